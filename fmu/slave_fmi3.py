"""FMI 3.0 co-simulation slave (pythonfmu3) of an armrobot plant.

This file is copied into the FMU; it imports armrobot from the FMU's own
``resources/armrobot_runtime`` and needs a Python with armrobot's third-party runtime
dependencies (exudyn, numpy, scipy, jsonschema).
"""

import sys
from pathlib import Path

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Slave, Fmi3Variability, Float64, String
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Initial, Fmi3Status
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.unit import Unit

_KINDS = {"real": Float64, "string": String, "boolean": Boolean}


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


class ArmrobotPlant(Fmi3Slave):
    """The armrobot plant (Exudyn) behind the FMI 3.0 co-simulation interface."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "armrobot"
        self.description = "Kinarm exoskeleton (and arm) closed-chain plant, Exudyn inside"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=2.0, step_size=1e-3)
        missing = _runtime(self.resources)
        if missing:
            message = (f"armrobot FMU: this Python ({sys.executable}) lacks {', '.join(missing)}; "
                       "install armrobot's runtime dependencies (pip install exudyn numpy scipy jsonschema)")
            self.log(message, Fmi3Status.fatal)
            raise ImportError(message)
        from armrobot.fmu.modeldescription import UNITS
        from armrobot.fmu.unit import PlantUnit

        self.unit = PlantUnit(self.resources)
        self.time = 0.0
        used = sorted({v.unit for v in self.unit.variables.values() if v.unit})
        self.register_units([Unit(u, **{k: int(x) for k, x in UNITS[u].items()}) for u in used])
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, getter=lambda: self.time))
        for var in self.unit.variables.values():
            self._register(var)

    def _register(self, var):
        kind = _KINDS[var.kind]
        name = var.name
        kw = dict(causality=getattr(Fmi3Causality, var.causality), description=var.description or None,
                  getter=lambda: self.unit.get(name))
        if var.kind == "real" and var.unit:
            kw["unit"] = var.unit
        if var.causality == "output":
            kw.update(variability=Fmi3Variability.continuous, initial=Fmi3Initial.calculated)
        elif var.causality == "input":
            kw.update(variability=Fmi3Variability.continuous, start=var.start, setter=self._setter(name))
        else:
            kw.update(variability=Fmi3Variability.fixed, initial=Fmi3Initial.exact, start=var.start,
                      setter=self._setter(name))
        self.register_variable(kind(name, **kw))

    def _setter(self, name):
        def set_value(value):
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
            self.log(f"armrobot FMU: {e}", Fmi3Status.error)
            self._failed = True
            return False

    def to_xml(self, model_options=dict()):
        from armrobot.fmu.modeldescription import complete_fmi3

        return complete_fmi3(super().to_xml(model_options), self.unit)

    def exit_initialization_mode(self):
        if getattr(self, "_failed", False):
            raise RuntimeError("armrobot FMU: a parameter was refused")
        if not self._guard(self.unit.initialize):
            raise RuntimeError("armrobot FMU: initialisation failed")

    def do_step(self, current_time, step_size):
        ok = self._guard(self.unit.do_step, current_time, step_size)
        self.time = self.unit.time
        return Fmi3StepResult(status=Fmi3Status.ok if ok else Fmi3Status.error)

    def terminate(self):
        self.unit.reset()

    def _get_fmu_state(self):
        return {"unit": self.unit.get_state(), "time": self.time}

    def _set_fmu_state(self, state):
        self.unit.set_state(state["unit"])
        self.time = state["time"]
