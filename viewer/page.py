"""The replay report: runs (a model posed over time, and plots on the same time axis) as one HTML file.

The file stands alone: plotly.js (from the ``plotly`` package, a declared dependency) and the
report's own script and style (``page/``) are inlined, the data is embedded, and nothing is
fetched from a server. The page draws each run's model in 3-D (plotly's scatter3d) and its
plots beside it, all on one time cursor: a slider, play / pause and a speed choice; a click
on a plot moves the cursor there. Runs are grouped (e.g. by condition): two lists choose the
group and the run.

Numbers travel compactly: point coordinates as 16-bit integers on a per-run scale (well below
0.1 mm), plot values and times as 32-bit floats (7 significant digits), both base64-encoded.
"""

from __future__ import annotations

import base64
import json
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from armrobot.errors import write_file
from armrobot.models.description import ModelDescription

from .scene import Scene, full_coordinates, neutral_coordinates

if TYPE_CHECKING:  # built only to pose a run here (not one posed where it ran: a verify trial's)
    from armrobot.plant.system import Plant

FRAME_RATE = 50.0    # Hz: the 3-D frames' rate (a display's; the plots keep their samples)
MAX_FRAMES = 1500    # frames of one run at most (a long run is shown at a lower frame rate)
MAX_POINTS = 1000    # samples of one plotted line at most (more are thinned to every k-th)
INT16 = 32000        # the largest point coordinate maps to this integer


@dataclass
class Line:
    """One plotted line: `values` at `time` (s). `kind` says how it is drawn: ``recorded``
    (solid), ``simulated`` (dashed), ``residual`` (simulated − recorded) or ``component``
    (a part of a vector, e.g. a force's x)."""

    name: str
    time: np.ndarray
    values: np.ndarray
    kind: str = "simulated"


@dataclass
class Panel:
    """One plot: a title, the unit of its values and its lines."""

    title: str
    unit: str
    lines: list[Line] = field(default_factory=list)


@dataclass
class Run:
    """One run to replay: `model` posed at robot angles `angles` (Kinarm L1Ang, L2Ang, rad) at
    `time` (s; None: the model's neutral pose); `recorded` (time, L1Ang, L2Ang) of a recording the run is compared with, whose
    hand path is drawn beside; `panels` of plots; `group` (e.g. "condition 2") and `label`
    (e.g. the trial file's name) choose it in the page; `notes` say what was computed how."""

    label: str
    model: ModelDescription | None
    time: np.ndarray
    angles: tuple[np.ndarray, np.ndarray] | None
    panels: list[Panel] = field(default_factory=list)
    group: str = ""
    notes: list[str] = field(default_factory=list)
    recorded: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    shows: str = "simulated"  # what `angles` are: "recorded" or "simulated" (how the hand path is drawn)


def comparison(title: str, unit: str, time: np.ndarray, recorded: dict[str, np.ndarray] | None,
               simulated: dict[str, np.ndarray] | None, simulated_time: np.ndarray | None = None,
               residual_title: str | None = None) -> list[Panel]:
    """A panel of recorded (solid) against simulated (dashed) lines by name, and where both are
    there a panel of their residuals (simulated − recorded, at the recorded samples; a
    simulation on other times is interpolated linearly onto them)."""
    recorded, simulated = recorded or {}, simulated or {}
    sim_time = time if simulated_time is None else simulated_time
    panel = Panel(title, unit, [Line(f"{n}, recorded", time, v, "recorded") for n, v in recorded.items()])
    panel.lines += [Line(f"{n}, simulated", sim_time, v, "simulated") for n, v in simulated.items()]
    both = [n for n in recorded if n in simulated]
    if not both:
        return [panel]
    residual = Panel(residual_title or f"{title}: residual, simulated − recorded", unit,
                     [Line(n, time, np.interp(time, sim_time, simulated[n]) - recorded[n], "residual") for n in both])
    return [panel, residual]


