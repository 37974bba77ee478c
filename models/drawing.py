"""A labelled top view of a linkage, drawn from its description.

Links are the bodies' visual polylines; joints are marked by type (○ revolute,
□ cylindrical), actuated joints are labelled with their actuator, loop
constraints are red crosses with their names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from armrobot.errors import ArmrobotError, refuse_overwrite, write_file

from .description import ModelDescription
from .interfaces import GROUND
from .kinematics import body_poses, point_in_ground


def _plane(p: np.ndarray) -> tuple[float, float]:
    return float(p[0]), float(-p[2])


@dataclass(frozen=True)
class Label:
    """A text to place near a point (data coordinates, m) with matplotlib text properties."""

    text: str
    at: tuple[float, float]
    style: dict


def _candidates() -> list[tuple[float, float]]:
    """Label offsets (points) to try, nearest first, in eight directions around the point."""
    return [(r * math.cos(a), r * math.sin(a)) for r in (7.0, 16.0, 28.0, 42.0, 60.0, 80.0)
            for a in np.radians([45, -45, 135, -135, 0, 180, 90, -90])]


def _annotate(ax, label: Label, dx: float, dy: float, renderer) -> tuple[object, object]:
    """`label` annotated at offset (dx, dy) points from its point, with a leader line when
    that is beyond a marker's size; also its text box (pixels, padded)."""
    ann = ax.annotate(label.text, label.at, xytext=(dx, dy), textcoords="offset points", zorder=8,
                      ha="left" if dx > 0.5 else "right" if dx < -0.5 else "center",
                      va="bottom" if dy > 0.5 else "top" if dy < -0.5 else "center",
                      arrowprops=dict(arrowstyle="-", lw=0.5, color="0.4") if math.hypot(dx, dy) > 10 else None,
                      **label.style)
    return ann, ann.get_window_extent(renderer).padded(1.5)


def _legend_clear_of(ax, handles: list, points: np.ndarray, margin: float):
    """The legend in the corner of the axes (upper left first) that hides the fewest of
    `points` (display pixels: markers and label points, e.g. a left arm's hand under the
    upper-left corner), within `margin` pixels."""
    renderer = ax.figure.canvas.get_renderer()
    hidden = {}
    for loc in ("upper left", "upper right", "lower left", "lower right"):
        box = ax.legend(handles=handles, loc=loc, fontsize=8).get_window_extent(renderer).padded(margin)
        hidden[loc] = sum(bool(box.contains(x, y)) for x, y in points)
    return ax.legend(handles=handles, loc=min(hidden, key=hidden.get), fontsize=8)


def _overlap(a, b) -> float:
    """Area (pixels²) shared by two boxes."""
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0.0) * max(h, 0.0)


def place_labels(ax, labels: list[Label], taken: list | None = None) -> list[tuple[str, tuple[float, ...]]]:
    """Annotate `labels` so that no two text boxes overlap (nor any box in `taken`, e.g.
    the legend): each takes the nearest free offset around its point, with a leader line
    when it had to move away. Call it once the axes' limits and layout are final.
    Returns (text, (x0, y0, x1, y1)) of every placed box in display pixels."""
    renderer = ax.figure.canvas.get_renderer()
    placed = list(taken or [])
    out = []
    for label in labels:
        tries = []  # (pixels² overlapped, offset) of each refused offset
        for dx, dy in _candidates():
            ann, box = _annotate(ax, label, dx, dy, renderer)
            overlap = sum(_overlap(box, other) for other in placed)
            if overlap == 0:
                break
            tries.append((overlap, (dx, dy)))
            ann.remove()
        else:  # nowhere free within reach: the offset that overlaps least, with its leader line to the point
            ann, box = _annotate(ax, label, *min(tries)[1], renderer)
        placed.append(box)
        out.append((label.text, tuple(float(v) for v in box.extents)))
    return out


