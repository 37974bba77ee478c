"""Components of a co-simulation: an FMU (fmpy's FMU2Slave / FMU3Slave) or a Python
controller (anything that follows :class:`armrobot.controllers.Controller`).

Both expose the same small interface to the master: their ports (name, causality, type,
unit), which outputs depend directly on which inputs, `start`, `set`, `get`, `do_step`,
state save / restore for a rollback, and `close`; for the step loop, `reader` and `writer`
resolve a list of variables once and move their values through preallocated float64
arrays (an FMU's Float64 / Real variables in one call of the library's own getter / setter).
Every other type is read and written with its own FMI function (see :mod:`.types`).
"""

from __future__ import annotations

import copy
import importlib
import os
import shutil
from ctypes import byref, c_bool, c_double, c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from armrobot.controllers import base as protocol
from armrobot.errors import ArmrobotError
from armrobot.names import did_you_mean

from . import types
from .system import FMU, ComponentSpec, CosimError

# String parameters of armrobot's own FMUs whose values are a fixed set (FMI has no choices for a String)
ARMROBOT_CHOICES = {"side": ("right", "left")}
FMI_WARNING = 1  # fmi2Warning = fmi3Warning; fmpy raises on any status above it
FMI2_DISCARD = 2
# fmpy's getter / setter suffix of each FMI 2.0 type; FMI 3.0 has one per type (Enumerations are Int64)
FMI2_ACCESSORS = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean",
                  "String": "String"}
FMI3_ACCESSORS = {**{k: k for k in (*types.FLOAT_BITS, *types.INTEGER_RANGES, "Boolean", "String", "Binary")},
                  "Enumeration": "Int64"}


@dataclass(frozen=True)
class Port:
    """A variable of a component: causality (input, output, parameter, …), its FMI type (Real,
    Float64, Int8, …, see :mod:`.types`), unit ('' when not declared), start value (its text,
    None when not declared) and, for an Enumeration, its items (name -> value)."""

    name: str
    causality: str
    type: str = "Real"
    unit: str = ""
    start: str | None = None
    items: tuple = ()


class Component:
    """What the master needs of a component (see the module docstring)."""

    name: str
    ports: dict[str, Port]
    feedthrough: dict[str, tuple[str, ...]]  # output -> the inputs it depends on directly
    step_size: float | None = None
    can_rollback: bool = False
    warnings: list[str] = []  # what the master reports before the first step

    def inputs(self) -> list[str]:
        """The names of the component's inputs."""
        return [n for n, p in self.ports.items() if p.causality == "input"]

    def outputs(self) -> list[str]:
        """The names of the component's outputs."""
        return [n for n, p in self.ports.items() if p.causality == "output"]

    def reader(self, names: list[str], into) -> Callable[[], None]:
        """A function, made once, that reads `names` (after :meth:`start`) into `into`, a ctypes
        float64 array of the same length, as :meth:`get` would give them."""
        def read() -> None:
            into[:] = self.get(names)
        return read

    def writer(self, names: list[str], values) -> Callable[[], None]:
        """A function, made once, that sets `names` from `values`, a ctypes float64 array of
        the same length that the caller fills before each call, as :meth:`set` would."""
        def write() -> None:
            self.set(dict(zip(names, values)))
        return write


def load(spec: ComponentSpec, folder: Path | None = None) -> Component:
    """The component of `spec`; a relative FMU path is taken relative to `folder`."""
    if spec.kind == FMU:
        path = Path(spec.source)
        if folder is not None and not path.is_absolute():
            path = folder / path
        return FMUComponent(spec.name, path, spec.parameters, spec.step_size)
    return PythonComponent(spec.name, spec.source, spec.parameters, spec.step_size)


