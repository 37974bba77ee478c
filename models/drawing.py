"""A labelled top view of a linkage, drawn from its description.

Links are the bodies' visual polylines; joints are marked by type (○ revolute,
□ cylindrical), actuated joints are labelled with their actuator, loop
constraints are red crosses with their names.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from armrobot.errors import refuse_overwrite

from .description import ModelDescription
from .interfaces import GROUND
from .kinematics import body_poses, point_in_ground


def _plane(p: np.ndarray) -> tuple[float, float]:
    return float(p[0]), float(-p[2])


def draw(desc: ModelDescription, values: dict[str, float], path: str | Path, force: bool = False,
         title: str | None = None, ghost: dict[str, float] | None = None) -> None:
    """Write a PNG top view of `desc` at coordinate `values` (rad, m) to `path`;
    `ghost` draws a second pose (e.g. the start of a reach) faintly beneath."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    refuse_overwrite(path, force)
    poses = body_poses(desc, values)
    fig, ax = plt.subplots(figsize=(8, 8))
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
            ax.annotate(body.name, mid, fontsize=9, fontweight="bold", color=colours[k % len(colours)],
                        xytext=(4, 4), textcoords="offset points")
    actuated = {a.coordinate: a.name for a in desc.actuators}
    for j in desc.joints:
        if j.type == "free" or j.parent == GROUND and not j.coordinates:
            continue
        x, y = _plane(point_in_ground(poses, j.parent, j.parent_frame.position) if j.parent != GROUND
                      else j.parent_frame.p)
        marker = "s" if j.type == "cylindrical" else "o"
        ax.plot(x, y, marker, ms=8, mfc="white", mec="black", zorder=5)
        motor = [actuated[c.name] for c in j.coordinates if c.name in actuated]
        if motor:
            ax.annotate(f"{motor[0]}", (x, y), fontsize=8, color="black", xytext=(-10, -14),
                        textcoords="offset points", bbox=dict(boxstyle="round", fc="#ffe9a8", lw=0.5))
    for c in desc.constraints:
        x, y = _plane(point_in_ground(poses, c.body_a, c.frame_a.position))
        ax.plot(x, y, "x", ms=11, mew=2.5, color="crimson", zorder=6)
        ax.annotate(c.name, (x, y), fontsize=8, color="crimson", xytext=(6, -12), textcoords="offset points")
    for o in desc.outputs:
        if o.kind == "position" and o.name.endswith("X"):
            x, y = _plane(point_in_ground(poses, o.body, o.point))
            ax.plot(x, y, "*", ms=12, color="darkgreen")
            ax.annotate("hand", (x, y), fontsize=8, color="darkgreen", xytext=(6, 6), textcoords="offset points")
    handles = [plt.Line2D([], [], ls="", marker="o", mfc="white", mec="black", label="revolute joint"),
               plt.Line2D([], [], ls="", marker="s", mfc="white", mec="black", label="cylindrical joint"),
               plt.Line2D([], [], ls="", marker="x", mew=2.5, color="crimson", label="loop (point) constraint"),
               plt.Line2D([], [], ls="", marker="*", color="darkgreen", label="hand / hand rest")]
    if ghost is not None:
        handles.append(plt.Line2D([], [], lw=3, color="0.75", label="start pose"))
    ax.legend(handles=handles, loc="upper left", fontsize=8)
    ax.margins(0.12)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x: subject's right (m)")
    ax.set_ylabel("y: forward (m)")
    ax.set_title(title or f"{desc.name} ({desc.side}), top view")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
