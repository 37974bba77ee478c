"""Outputs of the commands as a new user meets them: a missing --out folder is created, a
failure to write is one line naming the path (exit 2, no traceback), a drawing to a file name
that is no image format is refused before anything is drawn."""

from __future__ import annotations

import json

import pytest

from armrobot.cli import main


def _one_line_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("armrobot: error: ") and "\n" not in err
    return err


@pytest.mark.parametrize("argv, name", [(["params", "kinarm-exo"], "p.json"),
                                        (["describe", "kinarm-exo-4link"], "exo.json"),
                                        (["draw", "kinarm-exo-4link"], "linkage.png")])
def test_a_missing_out_folder_is_created(tmp_path, capsys, argv, name):
    out = tmp_path / "new" / "deeper" / name
    assert main([*argv, "--out", str(out)]) == 0
    assert out.is_file() and [p.name for p in out.parent.iterdir()] == [name]  # no temporary left
    if name.endswith(".json"):
        assert json.loads(out.read_text())  # complete JSON
    else:
        assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("argv", [["params", "kinarm-exo"], ["describe", "kinarm-exo"], ["draw", "kinarm-exo"]])
def test_a_file_in_place_of_the_folder_is_one_line_naming_both(tmp_path, capsys, argv):
    blocking = tmp_path / "afile"
    blocking.write_text("mine")
    out = blocking / "x" / "o.png"
    err = _one_line_error(capsys, [*argv, "--out", str(out)])
    assert f"{out}: cannot write: {blocking} is a file, not a folder" in err
    assert blocking.read_text() == "mine"


def test_draw_refuses_a_text_file_name_before_drawing(tmp_path, capsys, monkeypatch):
    from armrobot.models import drawing

    monkeypatch.setattr(drawing, "body_poses", lambda *a: pytest.fail("drew before checking the extension"))
    err = _one_line_error(capsys, ["draw", "kinarm-exo", "--out", str(tmp_path / "linkage.txt")])
    assert "linkage.txt" in err and ".png" in err and ".pdf" in err and ".svg" in err
    assert not list(tmp_path.iterdir())


def test_a_write_error_of_the_writer_names_the_path(tmp_path):
    from armrobot.errors import OutputError, write_file

    def full(temporary):
        temporary.write_text("half")
        raise OSError(28, "No space left on device")

    out = tmp_path / "sub" / "p.json"
    with pytest.raises(OutputError, match=r"p\.json: cannot write: No space left on device"):
        write_file(out, full)
    assert not out.exists() and not list(out.parent.iterdir())


def test_export_osim_creates_the_folder_and_keeps_a_file_on_failure(tmp_path, capsys, monkeypatch):
    pytest.importorskip("opensim", reason="opensim (PyPI) is a test dependency: pip install -e .[test]")
    out = tmp_path / "new" / "exo.osim"
    assert main(["export-osim", "kinarm-exo-4link", "--out", str(out)]) == 0
    assert "<OpenSimDocument" in out.read_text() and [p.name for p in out.parent.iterdir()] == ["exo.osim"]
    first = out.read_text()
    import opensim

    def refusing(self, name):  # Simbody's Xml::writeToFile as it fails (an unwritable folder)
        raise RuntimeError("std::exception in 'bool OpenSim::Object::print(std::string const &) const': ...")

    monkeypatch.setattr(opensim.Model, "printToXML", refusing)
    err = _one_line_error(capsys, ["export-osim", "kinarm-exo-4link", "--out", str(out), "--force"])
    assert f"{out}: cannot write" in err
    assert out.read_text() == first and [p.name for p in out.parent.iterdir()] == ["exo.osim"]
    capsys.readouterr()
    back = tmp_path / "again" / "b.json"
    monkeypatch.undo()
    assert main(["import-osim", str(out), "--out", str(back)]) == 0 and json.loads(back.read_text())["bodies"]


@pytest.mark.parametrize("flat", [[], ["--flat"]])
def test_export_modelica_below_a_file_is_one_line(tmp_path, capsys, flat):
    blocking = tmp_path / "afile"
    blocking.write_text("mine")
    err = _one_line_error(capsys, ["export-modelica", "kinarm-exo-4link", *flat, "--out", str(blocking / "pkg")])
    # the folder, or the flat model's file in it, named in one line; the user's file untouched
    assert err.startswith(f"armrobot: error: {blocking / 'pkg'}") and ": cannot write: " in err
    assert blocking.read_text() == "mine"


@pytest.mark.parametrize("argv", [["verify", "TRIAL"], ["generate-data"], ["sweep", "SWEEP"]])
def test_an_output_folder_below_a_file_is_refused_before_any_work(tmp_path, capsys, argv):
    from armrobot.verification.synthetic import bundled_dir

    trial = bundled_dir() / "cond1_target1_out_rep1.c3d"
    sweep = tmp_path / "sweep.json"
    sweep.write_text(json.dumps({"trials": [str(trial)], "conditions": [1], "grid": {}}))
    blocking = tmp_path / "afile"
    blocking.write_text("mine")
    argv = [{"TRIAL": str(trial), "SWEEP": str(sweep)}.get(a, a) for a in argv]
    err = _one_line_error(capsys, [*argv, "--out", str(blocking / "results")])
    assert f"--out {blocking / 'results'}: cannot write: {blocking} is a file, not a folder" in err
    assert blocking.read_text() == "mine"


def test_check_folder_creates_nothing(tmp_path):
    from armrobot.errors import check_folder, make_folder

    check_folder(tmp_path / "a" / "b")
    assert not (tmp_path / "a").exists()
    make_folder(tmp_path / "a" / "b")
    assert (tmp_path / "a" / "b").is_dir()


def test_verification_write_below_a_file_is_one_output_error(tmp_path):
    from armrobot.api import Verification
    from armrobot.errors import OutputError

    blocking = tmp_path / "results"
    blocking.write_text("a file")
    with pytest.raises(OutputError, match=f"{blocking / 'run'}: cannot write: {blocking} is a file, not a folder"):
        Verification().write(blocking / "run")
    assert blocking.read_text() == "a file"
