"""The report of a verification run: the study's Tables 4 and 5, trials.csv, summary.json, figures."""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

from armrobot.errors import ArmrobotError, ArmrobotWarning, write_file, written_together

from .verification import (JOINTS, STUDY_VALIDATION_R, STUDY_VALIDATION_RMSE_NM, STUDY_VERIFICATION_R,
                           STUDY_VERIFICATION_RMSE_DEG, TrialResult)


def mean_sd(m: dict, digits: int, sd_width: int = 0) -> str:
    """``mean ± SD`` of one metric's stats (:func:`.verification.stats`), the mean alone for a single
    trial (n = 1 has no spread: never "± 0.0000"); `sd_width` left-aligns the SD in columns."""
    if m.get("n", 2) == 1:
        return f"{m['mean']:.{digits}f}" + " " * (sd_width + 3 if sd_width else 0)
    return f"{m['mean']:.{digits}f} ± {m['sd']:<{sd_width}.{digits}f}"


def _cell(stats: dict | None, metric: str, digits: int) -> str:
    return mean_sd(stats[metric], digits) if stats else "—"


def table(summary: dict, section: str) -> list[str]:
    """Table 4 (verification) or Table 5 (validation) in the study's layout, ours beside the study's."""
    if section == "verification":
        title = "Table 4 — verification: robot joint angles, simulated vs recorded input (mean ± SD over trials)"
        unit, digits, study_rmse, study_r = "deg", 4, STUDY_VERIFICATION_RMSE_DEG, STUDY_VERIFICATION_R
    else:
        title = "Table 5 — validation: robot joint torques, mixed dynamics vs recorded CMD + FRC (mean ± SD)"
        unit, digits, study_rmse, study_r = "N·m", 3, STUDY_VALIDATION_RMSE_NM, STUDY_VALIDATION_R
    # every column says its unit: %RMSE is the RMSE in % of the trial's range, R is Pearson's (no unit)
    head = (f"{'cond':>4} {'joint':8} {'n':>3} {f'RMSE ({unit})':>22} {f'study ({unit})':>11} "
            f"{'%RMSE (% range)':>16} {'R (Pearson)':>16} {'study R':>8}")
    lines = [title, head, "-" * len(head)]
    for c, row in sorted(summary.get(section, {}).items(), key=lambda kv: int(kv[0])):
        for k, j in enumerate(JOINTS):
            st = row[j]
            ref = study_rmse.get(int(c))
            lines.append(f"{c:>4} {j:8} {st['rmse']['n']:>3} {_cell(st, 'rmse', digits):>22} "
                         f"{ref[k] if ref else float('nan'):>11.2f} {_cell(st, 'pct_rmse', 3):>16} "
                         f"{_cell(st, 'r', 4):>16} {study_r[int(c)][k] if int(c) in study_r else float('nan'):>8.2f}")
    return lines


def write_trials_csv(path: Path, results: list[TrialResult], metrics: tuple[str, ...] = ("rmse", "pct_rmse", "r")
                     ) -> None:
    """One row per trial × kind × joint: file, condition, kind, joint and `metrics` (empty where a row has none);
    written whole or not at all (:func:`~armrobot.errors.write_file`; an earlier file is the caller's to refuse)."""
    def write(temporary: Path) -> None:
        with temporary.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["file", "condition", "kind", "joint", *metrics])
            for r in results:
                if r.error is None:
                    for row in r.rows:
                        w.writerow([r.file, r.condition, row["kind"], row["joint"],
                                    *[repr(row[m]) if m in row else "" for m in metrics]])

    write_file(path, write, force=True)


def write_summary(path: Path, summary: dict) -> None:
    """summary.json: mean and SD per section, condition, joint and metric (n alongside), written whole or not at all."""
    text = json.dumps(summary, indent=1) + "\n"
    write_file(path, lambda temporary: temporary.write_text(text), force=True)


TABLES = ("trials.csv", "summary.json")  # what a verify or replay run writes besides its figures


def check_earlier(out: Path, force: bool, figures: Callable[[str], bool], what: str = "run") -> None:
    """Refuse, unless `force`, a folder `out` that holds an earlier `what`'s results: its
    :data:`TABLES` or a file whose name `figures` takes for one of its figures."""
    earlier = [p for p in (out.glob("*") if out.is_dir() else []) if p.name in TABLES or figures(p.name)]
    if earlier and not force:
        raise ArmrobotError(f"{out}: holds results of an earlier {what} (e.g. {earlier[0].name}); use --force to "
                            "overwrite")


def verify_figure(name: str) -> bool:
    """Whether a file name in a verify folder counts as an earlier run's figure (:func:`check_earlier`)."""
    return name == TOP_VIEW or name.startswith("condition")


def write_results(out: Path, results: list[TrialResult], summary: dict) -> tuple[list[Path], list[Path]]:
    """A verify run's trials.csv, summary.json, figures and top view in `out`, replacing an
    earlier run's together or not at all (:func:`~armrobot.errors.written_together`: a failed
    write leaves the earlier files whole, never new tables beside old figures); then the
    earlier run's figures this one did not draw again are removed. (written, removed) paths."""
    tables = [out / name for name in TABLES]
    with written_together():
        write_trials_csv(tables[0], results)
        write_summary(tables[1], summary)
        drawn = figures(out, results)
        view = top_view(out, results)
    written = tables + drawn + ([view] if view else [])
    return written, remove_stale_figures(out, written)


