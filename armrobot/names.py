"""Close-name suggestions for messages about a misspelt name (a parameter, a variable)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(name: str, known: Iterable[str], prefix: str = "") -> str:
    """``"; did you mean a, b?"`` with up to three of `known` closest to `name` (each shown
    with `prefix`, e.g. ``robot.``), or ``""`` when none is close."""
    close = difflib.get_close_matches(name, sorted(known), n=3)
    return f"; did you mean {', '.join(prefix + c for c in close)}?" if close else ""
