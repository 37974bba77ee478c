"""Parameter sets: JSON objects of named numbers, checked against the names a builder needs."""

from __future__ import annotations

import json
import math
from importlib import resources
from pathlib import Path

from armrobot.errors import DescriptionError

from ..description import read_json_object


# Read at import: an FMU's unpacked copy of this package may be deleted while it runs.
_BUNDLED = {f.name: f.read_text() for f in resources.files("armrobot.models.robots").iterdir() if f.name.endswith(".json")}


def bundled(filename: str) -> dict:
    """A parameter set shipped in this package (with its `_comment` fields)."""
    return json.loads(_BUNDLED[filename])


def read(source: str | Path | dict, required: tuple[str, ...], defaults: dict | None = None) -> dict[str, float]:
    """Read a parameter set (file path or dict) and check it.

    Keys starting with ``_`` are comments. Missing, unknown and non-finite
    parameters are errors that name the parameter and the source.
    """
    where = "<parameters>" if isinstance(source, dict) else str(source)
    raw = dict(source) if isinstance(source, dict) else read_json_object(source)
    values = dict(defaults or {})
    values.update({k: v for k, v in raw.items() if not k.startswith("_")})
    unknown = sorted(set(values) - set(required))
    if unknown:
        raise DescriptionError(f"{where}: unknown parameter(s) {unknown}")
    missing = [k for k in required if k not in values]
    if missing:
        raise DescriptionError(f"{where}: missing parameter(s) {missing}")
    out = {}
    for k in required:
        v = values[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DescriptionError(f"{where}: parameter {k!r} must be a finite number, got {v!r}")
        out[k] = float(v)
    return out
