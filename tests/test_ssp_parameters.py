"""SSP parameter semantics (SSP 2.0 §5.3.5, ParameterBindings) on a hand-written SSP of two
Reference FMUs: bindings on the system and on a component, inline and in .ssv files, with a
prefix; a later binding wins over an earlier one on the same level, the system's over the
component's; a binding on an input sets its start value; names that match nothing are
ignored (a warning). The values are computed by hand from the standard: Dahlquist's
x' = -k x stepped by explicit Euler at h = 0.1 gives x_n = (1 - 0.1 k)^n."""

from __future__ import annotations

import warnings
import zipfile

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.cosim.master import simulate
from armrobot.cosim.ssp import open_ssp
from armrobot.cosim.system import CosimError, CosimWarning

from .test_interop_types import needs_reference_fmus, reference_fmu

HEAD = ('<?xml version="1.0" encoding="UTF-8"?>\n<ssd:SystemStructureDescription '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" name="bound" version="{version}">')


def parameter_set(parameters: str, version: str = "2.0") -> str:
    return (f'<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
            f'version="{version}" name="p"><ssv:Parameters>{parameters}</ssv:Parameters></ssv:ParameterSet>')


def real(name: str, value: str, kind: str = "Real") -> str:
    return f'<ssv:Parameter name="{name}"><ssv:{kind} value="{value}"/></ssv:Parameter>'


def inline(parameters: str, prefix: str = "") -> str:
    return (f'<ssd:ParameterBinding{f" prefix={chr(34)}{prefix}{chr(34)}" if prefix else ""}><ssd:ParameterValues>'
            f'{parameter_set(parameters)}</ssd:ParameterValues></ssd:ParameterBinding>')


def from_file(source: str, prefix: str = "") -> str:
    return f'<ssd:ParameterBinding source="{source}"{f" prefix={chr(34)}{prefix}{chr(34)}" if prefix else ""}/>'


def make_ssp(path, system_bindings: str, dq_bindings: str, ft_bindings: str, files: dict[str, str],
             version: str = "2.0", fmi: int = 3):
    def bindings(text: str) -> str:
        return f"<ssd:ParameterBindings>{text}</ssd:ParameterBindings>" if text else ""

    text = (HEAD.format(version=version) + f'<ssd:System name="bound">{bindings(system_bindings)}<ssd:Elements>'
            f'<ssd:Component name="dq" source="resources/dq.fmu">{bindings(dq_bindings)}</ssd:Component>'
            f'<ssd:Component name="ft" source="resources/ft.fmu">{bindings(ft_bindings)}</ssd:Component>'
            '</ssd:Elements></ssd:System>'
            '<ssd:DefaultExperiment startTime="0" stopTime="1"/></ssd:SystemStructureDescription>')
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("SystemStructure.ssd", text)
        z.write(reference_fmu(fmi, "Dahlquist"), "resources/dq.fmu")
        z.write(reference_fmu(fmi, "Feedthrough"), "resources/ft.fmu")
        for name, content in files.items():
            z.writestr(name, content)
    return path


def run(ssp, strict: bool = False):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with open_ssp(ssp) as system:
            result = simulate(system, 1.0, 0.1, strict=strict)
    return result, [str(w.message) for w in caught if issubclass(w.category, CosimWarning)]


@needs_reference_fmus
@pytest.mark.parametrize("version", ("1.0", "2.0"))
def test_system_prefixed_inline_and_ssv_bindings_give_the_values_of_the_standard(tmp_path, version):
    if version == "1.0":  # SSP 1.0 has neither ssv:Int32 nor ParameterSet version 2.0
        files_version, int_kind = "1.0", "Integer"
    else:
        files_version, int_kind = "2.0", "Int32"
    files = {
        "resources/dq.ssv": parameter_set(real("k", "3"), files_version),  # component, .ssv, after inline k = 2
        "resources/system.ssv": parameter_set(real("k", "5") + real("nothing", "1"), files_version),  # prefix dq.
        "resources/ft.ssv": parameter_set(real("Int32_input", "9", int_kind)
                                          + f'<ssv:Parameter name="String_input"><ssv:String value="from ft.ssv"/>'
                                            '</ssv:Parameter>', files_version),
    }
    system = (from_file("resources/system.ssv", prefix="dq.")
              + inline(real("ft.Float64_continuous_input", "7.5") + real("ft.Int32_input", "-3", int_kind)
                       + real("nobody.x", "1")))
    if version == "1.0":
        system = system.replace('version="2.0"', 'version="1.0"')
    dq = inline(real("k", "2")) + from_file("dq.ssv".join(["resources/", ""]))
    ft = from_file("resources/ft.ssv") + inline(real("Float64_continuous_input", "1.0"))
    if version == "1.0":
        dq, ft = (b.replace('version="2.0"', 'version="1.0"') for b in (dq, ft))
    result, notes = run(make_ssp(tmp_path / "bound.ssp", system, dq, ft, files, version))
    n = np.arange(11)
    # k: inline 2, then dq.ssv 3 (later wins), then the system's dq.k = 5 (a higher level wins)
    assert np.max(np.abs(result.column("dq.x") - 0.5 ** n)) < 1e-15
    # a binding on an (unconnected) input sets its start value: the system's 7.5 and -3 over the component's
    assert set(result.column("ft.Float64_continuous_output")) == {7.5}
    assert set(result.column("ft.Int32_output")) == {-3}
    assert set(result.column("ft.String_output")) == {"from ft.ssv"}  # only the component sets it
    assert any("parameter binding nothing = 1" in m and "ignored" in m for m in notes), notes
    assert not any("nobody" in m for m in notes)  # a name that matches no component: ignored, as the standard says
    assert any("input ft.Float64_continuous_input is not connected: it keeps the value of its parameter binding" in m
               for m in notes)


@needs_reference_fmus
def test_strict_makes_a_binding_that_names_no_variable_an_error(tmp_path):
    ssp = make_ssp(tmp_path / "s.ssp", "", inline(real("kk", "2")), "", {})
    with pytest.raises(CosimError, match=r"component dq: parameter binding kk = 2.0 names no variable of dq.fmu, "
                                         r"ignored; did you mean k\? \(--strict makes warnings errors\)"):
        run(ssp, strict=True)


@needs_reference_fmus
def test_an_unconnected_input_keeps_its_start_value_with_a_warning_and_strict_refuses_it(tmp_path, capsys):
    ssp = make_ssp(tmp_path / "s.ssp", "", "", "", {})
    out = tmp_path / "run.csv"
    assert main(["cosim", str(ssp), "--step", "0.1", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "armrobot: warning: system bound: input ft.Int8_input is not connected: it keeps its start value 0" in err
    assert "input ft.String_input is not connected: it keeps its start value Set me!" in err
    table = np.genfromtxt(out, delimiter=",", names=True, dtype=None, encoding="utf-8")
    assert set(table["ftString_output"]) == {"Set me!"} and set(table["ftInt8_output"]) == {0}
    assert main(["cosim", str(ssp), "--step", "0.1", "--strict", "--out", str(out), "--force"]) == 2
    assert "input ft.Float32_continuous_input is not connected" in capsys.readouterr().err


@needs_reference_fmus
def test_a_bad_ssv_value_is_one_line_naming_the_file_and_parameter(tmp_path, capsys):
    ssp = make_ssp(tmp_path / "s.ssp", "", from_file("resources/dq.ssv"), "",
                   {"resources/dq.ssv": parameter_set(real("k", "abc"))})
    assert main(["cosim", str(ssp), "--step", "0.1", "--out", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "resources/dq.ssv: parameter k: ssv:Real value: 'abc' is not a number" in err


@needs_reference_fmus
def test_system_set_writes_the_ssv_type_of_the_variable(tmp_path):
    ssp = tmp_path / "dq.ssp"
    assert main(["system", "--fmu", str(reference_fmu(2, "Dahlquist")), "--set", "Dahlquist.k=3",
                 "--stop-time", "1", "--step", "0.1", "--out", str(ssp)]) == 0
    with zipfile.ZipFile(ssp) as z:
        text = z.read("SystemStructure.ssd").decode()
    assert '<ssv:Real value="3.0" />' in text and "ssv:Integer" not in text
    result, _ = run(ssp)
    assert np.max(np.abs(result.column("Dahlquist.x") - 0.7 ** np.arange(11))) < 1e-15
