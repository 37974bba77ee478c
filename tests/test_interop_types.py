"""Every FMI scalar type through the master, against the Modelica Reference FMUs
(../shared/tools/reference-fmus; FMUs nobody here wrote): two Feedthrough FMUs pass a value
of every type from one to the other through `armrobot cosim`, each read and written with
its own FMI function; narrowing connections are refused before the first step naming both
ends; 64-bit integers are recorded exactly."""

from __future__ import annotations

import csv
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from armrobot.cli import main
from armrobot.cosim.master import simulate
from armrobot.cosim.ssp import write_ssp
from armrobot.cosim.system import FMU, ComponentSpec, Connection, CosimError, System

REFERENCE_FMUS = Path(__file__).resolve().parents[1].parent.parent / "shared" / "tools" / "reference-fmus"
if not REFERENCE_FMUS.is_dir():
    REFERENCE_FMUS = Path("/work/shared/tools/reference-fmus")
needs_reference_fmus = pytest.mark.skipif(not REFERENCE_FMUS.is_dir(),
                                          reason="the Modelica Reference FMUs (../shared/tools/reference-fmus) are absent")

FMI3_PORTS = ("Float32_continuous", "Float32_discrete", "Float64_continuous", "Float64_discrete", "Int8", "UInt8",
              "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean", "String", "Binary", "Enumeration")
FMI2_PORTS = ("Float64_continuous", "Float64_discrete", "Int32", "Boolean", "String", "Enumeration")
# the extremes of every integer type, a Float32 that is not a Float64 (0.1 rounds), text, bytes, the second item
FMI3_VALUES = {"Float32_continuous": 0.1, "Float32_discrete": -3.4e38, "Float64_continuous": 0.1,
               "Float64_discrete": -1.7976931348623157e308, "Int8": -128, "UInt8": 255, "Int16": -32768,
               "UInt16": 65535, "Int32": -2**31, "UInt32": 2**32 - 1, "Int64": -2**63, "UInt64": 2**64 - 1,
               "Boolean": True, "String": "héllo, \"world\"", "Binary": b"\x00\xff\x10", "Enumeration": 2}


def reference_fmu(fmi: int, model: str) -> Path:
    return REFERENCE_FMUS / f"fmi{fmi}" / f"{model}.fmu"


def feedthrough_pair(fmi: int, ports, values: dict) -> System:
    """Feedthrough `a` (its inputs bound to `values`) feeding Feedthrough `b`, output to input, for each of `ports`."""
    fmu = str(reference_fmu(fmi, "Feedthrough"))
    bound = {f"{p}_input": v for p, v in values.items()}
    return System("ft", [ComponentSpec("a", fmu, FMU, bound), ComponentSpec("b", fmu, FMU)],
                  [Connection(("a", f"{p}_output"), ("b", f"{p}_input")) for p in ports], 0.0, 0.5, 0.1)


def expected_text(port: str, value) -> str:
    """The CSV text of `value` received by a `port` input: a Float32 rounded to single precision."""
    if port.startswith("Float32"):
        return repr(float(struct.unpack("f", struct.pack("f", value))[0]))
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, bytes):
        return value.hex()
    return repr(value) if isinstance(value, float) else str(value)


@needs_reference_fmus
@pytest.mark.parametrize("fmi", (3, 2))
def test_two_feedthrough_fmus_pass_a_value_of_every_type_through_armrobot_cosim(fmi, tmp_path, capsys):
    ports = FMI3_PORTS if fmi == 3 else FMI2_PORTS
    values = {p: FMI3_VALUES[p] for p in ports}
    if fmi == 2:  # FMI 2.0 has no Float32, Int64 or Binary: its Integer is 32-bit
        values.update(Float64_discrete=2.5e-300)
    ssp = write_ssp(feedthrough_pair(fmi, ports, values), tmp_path / "ft.ssp", version="2.0")
    out = tmp_path / "ft.csv"
    assert main(["cosim", str(ssp), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "input a.Int32_input is not connected: it keeps the value of its parameter binding" in err
    with out.open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["time"] for r in rows] == ["0.0", "0.1", "0.2", "0.30000000000000004", "0.4", "0.5"]
    for p in ports:
        assert {r[f"b.{p}_output"] for r in rows} == {expected_text(p, values[p])}, p
        assert {r[f"a.{p}_output"] for r in rows} == {expected_text(p, values[p])}, p


@needs_reference_fmus
def test_integer_columns_are_recorded_as_integers_not_through_float64():
    values = {"Int64": 2**53 + 1, "UInt64": 2**64 - 1, "UInt32": 2**32 - 1}  # 2**53 + 1 is no float64
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(feedthrough_pair(3, values, values))
    assert result.column("b.Int64_output").dtype == np.int64 and result.column("b.UInt64_output").dtype == np.uint64
    assert int(result.column("b.Int64_output")[-1]) == 2**53 + 1
    assert int(result.column("b.UInt64_output")[-1]) == 2**64 - 1


@needs_reference_fmus
@pytest.mark.parametrize("start, end", [("Int64", "Int8"), ("Float64_continuous", "Float32_continuous"),
                                        ("Float64_continuous", "Int32"), ("Int64", "Float64_continuous"),
                                        ("Int8", "UInt8"), ("Boolean", "Int32"), ("Int32", "Enumeration")])
def test_a_narrowing_connection_is_refused_before_the_first_step_naming_both_ends(start, end):
    system = feedthrough_pair(3, (), {})
    system.connections = [Connection(("a", f"{start}_output"), ("b", f"{end}_input"))]
    with pytest.raises(CosimError, match=rf"connection a\.{start}_output -> b\.{end}_input: type mismatch, "
                                         rf"\w+ output to \w+ input"):
        simulate(system)


@needs_reference_fmus
@pytest.mark.parametrize("start, end, value", [("Int8", "Int64", -128), ("UInt16", "Int32", 65535),
                                               ("Float32_continuous", "Float64_continuous", 0.1),
                                               ("Int32", "Float64_continuous", -2**31), ("UInt8", "Float32_continuous", 255)])
def test_a_widening_connection_passes_every_value_exactly(start, end, value):
    system = feedthrough_pair(3, (), {start: value})
    system.connections = [Connection(("a", f"{start}_output"), ("b", f"{end}_input"))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(system)
    received = result.column(f"b.{end}_output")[-1]
    assert received == (np.float32(value) if start.startswith("Float32") else value)


@needs_reference_fmus
def test_a_parameter_is_set_with_the_function_of_its_own_type():
    """The Reference FMU refuses a value set with another type's function (Int8 with Set Int32)."""
    values = {"Int8": 100, "UInt16": 4242, "Float32_continuous": 1.5}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = simulate(feedthrough_pair(3, (), values), record=[f"a.{p}_output" for p in values])
    for p, v in values.items():
        assert result.column(f"a.{p}_output")[-1] == v
    with pytest.raises(CosimError, match=r"parameter Int8_input: 300 is outside the range of a Int8 \[-128, 127\]"):
        simulate(feedthrough_pair(3, (), {"Int8": 300}))
