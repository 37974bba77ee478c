"""The bundled synthetic data set and the verification / validation pipeline."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import c3dfile, csvfile
from armrobot.verification import synthetic
from armrobot.verification.verification import evaluate, metrics

BUNDLED = synthetic.bundled_dir()


def test_bundled_set_is_complete_small_and_labelled_synthetic():
    files = sorted(BUNDLED.glob("*.c3d"))
    assert len(files) == 96
    assert sum(f.stat().st_size for f in files) <= 15 * 2**20
    trial = c3dfile.read(files[0])
    assert "SYNTHETIC" in str(trial.metadata["armrobot"]["SYNTHETIC"])
    assert {c3dfile.read(f).condition for f in files} == {1, 2, 3, 4}


def test_generator_rebuilds_bundled_files_bit_for_bit(tmp_path):
    names = ["cond1_target2_out_rep2.c3d", "cond3_target5_in_rep1.c3d"]
    synthetic.generate(tmp_path, only=names)
    for n in names:
        assert (tmp_path / n).read_bytes() == (BUNDLED / n).read_bytes(), n


def test_metrics_on_known_signals():
    x = np.linspace(0, 1, 101)
    rmse, pct, r = metrics(x, x + 0.1)
    assert rmse == pytest.approx(0.1) and pct == pytest.approx(10.0) and r == pytest.approx(1.0)
    assert metrics(x, -x)[2] == pytest.approx(-1.0)


def test_full_bundled_run_meets_the_bounds(tmp_path, capsys):
    out = tmp_path / "verify"
    assert main(["verify", "--jobs", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Table 4" in printed and "Table 5" in printed
    summary = json.loads((out / "summary.json").read_text())
    for c in "1234":
        for j in ("shoulder", "elbow"):
            s = summary["verification"][c][j]
            assert s["rmse"]["n"] == 24
            # measured RMSE 3.9e-4 deg (shoulder) and 5.5e-4 deg (elbow) in every condition, R = 1 - 1.2e-7
            # at worst (the study: 0.05-0.27 deg, R = 1.00): the spline's smoothing of the encoder's steps
            assert s["rmse"]["mean"] <= 3e-3 and s["r"]["mean"] >= 1.0 - 1e-6, (c, j)
    # Table 5, the validation (torques, N·m): the nominal model without the truth's friction and passive
    # moments against the recorded commands, measured on the bundled (seeded, bit-for-bit regenerated) set
    table5 = {("1", "shoulder"): (0.04399, 0.99161), ("1", "elbow"): (0.02810, 0.99594),
              ("2", "shoulder"): (0.08738, 0.98534), ("2", "elbow"): (0.03972, 0.96978)}
    for (c, j), (rmse, r) in table5.items():
        s = summary["validation"][c][j]
        assert s["rmse"]["n"] == 24
        assert s["rmse"]["mean"] == pytest.approx(rmse, rel=2e-3), (c, j)
        assert 1.0 - s["r"]["mean"] == pytest.approx(1.0 - r, rel=2e-3), (c, j)
    for j in ("shoulder", "elbow"):  # the passive moments of condition 2 are what the nominal model lacks most
        assert summary["validation"]["1"][j]["rmse"]["mean"] < summary["validation"]["2"][j]["rmse"]["mean"]
    rows = (out / "trials.csv").read_text().splitlines()
    assert rows[0] == "file,condition,kind,joint,rmse,pct_rmse,r" and len(rows) == 1 + 96 * 2 + 48 * 2
    assert (out / "top_view.png").exists() and (out / "condition3_angles.png").exists()


def test_a_bad_file_is_reported_and_the_others_finish(tmp_path, capsys):
    folder = tmp_path / "trials"
    folder.mkdir()
    shutil.copy(BUNDLED / "cond1_target1_out_rep1.c3d", folder)
    (folder / "broken.c3d").write_bytes((BUNDLED / "cond1_target1_in_rep1.c3d").read_bytes()[:3000])
    out = tmp_path / "out"
    assert main(["verify", str(folder), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "broken.c3d" in err and "truncated" in err
    assert "cond1_target1_out_rep1.c3d" in (out / "trials.csv").read_text()
    # an earlier run's results are not overwritten without --force
    assert main(["verify", str(folder), "--out", str(out)]) == 2
    assert "use --force" in capsys.readouterr().err


def test_csv_trial_needs_its_condition(tmp_path):
    trial = c3dfile.read(BUNDLED / "cond1_target3_out_rep1.c3d")
    path = tmp_path / "t.csv"
    csvfile.write(path, {"time": trial.time, **trial.channels})
    assert "--as-condition" in evaluate(path).error
    result = evaluate(path, model="kinarm-exo-4link", as_condition=1)
    assert result.error is None and {r["kind"] for r in result.rows} == {"angle", "torque"}


def test_odd_files_do_not_stop_the_batch_and_angles_survive_missing_torques(tmp_path, capsys):
    folder = tmp_path / "mixed"
    folder.mkdir()
    trial = c3dfile.read(BUNDLED / "cond1_target2_in_rep2.c3d")
    kept = {k: v for k, v in trial.channels.items() if "Tor" not in k}
    no_torque = type(trial)(trial.time, kept, "x", trial.side, trial.metadata, 1, 2, "in")
    c3dfile.write(folder / "no_torque.c3d", no_torque)
    (folder / "junk.mot").write_text("nonsense\n")
    out = tmp_path / "out"
    assert main(["verify", str(folder), "--out", str(out), "--conditions", "1"]) == 2
    err = capsys.readouterr().err
    assert "junk.mot" in err and "no validation: missing channel(s) Right_M1TorCMD" in err
    rows = (out / "trials.csv").read_text()
    assert "no_torque.c3d,1,angle,shoulder" in rows and ",torque," not in rows
    assert main(["verify", str(folder), "--out", str(out), "--conditions", "x"]) == 2
    assert "--conditions" in capsys.readouterr().err


def test_the_report_side_of_verify_loads_no_engine():
    """What verify's own process runs (the command, the trials' selection, tables, figures' jobs,
    the replay report from results posed in the workers) imports neither Exudyn, scipy, jsonschema
    nor matplotlib: those load in the worker processes, which need them."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import armrobot.cli, armrobot.verification.batch, armrobot.verification.report, armrobot.viewer\n"
            "from armrobot.verification.verification import trial_selection, summarise\n"
            "files, _ = trial_selection(None)\n"
            "print(len(files), *[m for m in ('exudyn', 'scipy', 'jsonschema', 'matplotlib') if m in sys.modules])\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["96"], done.stdout


