"""The bundled models by name, for either side, and description files by path."""

from __future__ import annotations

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
from .robots.params import bundled

ROBOTS = {m.NAME: m for m in (kinarm_exo, kinarm_exo_4link)}
COUPLED = "+arm"
SIDES = ("right", "left")


def names(robots_only: bool = False) -> list[str]:
    """Names of the bundled models: the robots and, unless `robots_only`, the arm and each robot with it."""
    return sorted(ROBOTS) + ([] if robots_only else [mobl_arms.NAME] + sorted(n + COUPLED for n in ROBOTS))


def coupled(robot: str, side: str = "right", parameters: str | Path | dict | None = None,
            subject: Subject | None = None, passive_moments: bool = False, fit: bool | None = None) -> ModelDescription:
    """Robot `robot` coupled to `subject`'s arm.

    The robot (its bundled parameters unless `parameters` are given) is fitted to the
    subject's upper-arm and hand-rest lengths, as a Kinarm calibration would, when `fit`
    is true — by default only for the bundled parameters; a given parameter set is used
    as it is, and the coupling reports any misalignment of the axes it leaves.
    """
    module = ROBOTS[robot]
    arm = mobl_arms.build(subject, passive_moments)
    lengths = arm.metadata["subject"]["lengths"]
    fit = parameters is None if fit is None else fit
    if parameters is None:
        parameters = bundled(module.DEFAULT_PARAMETERS)
    elif not isinstance(parameters, dict):
        parameters = description.read_json_object(parameters)
    if fit:
        parameters = module.fit(parameters, lengths["upper_arm"], lengths["forearm"] + lengths["hand"])
    robot_desc = module.build(parameters)
    if side != robot_desc.side:
        robot_desc, arm = mirror(robot_desc), mirror(arm)
    return couple(robot_desc, arm)[0]


def model(name: str, side: str = "right", parameters: str | Path | dict | None = None,
          subject: Subject | None = None, passive_moments: bool = False) -> ModelDescription:
    """A bundled model by `name` (or a description JSON file by path) for `side`.

    `parameters` (file or dict) replaces the bundled parameter set of a robot;
    `subject` and `passive_moments` shape the arm of a ``…+arm`` model.
    """
    if side not in SIDES:
        raise DescriptionError(f"side must be one of {SIDES}, got {side!r}")
    if name.endswith(COUPLED) and name[: -len(COUPLED)] in ROBOTS:
        return _validated(coupled(name[: -len(COUPLED)], side, parameters, subject, passive_moments))
    if name == mobl_arms.NAME:
        desc = mobl_arms.build(subject, passive_moments)
    elif name in ROBOTS:
        desc = ROBOTS[name].build(parameters)
    elif Path(name).suffix == ".json":
        if parameters is not None:
            raise DescriptionError(f"{name}: a description file takes no parameter set")
        desc = description.load(name)
    else:
        raise DescriptionError(f"unknown model {name!r}; bundled models: {', '.join(names())}")
    return _validated(desc if desc.side == side else mirror(desc))


def _validated(desc: ModelDescription) -> ModelDescription:
    """Builders construct descriptions directly; pass them through the schema and checks too."""
    checked = from_dict(desc.to_dict(), desc.name)
    return checked if not desc.source else desc
