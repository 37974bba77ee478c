"""What the FMI 2.0 and 3.0 slaves share: registering the unit's variables, guarding
every call, initialisation, state. The slaves supply the pythonfmu(3) classes.

Exceptions are never raised into pythonfmu: its wrapper turns them into fmiFatal, after
which freeing the instance can crash the importer. A refused parameter or a failed
initialisation is logged as an error and every later doStep is refused.
"""

import sys

DEPENDENCIES = ("numpy", "scipy", "exudyn", "jsonschema")


def missing_dependencies() -> list:
    """armrobot's third-party runtime dependencies this Python lacks."""
    missing = []
    for module in DEPENDENCIES:
        try:
            __import__(module)
        except ImportError:
            missing.append(module)
    return missing


class SlaveMixin:
    """Shared slave behaviour; the class using it sets `_types` (kind -> variable class),
    `_causality`, `_variability`, `_initial` (pythonfmu enums) and `_status`."""

    def _start_unit(self):
        missing = missing_dependencies()
        if missing:
            message = (f"armrobot FMU: this Python ({sys.executable}) lacks {', '.join(missing)}; "
                       "install armrobot's runtime dependencies (pip install exudyn numpy scipy jsonschema)")
            self.log(message, self._status.fatal)
            raise ImportError(message)
        from armrobot.fmu.unit import PlantUnit

        self.unit = PlantUnit(self.resources)
        self._refused = []

    def _register_all(self, unit_kw=lambda var: {}):
        for var in self.unit.variables.values():
            name = var.name
            kw = dict(causality=getattr(self._causality, var.causality), description=var.description or None,
                      getter=lambda name=name: self.unit.get(name), **unit_kw(var))
            if var.causality == "output":
                kw.update(variability=self._variability.continuous, initial=self._initial.calculated)
            elif var.causality == "input":
                kw.update(variability=self._variability.continuous, start=var.start, setter=self._setter(name))
            else:
                kw.update(variability=self._variability.fixed, initial=self._initial.exact, start=var.start,
                          setter=self._setter(name))
            self.register_variable(self._types[var.kind](name, **kw))

    def _setter(self, name):
        def set_value(value):
            # NaN inputs are stored and refused at doStep, where an error status can be returned
            if self.unit.variables[name].causality == "input":
                self.unit.values[name] = float(value)
            elif not self._guard(self.unit.set, name, value):
                self._refused.append(name)
        return set_value

    def _guard(self, call, *args):
        try:
            call(*args)
            return True
        except Exception as e:  # every failure becomes a logged error status, never a crash
            self.log(f"armrobot FMU: {e}", self._status.error)
            return False

    def enter_initialization_mode(self):
        # a provisional plant, so that outputs read in Initialization Mode are valid;
        # its errors (e.g. from parameters still to be set) are reported at exit
        try:
            self.unit.initialize()
        except Exception:
            self.unit.plant = None

    def exit_initialization_mode(self):
        if self._refused:
            self.log(f"armrobot FMU: not initialised, refused parameter(s) {', '.join(self._refused)}",
                     self._status.error)
        else:
            self._guard(self.unit.start)

    def _step(self, current_time, step_size) -> bool:
        return self._guard(self.unit.do_step, current_time, step_size)

    def terminate(self):
        self.unit.release()  # the Exudyn system goes; final values stay readable

    def _get_fmu_state(self):
        return {"unit": self.unit.get_state()}

    def _set_fmu_state(self, state):
        self.unit.set_state(state["unit"])
