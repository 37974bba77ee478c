"""The replay reports in a real browser (headless Chromium, tests/browser.py): they load with no
console error and no request beyond the file itself, the 3-D view is drawn, and moving the time
slider moves the model to the pose armrobot computes for that time (and every plot's cursor).

Set ARMROBOT_DOCS_SCREENSHOT=docs/viewer.png to also write the documentation's screenshot."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("playwright", reason="playwright (a test extra: pip install -e '.[test]') drives the browser")

from armrobot.cli import main  # noqa: E402
from armrobot.data.files import read_trial  # noqa: E402
from armrobot.models import model  # noqa: E402
from armrobot.plant.system import Plant  # noqa: E402
from armrobot.verification.synthetic import bundled_dir  # noqa: E402
from armrobot.viewer.page import frame_times  # noqa: E402
from armrobot.viewer.scene import Scene, full_coordinates  # noqa: E402

from .browser import browser, coloured_pixels, ensure_chromium  # noqa: E402

TRIAL = bundled_dir() / "cond2_target1_out_rep1.c3d"
DOCS_LIMIT = 300_000  # bytes: the screenshot committed under docs/


@pytest.fixture(scope="module")
def open_report():
    if ensure_chromium() is None:
        pytest.skip("no /usr/bin/chromium and `apt-get install -y chromium` failed (needs root and Debian's archive)")
    with browser() as open_page:
        yield open_page


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    from armrobot.controllers.pd import PD
    from armrobot.controllers.table import minimum_jerk_reference
    from armrobot.fmu.builder import build_fmu
    from armrobot.fmu.controllers import build_controller_fmu

    folder = tmp_path_factory.mktemp("report-fmus")
    reference = minimum_jerk_reference((0.0, np.pi / 2), (0.3, 1.2), duration=0.3)
    return build_fmu("kinarm-exo-4link", folder / "plant.fmu"), build_controller_fmu(PD(reference), folder / "pd.fmu")


def loaded_and_drawn(page) -> None:
    """No console error, nothing fetched but the file, and the 3-D view holds the links' colours."""
    assert page.errors == []
    assert page.requests and all(url.startswith("file://") for url in page.requests), page.requests
    assert coloured_pixels(page.scene_png()) > 1500  # the links; a blank or failed WebGL canvas has none


def slider_moves_the_model(page) -> float:
    """Drag the slider near its end: the drawn pose and the picture change, every plot's cursor
    follows; returns the cursor's time."""
    before, picture = page.pose(), page.scene_png()
    start, end = page.state("window.armrobotReport.state.span")
    page.drag_slider_to(0.9)
    time = page.state("window.armrobotReport.state.time")
    assert start + 0.8 * (end - start) < time <= end
    assert page.pose() != before and page.scene_png() != picture
    cursors = page.state("Array.from(document.querySelectorAll('.panel')).map((d) => d.layout.shapes[0].x0)")
    assert cursors and cursors == pytest.approx([time] * len(cursors))
    return time


def drawn_points(page) -> np.ndarray:
    """The drawn pose as (points, 3), traces in order (polylines, then markers)."""
    return np.vstack([np.array(trace).T for trace in page.pose()])


def test_the_view_of_a_trial_draws_the_pose_armrobot_computes_at_the_slider_time(open_report, tmp_path):
    out = tmp_path / "v.html"
    assert main(["view", "kinarm-exo+arm", "--trial", str(TRIAL), "--out", str(out)]) == 0
    page = open_report(out)
    loaded_and_drawn(page)
    # angles and torques, each with its residual; the interaction force; the arm's angles
    assert page.state("document.querySelectorAll('.panel').length") == 6
    time = slider_moves_the_model(page)
    # the oracle: the scene at that frame, computed here (the page draws it about its centre, as 16-bit integers)
    desc, trial = model("kinarm-exo+arm"), read_trial(TRIAL)
    plant = Plant(desc)
    frames = frame_times(trial.time)
    k = int(round((time - frames[0]) / (frames[1] - frames[0])))
    angles = [np.interp(frames[k:k + 1], trial.time, trial.side_channel(a)) for a in ("L1Ang", "L2Ang")]
    expected = Scene.of(desc).frames(plant, full_coordinates(plant, *angles))[0]
    offset = drawn_points(page) - expected
    assert np.ptp(offset, axis=0).max() < 1e-4  # one shift for every point: the same pose, to 0.1 mm
    page.page.screenshot(path=str(tmp_path / "viewer.png"))
    assert 0 < (tmp_path / "viewer.png").stat().st_size < DOCS_LIMIT
    if os.environ.get("ARMROBOT_DOCS_SCREENSHOT"):  # the documentation's picture, by this code path
        page.state("window.armrobotReport.setTime(0.45)")
        page.page.wait_for_timeout(400)
        page.page.screenshot(path=os.environ["ARMROBOT_DOCS_SCREENSHOT"])


def test_the_verify_report_opens_with_every_condition_and_trial_selectable(open_report, tmp_path):
    files = [bundled_dir() / n for n in ("cond1_target2_in_rep1.c3d", "cond3_target4_out_rep2.c3d")]
    out = tmp_path / "verify"
    assert main(["verify", *map(str, files), "--out", str(out)]) == 0
    page = open_report(out / "report.html")
    loaded_and_drawn(page)
    groups = page.page.locator("#group option").all_inner_texts()
    assert groups == ["condition 1 (1)", "condition 3 (1)"]
    page.page.select_option("#group", index=1)  # as a user picks condition 3: its run and its model
    page.page.wait_for_timeout(500)
    assert page.page.locator("#run option").all_inner_texts() == ["cond3_target4_out_rep2.c3d (out, target 4)"]
    assert "+arm" in page.state("document.getElementById('view3d').layout.title.text")
    loaded_and_drawn(page)
    slider_moves_the_model(page)


def test_the_replay_report_opens_and_follows_the_slider(open_report, fmus, tmp_path):
    plant, _ = fmus
    out = tmp_path / "replay"
    trial = bundled_dir() / "cond1_target5_out_rep1.c3d"
    assert main(["replay", str(trial), "--plant", str(plant), "--controller", "pd", "--out", str(out)]) == 0
    page = open_report(out / "report.html")
    loaded_and_drawn(page)
    slider_moves_the_model(page)


def test_the_cosim_report_beside_its_csv_opens_and_follows_the_slider(open_report, fmus, tmp_path):
    from armrobot.cosim.ssp import write_ssp
    from armrobot.cosim.wiring import system_of

    ssp = write_ssp(system_of([Path(p) for p in fmus], name="reach"), tmp_path / "reach.ssp")
    csv = tmp_path / "run.csv"
    assert main(["cosim", str(ssp), "--stop-time", "0.3", "--step", "0.001", "--out", str(csv)]) == 0
    page = open_report(tmp_path / "run.html")
    loaded_and_drawn(page)
    slider_moves_the_model(page)