def pyplot():
    """matplotlib's pyplot on the Agg backend: figures go to files, no display is needed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


PANEL_MARGINS = dict(left=0.085, right=0.985, bottom=0.085, top=0.9, wspace=0.25, hspace=0.3)  # 2×2 panels, 9×6 in


def save_figure(fig, title: str, path: Path) -> Path:
    """Give `fig` (2×2 panels, 9×6 in) its title and fixed margins, write it to `path` (PNG, 100
    dpi; whole or not at all), close it; `path`. Fixed margins, not tight_layout: that lays every
    label out twice, a third of a verify run's figure time."""
    try:
        fig.suptitle(title)
        fig.subplots_adjust(**PANEL_MARGINS)
        write_file(path, lambda temporary: fig.savefig(temporary, dpi=100, format="png"), force=True, suffix=".png")
    finally:
        pyplot().close(fig)
    return path


def figures(out: Path, results: list[TrialResult]) -> list[Path]:
    """Figures in the style of the study's Figs. 5–7: recorded solid, simulated dashed,
    shoulder and elbow, out and in; one per condition for angles and per validation condition for torques."""
    plt = pyplot()
    written = []
    for kind, unit in (("angle", "deg"), ("torque", "N·m")):
        for c in (1, 2, 3, 4):
            chosen = {seg: next((r for r in results if r.error is None and r.condition == c and kind in r.series
                                 and r.series.get("segment") == seg), None) for seg in ("out", "in")}
            if not any(chosen.values()):
                continue
            fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
            for col, seg in enumerate(("out", "in")):
                r = chosen[seg]
                for row, j in enumerate(JOINTS):
                    ax = axes[row, col]
                    if r is None:
                        ax.set_visible(False)
                        continue
                    rec, sim = r.series[kind][j]
                    ax.plot(r.series["time"], rec, "-", lw=2, label="recorded")
                    ax.plot(r.series["time"], sim, "--", lw=1.5, label="simulated")
                    ax.set_title(f"{j}, {seg} (target {r.series.get('target')})", fontsize=9)
                    ax.set_ylabel(f"{j} {kind} ({unit})")
                    ax.grid(alpha=0.3)
            for ax in axes[-1]:
                ax.set_xlabel("time (s)")
            next(ax for ax in axes.flat if ax.get_visible()).legend(fontsize=8)
            what = "verification: joint angles" if kind == "angle" else "validation: joint torques"
            written.append(save_figure(fig, f"Condition {c}, {what}", out / figure_name(c, kind)))
    return written


def figure_name(condition: int, kind: str) -> str:
    """The file name of :func:`figures`' figure of `condition` (1-4) and `kind` (angle, torque)."""
    return f"condition{condition}_{kind}s.png"


TOP_VIEW = "top_view.png"  # :func:`top_view`'s figure
FIGURES = tuple(figure_name(c, kind) for kind in ("angle", "torque") for c in (1, 2, 3, 4)) + (TOP_VIEW,)


def remove_stale_figures(out: Path, written: list[Path], names: tuple[str, ...] = FIGURES) -> list[Path]:
    """Remove the figures an earlier run left in `out` that this run did not write again
    (only `names`, a run's figure names, default verify's :data:`FIGURES`: nothing else in the
    folder is touched), so that every figure there belongs to the tables beside it; the removed paths."""
    kept = {Path(p).name for p in written}
    stale = [out / name for name in names if name not in kept and (out / name).is_file()]
    for path in stale:
        path.unlink()
    return stale


def top_view(out: Path, results: list[TrialResult]) -> Path | None:
    """Top view of the linkage and arm at the start and the farthest point of a reach."""
    from armrobot.data.files import read_trial
    from armrobot.models.drawing import draw

    from armrobot.plant import channels
    from armrobot.plant.assembly import Assembler
    from .verification import plants_for

    chosen = next((r for r in results if r.error is None and r.condition in (2, 3, 4)
                   and r.series.get("segment") == "out"), None)
    if chosen is None:
        return None
    trial = read_trial(chosen.file)
    with warnings.catch_warnings():  # the trial's own warnings were reported with it
        warnings.simplefilter("ignore", ArmrobotWarning)
        plant = plants_for(trial, chosen.condition, "kinarm-exo")
    desc = plant.description
    pre = channels.robot_prefix(desc)
    l1, l2 = trial.side_channel("L1Ang"), trial.side_channel("L2Ang")
    far = int(np.argmax(np.hypot(l1 - l1[0], l2 - l2[0])))
    assembler = Assembler(plant, desc.independent_coordinates)
    poses = []
    for k in (0, far):
        values = channels.coordinates_from_angles(desc, {pre + "L1Ang": l1[k], pre + "L2Ang": l2[k]})
        q, _ = assembler.positions(np.array([values[n] for n in desc.independent_coordinates]))
        poses.append(dict(zip(plant.names, q)))
    path = out / TOP_VIEW
    draw(desc, poses[1], path, force=True, ghost=poses[0],
         title=f"{Path(chosen.file).name}: start (grey) and farthest point, t = {trial.time[far]:.2f} s")
    return path


def setup_line(robot: str, model: str, plant: str | None, via_fmu: bool = False) -> str:
    """One line saying which robot and which plant a verify run uses (printed before its tables)."""
    who = (f"each file's own 4-link parameters, else {model} (--robot own)" if robot == "own"
           else f"{robot} for every file (--robot {robot})")
    what = {None: "reduced where exact, else full", "reduced": "reduced (refused where not exact)",
            "full": "full closed-chain Exudyn"}[plant]
    return f"robot: {who}; plant: {what}" + ("; forward steps through FMUs (--via-fmu)" if via_fmu else "")
