"""Model descriptions: the declarative source of truth (bodies, joints, loop
constraints, actuators, outputs), bundled robots, mirroring and checks.

Nothing here knows Exudyn or FMI.
"""

from .description import ModelDescription, from_dict, load, save
from .library import model, names
from .mirror import mirror

__all__ = ["ModelDescription", "from_dict", "load", "save", "model", "names", "mirror"]
