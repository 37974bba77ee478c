"""CSV trials: a header row of channel names, one of them `time` (s); SI units."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from armrobot.errors import OutputExistsError, TrialError

from .trial import Trial


def read(path: str | Path, side: str = "right") -> Trial:
    """Read a CSV trial; malformed files raise a TrialError naming the file and the problem."""
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise TrialError(f"{path}: cannot read: {e.strerror}") from None
    except UnicodeDecodeError:
        raise TrialError(f"{path}: not a text CSV file") from None
    if not rows or not rows[0]:
        raise TrialError(f"{path}: empty file (expected a header row with a 'time' column)")
    header = [h.strip() for h in rows[0]]
    if "time" not in header:
        raise TrialError(f"{path}: no 'time' column in the header {header}")
    if len(set(header)) != len(header):
        raise TrialError(f"{path}: duplicate column names in the header")
    data = []
    for k, row in enumerate(rows[1:], start=2):
        if not row:
            continue
        if len(row) != len(header):
            raise TrialError(f"{path}: line {k} has {len(row)} fields, the header has {len(header)}")
        try:
            data.append([float(x) for x in row])
        except ValueError:
            raise TrialError(f"{path}: line {k} holds a field that is not a number") from None
    table = np.array(data, dtype=float).reshape(-1, len(header))
    columns = {h: table[:, i] for i, h in enumerate(header)}
    time = columns.pop("time")
    return Trial(time, columns, str(path), side)


def write(path: str | Path, columns: dict[str, np.ndarray], force: bool = False) -> None:
    """Write columns (the first should be `time`) to CSV; an existing file needs `force`."""
    path = Path(path)
    if path.exists() and not force:
        raise OutputExistsError(f"{path}: exists; use --force to overwrite")
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])
    if path.is_dir():
        raise OutputExistsError(f"{path}: is a folder, not a file name")
    tmp = path.with_name(path.name + ".part")
    try:
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names)
            w.writerows([[repr(float(x)) for x in row] for row in table])
        tmp.replace(path)
    except OSError as e:
        raise TrialError(f"{path}: cannot write: {e.strerror}") from None
