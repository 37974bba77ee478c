"""The fixed-step co-simulation master.

Start: every component is instantiated, given its parameters and taken out of
initialization mode; then outputs are passed to the connected inputs once, in
dependency order (an output is read after the inputs it depends on directly have been
set), so that a controller starts from the plant's real initial angles, not from zeros.

Steps (master step H, times t_k = t_start + k·H, the last exactly the stop time):

* ``gauss-seidel`` (default): components step in the order of the system; right after a
  component's step its outputs are passed on, so later components see values already
  at t_k+1. A controller placed after the plant thus acts on the plant's state at t_k+1
  with no delay; a component placed before another sees that one's outputs one step late.
* ``jacobi``: every component steps from t_k with the inputs it holds, then all outputs
  at t_k+1 are passed on — libcosim's fixed-step algorithm: every connection between
  two components carries one step of delay.

A component with its own step size m·H steps every m master steps, from t_k+1−m to
t_k+1 (it ends its step together with the master), and its outputs are held in between.
Recorded values are the values passed on (for a component that did not step, its last).
A component that refuses a step stops the run with its name, the time and the FMU's
logged message; with `retry_smaller` a component that can save its state is rolled back
and retries the step in halves (down to 1/16). A NaN or infinite output stops the run
naming the component, the variable and the time.
"""

from __future__ import annotations

import math
import time
import warnings
from ctypes import Array, c_double
from itertools import chain
from operator import itemgetter
from pathlib import Path
from typing import Callable

import numpy as np

from . import types
from .checks import check
from .components import Component, StepRefused, Terminated, load
from .recording import BLOCK, MemoryRecording, Recording, Result, check_room
from .system import Connection, CosimError, CosimWarning, System

ORDERINGS = ("gauss-seidel", "jacobi")
MAX_HALVINGS = 4
__all__ = ["Result", "Run", "simulate", "CosimWarning"]


def step_count(start: float, stop: float, step: float, what: str = "--stop-time") -> int:
    """Number of steps of size `step` from `start` to `stop`; they must fit (to 1e-9 of a step)."""
    if not (math.isfinite(step) and step > 0):
        raise CosimError(f"--step {step!r}: must be a positive number of seconds")
    if not (math.isfinite(stop) and stop > start):
        raise CosimError(f"{what} {stop!r}: must be after the start time {start!r} s")
    n = round((stop - start) / step)
    if n < 1 or abs(n * step - (stop - start)) > 1e-9 * step:
        raise CosimError(f"{what} {stop!r}: the run from {start!r} s is not a whole number of {step!r} s steps")
    return n


def multiples(components: dict[str, Component], step: float) -> dict[str, int]:
    """Each component's step as a whole number of master steps."""
    out = {}
    for name, c in components.items():
        h = c.step_size or step
        m = round(h / step)
        if m < 1 or abs(m * step - h) > 1e-9 * step:
            raise CosimError(f"component {name}: its step size {h!r} s is not a whole multiple of the master's "
                             f"{step!r} s")
        out[name] = m
    return out