class FMUComponent(Component):
    """An FMI 2.0 or 3.0 co-simulation FMU run through fmpy."""

    def __init__(self, name: str, path: Path, parameters: dict | None = None, step_size: float | None = None):
        from fmpy import read_model_description

        if not path.is_file():
            raise CosimError(f"component {name}: no FMU file {path}")
        try:
            self.md = read_model_description(str(path))
        except Exception as e:  # fmpy's validation names the problem
            raise CosimError(f"component {name}: {path} is not a valid FMU: {str(e).splitlines()[0]}") from None
        if self.md.coSimulation is None:
            raise CosimError(f"component {name}: {path} is not a co-simulation FMU")
        self.name, self.path, self.step_size = name, path, step_size
        self.fmi3 = self.md.fmiVersion.startswith("3")
        import fmpy

        if fmpy.platform not in fmpy.supported_platforms(str(path)):
            held = [p for p in fmpy.supported_platforms(str(path)) if p != "c-code"]
            raise CosimError(f"component {name}: {path.name} has no binary for this platform ({fmpy.platform_tuple}); "
                             f"it holds {'binaries for ' + ', '.join(held) if held else 'no binary'}")
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.ports = {v.name: Port(v.name, v.causality, v.type, _unit(v), v.start, _items(v))
                      for v in self.md.modelVariables}
        # SSP: a bound value that matches no variable is ignored; the master reports it
        parameters = dict(parameters or {})
        self.parameters = {k: v for k, v in parameters.items() if k in self.variables}
        self.warnings = [f"component {name}: parameter binding {k} = {v!r} names no variable of {path.name}, "
                         f"ignored{did_you_mean(k, self.variables)}" for k, v in parameters.items()
                         if k not in self.variables]
        inputs = self.inputs()
        self.feedthrough = {}
        for u in self.md.outputs:
            deps = u.dependencies
            self.feedthrough[u.variable.name] = tuple(inputs) if deps is None else tuple(
                d.name for d in deps if d.name in self.ports and self.ports[d.name].causality == "input")
        for o in self.outputs():
            self.feedthrough.setdefault(o, tuple(inputs))  # no ModelStructure entry: depends on every input
        self.can_rollback = bool(self.md.coSimulation.canGetAndSetFMUstate)
        self.messages: list[str] = []
        self._plans: dict[tuple, list] = {}
        self.slave, self._instantiated = None, False
        self._unzipped = None
        self._do_step = None

    # -- lifecycle ---------------------------------------------------------------
    def start(self, start_time: float) -> None:
        """Instantiate, set the parameters, and leave initialization mode (a second start, e.g. a
        run's second simulate, first frees the previous instance and its extracted files)."""
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        self.close()
        self._unzipped = extract(str(self.path))
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        cwd = os.getcwd()
        try:
            self.slave = cls(guid=self.md.guid, unzipDirectory=self._unzipped,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=self.name)
        except Exception as e:  # a missing or unloadable library: fmpy names it by its extracted path
            os.chdir(cwd)  # fmpy changes into the library's folder and does not come back when loading fails
            reason = str(e).replace(str(Path(self._unzipped)) + "/", "").strip().rstrip(".")
            raise CosimError(f"component {self.name}: cannot load the binary of {self.path.name}: {reason}") from None
        self._call("instantiate", self._instantiate)
        if self.fmi3:
            self._call("enterInitializationMode", lambda: self.slave.enterInitializationMode(startTime=start_time))
        else:
            self._call("setupExperiment", lambda: self.slave.setupExperiment(startTime=start_time))
            self._call("enterInitializationMode", self.slave.enterInitializationMode)
        for key, value in self.parameters.items():
            self._set_parameter(key, value)
        self._call("exitInitializationMode", self.slave.exitInitializationMode)
        self._refs = {n: v.valueReference for n, v in self.variables.items()}
        self._do_step = self._raw_do_step()

    def _instantiate(self) -> None:
        if self.fmi3:
            def log(env, status, category, message):
                self.messages.append(message.decode("utf-8", "replace"))

            self.slave.instantiate(logMessage=log)
            self._keep = log
        else:
            callbacks = fmi2_callbacks(self.messages)
            self._keep = callbacks  # the FMU holds a pointer to it until freeInstance
            self.slave.instantiate(callbacks=callbacks)
        self._instantiated = True

    def _call(self, what: str, function):
        try:
            return function()
        except Exception as e:
            raise self._refusal(what, e) from None

    def _refusal(self, what: str, error: Exception) -> CosimError:
        """The error of a refused call: the FMU's last message, else fmpy's exception."""
        return CosimError(f"component {self.name}: {what} refused{self._logged()}"
                          f"{'' if self.messages else f' ({error})'}")

    def _logged(self) -> str:
        return f": {self.messages[-1]}" if self.messages else ""

    def _set_parameter(self, name: str, value) -> None:
        v = self.variables.get(name)
        if v is None:
            raise CosimError(f"component {self.name}: no variable {name!r} to set (parameter {name}={value!r})")
        port = self.ports[name]
        typed = types.checked(port.type, value, f"component {self.name}: parameter {name}", dict(port.items))
        setter = self._accessor(port.type, "set")
        self._call(f"setting parameter {name} = {value!r}", lambda: setter([v.valueReference], [typed]))

    def checked_parameter(self, name: str, value):
        """`value` for parameter (or input start) `name` as its modelDescription allows it:
        a known variable that can be set, of its type, within its min / max; a CosimError
        naming the variable and the constraint otherwise."""
        v = self.variables.get(name)
        if v is None:
            raise CosimError(f"no variable {name!r} to set in {self.path.name}{did_you_mean(name, self.variables)}")
        if v.causality not in ("parameter", "input") or v.variability == "constant":
            raise CosimError(f"{name} is not a parameter (causality {v.causality}, variability {v.variability})")
        port = self.ports[name]
        if types.canonical(port.type) == "String":
            choices = ARMROBOT_CHOICES.get(name) if (self.md.generationTool or "").startswith("armrobot") else None
            if choices and str(value) not in choices:
                raise CosimError(f"{name}: {value!r} is not one of {', '.join(choices)}")
            return str(value)
        typed = types.checked(port.type, value, name, dict(port.items))
        if isinstance(typed, (bool, str, bytes)):
            return typed
        limits = [_limit(v, "min"), _limit(v, "max")]
        if limits[0] is not None and typed < type(typed)(limits[0]):
            raise CosimError(f"{name}: {value!r} is below its minimum {limits[0]} (range [{limits[0]}, {limits[1]}])")
        if limits[1] is not None and typed > type(typed)(limits[1]):
            raise CosimError(f"{name}: {value!r} is above its maximum {limits[1]} (range [{limits[0]}, {limits[1]}])")
        return typed

    def close(self) -> None:
        """Terminate and free the instance, remove the extracted files."""
        if self.slave is not None:
            if self._instantiated:
                try:
                    self.slave.terminate()
                except Exception:  # freeing must happen even after a failed run
                    pass
                self.slave.freeInstance()
            else:  # instantiation failed: there is no instance to free, only the library
                self.slave.freeLibrary()
            self.slave, self._instantiated = None, False
            self._do_step = None  # it holds the freed instance's pointer
        if self._unzipped:
            shutil.rmtree(self._unzipped, ignore_errors=True)
            self._unzipped = None

    # -- values and steps -----------------------------------------------------------
    def _accessor(self, kind: str, verb: str):
        """fmpy's getter or setter (`verb` get / set) of FMI type `kind`: each type its own function."""
        suffix = (FMI3_ACCESSORS if self.fmi3 else FMI2_ACCESSORS).get(kind)
        if suffix is None:
            raise CosimError(f"component {self.name}: {kind} variables are not supported")
        return getattr(self.slave, verb + suffix)

    def _plan(self, names) -> list:
        """(accessor suffix, value references, positions) per port type of `names`, computed once."""
        key = tuple(names)
        plan = self._plans.get(key)
        if plan is None:
            groups = _by_type(self.ports, key)
            plan = [(kind, [self._refs[n] for n in group], [key.index(n) for n in group])
                    for kind, group in groups.items()]
            self._plans[key] = plan
        return plan

    def set(self, values: dict) -> None:
        """Set inputs by name, each with its type's FMI function (floats, ints, bool, str, bytes)."""
        names = list(values)
        numbers = list(values.values())
        for kind, refs, positions in self._plan(names):
            cast = types.transfer(kind)
            try:
                self._accessor(kind, "set")(refs, [cast(numbers[k]) for k in positions])
            except CosimError:
                raise
            except Exception as e:
                raise self._refusal(f"setting {', '.join(names)}", e) from None

    def get(self, names: list[str]) -> list:
        """Values by name, each read with its type's FMI function: floats, ints (integers and
        Enumerations), bool, str, bytes."""
        out = [0.0] * len(names)
        for kind, refs, positions in self._plan(names):
            try:
                values = self._accessor(kind, "get")(refs)
            except CosimError:
                raise
            except Exception as e:
                raise self._refusal(f"getting {', '.join(names)}", e) from None
            convert = _PYTHON_VALUES.get(types.canonical(kind), float)
            for k, x in zip(positions, values):
                out[k] = convert(x)
        return out

    def do_step(self, t: float, h: float) -> None:
        """One communication step; a refusal raises StepRefused with the FMU's last message; an
        FMU that completed the step and asks to end the simulation (FMI 3.0 terminateSimulation,
        FMI 2.0 fmi2Discard with fmi2Terminated) raises Terminated."""
        status = self._do_step(t, h)
        ended = (status == FMI2_DISCARD and self._terminated(t + h)) if not self.fmi3 else \
            (status <= FMI_WARNING and self._terminate.value)
        if ended:
            raise Terminated(f"component {self.name} ended the simulation at t = {t + h:.9g} s"
                             f"{self._logged()}")
        if status > FMI_WARNING:
            raise StepRefused(f"component {self.name} refused doStep at t = {t:.9g} s (step {h:g} s)"
                              f"{self._logged()}")

    # The step loop calls the FMU library's functions directly (fmpy's ctypes functions, whose
    # argument types fmpy has declared), with arrays made once: fmpy's getReal / setReal build
    # two ctypes arrays and a list per call and route through a logging wrapper, several µs a
    # step. The C calls, their arguments and fmpy's status rule (worse than warning refuses)
    # are the same.
    def _raw_do_step(self) -> Callable[[float, float], int]:
        """The library's doStep as t, h -> status (noSetFMUStatePriorToCurrentPoint true, as fmpy's)."""
        function, instance = getattr(self.slave.dll, "fmi3DoStep" if self.fmi3 else "fmi2DoStep"), self.slave.component
        self._terminate = c_bool()  # FMI 3.0's terminateSimulation of the last step (FMI 2.0: always false)
        if not self.fmi3:
            return lambda t, h: function(instance, t, h, 1)
        self._terminate = c_bool()
        flags = (byref(c_bool()), byref(self._terminate), byref(c_bool()), byref(c_double()))
        return lambda t, h: function(instance, t, h, True, *flags)

    def _terminated(self, t_end: float) -> bool:
        """FMI 2.0, after fmi2Discard: whether the FMU completed the step to `t_end` and asks to terminate."""
        from ctypes import c_int

        flag, last = c_int(), c_double()
        dll, instance = self.slave.dll, self.slave.component
        if dll.fmi2GetBooleanStatus(instance, 3, byref(flag)) > FMI_WARNING or not flag.value:  # 3: fmi2Terminated
            return False
        return dll.fmi2GetRealStatus(instance, 2, byref(last)) <= FMI_WARNING and last.value >= t_end - 1e-9 * abs(t_end)

    def _raw_transfer(self, verb: str, names: list[str], values) -> Callable[[], None]:
        """One call of the library's Get / Set (`verb`) Real (FMI 3.0: Float64) of `names` to or
        from the float64 array `values`; a refusal raises as :meth:`get` / :meth:`set` do."""
        from fmpy.fmi1 import FMICallException

        fname = f"fmi3{verb}Float64" if self.fmi3 else f"fmi2{verb}Real"
        function, n = getattr(self.slave.dll, fname), len(names)
        refs = (c_uint * n)(*(self._refs[v] for v in names))
        args = (self.slave.component, refs, n, values) + ((n,) if self.fmi3 else ())
        what = f"{'getting' if verb == 'Get' else 'setting'} {', '.join(names)}"

        def transfer() -> None:
            status = function(*args)
            if status > FMI_WARNING:
                raise self._refusal(what, FMICallException(fname, status))
        return transfer

    def reader(self, names: list[str], into) -> Callable[[], None]:
        """See :meth:`Component.reader`; Float64 (FMI 2.0: Real) variables in one call into `into`."""
        if not names or any(types.canonical(self.ports[v].type) != "Float64" for v in names):
            return super().reader(names, into)
        return self._raw_transfer("Get", names, into)

    def writer(self, names: list[str], values) -> Callable[[], None]:
        """See :meth:`Component.writer`; Float64 (FMI 2.0: Real) variables in one call from `values`."""
        if not names or any(types.canonical(self.ports[v].type) != "Float64" for v in names):
            return super().writer(names, values)
        return self._raw_transfer("Set", names, values)

    def get_state(self):
        """The FMU's state (fmiGetFMUstate), for a rollback."""
        return self.slave.getFMUState() if self.fmi3 else self.slave.getFMUstate()

    def set_state(self, state) -> None:
        """Back to a state of :meth:`get_state`."""
        (self.slave.setFMUState if self.fmi3 else self.slave.setFMUstate)(state)

    def free_state(self, state) -> None:
        """Release a state of :meth:`get_state`."""
        (self.slave.freeFMUState if self.fmi3 else self.slave.freeFMUstate)(state)


