"""Text a user reads: --help, the dof summary, label layout, input-error messages, README."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.data import csvfile
from armrobot.models import library, model
from armrobot.models.drawing import draw
from armrobot.plant.assembly import Assembler
from armrobot.plant.system import Plant

from .test_cli import _one_line_error as _error  # exit 2 and one line on stderr

ROOT = Path(__file__).resolve().parents[1]


def _csv(path: Path, columns: dict) -> Path:
    csvfile.write(path, {k: np.asarray(v, float) for k, v in columns.items()})
    return path


def test_help_speaks_to_users(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    assert "usage: armrobot [-h] [--version] COMMAND ..." in text
    assert "argument parsing" not in text and "examples:" in text and "armrobot dof --all" in text


def test_dof_all_ends_with_a_summary_line(capsys):
    assert main(["dof", "--all"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    count = len(library.names())
    assert last == f"dof: {2 * count} audits ({count} models, both sides): all consistent"


@pytest.mark.parametrize("name", ["kinarm-exo", "kinarm-exo+arm"])
def test_top_view_labels_are_non_overlapping_text_boxes(name, tmp_path):
    desc = model(name)
    plant = Plant(desc)
    assembler = Assembler(plant, desc.independent_coordinates)
    q, _ = assembler.positions(plant.default_coordinates()[assembler.prescribed])
    boxes = draw(desc, dict(zip(plant.names, q)), tmp_path / "view.png")
    assert (tmp_path / "view.png").stat().st_size > 10_000
    expected = len(desc.bodies) - 1 + len(desc.actuators) + len(desc.constraints) + 1  # the base has no outline
    assert len(boxes) >= expected - 1 and {"hand"} <= {text for text, _ in boxes}
    for (a, (ax0, ay0, ax1, ay1)), (b, (bx0, by0, bx1, by1)) in itertools.combinations(boxes, 2):
        assert ax1 <= bx0 or bx1 <= ax0 or ay1 <= by0 or by1 <= ay0, f"labels {a!r} and {b!r} overlap"


def test_a_too_short_trial_is_named_in_inverse_and_verify(tmp_path, capsys):
    trial = _csv(tmp_path / "two.csv", {"time": [0.0, 0.001], "Right_L1Ang": [0.1, 0.1], "Right_L2Ang": [1.5, 1.5]})
    err = _error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert f"{trial}: " in err and "at least 5 samples" in err
    assert main(["verify", str(trial), "--as-condition", "1", "--out", str(tmp_path / "v")]) == 2
    assert f"armrobot: error: {trial}: " in capsys.readouterr().err


def test_a_left_trial_read_as_right_suggests_side_left(tmp_path, capsys):
    t = np.linspace(0, 0.01, 11)
    trial = _csv(tmp_path / "left.csv", {"time": t, "Left_L1Ang": np.full(11, 2.9), "Left_L2Ang": np.full(11, 1.5)})
    err = _error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert f"{trial}: missing channel 'Right_L1Ang'" in err and "use --side left" in err


def test_angles_that_look_like_degrees_get_a_hint(tmp_path, capsys):
    t = np.linspace(0, 0.01, 11)
    trial = _csv(tmp_path / "deg.csv", {"time": t, "Right_L1Ang": np.full(11, 10.0), "Right_L2Ang": np.full(11, 90.0)})
    err = _error(capsys, ["inverse", "--model", "kinarm-exo", "--trial", str(trial), "--out", str(tmp_path / "o.csv")])
    assert f"{trial}: channel 'Right_L1Ang' reaches 10" in err and "looks like degrees" in err


def test_readme_stands_on_its_own_and_points_to_the_conventions():
    readme = (ROOT / "README.md").read_text()
    assert "shared folder" not in readme and "SPEC.md" not in readme
    assert "docs/conventions.md" in readme and (ROOT / "docs" / "conventions.md").is_file()
    conventions = (ROOT / "docs" / "conventions.md").read_text()
    assert "SPEC" not in conventions and "shared" not in conventions