class Run:
    """One co-simulation run of a system (see the module docstring). `strict`: a warning (e.g.
    an unconnected input) is an error instead."""

    def __init__(self, system: System, folder: Path | None = None, strict: bool = False):
        if len({c.name for c in system.components}) != len(system.components):
            raise CosimError(f"system {system.name}: two components have the same name")
        for c in system.components:
            if not c.name or "." in c.name:
                raise CosimError(f"system {system.name}: component name {c.name!r} must be non-empty, without '.'")
        self.system = system
        self.components: dict[str, Component] = {}
        try:
            for spec in system.components:
                self.components[spec.name] = load(spec, folder)
            bound = {(s.name, p) for s in system.components for p in s.parameters}
            self.order, self.warnings = check(self.components, system.connections, bound)
            self.warnings[:0] = [w for c in self.components.values() for w in c.warnings]
            if strict and self.warnings:
                raise CosimError(f"system {system.name}: {self.warnings[0]} (--strict makes warnings errors)")
        except BaseException:
            self.close()
            raise
        for message in self.warnings:
            warnings.warn(f"system {system.name}: {message}", CosimWarning, stacklevel=3)
        self.fed = {c.end: c.start for c in system.connections}
        self.targets: dict[str, dict[str, list[Connection]]] = {}  # source -> destination -> connections
        for c in system.connections:
            self.targets.setdefault(c.start[0], {}).setdefault(c.end[0], []).append(c)
        self.cache: dict[tuple[str, str], object] = {}  # the initial exchange's values
        # wall seconds of the last simulate: "start" (instantiation, initial exchange) and "steps"
        self.wall: dict[str, float] = {}

    def close(self) -> None:
        """Free every component."""
        for c in self.components.values():
            c.close()

    # -- value passing --------------------------------------------------------------
    def _read(self, name: str, t: float, variables: list[str]) -> None:
        values = self.components[name].get(variables)
        _check_finite(name, t, variables, values)
        for v, x in zip(variables, values):
            self.cache[name, v] = x

    def _initial_exchange(self, t: float) -> None:
        for comp, var in self.order:
            if self.components[comp].ports[var].causality == "output":
                self._read(comp, t, [var])
            elif (comp, var) in self.fed:  # an unconnected input keeps its start value
                self.components[comp].set({var: self.cache[self.fed[comp, var]]})

    def _step(self, name: str, t: float, h: float, retry: bool, depth: int = 0) -> None:
        comp = self.components[name]
        state = comp.get_state() if retry and comp.can_rollback else None
        try:
            comp.do_step(t, h)
        except StepRefused:
            if state is None or depth >= MAX_HALVINGS:
                raise
            comp.set_state(state)
            self._step(name, t, h / 2, retry, depth + 1)
            self._step(name, t + h / 2, h / 2, retry, depth + 1)
        finally:
            if state is not None:
                comp.free_state(state)

    # -- the run ------------------------------------------------------------------------
    def simulate(self, stop_time: float, step: float, ordering: str = "gauss-seidel",
                 record: list[str] | None = None, retry_smaller: bool = False, progress: bool = False,
                 recording: Callable[[list[str], list[str]], Recording] | None = None):
        """Run from the system's start time to `stop_time` with master step `step` (s); the
        recorded rows go to ``recording(names, types)`` (default: a :class:`Result` in memory),
        whose ``finish()`` this returns."""
        if ordering not in ORDERINGS:
            raise CosimError(f"--ordering {ordering!r}: expected {' or '.join(ORDERINGS)}")
        t0 = float(self.system.start_time)
        n = step_count(t0, stop_time, step)
        every = multiples(self.components, step)
        names = record or [f"{c}.{o}" for c, comp in self.components.items() for o in comp.outputs()]
        columns = [self._recorded(r) for r in names]
        kinds = [self.components[c].ports[v].type for c, v in columns]
        sink = (recording or MemoryRecording)(names, kinds)
        try:
            check_room(f"the run to {stop_time:g} s in steps of {step:g} s", n + 1, kinds, sink)
            result = self._run(sink, columns, t0, n, stop_time, step, every, ordering, retry_smaller, progress)
        except BaseException:
            getattr(sink, "abandon", lambda: None)()
            raise
        return result

    def _run(self, sink: Recording, columns, t0: float, n: int, stop_time: float, step: float, every, ordering: str,
             retry_smaller: bool, progress: bool):
        reads = {c: sorted({o for (cc, o) in columns if cc == c} | {s[1] for s in self.fed.values() if s[0] == c})
                 for c in self.components}
        began = time.perf_counter()
        for comp in self.components.values():
            comp.start(t0)
        self._initial_exchange(t0)
        bus, lanes = self._lanes(reads, every, step, retry_smaller)
        for lane in lanes:
            lane.take(t0)
        row = np.frombuffer(bus, dtype=np.float64)  # every float value passed on (the bus's layout)
        index = {(lane.name, v): lane.offset + j for lane in lanes for j, v in enumerate(lane.variables)}
        others = {(lane.name, v): lane.first + j for lane in lanes for j, v in enumerate(lane.others)}
        picks = [(index[key], True) if key in index else (others[key], False) for key in columns]
        objects = _object_row(lanes)
        steps = None
        if progress:  # no tqdm object otherwise: it would make a multiprocessing lock in a batch's worker
            from tqdm import tqdm

            steps = tqdm(total=n, unit="step", desc="cosim", disable=None, leave=False)
        started = time.perf_counter()
        try:
            _record(sink, picks, np.array([t0]), row[None, :].copy(), [objects()] if objects else [])
            history = np.empty((min(BLOCK, n), len(bus)))  # a block of rows of the bus, handed on when full
            for first in range(0, n, BLOCK):
                ks = range(first, min(n, first + BLOCK))
                rows = [] if objects else None
                done, ending = _steps(lanes, ks, t0, step, ordering == "jacobi", row, history, objects, rows)
                times = t0 + step * np.arange(ks.start + 1, ks.start + done + 1)
                if ks.start + done == n:
                    times[-1] = stop_time
                _record(sink, picks, times, history[:done], rows or [])
                if steps is not None:
                    steps.update(done)
                if ending is not None and ks.start + done < n:
                    warnings.warn(f"system {self.system.name}: {ending}; the run ends there", CosimWarning, stacklevel=4)
                if ending is not None:
                    break
        finally:
            if steps is not None:
                steps.close()
        self.wall = {"start": started - began, "steps": time.perf_counter() - started}
        return sink.finish()

    def _lanes(self, reads: dict[str, list[str]], every: dict[str, int], step: float,
               retry: bool) -> tuple[Array, list[_Lane]]:
        """The run resolved once: one float64 bus holding every float value read (component by
        component, `reads` order; other types beside it, in Python lists), and per component
        its step, its reader into its part of the bus and one push per destination (one set,
        after a gather from the bus unless the values lie there in order; values of other types
        through the destination's own setters)."""
        floats = {name: [v for v in variables if types.is_float(self.components[name].ports[v].type)]
                  for name, variables in reads.items()}
        bus = (c_double * sum(len(v) for v in floats.values()))()
        lanes, offset, first = [], 0, 0
        for name, comp in self.components.items():
            variables = floats[name]
            others = [v for v in reads[name] if v not in variables]
            values = (c_double * len(variables)).from_buffer(bus, offset * 8)
            stepper = comp.do_step if not (retry and comp.can_rollback) else (
                lambda t, h, name=name: self._step(name, t, h, True))
            read_others = (lambda comp=comp, others=others: comp.get(others)) if others else None
            lanes.append(_Lane(name, variables, values, offset, comp.reader(variables, values), stepper,
                               every[name], every[name] * step, float(self.system.start_time),
                               others, first, read_others))
            offset += len(variables)
            first += len(others)
        for lane in lanes:
            for destination, connections in self.targets.get(lane.name, {}).items():
                on_bus = [c for c in connections if c.start[1] in lane.variables]
                if on_bus:
                    lane.pushes.append(self._float_push(bus, lane, destination, on_bus))
                rest = [c for c in connections if c.start[1] not in lane.variables]
                if rest:
                    lane.pushes.append(_object_push(lane, self.components[destination], rest))
        return bus, lanes

    def _float_push(self, bus, lane: _Lane, destination: str, connections: list[Connection]) -> Callable[[], None]:
        """One set of `connections`' inputs of `destination` from `lane`'s part of the bus."""
        positions = [lane.variables.index(c.start[1]) for c in connections]
        contiguous = positions == list(range(positions[0], positions[0] + len(positions)))
        # values that lie in order in the source's part of the bus are set from there
        inputs = (c_double * len(positions)).from_buffer(bus, (lane.offset + positions[0]) * 8) \
            if contiguous else (c_double * len(positions))()
        write = self.components[destination].writer([c.end[1] for c in connections], inputs)
        return write if contiguous else _gather(lane.view, positions, inputs, write)

    def _recorded(self, name: str) -> tuple[str, str]:
        comp, _, var = name.partition(".")
        if comp not in self.components or self.components[comp].ports.get(var) is None:
            raise CosimError(f"--record {name}: no such <component>.<variable> in the system")
        port = self.components[comp].ports[var]
        if port.causality != "output":
            raise CosimError(f"--record {name}: is not an output")
        if port.type not in types.KNOWN:
            raise CosimError(f"--record {name}: {port.type} variables are not supported")
        return comp, var