# fmpy's native logger proxy (it formats the FMU's variadic messages) keeps ONE logger in a global
# of its library, called by every FMI 2.0 instance in the process, fmpy's default callbacks
# included. So the logger given to it is one function that lives as long as the process and
# routes each message by the componentEnvironment of the instance's callbacks: to that
# component's message list, or (an instance of someone else, e.g. fmpy's default callbacks) to
# fmpy's own printer. A per-component logger there would be called after it was freed.
_MESSAGES: dict[int, list[str]] = {}  # componentEnvironment -> the messages of that instance
_environments = iter(range(1, 2**31))


def _route(environment, instance, status, category, message) -> None:
    """The process-wide FMI 2.0 logger: a message to its component's list, or to fmpy's printer."""
    messages = _MESSAGES.get(environment or 0)
    if messages is None:
        from fmpy.fmi1 import printLogMessage

        printLogMessage(environment, instance, status, category, message)
    else:
        messages.append(message.decode("utf-8", "replace"))


_LOGGER = None  # fmi2CallbackLoggerTYPE(_route), made once: never freed


def fmi2_callbacks(messages: list[str]):
    """FMI 2.0 callbacks for an fmpy instance (``instantiate(callbacks=…)``) whose logger appends
    the instance's formatted messages to `messages`; keep them until freeInstance. The routing
    entry is dropped when the callbacks are garbage collected."""
    global _LOGGER
    import weakref

    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                           fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)

    if _LOGGER is None:
        _LOGGER = fmi2CallbackLoggerTYPE(_route)
    key = next(_environments)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = c_void_p(key)
    _MESSAGES[key] = messages
    weakref.finalize(callbacks, _MESSAGES.pop, key, None)
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))  # the proxy's global logger is _LOGGER from now on
    except Exception:  # without the proxy the raw format strings are logged
        pass
    return callbacks


