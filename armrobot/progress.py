"""Progress of long runs: a bar on a terminal, one line per stage otherwise.

A log (CI, a batch script, ``> run.log``) gets no bar redraws, only each stage's line when it
ends (``verify: 96 trials in 4.1 s``), on stdout with the rest of the command's report; a
terminal gets tqdm's bar on stderr while a stage runs and the same line after it. stderr keeps
only warnings and errors, so a failed command's error is its only line there. Used by the commands; the Python API takes what they pass: a batch (verify,
replay, sweep) a wrapper of the finished jobs (:func:`bar_of`), a single run on the full plant
(inverse, forward) a ``progress(done, total)`` callback (:func:`meter`).
"""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Iterable, Iterator, TypeVar

T = TypeVar("T")


def on_terminal() -> bool:
    """Whether stderr is a terminal (a bar is drawn there)."""
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced or closed stderr
        return False


def say(line: str) -> None:
    """One progress line (on stdout: see the module's docstring)."""
    print(line, flush=True)


def bar(items: Iterable[T], total: int | None = None, desc: str = "", unit: str = "item") -> Iterator[T]:
    """`items`, with a bar while they come (a terminal) and then the line
    ``desc: N units in T s``."""
    start, count = time.perf_counter(), 0
    if on_terminal():
        from tqdm import tqdm

        items = tqdm(items, total=total, desc=desc, unit=unit, leave=False)
    for item in items:
        count += 1
        yield item
    say(f"{desc}: {count} {unit}{'' if count == 1 else 's'} in {time.perf_counter() - start:.1f} s")


@contextmanager
def stage(desc: str) -> Iterator[None]:
    """A stage with no count (writing figures, building a plant): its line ``desc in T s`` when
    it ends, nothing when it fails (its error says why)."""
    start = time.perf_counter()
    yield
    say(f"{desc} in {time.perf_counter() - start:.1f} s")


def bar_of(desc: str, unit: str, total: int | None = None):
    """A `progress` wrapper for the Python API (``progress=bar_of("verify", "trial", n)``)."""
    return lambda items: bar(items, total, desc, unit)


@contextmanager
def meter(desc: str, unit: str) -> Iterator:
    """A ``progress(done, total)`` callback for the loop inside one call (the full plant's samples
    or steps; the reduced plant's closed form and C loop call it not at all): a bar on a terminal
    while it is called, and the line ``desc in T s`` when the block ends."""
    shown: list = []

    def progress(done: int, total: int) -> None:
        if not on_terminal():
            return
        if not shown:
            from tqdm import tqdm

            shown.append(tqdm(total=total, desc=desc, unit=unit, leave=False))
        shown[0].update(done - shown[0].n)

    with stage(desc):
        try:
            yield progress
        finally:
            if shown:
                shown[0].close()
