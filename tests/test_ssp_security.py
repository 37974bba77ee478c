"""An SSP file from someone else runs no code and reaches nothing outside itself (issue 20,
items 1 and 2), and bad files and runs give one line, no traceback (item 15, its SSP and
co-simulation parts). Each test first builds the file that used to do harm."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.cosim.ssp import open_ssp

from .test_interop_types import needs_reference_fmus, reference_fmu

SSD = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
       'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
       'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
       'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="s" version="1.0">'
       '<ssd:System name="s"><ssd:Elements>{elements}</ssd:Elements></ssd:System>'
       '<ssd:DefaultExperiment startTime="0" stopTime="0.3"/></ssd:SystemStructureDescription>')
POPEN = ('<ssd:Component name="evil" type="application/x-armrobot-python" source="python:subprocess:Popen">'
         '<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
         '<ssv:ParameterSet version="1.0" name="evil"><ssv:Parameters>'
         '<ssv:Parameter name="args"><ssv:String value="touch {marker}"/></ssv:Parameter>'
         '<ssv:Parameter name="shell"><ssv:Boolean value="true"/></ssv:Parameter>'
         '</ssv:Parameters></ssv:ParameterSet></ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings>'
         '</ssd:Component>')


def ssp_of(path: Path, elements: str, members: dict[str, bytes] | None = None) -> Path:
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", SSD.format(elements=elements))
        for name, data in (members or {}).items():
            z.writestr(name, data)
    return path


def one_line_error(capsys, argv: list[str]) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_an_ssp_python_component_runs_no_code_from_a_name_in_the_file(tmp_path, capsys):
    marker = tmp_path / "pwned"
    ssp = ssp_of(tmp_path / "evil.ssp", POPEN.format(marker=marker))
    err = one_line_error(capsys, ["cosim", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r.csv")])
    assert "component evil: Python source 'subprocess:Popen' is not allowed" in err and "--allow-python" in err
    assert not marker.exists()
    # allowing another module does not allow this one; the API refuses it the same way
    one_line_error(capsys, ["cosim", str(ssp), "--allow-python", "armrobot.controllers", "--step", "0.1",
                            "--out", str(tmp_path / "r.csv")])
    with pytest.raises(Exception, match="not allowed"):
        with open_ssp(ssp, allow_python=["subprocessx", "sub"]):
            pass
    assert not marker.exists()


def test_an_allowed_python_module_is_loaded(tmp_path):
    ssp = ssp_of(tmp_path / "ok.ssp", '<ssd:Component name="zero" type="application/x-armrobot-python" '
                                      'source="python:armrobot.controllers.torques:Passive"/>')
    out = tmp_path / "r.csv"
    assert main(["cosim", str(ssp), "--allow-python", "armrobot.controllers", "--step", "0.1", "--out", str(out)]) == 0
    assert np.all(np.genfromtxt(out, delimiter=",", names=True)["zerorobotmotor1tau"] == 0.0)


@needs_reference_fmus
def test_an_ssp_source_that_leaves_the_ssp_is_refused_naming_it(tmp_path, capsys):
    host = tmp_path / "host" / "host.fmu"  # a file of the machine, outside the SSP
    host.parent.mkdir()
    host.write_bytes(reference_fmu(2, "VanDerPol").read_bytes())
    inside = tmp_path / "deep" / "er" / "er"
    inside.mkdir(parents=True)
    depth = "../" * len(inside.relative_to(tmp_path).parts)
    source = f"{depth}host/host.fmu"
    ssp = ssp_of(inside / "s.ssp", f'<ssd:Component name="m" source="{source}"/>',
                 {source: reference_fmu(2, "Dahlquist").read_bytes()})  # a zip entry of that very name
    err = one_line_error(capsys, ["cosim", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r.csv")])
    assert f"component m: source '{source}' resolves outside the SSP" in err
    for source in ("/etc/passwd", "file:///tmp/x.fmu", "http://example.com/x.fmu", "resources/../../x.fmu"):
        bad = ssp_of(tmp_path / "b.ssp", f'<ssd:Component name="m" source="{source}"/>')
        assert "resolves outside the SSP" in one_line_error(
            capsys, ["cosim", str(bad), "--step", "0.1", "--out", str(tmp_path / "r.csv")])


@needs_reference_fmus
def test_a_component_name_with_an_apostrophe_is_read_not_a_traceback(tmp_path):
    ssp = ssp_of(tmp_path / "a.ssp", '<ssd:Component name="van der pol\'s" source="resources/vdp.fmu"/>',
                 {"resources/vdp.fmu": reference_fmu(2, "VanDerPol").read_bytes()})
    with open_ssp(ssp) as system:
        assert [c.name for c in system.components] == ["van der pol's"]


@needs_reference_fmus
def test_a_step_size_annotation_that_is_not_a_number_is_one_line(tmp_path, capsys):
    note = ('<ssd:Annotations><ssc:Annotation type="org.armrobot.cosim"><armrobot:Settings '
            'xmlns:armrobot="urn:armrobot:cosim" stepSize="fast"/></ssc:Annotation></ssd:Annotations>')
    ssp = ssp_of(tmp_path / "a.ssp", f'<ssd:Component name="m" source="resources/vdp.fmu">{note}</ssd:Component>',
                 {"resources/vdp.fmu": reference_fmu(2, "VanDerPol").read_bytes()})
    err = one_line_error(capsys, ["cosim", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r.csv")])
    assert "component m: annotation org.armrobot.cosim: stepSize 'fast' is not a number" in err


def _fmu_without(source: Path, target: Path, binary: bytes | None) -> Path:
    """A copy of FMU `source` whose binaries are removed (`binary` None) or replaced by `binary`."""
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w") as out:
        for name in z.namelist():
            if name.startswith("binaries/"):
                if binary is not None and name.endswith(".so"):
                    out.writestr(name, binary)
                continue
            out.writestr(name, z.read(name))
    return target


@needs_reference_fmus
@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("binary, message", [(None, r"vdp.fmu has no binary for this platform \(x86_64-linux\); "
                                                    r"it holds no binary"),
                                             (b"junk", r"cannot load the binary of vdp.fmu: Failed to load shared "
                                                       r"library binaries/[\w-]+/VanDerPol.so\. binaries/[\w-]+/"
                                                       r"VanDerPol.so: (file too short|invalid ELF header)")])
def test_an_fmu_without_its_binary_or_with_a_junk_one_is_one_line(tmp_path, capsys, fmi, binary, message):
    import re

    fmu = _fmu_without(reference_fmu(fmi, "VanDerPol"), tmp_path / "vdp.fmu", binary)
    ssp = ssp_of(tmp_path / "a.ssp", '<ssd:Component name="m" source="resources/vdp.fmu"/>',
                 {"resources/vdp.fmu": fmu.read_bytes()})
    err = one_line_error(capsys, ["cosim", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r.csv")])
    assert re.search(message, err), err


@needs_reference_fmus
def test_a_run_whose_csv_cannot_fit_on_the_disk_is_refused_before_it_starts(tmp_path, capsys):
    ssp = ssp_of(tmp_path / "a.ssp", '<ssd:Component name="m" source="resources/vdp.fmu"/>',
                 {"resources/vdp.fmu": reference_fmu(2, "VanDerPol").read_bytes()})
    out = tmp_path / "r.csv"
    err = one_line_error(capsys, ["cosim", str(ssp), "--stop-time", "1e12", "--step", "0.001", "--out", str(out)])
    assert "the run to 1e+12 s in steps of 0.001 s: 1000000000000001 rows of 3 columns need about" in err
    assert "free: record fewer variables (--record), or run a shorter time or with a longer step" in err
    assert not out.exists() and list(tmp_path.glob(".r.csv*")) == []


@needs_reference_fmus
def test_cosim_writes_the_csv_as_the_run_goes_a_block_at_a_time(tmp_path, monkeypatch):
    """The CSV gets its rows in blocks while the run goes on (the run holds one block, not every row)."""
    from armrobot import api
    from armrobot.cosim import recording

    blocks, sizes = [], []
    original = recording.CsvRecording.add

    def add(self, times, columns):
        blocks.append(len(times))
        original(self, times, columns)
        sizes.append(self._temporary.stat().st_size)  # the rows so far are on the disk already

    monkeypatch.setattr(recording.CsvRecording, "add", add)
    monkeypatch.setattr(recording, "BLOCK", 64)
    monkeypatch.setattr("armrobot.cosim.master.BLOCK", 64)
    ssp = ssp_of(tmp_path / "a.ssp", '<ssd:Component name="m" source="resources/vdp.fmu"/>',
                 {"resources/vdp.fmu": reference_fmu(2, "VanDerPol").read_bytes()})
    out = tmp_path / "r.csv"
    rows, first, last, recorded = api.cosimulate_ssp(ssp, out, 3.0, 0.01)
    assert (rows, first, last, recorded) == (301, 0.0, 3.0, 2)
    assert blocks == [1, 64, 64, 64, 64, 44]
    assert sizes[0] > 0 and all(b > a for a, b in zip(sizes, sizes[1:])) and sizes[-1] == out.stat().st_size
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert table.size == 301 and table["time"][-1] == 3.0


@needs_reference_fmus
def test_a_run_longer_than_one_block_keeps_every_row_in_memory_too(monkeypatch):
    """The in-memory Result of a run of many blocks equals the reference result row for row."""
    from armrobot.cosim.master import simulate
    from armrobot.cosim.system import ComponentSpec, System

    from .test_interop_reference_fmus import reference

    monkeypatch.setattr("armrobot.cosim.master.BLOCK", 64)  # 2000 steps: 32 blocks
    table = reference("VanDerPol")
    result = simulate(System("v", [ComponentSpec("m", str(reference_fmu(3, "VanDerPol")))], []), 20.0, 0.01)
    assert np.array_equal(result.times, table["time"])
    assert np.array_equal(result.column("m.x0"), table["x0"]) and np.array_equal(result.column("m.x1"), table["x1"])