class StepRefused(CosimError):
    """A component refused a communication step."""


class Terminated(CosimError):
    """A component completed its step and asked to end the simulation there."""


class PythonComponent(Component):
    """A Python controller as a component: called once per sample (at the start time, then
    after each of its steps) with its inputs at that sample; outputs held in between."""

    def __init__(self, name: str, source, parameters: dict | None = None, step_size: float | None = None):
        self.name = name
        self.controller = _instantiate(name, source, parameters or {}) if isinstance(source, str) else source
        for attr in ("inputs", "outputs", "step"):
            if not hasattr(self.controller, attr):
                raise CosimError(f"component {name}: {type(self.controller).__name__} has no {attr!r} "
                                 "(see armrobot.controllers.Controller)")
        self.step_size = step_size if step_size is not None else protocol.step_size(self.controller)
        units = protocol.units(self.controller)
        self.ports = {n: Port(n, "input", "Real", units[n], "0.0") for n in self.controller.inputs}
        self.ports.update({n: Port(n, "output", "Real", units[n]) for n in self.controller.outputs})
        direct = getattr(self.controller, "feedthrough", True)
        self.feedthrough = {o: tuple(self.controller.inputs) if direct else () for o in self.controller.outputs}
        self.can_rollback = True
        self.time = 0.0
        self.values: dict[str, float] = {}
        self._outputs: dict[str, float] | None = None

    def start(self, start_time: float) -> None:
        """Reset the controller; its inputs are zero until the master passes values."""
        if hasattr(self.controller, "reset"):
            self.controller.reset()
        self.time = start_time
        self.values = {n: 0.0 for n in self.controller.inputs}
        self._outputs = None

    def set(self, values: dict[str, float]) -> None:
        """Hold input values by name (as floats: a controller's inputs are Real) until the next sample."""
        self.values.update({k: float(v) for k, v in values.items()})

    def get(self, names: list[str]) -> list[float]:
        """Outputs (or held inputs) by name; the first read after a step is the controller's sample."""
        if self._outputs is None:  # the sample at the current time, from the inputs held now
            try:
                out = self.controller.step(self.time, dict(self.values))
            except Exception as e:
                raise CosimError(f"component {self.name} failed at t = {self.time:.9g} s: "
                                 f"{type(e).__name__}: {e}") from None
            missing = [n for n in self.controller.outputs if n not in out]
            if missing:
                raise CosimError(f"component {self.name} returned no {missing[0]!r} at t = {self.time:.9g} s")
            self._outputs = {n: float(out[n]) for n in self.controller.outputs}
        return [self._outputs[n] if n in self._outputs else self.values[n] for n in names]

    def do_step(self, t: float, h: float) -> None:
        """Advance to t + h (s); the next read samples the controller there."""
        self.time = t + h
        self._outputs = None

    def get_state(self):
        """A deep copy of the controller, its time, inputs and outputs."""
        return copy.deepcopy((self.controller, self.time, self.values, self._outputs))

    def set_state(self, state) -> None:
        """Back to a state of :meth:`get_state`."""
        self.controller, self.time, self.values, self._outputs = copy.deepcopy(state)

    def free_state(self, state) -> None:
        """Nothing to free."""

    def close(self) -> None:
        """Nothing to release."""


