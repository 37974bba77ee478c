"""Parameter sets: JSON objects of named numbers, checked against what a builder needs.

Each builder declares its parameters as :class:`Spec` (unit, allowed range, meaning). A
set is read from a file or a dict; keys starting with ``_`` are comments. A user's set
may be partial (``{name: value}``): :func:`merged` lays it over the builder's bundled
set and says which names it changed. :func:`read` then checks every value: unknown,
missing, non-finite and out-of-range parameters are errors naming the source (the file),
the parameter, its value and the allowed range.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from armrobot.errors import DescriptionError, write_file
from armrobot.names import did_you_mean

from ..description import read_json_object


# Read at import: an FMU's unpacked copy of this package may be deleted while it runs.
_BUNDLED = {f.name: f.read_text() for f in resources.files("armrobot.models.robots").iterdir() if f.name.endswith(".json")}
ABOUT = "_about"  # the key of a written set's units, ranges and descriptions (a comment: read() skips it)


@dataclass(frozen=True)
class Spec:
    """One parameter: SI unit, allowed range [low, high] and what it is."""

    unit: str
    low: float
    high: float
    description: str

    def range_text(self) -> str:
        """The allowed range with its unit, for messages."""
        return f"[{self.low:g}, {self.high:g}] {self.unit}".rstrip()


class ParameterSet(dict):
    """A parameter dict that remembers where it came from (a file name, for messages)."""

    def __init__(self, values: dict, source: str):
        super().__init__(values)
        self.source = source


def bundled(filename: str) -> dict:
    """A parameter set shipped in this package (with its `_comment` fields)."""
    return json.loads(_BUNDLED[filename])


def source_of(parameters) -> str:
    """The file a parameter set came from, or a plain label for a set built in code."""
    return getattr(parameters, "source", "") or (str(parameters) if isinstance(parameters, (str, Path))
                                                 else "parameter set")


def load(source: str | Path | dict) -> ParameterSet:
    """A parameter set from a file (JSON object) or a dict, comments dropped, source kept."""
    raw = source if isinstance(source, dict) else read_json_object(source)
    return ParameterSet({k: v for k, v in raw.items() if not k.startswith("_")}, source_of(source))


def merged(source: str | Path | dict | None, default_file: str) -> tuple[ParameterSet, list[str]]:
    """`source` (partial or full) laid over the bundled set `default_file`; also the names whose value it changed."""
    base = load(bundled(default_file))
    if source is None:
        return ParameterSet(base, f"{default_file} (bundled)"), []
    given = load(source)
    changed = [k for k, v in given.items() if k not in base or base[k] != v]
    return ParameterSet({**base, **given}, given.source), changed


def _unknown(where: str, unknown: list[str], specs: dict[str, Spec], model: str) -> DescriptionError:
    """The error for parameter names `specs` lacks: a sweep's ``robot.<name>`` spelling is
    pointed to the plain name, a misspelt name gets the closest ones, and the model is named."""
    of = f" of {model}" if model else ""
    swept = [n for n in unknown if n.startswith("robot.")]
    if swept:  # a sweep grid's spelling: point to the plain name, or to the closest plain ones
        plain = swept[0][len("robot."):]
        name = (f"({plain!r})" if plain in specs else
                f"(it has no {plain!r}{did_you_mean(plain, specs)}: `armrobot params {model or 'MODEL'}` lists them)")
        return DescriptionError(f"{where}: unknown parameter {swept[0]!r}{of}: --params takes the robot's own names "
                                f"{name}; the 'robot.<name>' spelling is for sweep grids")
    return DescriptionError(f"{where}: unknown parameter(s) {unknown}{of}{did_you_mean(unknown[0], specs)} "
                            f"(`armrobot params {model or 'MODEL'}` lists the {len(specs)} it takes)")


def check_names(values: ParameterSet, specs: dict[str, Spec], model: str = "") -> None:
    """Refuse a set with names `specs` lacks (DescriptionError naming its source and `model`)."""
    unknown = sorted(set(values) - set(specs))
    if unknown:
        raise _unknown(values.source, unknown, specs, model)


def read(source: str | Path | dict, specs: dict[str, Spec], model: str = "") -> dict[str, float]:
    """A complete, checked parameter set (floats in SI units) from `source` (file or dict) for
    the builder of `model` (its name, for messages)."""
    values = load(source)
    where = values.source
    check_names(values, specs, model)
    missing = [k for k in specs if k not in values]
    if missing:
        shown = ", ".join(missing[:5]) + (f" and {len(missing) - 5} more" if len(missing) > 5 else "")
        raise DescriptionError(f"{where}: missing parameter(s) {shown}")
    out = {}
    for k, spec in specs.items():
        v = values[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DescriptionError(f"{where}: parameter {k!r} must be a finite number, got {v!r}")
        if not spec.low <= v <= spec.high:
            raise DescriptionError(f"{where}: parameter {k!r} = {v:g} {spec.unit} is outside its allowed range "
                                   f"{spec.range_text()} ({spec.description})")
        out[k] = float(v)
    return out


def read_for_builder(parameters: str | Path | dict | None, default_file: str,
                     specs: dict[str, Spec], model: str = "") -> tuple[dict[str, float], str]:
    """A builder's checked set (None: its bundled `default_file`) and the source its construction
    checks name; `model` is the builder's model name, for messages."""
    if parameters is None:
        return read(merged(None, default_file)[0], specs, model), default_file
    return read(parameters, specs, model), source_of(parameters)


def template(values: dict[str, float], specs: dict[str, Spec], comment: str) -> dict:
    """A full parameter set as written by ``armrobot params``: the values, plus units, ranges
    and descriptions under ``_about`` (a comment key, so the file reads back as is)."""
    about = {k: {"unit": s.unit, "range": [s.low, s.high], "description": s.description} for k, s in specs.items()}
    return {"_comment": comment, **{k: values[k] for k in specs}, ABOUT: about}


def write(path: str | Path, data: dict, force: bool = False) -> None:
    """Write a parameter set (JSON) through :func:`armrobot.errors.write_file` (an existing file
    is kept unless `force`, missing folders are created, the file is complete or absent)."""
    text = json.dumps(data, indent=1) + "\n"
    write_file(path, lambda temporary: temporary.write_text(text), force)


# Ranges shared by the builders: plausible for an exoskeleton fitted to an adult or a child
# (segment lengths of statures 1.0–2.5 m), wide enough for any real robot's calibration.
SEGMENT = (0.12, 0.80)      # m: shoulder-elbow, elbow-hand-rest
CRANK = (0.02, 0.20)        # m: cranks and the forearm's rear extension
PLANE = (-0.60, 0.60)       # m: a joint's position on the base plate
LINK_MASS = (1e-3, 10.0)    # kg
LINK_INERTIA = (1e-7, 1.0)  # kg·m², about the centre of mass, vertical axis
ROTOR_INERTIA = (0.0, 0.1)  # kg·m², after the gear
ANGLE = (-2 * math.pi, 2 * math.pi)  # rad


def mass_specs(link: str, what: str) -> dict[str, Spec]:
    """Mass (``<link>_M``) and inertia (``<link>_I``) specs of one link."""
    return {f"{link}_M": Spec("kg", *LINK_MASS, f"mass of {what}"),
            f"{link}_I": Spec("kg.m2", *LINK_INERTIA, f"inertia of {what} about its centre of mass, vertical axis")}


def rotor_specs() -> dict[str, Spec]:
    """The two motors' rotor inertias."""
    return {f"MOTOR{k}_I": Spec("kg.m2", *ROTOR_INERTIA, f"motor {k} rotor inertia after the gear") for k in (1, 2)}
