"""OpenSim storage files (.sto / .mot): a header ending in ``endheader``, then a
tab-separated table whose first column is ``time``.

With ``inDegrees=yes`` the angular channels (names ending in Ang, Vel, Acc) are in
degrees in the file and in rad in the trial.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armrobot.errors import TrialError, write_file

from .trial import Trial, infer_side, numeric_rows

ANGULAR = ("Ang", "Vel", "Acc")


def _angular(name: str) -> bool:
    return name.endswith(ANGULAR)


def read(path: str | Path, side: str | None = None) -> Trial:
    """Read an OpenSim .sto / .mot trial."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise TrialError(f"{path}: cannot read: {getattr(e, 'strerror', None) or 'not a text file'}") from None
    try:
        end = next(i for i, l in enumerate(lines) if l.strip().lower() == "endheader")
    except StopIteration:
        raise TrialError(f"{path}: no 'endheader' line: not an OpenSim storage file") from None
    header = {}
    for line in lines[1:end]:
        if "=" in line:
            k, v = line.split("=", 1)
            header[k.strip()] = v.strip()
    degrees = header.get("inDegrees", "no").lower()
    if degrees not in ("yes", "no"):
        raise TrialError(f"{path}: header inDegrees={header['inDegrees']!r}: expected yes or no")
    if end + 1 >= len(lines):
        raise TrialError(f"{path}: no column labels after endheader")
    names = lines[end + 1].split("\t")
    names = [n.strip() for n in names]
    if not names or names[0] != "time":
        raise TrialError(f"{path}: the first column must be 'time', got {names[:1]}")
    table = numeric_rows(path, ((k, line.split()) for k, line in enumerate(lines[end + 2:], start=end + 3)
                                if line.strip()), len(names))
    if "nRows" in header and header["nRows"].isdigit() and int(header["nRows"]) != len(table):
        raise TrialError(f"{path}: header says nRows={header['nRows']}, the file has {len(table)} rows")
    scale = np.pi / 180.0 if degrees == "yes" else 1.0
    channels = {n: table[:, i] * (scale if _angular(n) else 1.0) for i, n in enumerate(names) if i > 0}
    return Trial(table[:, 0], channels, str(path), side or infer_side(channels, str(path)),
                 {"mot_header": lines[0].strip()})


def write(path: str | Path, trial: Trial, in_degrees: bool = True, force: bool = False) -> None:
    """Write `trial` as an OpenSim storage file (angles in degrees when `in_degrees`)."""
    path = Path(path)
    names = list(trial.channels)
    scale = 180.0 / np.pi if in_degrees else 1.0
    cols = [trial.time] + [trial.channels[n] * (scale if _angular(n) else 1.0) for n in names]
    head = [trial.metadata.get("mot_header", path.stem), "version=1", f"nRows={trial.time.size}",
            f"nColumns={len(names) + 1}", f"inDegrees={'yes' if in_degrees else 'no'}", "endheader",
            "\t".join(["time"] + names)]
    body = ["\t".join(repr(float(x)) for x in row) for row in np.column_stack(cols)]
    write_file(path, lambda tmp: tmp.write_text("\n".join(head + body) + "\n"), force)