def python_class(name: str, source: str) -> type:
    """The class of Python component `name`'s `source` ``module:Class``, imported (not instantiated)."""
    module_name, sep, class_name = source.partition(":")
    if not sep or not module_name or not class_name:
        raise CosimError(f"component {name}: {source!r} is not module:Class")
    try:
        return getattr(importlib.import_module(module_name), class_name)
    except ModuleNotFoundError as e:
        own = e.name is not None and (module_name + ".").startswith(e.name + ".")  # the module itself, not one it imports
        hint = (f" (is the folder holding {e.name.replace('.', '/')}.py on the Python path? run with "
                f"PYTHONPATH=that/folder)" if own else "")
        raise CosimError(f"component {name}: cannot import {source}: {e}{hint}") from None
    except (ImportError, AttributeError) as e:
        raise CosimError(f"component {name}: cannot import {source}: {e}") from None


def _instantiate(name: str, source: str, parameters: dict):
    cls = python_class(name, source)
    try:
        return cls(**parameters)
    except (ArmrobotError, TypeError, ValueError, KeyError, OSError) as e:
        raise CosimError(f"component {name}: {source}({', '.join(f'{k}={v!r}' for k, v in parameters.items())}) "
                         f"failed: {e}") from None


def _by_type(ports: dict[str, Port], names) -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(ports[n].type, []).append(n)
    return groups


# what fmpy's getters give, as the master passes it on: FMI 2.0 Booleans are ints, Strings bytes
_PYTHON_VALUES = {**{k: int for k in types.INTEGER_RANGES}, "Enumeration": int, "Boolean": bool,
                  "String": lambda x: x.decode("utf-8", "replace") if isinstance(x, bytes) else x,
                  "Binary": lambda x: b"" if x is None else bytes(x)}


def _items(v) -> tuple:
    """An Enumeration variable's items as (name, value) pairs (empty for other types)."""
    declared = getattr(v, "declaredType", None)
    return tuple((i.name, int(i.value)) for i in getattr(declared, "items", None) or ()) if v.type == "Enumeration" else ()


def _limit(v, which: str):
    """A variable's min or max, its own or its declared type's (None when neither says)."""
    own = getattr(v, which, None)
    declared = getattr(v, "declaredType", None)
    return own if own is not None else getattr(declared, which, None) if declared is not None else None


def _unit(v) -> str:
    unit = v.unit or (v.declaredType.unit if getattr(v, "declaredType", None) is not None else None)
    return unit or ""