def check_format(path: str | Path) -> None:
    """Refuse a file name whose extension is no image format matplotlib writes (before drawing)."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if Path(path).suffix.lower().lstrip(".") not in formats:
        raise ArmrobotError(f"{path}: not an image file name; give one of .{', .'.join(formats)} "
                            f"(e.g. linkage.png)")


def draw(desc: ModelDescription, values: dict[str, float], path: str | Path, force: bool = False,
         title: str | None = None, ghost: dict[str, float] | None = None) -> list[tuple[str, tuple[float, ...]]]:
    """Write a top view of `desc` at coordinate `values` (rad, m) to `path` (any image format
    matplotlib writes, told by the extension: :func:`check_format`; written through
    :func:`armrobot.errors.write_file`: an existing file is kept unless `force`);
    `ghost` draws a second pose (e.g. the start of a reach) faintly beneath. Labels
    never overlap (:func:`place_labels`); returns their text boxes (pixels)."""
    import matplotlib.pyplot as plt

    path = Path(path)
    check_format(path)
    refuse_overwrite(path, force)
    fig, boxes = top_view_figure(desc, values, title, ghost)
    # complete or absent, folders created (errors.write_file); matplotlib tells the format by the
    # temporary's extension, which is `path`'s
    write_file(path, lambda temporary: fig.savefig(temporary, dpi=fig.dpi), force, path.suffix)
    plt.close(fig)
    return boxes


def top_view_figure(desc: ModelDescription, values: dict[str, float], title: str | None = None,
                    ghost: dict[str, float] | None = None) -> tuple[object, list[tuple[str, tuple[float, ...]]]]:
    """:func:`draw`'s figure (matplotlib, Agg; the caller saves and closes it) and its labels' text boxes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    poses = body_poses(desc, values)
    labels: list[Label] = []  # placed last, once the layout is fixed
    markers: list[tuple[float, float]] = []  # joints, constraints, hand: labels keep off them too
    fig, ax = plt.subplots(figsize=(8, 8), dpi=110)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    if ghost is not None:
        faint = body_poses(desc, ghost)
        for body in desc.bodies:
            for line in body.visual:
                pts = np.array([_plane(point_in_ground(faint, body.name, p)) for p in line])
                ax.plot(pts[:, 0], pts[:, 1], "-", lw=3, color="0.75", solid_capstyle="round", zorder=0)
    for k, body in enumerate(desc.bodies):
        for line in body.visual:
            pts = np.array([_plane(point_in_ground(poses, body.name, p)) for p in line])
            ax.plot(pts[:, 0], pts[:, 1], "-", lw=4 if body.mass > 1 else 2.5, color=colours[k % len(colours)],
                    solid_capstyle="round", alpha=0.85)
            mid = pts[0] + 0.55 * (pts[-1] - pts[0])
            labels.append(Label(body.name, (float(mid[0]), float(mid[1])),
                                dict(fontsize=9, fontweight="bold", color=colours[k % len(colours)])))
    actuated = {a.coordinate: a.name for a in desc.actuators}
    for j in desc.joints:
        if j.type == "free" or j.parent == GROUND and not j.coordinates:
            continue
        x, y = _plane(point_in_ground(poses, j.parent, j.parent_frame.position) if j.parent != GROUND
                      else j.parent_frame.p)
        marker = "s" if j.type == "cylindrical" else "o"
        ax.plot(x, y, marker, ms=8, mfc="white", mec="black", zorder=5)
        markers.append((x, y))
        motor = [actuated[c.name] for c in j.coordinates if c.name in actuated]
        if motor:
            labels.append(Label(motor[0], (x, y), dict(fontsize=8, color="black",
                                                        bbox=dict(boxstyle="round", fc="#ffe9a8", lw=0.5))))
    for c in desc.constraints:
        x, y = _plane(point_in_ground(poses, c.body_a, c.frame_a.position))
        ax.plot(x, y, "x", ms=11, mew=2.5, color="crimson", zorder=6)
        markers.append((x, y))
        labels.append(Label(c.name, (x, y), dict(fontsize=8, color="crimson")))
    for o in desc.outputs:
        if o.kind == "position" and o.name.endswith("X"):
            x, y = _plane(point_in_ground(poses, o.body, o.point))
            ax.plot(x, y, "*", ms=12, color="darkgreen")
            markers.append((x, y))
            labels.append(Label("hand", (x, y), dict(fontsize=8, color="darkgreen")))
    handles = [plt.Line2D([], [], ls="", marker="o", mfc="white", mec="black", label="revolute joint"),
               plt.Line2D([], [], ls="", marker="s", mfc="white", mec="black", label="cylindrical joint"),
               plt.Line2D([], [], ls="", marker="x", mew=2.5, color="crimson", label="loop (point) constraint"),
               plt.Line2D([], [], ls="", marker="*", color="darkgreen", label="hand / hand rest")]
    if ghost is not None:
        handles.append(plt.Line2D([], [], lw=3, color="0.75", label="start pose"))
    ax.legend(handles=handles, loc="upper left", fontsize=8)  # in the layout; its corner is chosen below
    ax.margins(0.12)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x: subject's right (m)")
    ax.set_ylabel("y: forward (m)")
    ax.set_title(title or f"{desc.name} ({desc.side}), top view")
    fig.tight_layout()
    fig.canvas.draw()  # final limits and layout: label boxes measured now stay where they are
    ax.set_xlim(ax.get_xlim())
    ax.set_ylim(ax.get_ylim())
    from matplotlib.transforms import Bbox

    half = 6.0 * fig.dpi / 72  # a marker's half size, pixels
    pixels = ax.transData.transform(markers)
    legend = _legend_clear_of(ax, handles, np.vstack([pixels, ax.transData.transform([lb.at for lb in labels])]),
                              half)
    taken = [Bbox.from_extents(x - half, y - half, x + half, y + half) for x, y in pixels]
    return fig, place_labels(ax, labels, [legend.get_window_extent(fig.canvas.get_renderer())] + taken)
