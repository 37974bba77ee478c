"""Where a run's recorded values go, a block of rows at a time: into memory (a :class:`Result`)
or straight into a CSV file (:class:`CsvRecording`, written as the run goes, so a long run
holds one block, not every row). Each column keeps its variable's type (:func:`.types.dtype`:
integers exact, not rounded through float64). A run whose rows cannot fit, in memory or on
the disk, is refused before its first step (:func:`check_room`)."""

from __future__ import annotations

import csv
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armrobot.errors import atomic_write, refuse_overwrite, writing

from . import types
from .system import CosimError

BLOCK = 4096  # rows held before they are handed on
# CSV characters per value, at most (a float's repr, an Int64 with its sign, Boolean 1 / 0); text columns a guess
CSV_WIDTH = {np.float64: 25, np.int64: 21, np.uint64: 21, bool: 2, object: 33}


@dataclass
class Result:
    """Recorded values: `times` (s) and one column per ``<component>.<variable>``, each of its
    variable's type (float64; int64 / uint64 for integers and Enumerations; bool; str / bytes)."""

    names: list[str]
    times: np.ndarray
    data: dict[str, np.ndarray]

    def column(self, name: str) -> np.ndarray:
        """The recorded series `name` (``<component>.<variable>``)."""
        return self.data[name]

    def columns(self) -> dict[str, np.ndarray]:
        """``time`` first, then every recorded series, by name."""
        return {"time": self.times, **self.data}

    @property
    def values(self) -> np.ndarray:
        """Every recorded column side by side, (times, names) (an object array when a column is
        not float64)."""
        columns = [self.data[n] for n in self.names]
        kind = np.float64 if all(c.dtype == np.float64 for c in columns) else object
        return np.column_stack(columns).astype(kind) if columns else np.empty((self.times.size, 0))


class Recording:
    """Rows handed on a block at a time: :meth:`add` (times and one array per column), then
    :meth:`finish` once the run has ended."""

    def __init__(self, names: list[str], kinds: list[str]):
        self.names, self.dtypes = names, [types.dtype(k) for k in kinds]

    def add(self, times: np.ndarray, columns: list) -> None:
        raise NotImplementedError

    def finish(self):
        """What the run returns."""


class MemoryRecording(Recording):
    """Every row kept in memory; :meth:`finish` gives the :class:`Result`."""

    def __init__(self, names: list[str], kinds: list[str]):
        super().__init__(names, kinds)
        self.blocks: list[tuple[np.ndarray, list]] = []

    def add(self, times, columns) -> None:
        # copies: a block's float columns are views of the run's block buffer, which the next block overwrites
        self.blocks.append((np.array(times), [np.array(c, dtype=d) for c, d in zip(columns, self.dtypes)]))

    def finish(self) -> Result:
        times = np.concatenate([t for t, _ in self.blocks])
        data = {n: np.concatenate([block[k] for _, block in self.blocks]).astype(d, copy=False)
                for k, (n, d) in enumerate(zip(self.names, self.dtypes))}
        return Result(self.names, times, data)


class CsvRecording(Recording):
    """Rows written to `path` as they come (a temporary file beside it, renamed when the run
    has ended: a failed run leaves no half-written file under the user's name, and an
    existing `path` as it was). Floats as their repr (round-trip exact), integers whole;
    :meth:`finish` gives the number of rows and the first and last time."""

    def __init__(self, path: str | Path, names: list[str], kinds: list[str], force: bool = False):
        super().__init__(names, kinds)
        self.path = Path(path)
        refuse_overwrite(self.path, force)
        self._context = atomic_write(self.path)
        self._temporary = self._context.__enter__()
        self.rows, self.first, self.last = 0, None, None
        with writing(self.path):
            self._file = self._temporary.open("w", newline="")
            self._writer = csv.writer(self._file)
            self._writer.writerow(["time", *names])

    def add(self, times, columns) -> None:
        text = [[types.text(x) for x in c] for c in columns]
        with writing(self.path):
            self._writer.writerows(zip([repr(float(t)) for t in times], *text))
            self._file.flush()  # on the disk as the run goes, not in a buffer
        self.rows += len(times)
        self.first = float(times[0]) if self.first is None else self.first
        self.last = float(times[-1])

    def finish(self) -> tuple[int, float, float]:
        with writing(self.path):
            self._file.close()
        self._context.__exit__(None, None, None)
        return self.rows, self.first, self.last

    def abandon(self) -> None:
        """Remove the temporary file (a run that failed)."""
        self._file.close()
        self._context.__exit__(CosimError, CosimError("abandoned"), None)


def check_room(what: str, rows: int, kinds: list[str], recording: Recording) -> None:
    """Refuse, naming the sizes, a run of `rows` rows of columns of `kinds` (time first) that
    cannot fit: its CSV on the free disk beside a CsvRecording's file, or its rows in the
    memory available (a MemoryRecording)."""
    dtypes = [np.float64] + [types.dtype(k) for k in kinds]
    if isinstance(recording, CsvRecording):
        need = rows * sum(CSV_WIDTH.get(d, 33) for d in dtypes)
        folder = next(p for p in (recording.path.parent, *recording.path.parents) if p.exists())
        free = shutil.disk_usage(folder).free
        where = f"the disk holding {folder} has {_size(free)} free"
    else:
        need = rows * 8 * len(dtypes)
        free = _available_memory()
        where = f"{_size(free)} of memory is available"
    if free is not None and need > free:
        raise CosimError(f"{what}: {rows} rows of {len(dtypes)} columns need about {_size(need)} and {where}: "
                         "record fewer variables (--record), or run a shorter time or with a longer step")


def _available_memory() -> int | None:
    """Bytes of memory available to a new allocation (Linux's MemAvailable), None when unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} TiB"
