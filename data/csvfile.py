"""CSV trials: a header row of channel names, one of them `time` (s); SI units."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from armrobot.errors import TrialError, write_file

from .trial import Trial, numeric_rows


def read(path: str | Path, side: str = "right", numeric_only: bool = False) -> Trial:
    """Read a CSV trial; malformed files raise a TrialError naming the file and the problem.
    `numeric_only`: columns that are not all numbers (a co-simulation's strings, binaries) are
    left out instead of refused."""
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
    body = [(k, row) for k, row in enumerate(rows[1:], start=2) if row]
    if numeric_only:
        keep = [i for i, h in enumerate(header) if h == "time" or all(_is_number(row[i]) for _, row in body
                                                                       if i < len(row))]
        header = [header[i] for i in keep]
        body = [(k, [row[i] for i in keep if i < len(row)]) for k, row in body]
    table = numeric_rows(path, body, len(header))
    columns = {h: table[:, i] for i, h in enumerate(header)}
    time = columns.pop("time")
    return Trial(time, columns, str(path), side)


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def write(path: str | Path, columns: dict[str, np.ndarray], force: bool = False) -> None:
    """Write columns (the first should be `time`) to CSV; an existing file needs `force`."""
    path = Path(path)
    names = list(columns)
    table = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])

    def write_table(tmp: Path) -> None:
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(names)
            w.writerows([[repr(float(x)) for x in row] for row in table])

    write_file(path, write_table, force)
