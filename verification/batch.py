"""Running independent jobs (trials, sweep points) on local processes or on a Dask cluster.

A job is a pure function of its inputs: ``function(job)`` reads its file, builds its own
plant and returns a picklable result, with no shared state. So a job may run anywhere
and any number of times, and the results, returned in the order of the jobs, do not
depend on the engine: ``--jobs 1``, ``--jobs N`` (local processes) and ``--dask ADDRESS``
give the same values.

Every job runs in a worker process, ``--jobs 1`` too, so that a job whose process dies (a
crash in a library, e.g. the c3d reader on a damaged file, or a kill by the out-of-memory
killer) cannot take the batch down: the jobs that were running when a worker died are run
again, each in a process of its own; one that dies there too is reported through
``crashed(job, why)``, and the other jobs are finished.

Dask: ``"local"`` starts a :class:`distributed.LocalCluster` of worker processes on this
machine (bound to 127.0.0.1, no dashboard) and closes it afterwards; any other address
(``tcp://host:8786``) is a running ``dask.distributed`` scheduler, whose workers need
armrobot installed. A worker lost mid-run has its jobs resubmitted by the scheduler
(each job is one task with a key derived from its inputs); a job whose workers keep dying
(``KilledWorker``) is reported through ``crashed``; a job that raises is retried
``RETRIES`` times before its error is raised here.

Local processes can be kept for several batches (:func:`workers`: a verify run's trials, then its
figures), so that each batch after the first finds its workers started and their imports done.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
from contextlib import contextmanager
from typing import Any, Callable, Generator, Iterable, Iterator

from armrobot.errors import ArmrobotError

LOCAL = "local"
RETRIES = 2            # an exception in a job (not a lost worker: that is resubmitted anyway)
LOCAL_WORKERS = 2      # --dask local: one single-threaded worker process per core of a 2-core machine
LOCAL_ALLOWED_FAILURES = 1  # --dask local: a task whose worker dies runs once more; dying again, it is reported
Progress = Callable[[Iterable], Iterable]
Crashed = Callable[[Any, str], Any]  # (job, how its process died) -> the job's result


def report_errors(messages: Iterable[str]) -> None:
    """Each failed job's one-line message on stderr, as the CLI prints an error."""
    for message in messages:
        print(f"armrobot: error: {message}", file=sys.stderr)


def report_warnings(results: Iterable) -> None:
    """Each trial's warnings (``TrialResult.warnings``) on stderr, one line per file and warning
    (a sweep's points repeat them)."""
    for line in dict.fromkeys(f"{r.file}: {w}" for r in results for w in r.warnings):
        print(f"armrobot: warning: {line}", file=sys.stderr)


def require_success(succeeded: int, errors: Iterable[str], line: str) -> None:
    """When no job of a batch succeeded (`succeeded` 0): each job's error (:func:`report_errors`),
    then ArmrobotError `line`, raised before anything is written so an earlier run's outputs stay."""
    if not succeeded:
        report_errors(errors)
        raise ArmrobotError(line)


def run(function: Callable[[Any], Any], jobs: list, processes: int = 1, dask: str | None = None,
        progress: Progress | None = None, crashed: Crashed | None = None, pool: Workers | None = None) -> list:
    """``[function(j) for j in jobs]``, on `processes` local worker processes or the Dask scheduler `dask`.

    `function` must be importable by name (a module-level function) and each job
    picklable; `progress` wraps the iterable of completed jobs (e.g. a tqdm bar).
    `crashed(job, why)` is the result of a job whose process died running it, alone too
    (`why` says how, e.g. ``SIGSEGV``); without it such a job raises ArmrobotError.
    `pool`: local processes kept across batches (:func:`workers`; its size, not `processes`).
    """
    progress = progress or (lambda xs: xs)
    crashed = crashed or _refuse_crashed
    if processes < 1:
        raise ArmrobotError(f"--jobs: expected a number of processes of at least 1, got {processes}")
    if dask is not None:
        if processes > 1:
            raise ArmrobotError(f"--jobs {processes} and --dask {dask}: give one (the cluster sets its own workers)")
        with dask_client(dask) as client:
            return on_dask(client, function, jobs, progress, crashed=crashed)
    results: list = [None] * len(jobs)
    for k, result in progress(on_processes(function, jobs, processes, crashed, pool)):
        results[k] = result
    return results


