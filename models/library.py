"""The bundled models by name, for either side, and description files by path."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

from armrobot.errors import DescriptionError

from . import description
from .description import ModelDescription
from .mirror import mirror
from .robots import kinarm_exo, kinarm_exo_4link

BUILDERS: dict[str, Callable[..., ModelDescription]] = {
    kinarm_exo.NAME: kinarm_exo.build,
    kinarm_exo_4link.NAME: kinarm_exo_4link.build,
}
SIDES = ("right", "left")


def names() -> list[str]:
    """Names of the bundled models."""
    return sorted(BUILDERS)


def model(name: str, side: str = "right", parameters: str | Path | dict | None = None) -> ModelDescription:
    """A bundled model by `name` (or a description JSON file by path) for `side`.

    `parameters` (file or dict) replaces the bundled parameter set of a builder.
    """
    if side not in SIDES:
        raise DescriptionError(f"side must be one of {SIDES}, got {side!r}")
    if name in BUILDERS:
        desc = BUILDERS[name](parameters)
    elif Path(name).suffix == ".json":
        if parameters is not None:
            raise DescriptionError(f"{name}: a description file takes no parameter set")
        desc = description.load(name)
    else:
        raise DescriptionError(f"unknown model {name!r}; bundled models: {', '.join(names())}")
    return desc if desc.side == side else mirror(desc)
