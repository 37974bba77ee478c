"""Top views of the left side (item 9 of the new user's report): labels at their points."""

from __future__ import annotations

import itertools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from armrobot.models import model  # noqa: E402
from armrobot.models.drawing import _legend_clear_of, draw  # noqa: E402
from armrobot.plant.assembly import Assembler  # noqa: E402
from armrobot.plant.system import Plant  # noqa: E402


@pytest.mark.parametrize("name", ["kinarm-exo+arm", "kinarm-exo-4link+arm"])
def test_left_top_view_places_every_label_apart(name, tmp_path):
    # the left arm's hand lies under the upper-left legend; labels found no free place there and
    # all fell back onto one spot 80 pt below (the wrist, an idler for arm.elv_angle), overlapping
    desc = model(name, side="left")
    plant = Plant(desc)
    assembler = Assembler(plant, desc.independent_coordinates)
    q, _ = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    boxes = draw(desc, dict(zip(plant.names, q)), tmp_path / "left.png")
    assert {"hand", "interaction", "arm.elv_angle"} <= {text for text, _ in boxes}
    for (a, (ax0, ay0, ax1, ay1)), (b, (bx0, by0, bx1, by1)) in itertools.combinations(boxes, 2):
        assert ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0, f"labels {a!r} and {b!r} overlap"


def test_the_legend_takes_a_corner_that_hides_no_point():
    fig, ax = plt.subplots(figsize=(4, 4), dpi=100)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    handles = [plt.Line2D([], [], ls="", marker="o", label="a marker with a long legend text")]
    fig.canvas.draw()
    points = ax.transData.transform([(0.05, 0.95), (0.95, 0.95)])  # both upper corners taken
    legend = _legend_clear_of(ax, handles, np.asarray(points), 5.0)
    box = legend.get_window_extent(fig.canvas.get_renderer())
    assert not any(box.contains(x, y) for x, y in points)
    assert box.y0 < ax.transAxes.transform((0, 0.5))[1]  # a lower corner
    plt.close(fig)