def _record(sink: Recording, picks, times, floats: np.ndarray, objects: list) -> None:
    """Hand a block of rows to `sink`: each recorded column from the float rows or the object rows."""
    sink.add(times, [floats[:, j] if on_bus else [r[j] for r in objects] for j, on_bus in picks])


class _Lane:
    """One component's part of a run (see :meth:`Run._lanes`)."""

    __slots__ = ("name", "variables", "values", "view", "offset", "read", "step", "every", "h", "last", "pushes",
                 "others", "first", "objects", "read_others")

    def __init__(self, name: str, variables: list[str], values, offset: int, read: Callable[[], None],
                 step: Callable[[float, float], None], every: int, h: float, last: float,
                 others: list[str] = (), first: int = 0, read_others: Callable[[], list] | None = None):
        self.name, self.variables, self.values, self.offset, self.read = name, variables, values, offset, read
        self.view = memoryview(values).cast("B").cast("d")  # the same float64 values, fast to iterate
        self.step, self.every, self.h, self.last = step, every, h, last  # h = every · master step (s)
        self.pushes: list[Callable[[], None]] = []
        # values of other types than floats (integers, Booleans, Strings, Binaries), read in one get
        self.others, self.first, self.read_others = list(others), first, read_others
        self.objects: list = [None] * len(self.others)

    def take(self, t: float) -> None:
        """Read the component's values at `t` (s) into the bus; a NaN or infinite one stops the run."""
        self.read()
        # a sum is finite only if every value is: one C-level pass over the memoryview (iterating
        # the ctypes array costs ~1 µs); when it is not (or finite values overflowed),
        # _check_finite names the first bad value or finds none
        if not math.isfinite(sum(self.view)):
            _check_finite(self.name, t, self.variables, self.values)
        if self.read_others is not None:
            self.objects[:] = self.read_others()


