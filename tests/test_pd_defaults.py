"""The pd controller has one set of default gains, documented (docs/controller-gains.md), the same for
`build-controller-fmu pd`, `replay --controller pd`, the PD class and the replay function."""

from __future__ import annotations

import inspect
import zipfile
from pathlib import Path

from fmpy import read_model_description

from armrobot.cli import controller_of, main, parser
from armrobot.controllers import pd
from armrobot.verification import replay

DOC = Path(__file__).parents[1] / "docs" / "controller-gains.md"


def _defaults(command: str, *args: str) -> tuple[float, float]:
    parsed = parser().parse_args([command, *args])
    return parsed.kp, parsed.kd


def test_the_pd_controller_has_one_set_of_default_gains_everywhere(tmp_path):
    gains = (pd.KP, pd.KD)
    built_by_cli = controller_of(parser().parse_args(["build-controller-fmu", "pd", "--out", "x.fmu"]))
    assert (built_by_cli.kp, built_by_cli.kd) == gains
    assert _defaults("replay", "t.c3d", "--plant", "p.fmu", "--controller", "pd") == gains
    built = inspect.signature(pd.PD).parameters
    assert (built["kp"].default, built["kd"].default) == gains
    for function in (replay.replay, replay.replay_trial):
        own = inspect.signature(function).parameters
        assert (own["kp"].default, own["kd"].default) == gains
    fmu = tmp_path / "pd.fmu"
    assert main(["build-controller-fmu", "pd", "--out", str(fmu)]) == 0
    starts = {v.name: float(v.start) for v in read_model_description(str(fmu)).modelVariables
              if v.causality == "parameter"}
    assert (starts["kp"], starts["kd"]) == gains
    text = DOC.read_text()
    assert f"kp = {pd.KP:g} N·m/rad" in text and f"kd = {pd.KD:g} N·m·s/rad" in text
    assert zipfile.is_zipfile(fmu)
