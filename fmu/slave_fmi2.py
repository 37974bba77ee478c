"""FMI 2.0 co-simulation slave (pythonfmu) of an armrobot plant.

This file is copied into the FMU's resources; it imports armrobot from the FMU's own
``resources/armrobot_runtime`` and needs a Python with armrobot's third-party runtime
dependencies (exudyn, numpy, scipy, jsonschema). The model comes from the description
embedded in ``resources``.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent / "armrobot_runtime"))

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Initial, Fmi2Status  # noqa: E402

from armrobot.fmu.slave_common import SlaveMixin  # noqa: E402


class ArmrobotPlant(SlaveMixin, Fmi2Slave):
    """The armrobot plant (Exudyn) behind the FMI 2.0 co-simulation interface."""

    author = "armrobot"
    description = "Kinarm exoskeleton (and arm) closed-chain plant, Exudyn inside"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=1e-3)
    _types = {"real": Real, "string": String, "boolean": Boolean}
    _causality, _variability, _initial, _status = Fmi2Causality, Fmi2Variability, Fmi2Initial, Fmi2Status

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._start_unit()
        self._register_all()

    def to_xml(self, model_options=dict()):
        from armrobot.fmu.modeldescription import complete_fmi2

        return complete_fmi2(super().to_xml(model_options), self.unit)

    def do_step(self, current_time, step_size):
        return self._step(current_time, step_size)
