"""OpenSim's Python package, an optional dependency of the OpenSim export and import.

`pip install "armrobot[opensim]"` (or `pip install opensim`) brings it; without it the two
commands stop with one line saying so instead of an ImportError.
"""

from __future__ import annotations

from types import ModuleType

from armrobot.errors import ArmrobotError


def opensim() -> ModuleType:
    """The `opensim` module; raises ArmrobotError with the install hint when it is missing."""
    try:
        import opensim as osim
    except ImportError:
        raise ArmrobotError("the OpenSim export and import need OpenSim's Python package: "
                            "pip install 'armrobot[opensim]' (from a checkout: pip install -e '.[opensim]'), "
                            "or pip install opensim") from None
    return osim