class Workers:
    """Local worker processes kept for several batches (:func:`workers`): a pool that breaks
    (a worker died) is replaced by a new one for the next jobs, as a batch's own pool would be."""

    def __init__(self, processes: int):
        self.processes = processes
        self._executor = None

    def executor(self):
        """The live pool, started on first use."""
        from concurrent.futures import ProcessPoolExecutor

        if self._executor is None:
            self._executor = ProcessPoolExecutor(self.processes, mp_context=_spawn())
        return self._executor

    def discard(self) -> None:
        """Shut the pool down (a broken one, or at the end); the next job starts a new one."""
        if self._executor is not None:
            self._executor.shutdown(wait=True, cancel_futures=True)
            self._executor = None

    def run(self, function: Callable[[Any], Any], jobs: list, crashed: Crashed | None = None) -> list:
        """:func:`run` of `jobs` on these workers."""
        return run(function, jobs, self.processes, crashed=crashed, pool=self)


@contextmanager
def workers(processes: int = 1, dask: str | None = None) -> Iterator[Workers | None]:
    """`processes` local worker processes for the batches of the block (:func:`run`'s `pool`),
    closed at its end; None with `dask` (the cluster has its own workers)."""
    if dask is not None:
        yield None
        return
    if processes < 1:
        raise ArmrobotError(f"--jobs: expected a number of processes of at least 1, got {processes}")
    kept = Workers(processes)
    try:
        yield kept
    finally:
        kept.discard()


def _refuse_crashed(job, why: str):
    raise ArmrobotError(f"a batch job's process died ({why}): {job!r}")


def on_processes(function: Callable[[Any], Any], jobs: list, processes: int, crashed: Crashed,
                 pool: Workers | None = None) -> Iterator[tuple[int, Any]]:
    """(job index, result) of every job as it completes, on `processes` worker processes.

    When a worker dies the pool breaks (:class:`~concurrent.futures.process.BrokenProcessPool`
    hears of it, where a multiprocessing.Pool would wait forever): the jobs the pool held then
    are each run again in a process of their own (:func:`alone`), where a job whose process dies
    again gets ``crashed(job, why)``; the jobs not handed out yet go to a new pool. `pool`: the
    kept workers to use (:func:`workers`), replaced when they break."""
    waiting = list(range(len(jobs)))
    while waiting:
        suspects, waiting = yield from _pool(function, jobs, waiting, processes, pool)
        for k in suspects:
            yield k, alone(function, jobs[k], crashed)


def _pool(function, jobs: list, indices: list[int], processes: int, kept: Workers | None = None
          ) -> Generator[tuple[int, Any], None, tuple[list[int], list[int]]]:
    """Run jobs `indices` on a pool (`kept`'s, else one of `processes` for these jobs), yielding
    (index, result). The pool holds one job per worker (a job is handed out as another completes),
    so that when it breaks the jobs it held are the only suspects: returns (those, the jobs not
    handed out), both empty when it did not break; a kept pool that broke is discarded."""
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    if kept is None:
        own = Workers(min(processes, len(indices)))
        try:
            return (yield from _pool(function, jobs, indices, own.processes, own))
        finally:
            own.discard()
    pool, processes = kept.executor(), kept.processes
    queue, held, lost, broken = list(reversed(indices)), {}, [], []

    def hand_out() -> None:
        while queue and not lost and len(held) < processes:
            try:
                held[pool.submit(function, jobs[queue[-1]])] = queue[-1]
            except BrokenProcessPool:  # it broke since the last wait: the held jobs will say so
                broken.append(True)
                return
            queue.pop()

    hand_out()
    while held:
        done, _ = wait(held, return_when=FIRST_COMPLETED)
        for future in done:
            k = held.pop(future)
            if isinstance(future.exception(), BrokenProcessPool):
                lost.append(k)
            else:
                yield k, future.result()  # a job's own exception is raised, as without a crash
        hand_out()
    if lost or broken:
        kept.discard()
    return sorted(lost), list(reversed(queue))


def alone(function: Callable[[Any], Any], job, crashed: Crashed):
    """`function(job)` in a process of its own; ``crashed(job, why)`` if that process dies."""
    context = _spawn()
    receive, send = context.Pipe(duplex=False)
    worker = context.Process(target=_send_result, args=(send, function, job), daemon=True)
    worker.start()
    send.close()  # the worker holds the only writing end: its death ends the wait below
    try:
        ok, value = receive.recv()
    except EOFError:
        worker.join()
        return crashed(job, _death(worker.exitcode))
    finally:
        receive.close()
    worker.join()
    if not ok:
        raise value
    return value