def test_a_description_built_once_per_process_repeats_its_warnings_to_every_trial():
    """verification._built: `build` runs once per key; every later call gives the same description
    and the warnings the building gave, as if it were built again (each trial lists its warnings)."""
    import warnings

    from armrobot.errors import ArmrobotWarning
    from armrobot.verification import verification as V

    calls = []

    def build():
        calls.append(1)
        warnings.warn("looks odd", ArmrobotWarning)
        return object()

    key = ("test", object())
    heard = []
    for _ in range(3):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            heard.append((V._built(key, build), [str(w.message) for w in caught]))
    assert len(calls) == 1
    assert all(desc is heard[0][0] and said == ["looks odd"] for desc, said in heard)


def test_a_trial_gives_the_same_rows_whatever_ran_before_it_in_the_process():
    """A process's trials share their plants (verification.plant_of): a condition-4 trial, whose
    closed-form inverse applies the arm's torques sample by sample in the C plant, must leave
    nothing behind. It left the last sample's arm torques applied: the next condition-2 trial's
    angle RMSE went from 0.0004 to 3.6 deg, and condition 4 itself changed in the last bits."""
    from armrobot.verification import verification

    verification._PLANTS.clear()
    verification._BUILT.clear()
    cond2, cond4 = BUNDLED / "cond2_target5_in_rep1.c3d", BUNDLED / "cond4_target5_in_rep2.c3d"
    fresh2, fresh4 = evaluate(cond2).rows, evaluate(cond4).rows
    assert evaluate(cond2).rows == fresh2
    assert evaluate(cond4).rows == fresh4
