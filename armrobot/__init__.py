"""armrobot: closed-chain multibody models of a Kinarm exoskeleton and a human arm.

Data flows one way: a declarative model description (:mod:`armrobot.models`) is
turned into an Exudyn plant (:mod:`armrobot.plant`), which the packagings (FMUs,
exports) wrap. Trials and channel conventions live in :mod:`armrobot.data`.

The Python API is this package's own namespace (defined in :mod:`armrobot.api`):
:func:`model`, :func:`model_names`, :class:`Subject`, :class:`Plant`, :func:`audit`,
:func:`inverse`, :func:`forward`, :func:`verify`, :func:`build_fmu`, the trial readers
:func:`read_trial` (a .c3d, .csv, .mot or .sto into a :class:`Trial`) and :func:`recorded_angles`, and the
controller protocol :class:`Controller` (with :class:`PositionController`,
:class:`Reference`), and co-simulation: :func:`build_controller_fmu`, :func:`system_of`,
:func:`system_with`, :class:`System`, :class:`ComponentSpec`, :func:`cosimulate`,
:func:`cosimulate_ssp`, :func:`write_ssp`, :func:`open_ssp` (from :mod:`armrobot.cosim`), and :func:`view`, the
interactive 3-D replay report (:mod:`armrobot.viewer`). SI units, angles in rad. Errors a user can cause raise
:class:`armrobot.errors.ArmrobotError` with a one-line message.
"""

from __future__ import annotations

__version__ = "0.1.0"

# The API is loaded on first use: `import armrobot.errors` (done by every module, and by
# the runtime inside each FMU) stays free of Exudyn, SciPy and Dask.
_API = ("model", "model_names", "Subject", "ModelDescription", "Plant", "audit", "DofAudit", "inverse", "forward",
        "verify", "Verification", "bundled_trials", "read_trial", "Trial", "recorded_angles", "build_fmu", "Controller", "PositionController", "Reference",
        "build_controller_fmu", "system_of", "system_with", "System", "ComponentSpec", "cosimulate",
        "cosimulate_ssp", "write_ssp", "open_ssp", "view")
__all__ = list(_API)


def __getattr__(name: str):
    """The API names, imported from :mod:`armrobot.api` when first asked for."""
    if name in _API:
        from importlib import import_module

        value = getattr(import_module(f"{__name__}.api"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))
