"""The reports the commands write: ``armrobot view``'s, and those beside verify's, replay's and
cosim's results (one HTML file each, :mod:`.page`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from armrobot.errors import ArmrobotError, refuse_overwrite
from armrobot.models.description import ModelDescription
from armrobot.plant.motion import DEFAULT_CUTOFF_HZ

from . import runs as R
from .page import RunData, run_data, write_report

if TYPE_CHECKING:
    from armrobot.plant.system import Plant

REPORT = "report.html"  # verify's and replay's report, in their --out folder
SUFFIXES = (".html", ".htm")


def check_name(path: str | Path) -> Path:
    """Refuse a report file name that is not .html (before any work)."""
    path = Path(path)
    if path.suffix.lower() not in SUFFIXES:
        raise ArmrobotError(f"{path}: a report is an HTML file; give a name ending in .html (e.g. view.html)")
    return path


def view(desc: ModelDescription, trial: str | Path | None = None, run: str | Path | None = None,
         out: str | Path = "view.html", force: bool = False, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> Path:
    """Write the report of `desc` alone (its neutral pose), of a `trial` on it (with the model's
    inverse → forward round trip beside the recording: :func:`.runs.trial_run`), or of a `run`'s
    CSV (``forward``, ``inverse`` or ``cosim``), beside `trial` when both are given
    (:func:`.runs.csv_run`); an existing `out` is kept unless `force`. Returns `out`."""
    out = check_name(out)
    refuse_overwrite(out, force)  # before the dynamics: a refused file costs nothing
    if run is not None:
        shown = R.csv_run(desc, run, trial)
        title = f"{desc.name}: {Path(run).name}"
    elif trial is not None:
        shown = R.trial_run(desc, trial, cutoff_hz)
        title = f"{desc.name}: {Path(trial).name}"
    else:
        shown = R.model_run(desc)
        title = desc.name
    return write_report(out, [shown], title, f"armrobot view, {desc.name} ({desc.side})", force)


def verification_view(result, plant: Plant) -> RunData:
    """A verify trial result's run in the report (:func:`.runs.verification_run`), posed on
    `plant`, the plant it was simulated on: made where the trial ran (``TrialResult.view``)."""
    return run_data(R.verification_run(result), plant)


def report_of_verification(results: list, out_dir: str | Path, subtitle: str = "") -> Path:
    """Write ``report.html`` into verify's `out_dir` over its evaluated trial `results`, every
    condition and trial selectable (:func:`.runs.verification_run`; a result's ``view`` where it
    has one, made where it ran); returns its path. It belongs to the run beside it (trials.csv,
    summary.json), so an earlier one is replaced."""
    shown = [r.view if r.view is not None else R.verification_run(r) for r in results]
    return write_report(Path(out_dir) / REPORT, shown, f"armrobot verify: {len(shown)} trial(s)", subtitle, True)


def report_of_replay(results: list, out_dir: str | Path, plant_fmu: str | Path, subtitle: str = "") -> Path:
    """Write ``report.html`` into replay's `out_dir` over its replayed trial `results` through
    `plant_fmu` (whose embedded description is drawn); returns its path, replacing an earlier one."""
    desc = R.fmu_description(plant_fmu)
    shown = [R.replay_run(r, desc) for r in results]
    return write_report(Path(out_dir) / REPORT, shown, f"armrobot replay: {len(shown)} trial(s) through "
                        f"{Path(plant_fmu).name}", subtitle, True)


def report_path(csv: str | Path) -> Path:
    """Where cosim's report goes: beside its CSV, the same name with .html."""
    csv = Path(csv)
    return csv.with_suffix(".html") if csv.suffix.lower() not in SUFFIXES else csv.with_name(csv.name + ".report.html")


def report_of_cosim(csv: str | Path, model: ModelDescription | str | Path | None, out: str | Path | None = None,
                    plant: str | None = None, side: str | None = None, force: bool = False) -> Path:
    """Write the report of a co-simulation's CSV to `out` (default :func:`report_path`): `model`
    (a description, or the plant FMU whose embedded description is drawn; None: plots only) posed
    at the plant component `plant`'s robot angles, on `side` (default the model's); returns `out`."""
    desc = R.fmu_description(model) if isinstance(model, (str, Path)) else model
    shown = R.csv_run(desc, csv, plant=plant, side=side)
    shown.group = "co-simulation"
    out = check_name(report_path(csv) if out is None else out)
    return write_report(out, [shown], f"armrobot cosim: {Path(csv).name}",
                        "" if desc is None else f"plant {plant or ''} {desc.name} ({side or desc.side})".replace("  ", " "),
                        force)
