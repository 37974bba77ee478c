"""Reading and writing trials by file type (.c3d, .csv, .sto / .mot)."""

from __future__ import annotations

from pathlib import Path

from armrobot.errors import TrialError

from . import c3dfile, csvfile, motfile
from .trial import Trial, infer_side

SUFFIXES = (".c3d", ".csv", ".mot", ".sto")


def read_trial(path: str | Path, side: str | None = None) -> Trial:
    """Read a trial of any supported type; the side is inferred when not given."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".c3d":
        return c3dfile.read(path, side)
    if suffix in (".mot", ".sto"):
        return motfile.read(path, side)
    if suffix == ".csv":
        if side is None:
            probe = csvfile.read(path, "right")
            probe.side = infer_side(probe.channels, str(path))
            return probe
        return csvfile.read(path, side)
    raise TrialError(f"{path}: unknown trial file type {suffix!r} (expected {', '.join(SUFFIXES)})")


def trial_files(paths: list[str | Path], exclude: str | Path | None = None) -> list[Path]:
    """The trial files named by `paths` (files, or folders searched recursively), sorted;
    partial writes (hidden temporaries) and anything under `exclude` (e.g. a results folder) are left out.
    A path that does not exist is refused (TrialError) before any is listed."""
    missing = [str(p) for p in map(Path, paths) if not p.exists()]
    if missing:  # refused before any trial runs, so nothing is written
        raise TrialError(f"{missing[0]}: no such file or folder")
    skip = None if exclude is None else Path(exclude).resolve()
    out: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            out += sorted(f for f in p.rglob("*") if f.suffix.lower() in SUFFIXES and not f.name.startswith(".")
                          and not (skip is not None and skip in f.resolve().parents))
        else:
            out.append(p)
    return out