def _send_result(send, function, job) -> None:
    try:
        result = (True, function(job))
    except BaseException as e:  # raised in the batch's process, as a pool would
        result = (False, e)
    send.send(result)
    send.close()


def _death(exitcode: int | None) -> str:
    """How a worker process ended, for messages: ``SIGSEGV``, ``SIGKILL``, ``exit status 1``."""
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return name + {"SIGSEGV": ": a crash", "SIGKILL": ": killed, e.g. by the out-of-memory killer",
                       "SIGBUS": ": a crash", "SIGABRT": ": aborted"}.get(name, "")
    return f"exit status {exitcode}"


def _spawn():
    from multiprocessing import get_context

    return get_context("spawn")  # fresh interpreters: no state of this process's threads or plants


def on_dask(client, function: Callable[[Any], Any], jobs: list, progress: Progress | None = None,
            on_result: Callable[[int], None] | None = None, crashed: Crashed | None = None) -> list:
    """Run the jobs as tasks of `client`'s cluster; results in job order.

    `on_result(n)` is called after the n-th completed job (n from 1), e.g. to report;
    a job whose workers all died running it (``KilledWorker``) gets ``crashed(job, why)``.
    """
    from dask.base import tokenize
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    progress = progress or (lambda xs: xs)
    crashed = crashed or _refuse_crashed
    # one key per job, from its inputs: a resubmitted or retried job is the same task
    keys = [f"armrobot-job-{i}-{tokenize(function.__module__, function.__qualname__, job)}"
            for i, job in enumerate(jobs)]
    futures = client.map(function, jobs, key=keys, retries=RETRIES, pure=True)
    order = {f.key: i for i, f in enumerate(futures)}
    results: list = [None] * len(jobs)
    for n, future in enumerate(progress(as_completed(futures)), start=1):
        k = order[future.key]
        try:
            results[k] = future.result()
        except KilledWorker as e:
            results[k] = crashed(jobs[k], f"KilledWorker: {e.allowed_failures + 1} Dask workers died running it, "
                                          "a crash or a memory limit")
        if on_result:
            on_result(n)
    return results


@contextmanager
def dask_client(address: str, timeout: float = 10.0) -> Iterator:
    """A connected :class:`distributed.Client`: a new local cluster for ``"local"``, else the
    scheduler at `address`, given `timeout` seconds to answer."""
    from distributed import Client, LocalCluster

    if address == LOCAL:
        import dask

        # the workers start with no tasks; 127.0.0.1 keeps the cluster off the network; a worker holds
        # only the task it runs, so that a worker's death makes only that task suspect, and a task whose
        # worker dies is run once more (LOCAL_ALLOWED_FAILURES), as a local process's would be
        settings = {"distributed.scheduler.worker-saturation": 1.0,
                    "distributed.scheduler.allowed-failures": LOCAL_ALLOWED_FAILURES}
        with dask.config.set(settings), \
                LocalCluster(n_workers=min(LOCAL_WORKERS, os.cpu_count() or 1), threads_per_worker=1, processes=True,
                             host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
                Client(cluster) as client:
            yield client
        return
    if "://" not in address:
        raise ArmrobotError(f"--dask {address!r}: expected 'local' or a scheduler address such as tcp://127.0.0.1:8786")
    _check_reachable(address, timeout)
    try:
        client = Client(address, timeout=f"{timeout}s")
    except (OSError, TimeoutError) as e:
        raise ArmrobotError(f"--dask {address}: no Dask scheduler answered ({e})") from None
    with client:
        yield client


def _check_reachable(address: str, timeout: float) -> None:
    """Refuse a tcp:// scheduler address that accepts no connection, before a Client is made
    (a Client that fails to connect leaves its event-loop thread running in this process)."""
    scheme, _, rest = address.partition("://")
    host, _, port = rest.rpartition(":")
    if scheme != "tcp" or not port.isdigit():
        return  # other transports (tls, ws, inproc): the Client says what is wrong
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout).close()
    except OSError as e:
        raise ArmrobotError(f"--dask {address}: no Dask scheduler answered ({e.strerror or e})") from None
