"""The bundled models by name, for either side, and description files by path."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from armrobot.errors import DescriptionError

from . import description
from .description import from_dict
from .description import ModelDescription
from .mirror import mirror
from .arms import mobl_arms
from .arms.anthropometry import Subject
from .combine import couple
from .robots import kinarm_exo, kinarm_exo_4link
from .robots import params as P

ROBOTS = {m.NAME: m for m in (kinarm_exo, kinarm_exo_4link)}
COUPLED = "+arm"
SIDES = ("right", "left")


def names(robots_only: bool = False) -> list[str]:
    """Names of the bundled models: the robots and, unless `robots_only`, the arm and each robot with it."""
    return sorted(ROBOTS) + ([] if robots_only else [mobl_arms.NAME] + sorted(n + COUPLED for n in ROBOTS))


def coupled(robot: str, side: str = "right", parameters: str | Path | dict | None = None,
            subject: Subject | None = None, passive_moments: bool = False, fit: bool | None = None) -> ModelDescription:
    """Robot `robot` coupled to `subject`'s arm.

    The robot (its bundled parameters, changed by `parameters` if given) is fitted to the
    subject's upper-arm and hand-rest lengths, as a Kinarm calibration would, when `fit`
    is true — by default unless `parameters` change those lengths (:func:`robot_parameters`):
    lengths given are used as they are, and the coupling reports any misalignment of the
    axes they leave; the lengths that differ from the fit's are recorded in the coupling
    metadata under ``unfitted`` (``{name: {"given": m, "subject": m}}``).
    """
    module = ROBOTS[robot]
    arm = mobl_arms.build(subject, passive_moments)
    lengths = arm.metadata["subject"]["lengths"]
    parameters, fits = robot_parameters(robot, parameters)
    P.check_names(parameters, module.SPECS, module.NAME)  # before the fit renames the set's source
    fit = fits if fit is None else fit
    fitted = module.fit(parameters, lengths["upper_arm"], lengths["forearm"] + lengths["hand"])
    if fit:
        _check_fit(robot, subject or Subject(), fitted)
        parameters, unfitted = P.ParameterSet(fitted, f"{parameters.source} fitted to the subject"), {}
    else:  # the lengths as given: those the fit would have set otherwise are recorded
        unfitted = {k: {"given": parameters[k], "subject": fitted[k]} for k in module.FITTED
                    if parameters[k] != fitted[k]}
    robot_desc = module.build(parameters)
    if side != robot_desc.side:
        robot_desc, arm = mirror(robot_desc), mirror(arm)
    desc = couple(robot_desc, arm)[0]
    if not unfitted:
        return desc
    return replace(desc, metadata={**desc.metadata, "coupling": {**desc.metadata["coupling"], "unfitted": unfitted}})


def _check_fit(robot: str, subject: Subject, fitted: dict) -> None:
    """Refuse a subject whose arm lengths (m) the robot cannot be fitted to, naming the subject
    and its options: the robot's own range check would blame the robot's parameter."""
    module = ROBOTS[robot]
    measured = dict(subject.lengths)
    parts = (("upper arm", ("upper_arm",), "--upper-arm"), ("forearm + hand", ("forearm", "hand"), "--forearm / --hand"))
    for name, (what, segments, options) in zip(module.FITTED, parts):
        spec, value = module.SPECS[name], fitted[name]
        if not spec.low <= value <= spec.high:
            is_measured = all(s in measured for s in segments)
            origin, change = (("measured", f"change {options}") if is_measured else
                              (f"from --height {subject.height:g} m", f"change --height or give the measured {options}"))
            raise DescriptionError(
                f"subject: its {what}, {value:.3g} m ({origin}), is too {'short' if value < spec.low else 'long'} "
                f"for {robot}, whose {name} is fitted to it (allowed {spec.range_text()}); {change}")


def robot_parameters(robot: str, parameters: str | Path | dict | None) -> tuple[P.ParameterSet, bool]:
    """Robot `robot`'s complete parameter set, `parameters` (file or dict, all or some; None:
    none) laid over its bundled set, and whether coupling fits it to a subject's arm: unless
    `parameters` change one of the lengths the fit sets (its upper arm and hand rest).

    The set is read once here; passing it on (to :func:`model`, :func:`coupled`) gives the
    same model and the same fit as passing `parameters`, since it changes the same names.
    """
    module = ROBOTS[robot]
    values, changed = P.merged(parameters, module.DEFAULT_PARAMETERS)
    return values, not set(changed) & set(module.FITTED)


def model(name: str, side: str = "right", parameters: str | Path | dict | None = None,
          subject: Subject | None = None, passive_moments: bool = False) -> ModelDescription:
    """A bundled model by `name` (or a description JSON file by path) for `side`.

    `parameters` (file or dict, all of a robot's parameters or some: the others keep
    their bundled values) changes the robot's parameter set; `subject` and
    `passive_moments` shape the arm of a ``…+arm`` model.
    """
    if not name:
        raise DescriptionError(f"no model given: name a bundled model ({', '.join(names())}) or a description .json")
    if side not in SIDES:
        raise DescriptionError(f"side must be one of {SIDES}, got {side!r}")
    if name.endswith(COUPLED) and name[: -len(COUPLED)] in ROBOTS:
        return _validated(coupled(name[: -len(COUPLED)], side, parameters, subject, passive_moments))
    if name == mobl_arms.NAME:
        desc = mobl_arms.build(subject, passive_moments)
    elif name in ROBOTS:
        desc = ROBOTS[name].build(P.merged(parameters, ROBOTS[name].DEFAULT_PARAMETERS)[0])
    elif Path(name).suffix == ".json":
        if parameters is not None:
            raise DescriptionError(f"{name}: a description file takes no parameter set")
        desc = description.load(name)
    else:
        raise DescriptionError(f"unknown model {name!r}; bundled models: {', '.join(names())}")
    return _validated(desc if desc.side == side else mirror(desc))


def robot_module(name: str):
    """The builder module of bundled model `name` (a robot or ROBOT+arm); a clear error for others."""
    robot = name[: -len(COUPLED)] if name.endswith(COUPLED) else name
    if robot not in ROBOTS:
        what = "the arm's segments come from the subject (--sex, --height, --mass)" if name == mobl_arms.NAME else (
            "a description file holds its geometry itself" if Path(name).suffix == ".json" else
            f"bundled robots: {', '.join(sorted(ROBOTS))}")
        raise DescriptionError(f"{name}: has no robot parameter set ({what})")
    return ROBOTS[robot]


def parameter_changes(name: str, parameters: str | Path | dict) -> list[str]:
    """Names of the parameters that `parameters` (partial or full) changes from model `name`'s bundled set."""
    return P.merged(parameters, robot_module(name).DEFAULT_PARAMETERS)[1]


