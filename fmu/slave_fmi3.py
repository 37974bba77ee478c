"""FMI 3.0 co-simulation slave (pythonfmu3) of an armrobot plant.

This file is copied into the FMU's resources; it imports armrobot from the FMU's own
``resources/armrobot_runtime`` and needs a Python with armrobot's third-party runtime
dependencies (exudyn, numpy, scipy, jsonschema).
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "armrobot_runtime"))

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, String  # noqa: E402
from pythonfmu3.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu3.enums import Fmi3Initial, Fmi3Status  # noqa: E402
from pythonfmu3.fmi3slave import Fmi3StepResult  # noqa: E402
from pythonfmu3.unit import Unit  # noqa: E402

from armrobot.fmu.slave_common import SlaveMixin  # noqa: E402


class ArmrobotPlant(SlaveMixin, Fmi3Slave):
    """The armrobot plant (Exudyn) behind the FMI 3.0 co-simulation interface."""

    _types = {"real": Float64, "string": String, "boolean": Boolean}
    _causality, _variability, _initial, _status = Fmi3Causality, Fmi3Variability, Fmi3Initial, Fmi3Status

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "armrobot"
        self.description = "Kinarm exoskeleton (and arm) closed-chain plant, Exudyn inside"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=1e-3)
        self._start_unit()
        from armrobot.fmu.modeldescription import UNITS

        used = sorted({v.unit for v in self.unit.variables.values() if v.unit})
        self.register_units([Unit(u, **{k: int(x) for k, x in UNITS[u].items()}) for u in used])
        self.time = 0.0
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, getter=lambda: self.time))
        self._register_all(lambda var: {"unit": var.unit} if var.kind == "real" and var.unit else {})

    def to_xml(self, model_options=dict()):
        from armrobot.fmu.modeldescription import complete_fmi3

        return complete_fmi3(super().to_xml(model_options), self.unit)

    def do_step(self, current_time, step_size):
        ok = self._step(current_time, step_size)
        self.time = self.unit.time
        return Fmi3StepResult(status=Fmi3Status.ok if ok else Fmi3Status.error)

    def _get_fmu_state(self):
        return {**super()._get_fmu_state(), "time": self.time}

    def _set_fmu_state(self, state):
        super()._set_fmu_state(state)
        self.time = state["time"]