def components(title: str, unit: str, time: np.ndarray, parts: dict[str, np.ndarray], magnitude: bool = True
               ) -> Panel:
    """A panel of a vector's components (e.g. a force's x, y, z) and, with `magnitude`, its length."""
    lines = [Line(n, time, v, "component") for n, v in parts.items()]
    if magnitude and parts:
        lines.append(Line("magnitude", time, np.sqrt(sum(np.asarray(v) ** 2 for v in parts.values())), "recorded"))
    return Panel(title, unit, lines)


# -- the page's data ---------------------------------------------------------------------
def _floats(values) -> str:
    """base64 of float32 values (those beyond float32's range at its limits: e.g. an FMU's 1e300)."""
    big = float(np.finfo(np.float32).max)
    return base64.b64encode(np.clip(np.asarray(values, dtype=float), -big, big).astype("<f4").tobytes()).decode("ascii")


def _integers(values: np.ndarray) -> tuple[str, float]:
    """(base64 of int16 values, metres per unit): every coordinate within ±INT16 units."""
    peak = float(np.abs(values).max()) if values.size else 0.0
    scale = peak / INT16 if peak > 0 else 1.0
    return base64.b64encode(np.round(values / scale).astype("<i2").tobytes()).decode("ascii"), scale


def _thinned(time: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At most MAX_POINTS samples: every k-th, and the last."""
    if time.size <= MAX_POINTS:
        return time, values
    keep = np.unique(np.append(np.arange(0, time.size, math.ceil(time.size / MAX_POINTS)), time.size - 1))
    return time[keep], values[keep]


def frame_times(time: np.ndarray) -> np.ndarray:
    """Equally spaced frame times over `time`'s span: FRAME_RATE, or fewer frames for a long run."""
    span = float(time[-1] - time[0])
    count = max(2, min(MAX_FRAMES, int(math.ceil(span * FRAME_RATE)) + 1)) if span > 0 else 1
    return np.linspace(time[0], time[-1], count)


@dataclass
class RunData:
    """A run's page data made ahead of its page (:func:`run_data`), e.g. in the process that
    simulated it, where its plant already is: JSON-ready, the id of its model in the page left to
    the page (``data["model"]`` None), `model` its description (None: plots only)."""

    model: ModelDescription | None
    data: dict


class _Models:
    """Each distinct description once: an id in the page, its scene, and a plant (for runs posed here)."""

    def __init__(self):
        self.by_text: dict[str, tuple[str, ModelDescription]] = {}
        self.plants: dict[str, Plant] = {}

    def key(self, desc: ModelDescription) -> str:
        """`desc`'s id in the page (m0, m1, … in the order of first use)."""
        text = _text(desc)
        if text not in self.by_text:
            self.by_text[text] = (f"m{len(self.by_text)}", desc)
        return self.by_text[text][0]

    def plant(self, desc: ModelDescription) -> Plant:
        """A plant of `desc`, built once per distinct description."""
        text = _text(desc)
        if text not in self.plants:
            from armrobot.plant.system import Plant

            self.plants[text] = Plant(desc)
        return self.plants[text]

    def page_data(self) -> dict:
        out = {}
        for key, desc in self.by_text.values():
            scene = Scene.of(desc)
            out[key] = {"name": desc.name, "side": desc.side,
                        "polylines": [{"body": p.body, "points": len(p.points)} for p in scene.polylines],
                        "markers": [{"name": m.name, "kind": m.kind} for m in scene.markers]}
        return out


def _text(desc: ModelDescription) -> str:
    return json.dumps(desc.to_dict(), sort_keys=True)


def _hand_index(scene: Scene) -> int | None:
    """The hand marker's row in a :meth:`Scene.pose` (None without one)."""
    hands = [k for k, m in enumerate(scene.markers) if m.kind == "hand"]
    return sum(len(p.points) for p in scene.polylines) + hands[0] if hands else None


def run_data(run: Run, plant: Plant | None = None) -> RunData:
    """The page data of `run`, its model posed on `plant` (a plant of ``run.model``; default a new one)."""
    out: dict = {"label": run.label, "group": run.group, "notes": list(run.notes), "model": None, "paths": []}
    t0, t1 = float(run.time[0]), float(run.time[-1])
    if run.model is not None:
        scene, plant = Scene.of(run.model), plant or _Models().plant(run.model)
        if run.angles is None:
            frames, points = run.time[:1], scene.frames(plant, neutral_coordinates(plant)[None, :])
        else:
            frames = frame_times(run.time)
            l1, l2 = (np.interp(frames, run.time, a) for a in run.angles)
            points = scene.frames(plant, full_coordinates(plant, l1, l2))
        encoded, scale = _integers(points)
        out["frames"] = {"start": float(frames[0]), "step": float(frames[1] - frames[0]) if frames.size > 1 else 0.0,
                         "count": int(frames.size), "points": encoded, "scale": scale}
        hand = _hand_index(scene)
        if hand is not None and frames.size > 1:
            out["paths"].append({"name": f"hand path, {run.shows}", "kind": run.shows,
                                 "points": _floats(points[:, hand])})
            if run.recorded is not None and run.shows != "recorded":
                rt, r1, r2 = run.recorded
                at = frame_times(rt)
                rec = scene.frames(plant, full_coordinates(plant, np.interp(at, rt, r1), np.interp(at, rt, r2)))
                out["paths"].append({"name": "hand path, recorded", "kind": "recorded", "points": _floats(rec[:, hand])})
    times: list[np.ndarray] = []
    panels = []
    for panel in run.panels:
        lines = []
        for line in panel.lines:
            t, v = _thinned(np.asarray(line.time, dtype=float), np.asarray(line.values, dtype=float))
            t0, t1 = min(t0, float(t[0])), max(t1, float(t[-1]))
            index = next((k for k, known in enumerate(times) if known.shape == t.shape and np.array_equal(known, t)),
                         None)
            if index is None:
                times.append(t)
                index = len(times) - 1
            lines.append({"name": line.name, "kind": line.kind, "time": index, "values": _floats(v)})
        panels.append({"title": panel.title, "unit": panel.unit, "lines": lines})
    out["panels"] = panels
    out["times"] = [_floats(t) for t in times]
    out["span"] = [t0, t1]
    return RunData(run.model, out)


def page_data(runs: list[Run | RunData], title: str, subtitle: str = "") -> dict:
    """What the page shows, as JSON-ready data: models, runs (in groups, in order) and titles. A
    :class:`Run` is posed here (on one plant per distinct model), a :class:`RunData` was already."""
    models = _Models()
    data = []
    for r in runs:
        made = r if isinstance(r, RunData) else run_data(r, None if r.model is None else models.plant(r.model))
        data.append({**made.data, "model": None if made.model is None else models.key(made.model)})
    groups: dict[str, list[int]] = {}
    for k, d in enumerate(data):
        groups.setdefault(d["group"], []).append(k)
    return {"title": title, "subtitle": subtitle, "models": models.page_data(), "runs": data,
            "groups": [{"name": g, "runs": ks} for g, ks in groups.items()]}


def _asset(name: str) -> str:
    return resources.files("armrobot.viewer").joinpath("page", name).read_text(encoding="utf-8")


def _inline(text: str) -> str:
    """Text safe inside a <script> element: no '</' that could close it early."""
    return text.replace("</", "<\\/")


def html(runs: list[Run | RunData], title: str, subtitle: str = "") -> str:
    """The report page as one self-contained HTML text."""
    from plotly.offline import get_plotlyjs

    data = json.dumps(page_data(runs, title, subtitle), separators=(",", ":"), allow_nan=False)
    page = _asset("template.html")
    for key, value in (("TITLE", _escape(title)), ("STYLE", _asset("viewer.css")), ("PLOTLY", _inline(get_plotlyjs())),
                       ("DATA", _inline(data)), ("SCRIPT", _inline(_asset("viewer.js")))):
        page = page.replace("{{" + key + "}}", value, 1)
    return page


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_report(path: str | Path, runs: list[Run | RunData], title: str, subtitle: str = "", force: bool = False) -> Path:
    """Write the report of `runs` to `path` (.html), through :func:`armrobot.errors.write_file`
    (an existing file is kept unless `force`; complete or absent); returns `path`."""
    text = html(runs, title, subtitle)
    return write_file(Path(path), lambda tmp: tmp.write_text(text, encoding="utf-8"), force)
