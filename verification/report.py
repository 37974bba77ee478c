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


def write_results(out: Path, results: list[TrialResult], summary: dict, draw: Draw | None = None
                  ) -> tuple[list[Path], list[Path]]:
    """A verify run's trials.csv, summary.json, figures and top view in `out`, replacing an
    earlier run's together or not at all (:func:`~armrobot.errors.written_together`: a failed
    write leaves the earlier files whole, never new tables beside old figures); then the
    earlier run's figures this one did not draw again are removed. (written, removed) paths.
    `draw(draw_figure, jobs)`: the figures' images, e.g. drawn on a batch's worker processes
    (:meth:`.batch.Workers.run`), side by side; default one after the other here."""
    tables = [out / name for name in TABLES]
    jobs = figure_jobs(results)
    images = draw(draw_figure, [job for _, job in jobs]) if draw else [draw_figure(job) for _, job in jobs]
    with written_together():
        write_trials_csv(tables[0], results)
        write_summary(tables[1], summary)
        drawn = [write_file(out / name, lambda temporary, image=image: temporary.write_bytes(image), force=True,
                            suffix=".png") for (name, _), image in zip(jobs, images)]
    written = tables + drawn
    return written, remove_stale_figures(out, written)


Draw = Callable[[Callable[[tuple], bytes], list[tuple]], list[bytes]]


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
        image = png(fig)
    finally:
        pyplot().close(fig)
    return write_file(path, lambda temporary: temporary.write_bytes(image), force=True, suffix=".png")


def figure_jobs(results: list[TrialResult]) -> list[tuple[str, tuple]]:
    """The figures of a verify run as (file name, job of :func:`draw_figure`), each job the little
    data its figure needs: the top view (:data:`TOP_VIEW`; first, the longest job, so that workers
    drawing side by side end together), then in the style of the study's Figs. 5–7 one per condition
    for angles and per validation condition for torques (:func:`figure_name`)."""
    jobs = []
    chosen = next((r for r in results if r.error is None and r.condition in (2, 3, 4)
                   and r.series.get("segment") == "out"), None)
    if chosen is not None:
        jobs.append((TOP_VIEW, ("top view", chosen.file, chosen.condition)))
    for kind, unit in (("angle", "deg"), ("torque", "N·m")):
        for c in (1, 2, 3, 4):
            chosen = {seg: next((r for r in results if r.error is None and r.condition == c and kind in r.series
                                 and r.series.get("segment") == seg), None) for seg in ("out", "in")}
            if not any(chosen.values()):
                continue
            what = "verification: joint angles" if kind == "angle" else "validation: joint torques"
            columns = tuple(None if r is None else (seg, r.series["time"], r.series[kind], r.series.get("target"))
                            for seg, r in chosen.items())
            jobs.append((figure_name(c, kind), ("panels", f"Condition {c}, {what}", kind, unit, columns)))
    return jobs


def draw_figure(job: tuple) -> bytes:
    """The PNG image of one job of :func:`figure_jobs`: a pure function of the job, so it may
    run in any process (a batch's worker)."""
    if job[0] == "top view":
        return top_view(*job[1:])
    _, title, kind, unit, columns = job
    fig, axes = _panels()
    for col, column in enumerate(columns):
        for row, j in enumerate(JOINTS):
            ax = axes[row, col]
            if column is None:
                ax.set_visible(False)
                continue
            seg, time, series, target = column
            rec, sim = series[j]
            ax.plot(time, rec, "-", lw=2, label="recorded")
            ax.plot(time, sim, "--", lw=1.5, label="simulated")
            ax.set_title(f"{j}, {seg} (target {target})", fontsize=9, y=1.0)  # y given: no title layout pass
            ax.set_ylabel(f"{j} {kind} ({unit})")
            ax.grid(alpha=0.3)
    for ax in axes.flat:
        ax.relim()  # the limits of this job's lines only
        ax.autoscale()
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    next(ax for ax in axes.flat if ax.get_visible()).legend(fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(**PANEL_MARGINS)
    return png(fig)


_PANELS: list = []  # this process's 2×2 figure of sharing x axes: drawn again for every figure of panels


def _panels():
    """This process's figure of 2×2 panels (9×6 in), emptied of an earlier figure's lines and
    legend: the same image as a new figure's, at about half the cost (its axes and ticks exist)."""
    if not _PANELS:
        _PANELS.append(pyplot().subplots(2, 2, figsize=(9, 6), sharex=True))
    fig, axes = _PANELS[0]
    for ax in axes.flat:
        for line in list(ax.lines):
            line.remove()
        if ax.get_legend() is not None:
            ax.get_legend().remove()
        ax.set_prop_cycle(None)  # the colours start again
        ax.set_visible(True)
    return fig, axes


def png(fig, dpi: float = 100) -> bytes:
    """`fig`'s PNG image at `dpi`."""
    import io

    image = io.BytesIO()
    fig.savefig(image, dpi=dpi, format="png")
    return image.getvalue()


def figure_name(condition: int, kind: str) -> str:
    """The file name of the figure of `condition` (1-4) and `kind` (angle, torque)."""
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


def top_view(file: str, condition: int) -> bytes:
    """Top view of the linkage and arm of trial `file` (of `condition`) at the start and the
    farthest point of its reach: a PNG image."""
    from armrobot.data.files import read_trial
    from armrobot.models.drawing import top_view_figure

    from armrobot.plant import channels
    from armrobot.plant.assembly import Assembler
    from .verification import plants_for

    trial = read_trial(file)
    with warnings.catch_warnings():  # the trial's own warnings were reported with it
        warnings.simplefilter("ignore", ArmrobotWarning)
        plant = plants_for(trial, condition, "kinarm-exo")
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
    fig, _ = top_view_figure(desc, poses[1], ghost=poses[0],
                             title=f"{Path(file).name}: start (grey) and farthest point, t = {trial.time[far]:.2f} s")
    try:
        return png(fig, fig.dpi)
    finally:
        pyplot().close(fig)


def setup_line(robot: str, model: str, plant: str | None, via_fmu: bool = False) -> str:
    """One line saying which robot and which plant a verify run uses (printed before its tables)."""
    who = (f"each file's own 4-link parameters, else {model} (--robot own)" if robot == "own"
           else f"{robot} for every file (--robot {robot})")
    what = {None: "reduced where exact, else full", "reduced": "reduced (refused where not exact)",
            "full": "full closed-chain Exudyn"}[plant]
    return f"robot: {who}; plant: {what}" + ("; forward steps through FMUs (--via-fmu)" if via_fmu else "")