def parameter_template(name: str) -> dict:
    """The full parameter set of model `name`'s robot as ``armrobot params`` writes it: values,
    units, allowed ranges and descriptions, readable back by ``--params`` as it is."""
    module = robot_module(name)
    values, _ = P.merged(None, module.DEFAULT_PARAMETERS)
    comment = (f"Parameters of {module.NAME} (right side, SI units; written by `armrobot params`). Edit the values, "
               f"or keep only those you change: --params lays a partial set over the bundled one. "
               f"{P.bundled(module.DEFAULT_PARAMETERS).get('_comment', '')}").strip()
    return P.template(values, module.SPECS, comment)


_SCHEMA_CHECKED: dict[str, None] = {}  # the JSON of the builders' descriptions the schema passed, in this process
_SCHEMA_CHECKED_MAX = 64


def _validated(desc: ModelDescription) -> ModelDescription:
    """Builders construct descriptions directly; pass them through the schema and checks too (the
    schema once per description in a process: a batch builds the same model for every trial)."""
    d = desc.to_dict()
    key = json.dumps([desc.name, d], sort_keys=True)
    checked = from_dict(d, desc.name, schema=key not in _SCHEMA_CHECKED)  # messages of the check name the model
    if key not in _SCHEMA_CHECKED:
        if len(_SCHEMA_CHECKED) >= _SCHEMA_CHECKED_MAX:
            _SCHEMA_CHECKED.pop(next(iter(_SCHEMA_CHECKED)))
        _SCHEMA_CHECKED[key] = None
    return replace(checked, source="") if not desc.source else desc  # a bundled model comes from no file
