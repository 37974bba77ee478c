"""Trial files: round trips, a c3d written from scratch with ezc3d, and bad files."""

from __future__ import annotations

import numpy as np
import pytest

from armrobot.data import c3dfile, csvfile, motfile
from armrobot.data.files import read_trial
from armrobot.data.trial import Trial
from armrobot.errors import OutputExistsError, TrialError
from armrobot.models.robots import kinarm_exo_4link
from armrobot.models.robots.params import bundled

PARAMS = {k: v for k, v in bundled(kinarm_exo_4link.DEFAULT_PARAMETERS).items() if not k.startswith("_")}


def _trial(n=501) -> Trial:
    t = np.arange(n) / 1000.0
    rng = np.random.default_rng(0)
    ch = {"Right_L1Ang": 0.3 * np.sin(t), "Right_L2Ang": 1.5 + 0.2 * t, "Right_M1TorCMD": rng.normal(size=n),
          "Right_M1TorFRC": rng.normal(size=n) * 0.01, "Right_HandX": 0.3 + 0 * t}
    return Trial(t, ch, "mem", "right", {"robot_parameters": PARAMS}, 2, 5, "in")


def test_c3d_round_trip_keeps_every_sample(tmp_path):
    a, b = tmp_path / "a.c3d", tmp_path / "b.c3d"
    c3dfile.write(a, _trial())
    first = c3dfile.read(a)
    c3dfile.write(b, first)
    second = c3dfile.read(b)
    assert (second.condition, second.target, second.segment) == (2, 5, "in")
    for k, v in first.channels.items():
        np.testing.assert_array_equal(second.channels[k], v)  # float32 storage: exact after the first write
        np.testing.assert_allclose(v, _trial().channels[k], rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(second.time, first.time)
    assert second.metadata["robot_parameters"] == first.metadata["robot_parameters"]


def test_csv_and_mot_round_trips_keep_every_sample(tmp_path):
    t = _trial()
    csvfile.write(tmp_path / "a.csv", {"time": t.time, **t.channels})
    back = csvfile.read(tmp_path / "a.csv")
    for k, v in t.channels.items():
        np.testing.assert_array_equal(back.channels[k], v)
    csvfile.write(tmp_path / "b.csv", {"time": back.time, **back.channels})  # file -> trial -> file
    assert (tmp_path / "b.csv").read_text() == (tmp_path / "a.csv").read_text()
    motfile.write(tmp_path / "a.mot", t, in_degrees=True)
    text = (tmp_path / "a.mot").read_text()
    assert "inDegrees=yes" in text
    m = motfile.read(tmp_path / "a.mot")
    for k, v in t.channels.items():
        np.testing.assert_allclose(m.channels[k], v, rtol=1e-15, atol=1e-15)
    motfile.write(tmp_path / "b.mot", m, in_degrees=True)
    again = motfile.read(tmp_path / "b.mot")
    for k, v in m.channels.items():  # degrees <-> rad costs at most an ulp per trip
        np.testing.assert_allclose(again.channels[k], v, rtol=1e-15, atol=1e-15)


def test_c3d_written_from_scratch_with_ezc3d_builds_its_robot(tmp_path):
    import ezc3d

    from armrobot.plant.audit import audit
    from armrobot.verification.verification import plants_for

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [1000.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = []
    c["parameters"]["ANALOG"]["RATE"]["value"] = [1000.0]
    c["parameters"]["ANALOG"]["LABELS"]["value"] = ["Left_L1Ang", "Left_L2Ang"]
    n = 200
    c["data"]["points"] = np.zeros((4, 0, n))
    c["data"]["analogs"] = np.array([[np.full(n, np.pi), np.full(n, np.pi / 2)]])
    own = dict(PARAMS, L1_M=2.5, L2_L5_ANGLE=2.9)
    for k in c3dfile.ROBOT_PARAMETERS:
        c.add_parameter("LEFT_KINARM", k, [own[k]])
    c.add_parameter("CALIBRATION", "LEFT_L1", [0.31])
    c.add_parameter("CALIBRATION", "LEFT_L2", [0.36])
    path = tmp_path / "scratch.c3d"
    c.write(str(path))
    trial = read_trial(path)
    assert trial.side == "left" and trial.time.size == n and trial.condition is None
    p = trial.metadata["robot_parameters"]
    assert p["L1"] == pytest.approx(0.31) and p["L1_M"] == pytest.approx(2.5)
    plant = plants_for(trial, 1, "kinarm-exo")
    assert plant.description.name == "kinarm-exo-4link" and plant.description.side == "left"
    assert plant.description.body("L1").mass == pytest.approx(2.5)
    assert audit(plant.description).consistent


def test_bad_files(tmp_path):
    c3dfile.write(tmp_path / "good.c3d", _trial())
    data = (tmp_path / "good.c3d").read_bytes()
    (tmp_path / "truncated.c3d").write_bytes(data[: len(data) // 3])
    with pytest.raises(TrialError, match="truncated.c3d: truncated c3d"):
        c3dfile.read(tmp_path / "truncated.c3d")
    (tmp_path / "bad.mot").write_text("x\nversion=1\ninDegrees=maybe\nendheader\ntime\tRight_L1Ang\n0\t1\n")
    with pytest.raises(TrialError, match="inDegrees='maybe'"):
        motfile.read(tmp_path / "bad.mot")
    (tmp_path / "t.csv").write_text("time,Right_L1Ang,Right_L2Ang\n0,0,1\n0.001,nan,1\n")
    with pytest.raises(TrialError, match="'Right_L1Ang' sample 1"):
        read_trial(tmp_path / "t.csv").side_channel("L1Ang")
    with pytest.raises(OutputExistsError):
        c3dfile.write(tmp_path / "good.c3d", _trial())
    with pytest.raises(TrialError, match="unknown trial file type"):
        read_trial(tmp_path / "x.txt")


def test_c3d_units_start_time_and_bad_parameters(tmp_path):
    import ezc3d

    t = _trial()
    t.time = t.time + 0.5
    c3dfile.write(tmp_path / "late.c3d", t)
    back = c3dfile.read(tmp_path / "late.c3d")
    assert back.time[0] == pytest.approx(0.5) and back.time[-1] == pytest.approx(t.time[-1])

    def scratch(name, units, condition="1"):
        c = ezc3d.c3d()
        c["parameters"]["POINT"]["RATE"]["value"] = [1000.0]
        c["parameters"]["POINT"]["LABELS"]["value"] = []
        c["parameters"]["ANALOG"]["RATE"]["value"] = [1000.0]
        c["parameters"]["ANALOG"]["LABELS"]["value"] = ["Right_L1Ang", "Right_L2Ang"]
        c["parameters"]["ANALOG"]["UNITS"]["value"] = units
        c["data"]["points"] = np.zeros((4, 0, 100))
        c["data"]["analogs"] = np.array([[np.full(100, 30.0), np.full(100, 90.0)]])
        c.add_parameter("ARMROBOT", "CONDITION", condition)
        c.write(str(tmp_path / name))
        return tmp_path / name

    deg = c3dfile.read(scratch("deg.c3d", ["deg", "deg"], [1.0]))
    assert deg.side_channel("L1Ang")[0] == pytest.approx(np.radians(30.0), rel=1e-6)
    with pytest.raises(TrialError, match="channel 'Right_L2Ang' declares unit 'furlong'"):
        c3dfile.read(scratch("bad_unit.c3d", ["rad", "furlong"], [1.0]))
    with pytest.raises(TrialError, match="ARMROBOT:CONDITION is not a number"):
        c3dfile.read(scratch("bad_condition.c3d", ["rad", "rad"], "one"))


@pytest.mark.parametrize("label, unit, value, si", [
    ("Right_L1Ang", "deg", 30.0, np.pi / 6), ("Right_L1Vel", "deg/s", 90.0, np.pi / 2),
    ("Right_L1Acc", "deg/s^2", 180.0, np.pi), ("Right_L1Acc", "deg/s2", -45.0, -np.pi / 4),
    ("Right_L1Vel", "rad/s", 2.0, 2.0), ("Right_HandX", "mm", 250.0, 0.25), ("Right_M1TorCMD", "N.m", 1.5, 1.5)])
def test_every_declared_c3d_unit_is_converted_to_si(tmp_path, label, unit, value, si):
    """A channel in a unit the reader accepts arrives in SI: by the hand factors π/180 and 1/1000."""
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [1000.0]
    c["parameters"]["POINT"]["LABELS"]["value"] = []
    c["parameters"]["ANALOG"]["RATE"]["value"] = [1000.0]
    labels = ["Right_L1Ang", "Right_L2Ang"] + ([label] if label != "Right_L1Ang" else [])
    c["parameters"]["ANALOG"]["LABELS"]["value"] = labels
    c["parameters"]["ANALOG"]["UNITS"]["value"] = [unit if x == label else "rad" for x in labels]
    c["data"]["points"] = np.zeros((4, 0, 10))
    c["data"]["analogs"] = np.array([[np.full(10, value if x == label else 0.5) for x in labels]])
    c.write(str(tmp_path / "units.c3d"))
    trial = c3dfile.read(tmp_path / "units.c3d")
    np.testing.assert_allclose(trial.channels[label], si, rtol=1e-6)  # c3d stores analogs as float32
    assert trial.channels["Right_L2Ang"][0] == pytest.approx(0.5, rel=1e-7)  # rad: unchanged
