"""FMI 2.0 co-simulation slave (pythonfmu) of an armrobot plant.

This file is copied into the FMU; it imports armrobot from the FMU's own
``resources/armrobot_runtime`` and needs a Python with armrobot's third-party runtime
dependencies (exudyn, numpy, scipy, jsonschema). The model comes from the description
embedded in ``resources``.
"""

import sys
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

_KINDS = {"real": Real, "string": String, "boolean": Boolean}


def _runtime(resources):
    """Make the embedded armrobot importable and check the third-party dependencies."""
    runtime = str(Path(resources) / "armrobot_runtime")
    if runtime not in sys.path:
        sys.path.insert(0, runtime)
    missing = []
    for module in ("numpy", "scipy", "exudyn", "jsonschema"):
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    return missing


class ArmrobotPlant(Fmi2Slave):
    """The armrobot plant (Exudyn) behind the FMI 2.0 co-simulation interface."""

    author = "armrobot"
    description = "Kinarm exoskeleton (and arm) closed-chain plant, Exudyn inside"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        missing = _runtime(self.resources)
        if missing:
            message = (f"armrobot FMU: this Python ({sys.executable}) lacks {', '.join(missing)}; "
                       "install armrobot's runtime dependencies (pip install exudyn numpy scipy jsonschema)")
            self.log(message, Fmi2Status.fatal)
            raise ImportError(message)
        from armrobot.fmu.unit import PlantUnit

        self.unit = PlantUnit(self.resources)
        for var in self.unit.variables.values():
            self._register(var)

    def _register(self, var):
        kind = _KINDS[var.kind]
        name = var.name
        kw = dict(causality=getattr(Fmi2Causality, var.causality), description=var.description or None,
                  getter=lambda: self.unit.get(name))
        if var.causality == "output":
            kw.update(variability=Fmi2Variability.continuous, initial=Fmi2Initial.calculated)
        elif var.causality == "input":
            kw.update(variability=Fmi2Variability.continuous, start=var.start, setter=self._setter(name))
        else:
            kw.update(variability=Fmi2Variability.fixed, initial=Fmi2Initial.exact, start=var.start,
                      setter=self._setter(name))
        self.register_variable(kind(name, **kw))

    def _setter(self, name):
        def set_value(value):
            # NaN inputs are stored and refused at doStep, where an error status can be returned
            if self.unit.variables[name].causality == "input":
                self.unit.values[name] = float(value)
            else:
                self._guard(self.unit.set, name, value)
        return set_value

    def _guard(self, call, *args):
        try:
            call(*args)
            return True
        except Exception as e:  # every failure becomes a logged error status, never a crash
            self.log(f"armrobot FMU: {e}", Fmi2Status.error)
            self._failed = True
            return False

    def to_xml(self, model_options=dict()):
        from armrobot.fmu.modeldescription import complete_fmi2

        return complete_fmi2(super().to_xml(model_options), self.unit)

    def exit_initialization_mode(self):
        if getattr(self, "_failed", False):
            raise RuntimeError("armrobot FMU: a parameter was refused")
        if not self._guard(self.unit.initialize):
            raise RuntimeError("armrobot FMU: initialisation failed")

    def do_step(self, current_time, step_size):
        return self._guard(self.unit.do_step, current_time, step_size)

    def terminate(self):
        self.unit.reset()

    def _get_fmu_state(self):
        return {"unit": self.unit.get_state()}

    def _set_fmu_state(self, state):
        self.unit.set_state(state["unit"])
