"""The Modelica Reference FMUs (FMI 2.0 and 3.0) in armrobot's master reproduce the reference
results of their repository (results/<Model>/<Model>_out.csv), alone and chained through a
Feedthrough FMU (whose outputs must then carry the first FMU's reference values)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from fmpy import read_model_description

from armrobot.cosim.master import simulate
from armrobot.cosim.system import FMU, ComponentSpec, Connection, System

from .test_interop_types import REFERENCE_FMUS, needs_reference_fmus, reference_fmu

MODELS = ("VanDerPol", "Dahlquist", "Stair", "BouncingBall")


def reference(model: str) -> np.ndarray:
    return np.genfromtxt(REFERENCE_FMUS / "results" / model / f"{model}_out.csv", delimiter=",", names=True)


def experiment(fmi: int, model: str, table: np.ndarray) -> tuple[float, float]:
    """The FMU's own step (its DefaultExperiment) and the reference's last time (s)."""
    return float(read_model_description(str(reference_fmu(fmi, model))).defaultExperiment.stepSize), \
        float(table["time"][-1])


def run(system: System, stop: float, step: float):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Feedthrough's other inputs are unconnected
        return simulate(system, stop, step)


@needs_reference_fmus
@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("model", MODELS)
def test_a_reference_fmu_alone_reproduces_its_reference_result(model, fmi):
    table = reference(model)
    step, stop = experiment(fmi, model, table)
    result = run(System(model, [ComponentSpec("m", str(reference_fmu(fmi, model)))], []), stop, step)
    assert result.times.size == table.size
    assert np.max(np.abs(result.times - table["time"])) < 1e-12
    for name in table.dtype.names[1:]:
        assert np.max(np.abs(result.column(f"m.{name}") - table[name])) <= 1e-12 * max(1.0, np.max(np.abs(table[name])))


@needs_reference_fmus
@pytest.mark.parametrize("fmi", (2, 3))
@pytest.mark.parametrize("model, output, port", [("VanDerPol", "x0", "Float64_continuous"),
                                                 ("BouncingBall", "h", "Float64_continuous"),
                                                 ("Stair", "counter", "Int32")])
def test_a_reference_fmu_chained_through_feedthrough_reproduces_its_reference_result(model, output, port, fmi):
    table = reference(model)
    step, stop = experiment(fmi, model, table)
    system = System("chain", [ComponentSpec("m", str(reference_fmu(fmi, model))),
                              ComponentSpec("ft", str(reference_fmu(fmi, "Feedthrough")), FMU)],
                    [Connection(("m", output), ("ft", f"{port}_input"))])
    result = run(system, stop, step)
    passed = result.column(f"ft.{port}_output")
    assert passed.dtype == (np.int64 if port == "Int32" else np.float64)
    assert np.max(np.abs(passed - table[output])) <= 1e-12 * max(1.0, np.max(np.abs(table[output])))
    assert np.ptp(passed) > 0  # it moved


@needs_reference_fmus
@pytest.mark.parametrize("fmi", (2, 3))
def test_the_feedthrough_fmu_alone_reproduces_its_reference_result(fmi):
    table = reference("Feedthrough")
    stop = float(table["time"][-1])
    result = run(System("ft", [ComponentSpec("ft", str(reference_fmu(fmi, "Feedthrough")))], []), stop, 0.1)
    for name in ("Float64_continuous_output", "Int32_output", "Enumeration_output"):
        assert np.array_equal(result.column(f"ft.{name}"), table[name].astype(result.column(f"ft.{name}").dtype))
    assert set(result.column("ft.String_output")) == {"Set me!"}
    assert not result.column("ft.Boolean_output").any()
    if fmi == 3:
        assert set(result.column("ft.Binary_output")) == {bytes.fromhex("666f6f")}
