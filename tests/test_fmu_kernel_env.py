"""ARMROBOT_FMU_KERNEL: 0 / false / no / off (any case) turn the native kernel off, 1 / true /
yes / on or no variable leave it on, and any other value leaves it on with one warning per
instance naming the variable and the value."""

from __future__ import annotations

import pytest

from armrobot.fmu.builder import build_fmu
from armrobot.fmu.kernel import ENVIRONMENT, setting

from .test_fmu import Instance


@pytest.mark.parametrize("value", ["0", "false", "False", "NO", "off", " Off "])
def test_off_values(value, monkeypatch):
    monkeypatch.setenv(ENVIRONMENT, value)
    assert setting() == (False, "")


@pytest.mark.parametrize("value", ["1", "true", "TRUE", "Yes", "on", "", " ", None])
def test_on_values(value, monkeypatch):
    if value is None:
        monkeypatch.delenv(ENVIRONMENT, raising=False)
    else:
        monkeypatch.setenv(ENVIRONMENT, value)
    assert setting() == (True, "")


@pytest.mark.parametrize("value", ["2", "disable", "o n"])
def test_other_values_leave_it_on_with_a_warning_naming_variable_and_value(value, monkeypatch):
    monkeypatch.setenv(ENVIRONMENT, value)
    on, warning = setting()
    assert on and warning.startswith(f"{ENVIRONMENT}={value!r} is neither on") and "stays on" in warning


@pytest.fixture(scope="module")
def reduced_fmu(tmp_path_factory):
    return build_fmu("kinarm-exo-4link", tmp_path_factory.mktemp("kernel_env") / "plant.fmu", fmi=3)


def _log_of_a_run(path, capfd) -> str:
    capfd.readouterr()
    f = Instance(path)
    for k in range(5):
        f.set("robot.motor1.tau", 0.1 * k)
        f.fmu.doStep(k * 1e-3, 1e-3)
    f.fmu.reset()  # the same instance again: no second warning
    f.fmu.enterInitializationMode()
    f.fmu.exitInitializationMode()
    f.fmu.doStep(0.0, 1e-3)
    f.close()
    return capfd.readouterr().out


@pytest.mark.parametrize("value, kernel", [("False", False), ("OFF", False), ("yes", True), ("maybe", True)])
def test_the_fmu_follows_the_variable_and_warns_once_for_an_unknown_value(reduced_fmu, value, kernel, monkeypatch,
                                                                           capfd):
    monkeypatch.setenv(ENVIRONMENT, value)
    log = _log_of_a_run(reduced_fmu, capfd)
    assert ("native kernel on" in log) == kernel, log
    warnings = [line for line in log.splitlines() if ENVIRONMENT in line]
    assert len(warnings) == (1 if value == "maybe" else 0), log
    if warnings:
        assert f"{ENVIRONMENT}='maybe'" in warnings[0] and "stays on" in warnings[0]