def _object_row(lanes: list[_Lane]) -> Callable[[], tuple] | None:
    """The values of other types than floats of every lane, as one tuple (None when there are none)."""
    carrying = [lane for lane in lanes if lane.others]
    if not carrying:
        return None
    return lambda: tuple(chain.from_iterable(lane.objects for lane in carrying))


def _object_push(lane: _Lane, destination: Component, connections: list[Connection]) -> Callable[[], None]:
    """Set `connections`' inputs of `destination` from `lane`'s values of other types, each
    converted to its input's type (the connection check allowed only conversions that keep it)."""
    moves = [(c.end[1], lane.others.index(c.start[1]), types.transfer(destination.ports[c.end[1]].type))
             for c in connections]

    def push() -> None:
        destination.set({end: convert(lane.objects[j]) for end, j, convert in moves})
    return push


def _steps(lanes: list[_Lane], steps: range, t0: float, step: float, jacobi: bool, row: np.ndarray,
           history: np.ndarray, objects: Callable[[], tuple] | None = None,
           rows: list | None = None) -> tuple[int, Terminated | None]:
    """The master's steps k of `steps` (master step `step`, s, from `t0`): every lane due steps
    from its last time over its own h, then its values are read into the bus and pushed on, at
    once (Gauss-Seidel) or after every due lane has stepped and been read (Jacobi); the bus
    (`row`, a view of it) after step k is copied into ``history[k - steps.start]`` (and the
    values of other types, ``objects()``, appended to `rows`). Returns the steps done and, when
    a component ended the simulation (that step still completed), its Terminated."""
    single_rate = all(lane.every == 1 for lane in lanes)
    first, ending = steps.start, None
    for k in steps:
        t_next = t0 + (k + 1) * step
        due = lanes if single_rate else [lane for lane in lanes if (k + 1) % lane.every == 0]
        for lane in due:
            try:
                lane.step(lane.last, lane.h)
            except Terminated as e:  # the other components still end this step, then the run ends
                ending = e
            lane.last = t_next
            if not jacobi:
                lane.take(t_next)
                for push in lane.pushes:
                    push()
        if jacobi:
            for lane in due:
                lane.take(t_next)
            for lane in due:
                for push in lane.pushes:
                    push()
        history[k - first] = row
        if objects is not None:
            rows.append(objects())
        if ending is not None:
            return k + 1 - first, ending
    return len(steps), None


def _gather(source, positions: list[int], inputs, write: Callable[[], None]) -> Callable[[], None]:
    """Copy `source[positions]` into `inputs`, then `write()` them to the destination."""
    if len(positions) == 1:
        (j,) = positions

        def push() -> None:
            inputs[0] = source[j]
            write()
    else:
        pick = itemgetter(*positions)

        def push() -> None:
            inputs[:] = pick(source)
            write()
    return push


def _check_finite(name: str, t: float, variables: list[str], values) -> None:
    """A CosimError naming the first NaN or infinite float of `values` (outputs of `name` at t, s)."""
    for v, x in zip(variables, values):
        if isinstance(x, float) and not math.isfinite(x):
            raise CosimError(f"component {name}: output {v} = {x!r} at t = {t:.9g} s")


def simulate(system: System, stop_time: float | None = None, step: float | None = None,
             ordering: str = "gauss-seidel", record: list[str] | None = None, retry_smaller: bool = False,
             progress: bool = False, folder: str | Path | None = None, strict: bool = False,
             recording: Callable[[list[str], list[str]], Recording] | None = None):
    """Co-simulate `system` (stop time and step default to its experiment); see :class:`Run`.
    Returns the :class:`Result`, or what `recording`'s ``finish()`` gives (e.g. a CSV file's rows)."""
    stop_time = system.stop_time if stop_time is None else stop_time
    step = system.step_size if step is None else step
    if stop_time is None or step is None:
        raise CosimError(f"system {system.name}: give the stop time and the step (the system has no default)")
    run = Run(system, None if folder is None else Path(folder), strict)
    try:
        return run.simulate(float(stop_time), float(step), ordering, record, retry_smaller, progress, recording)
    finally:
        run.close()
