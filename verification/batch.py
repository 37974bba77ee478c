"""Running independent jobs (trials, sweep points) on local processes or on a Dask cluster.

A job is a pure function of its inputs: ``function(job)`` reads its file, builds its own
plant and returns a picklable result, with no shared state. So a job may run anywhere
and any number of times, and the results, returned in the order of the jobs, do not
depend on the engine: ``--jobs 1``, ``--jobs N`` (local processes) and ``--dask ADDRESS``
give the same values.

Dask: ``"local"`` starts a :class:`distributed.LocalCluster` of worker processes on this
machine (bound to 127.0.0.1, no dashboard) and closes it afterwards; any other address
(``tcp://host:8786``) is a running ``dask.distributed`` scheduler, whose workers need
armrobot installed. A worker lost mid-run has its jobs resubmitted by the scheduler
(each job is one task with a key derived from its inputs); a job that raises is retried
``RETRIES`` times before its error is raised here.
"""

from __future__ import annotations

import logging
import os
import socket
import sys
from contextlib import contextmanager
from typing import Any, Callable, Iterable, Iterator

from armrobot.errors import ArmrobotError

LOCAL = "local"
RETRIES = 2            # an exception in a job (not a lost worker: that is resubmitted anyway)
LOCAL_WORKERS = 2      # --dask local: one single-threaded worker process per core of a 2-core machine
Progress = Callable[[Iterable], Iterable]


def report_errors(messages: Iterable[str]) -> None:
    """Each failed job's one-line message on stderr, as the CLI prints an error."""
    for message in messages:
        print(f"armrobot: error: {message}", file=sys.stderr)


def require_success(succeeded: int, errors: Iterable[str], line: str) -> None:
    """When no job of a batch succeeded (`succeeded` 0): each job's error (:func:`report_errors`),
    then ArmrobotError `line`, raised before anything is written so an earlier run's outputs stay."""
    if not succeeded:
        report_errors(errors)
        raise ArmrobotError(line)


def run(function: Callable[[Any], Any], jobs: list, processes: int = 1, dask: str | None = None,
        progress: Progress | None = None) -> list:
    """``[function(j) for j in jobs]``, on `processes` local processes or the Dask scheduler `dask`.

    `function` must be importable by name (a module-level function) and each job
    picklable; `progress` wraps the iterable of completed jobs (e.g. a tqdm bar).
    """
    progress = progress or (lambda xs: xs)
    if processes < 1:
        raise ArmrobotError(f"--jobs: expected a number of processes of at least 1, got {processes}")
    if dask is not None:
        if processes > 1:
            raise ArmrobotError(f"--jobs {processes} and --dask {dask}: give one (the cluster sets its own workers)")
        with dask_client(dask) as client:
            return on_dask(client, function, jobs, progress)
    if processes == 1 or len(jobs) < 2:
        return [function(j) for j in progress(jobs)]
    from multiprocessing import get_context

    with get_context("spawn").Pool(min(processes, len(jobs))) as pool:
        return list(progress(pool.imap(function, jobs)))


def on_dask(client, function: Callable[[Any], Any], jobs: list, progress: Progress | None = None,
            on_result: Callable[[int], None] | None = None) -> list:
    """Run the jobs as tasks of `client`'s cluster; results in job order.

    `on_result(n)` is called after the n-th completed job (n from 1), e.g. to report.
    """
    from dask.base import tokenize
    from distributed import as_completed

    progress = progress or (lambda xs: xs)
    # one key per job, from its inputs: a resubmitted or retried job is the same task
    keys = [f"armrobot-job-{i}-{tokenize(function.__module__, function.__qualname__, job)}"
            for i, job in enumerate(jobs)]
    futures = client.map(function, jobs, key=keys, retries=RETRIES, pure=True)
    order = {f.key: i for i, f in enumerate(futures)}
    results: list = [None] * len(jobs)
    for n, future in enumerate(progress(as_completed(futures)), start=1):
        results[order[future.key]] = future.result()
        if on_result:
            on_result(n)
    return results


@contextmanager
def dask_client(address: str, timeout: float = 10.0) -> Iterator:
    """A connected :class:`distributed.Client`: a new local cluster for ``"local"``, else the
    scheduler at `address`, given `timeout` seconds to answer."""
    from distributed import Client, LocalCluster

    if address == LOCAL:
        # the workers start with no tasks; 127.0.0.1 keeps the cluster off the network
        with LocalCluster(n_workers=min(LOCAL_WORKERS, os.cpu_count() or 1), threads_per_worker=1, processes=True,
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
