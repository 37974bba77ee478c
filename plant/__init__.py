"""The Exudyn plant: build, assemble, audit and simulate a model description."""

import contextlib as _contextlib
import io as _io
import sys as _sys

if "exudyn" not in _sys.modules and not hasattr(_sys, "exudynFast"):
    # Exudyn's build without range checks (the stepping plant is ~30 % faster with it); the
    # choice must precede exudyn's first import, and a user's own sys.exudynFast wins.
    _sys.exudynFast = True


def import_exudyn():
    """Exudyn, imported without its banner on stdout: called by the modules that use it (not at
    the package's import, so that what needs only the descriptions' side, e.g. channels or a
    report, does not load it)."""
    if "exudyn" not in _sys.modules:
        with _contextlib.redirect_stdout(_io.StringIO()):  # its import banner
            import exudyn  # noqa: F401
    return _sys.modules["exudyn"]
