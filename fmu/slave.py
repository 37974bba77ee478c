"""The Python side of a Python-hosted FMU instance: what its binary (``fmu/native/python``) calls.

One :class:`Slave` per FMU instance, the same for FMI 2.0 and 3.0. Every method returns
``(status, payload)``: an FMI status (equal in both versions) and bytes. Values travel as
packed C arrays, strings NUL-terminated. No exception leaves a method: a refused call
returns ``ERROR`` and logs why, and the instance stays usable for ``reset`` and
``freeInstance``. Errors are always logged; other messages only with logging on.

This module is copied into every FMU under the build's own package name and must
import nothing but the standard library at module level: the importing Python's
missing dependencies are reported by :func:`instantiate`.
"""

from __future__ import annotations

import json
import math
import struct
import sys
from collections import deque
from pathlib import Path

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
DEPENDENCIES = ("numpy", "scipy", "exudyn", "jsonschema")
# C array types the binary passes, by the name it uses
FORMATS = {"float64": "d", "float32": "f", "int8": "b", "uint8": "B", "int16": "h", "uint16": "H",
           "int32": "i", "uint32": "I", "int64": "q", "uint64": "Q", "bool8": "?", "bool32": "i"}
KINDS = {"real": ("float64",), "boolean": ("bool8", "bool32"), "string": ("string",)}
EMPTY = b""


def missing_dependencies() -> list[str]:
    """armrobot's third-party runtime dependencies this Python cannot import."""
    import importlib.util

    return [m for m in DEPENDENCIES if importlib.util.find_spec(m) is None]


def instantiate(resources: str, instance_name: str, token: str, fmi_version: int, logging_on: int) -> "Slave":
    """A new slave for the FMU whose resources folder is `resources`; raises with a message
    for the importer's log when this Python cannot run it."""
    build = json.loads((Path(resources) / "armrobot_build.json").read_text())
    if token != build["token"]:
        raise RuntimeError(f"instantiation token {token!r} is not this FMU's {build['token']!r}")
    same_python = build["python"]["version"].split(".")[:2] == sys.version.split()[0].split(".")[:2]
    if missing_dependencies() and same_python:
        # an interpreter the binary started itself knows nothing of the builder's environment:
        # its site-packages are the best guess on the machine the FMU was built on
        sys.path.extend(p for p in build["python"]["site_packages"] if Path(p).is_dir() and p not in sys.path)
    missing = missing_dependencies()
    if missing:
        raise RuntimeError(
            f"this Python ({sys.executable or 'embedded'}, {sys.version.split()[0]}) lacks {', '.join(missing)}; "
            "install armrobot's runtime dependencies (pip install exudyn numpy scipy jsonschema) or put them "
            "on PYTHONPATH")
    return Slave(resources, instance_name, fmi_version, bool(logging_on))


class Slave:
    """One FMU instance: the co-simulation unit behind the FMI calls."""

    def __init__(self, resources: str, instance_name: str, fmi_version: int, logging_on: bool):
        from .unit import PlantUnit  # needs numpy & co: imported once they are checked

        self.unit = PlantUnit(resources)
        self.variables = self.unit.references
        self.fmi_version = fmi_version
        self.logging_on = logging_on
        self.log = deque()
        self.refused: list[str] = []  # parameters refused before initialisation
        self._resolved: dict[tuple[str, bytes], list[str]] = {}  # value references -> names, by request
        self._info(f"instance {instance_name!r} of {self.unit.build['robot']} (arm {self.unit.build['arm']}), "
                   f"Python {sys.version.split()[0]}")

    # -- logging -------------------------------------------------------------------
    def _error(self, message: str) -> tuple[int, bytes]:
        self.log.append((ERROR, "logStatusError", f"armrobot FMU: {message}"))
        return ERROR, EMPTY

    def _info(self, message: str) -> None:
        if self.logging_on:
            self.log.append((OK, "logInfo", f"armrobot FMU: {message}"))

    def next_log(self) -> tuple:
        """The oldest message not yet passed to the importer, or ()."""
        return self.log.popleft() if self.log else ()

    def set_debug_logging(self, on: int) -> tuple[int, bytes]:
        self.logging_on = bool(on)
        return OK, EMPTY

    def _guarded(self, call, *args) -> tuple[int, bytes]:
        try:
            call(*args)
            return OK, EMPTY
        except Exception as e:  # every failure is an error status with its reason, never a crash
            return self._error(str(e))

    # -- values --------------------------------------------------------------------
    def _unpack(self, kind: str, refs: bytes, values: bytes | None = None):
        vrs = struct.unpack(f"{len(refs) // 4}I", refs)
        if values is None:
            return vrs, None
        if kind == "string":
            decoded = values.decode("utf-8", errors="replace").split("\0")[:len(vrs)]
        else:
            decoded = struct.unpack(f"{len(vrs)}{FORMATS[kind]}", values)
        return vrs, decoded

    def _variable(self, vr: int, kind: str):
        if vr == 0 and self.fmi_version == 3:
            return "time", "float64"
        var = self.variables.get(vr)
        if var is None:
            raise LookupError(f"no variable has value reference {vr}")
        if kind not in KINDS[var.kind]:
            raise TypeError(f"{var.name} (value reference {vr}) is {KINDS[var.kind][0]}, not {kind}")
        return var.name, var.kind

    def set(self, kind: str, refs: bytes, values: bytes) -> tuple[int, bytes]:
        """Set inputs or (before initialisation ends) parameters; each refusal is logged."""
        status = OK
        try:
            vrs, decoded = self._unpack(kind, refs, values)
        except (struct.error, KeyError) as e:
            return self._error(f"set {kind}: malformed values ({e})")
        for vr, value in zip(vrs, decoded):
            try:
                name, _ = self._variable(vr, kind)
                if name == "time":
                    raise PermissionError("time (value reference 0) is the independent variable, not settable")
                self.unit.set(name, value)
                if name in self.refused:
                    self.refused.remove(name)
            except Exception as e:
                status = self._error(str(e))[0]
                var = self.variables.get(vr)
                if not self.unit.started and var is not None and var.causality == "parameter" \
                        and var.name not in self.refused:
                    self.refused.append(var.name)
        return status, EMPTY

    def get(self, kind: str, refs: bytes) -> tuple[int, bytes]:
        """Values of any variables, packed as `kind`."""
        try:
            names = self._resolved.get((kind, refs))
            if names is None:  # an importer asks for the same list every step: resolved once
                vrs, _ = self._unpack(kind, refs)
                names = [self._variable(vr, kind)[0] for vr in vrs]
                if len(self._resolved) < 64:
                    self._resolved[kind, refs] = names
            get = self.unit.get
            values = [self.unit.time if name == "time" else get(name) for name in names]
            if kind == "string":
                return OK, b"".join(str(v).encode() + b"\0" for v in values)
            return OK, struct.pack(f"{len(values)}{FORMATS[kind]}", *values)
        except Exception as e:
            return self._error(f"get {kind}: {e}")

    # -- life cycle ----------------------------------------------------------------
    def enter_initialization_mode(self, start_time: float) -> tuple[int, bytes]:
        # a provisional plant, so that outputs read in Initialization Mode are valid; its
        # errors (e.g. from parameters still to be set) are reported when the mode ends
        self.unit.time = float(start_time)
        try:
            self.unit.initialize()
        except Exception:
            self.unit.plant = None
        return OK, EMPTY

    def exit_initialization_mode(self) -> tuple[int, bytes]:
        if self.refused:
            return self._error(f"not initialised: parameter(s) {', '.join(self.refused)} refused (see above)")
        status = self._guarded(self.unit.start)
        if status[0] == OK:
            self._info(f"initialised at t = {self.unit.time:g} s")
        return status

    def do_step(self, current_time: float, step_size: float) -> tuple[int, bytes]:
        if not math.isclose(current_time, self.unit.time, rel_tol=0, abs_tol=1e-9 * max(1.0, abs(current_time))):
            return self._error(f"doStep from t = {current_time!r} s, but the FMU is at t = {self.unit.time!r} s")
        return self._guarded(self.unit.do_step, current_time, step_size)

    def current_time(self) -> tuple[int, bytes]:
        """Where the last successful step ended (s)."""
        return OK, struct.pack("d", self.unit.time)

    def terminate(self) -> tuple[int, bytes]:
        self.unit.release()  # the Exudyn system goes; final values stay readable
        return OK, EMPTY

    def reset(self) -> tuple[int, bytes]:
        self.unit.reset()
        self.refused = []
        return OK, EMPTY

    # -- FMU state (held by the binary as these bytes) ----------------------------------
    def get_state(self) -> tuple[int, bytes]:
        try:
            state = {"token": self.unit.build["token"], "unit": self.unit.get_state(), "refused": self.refused}
            return OK, json.dumps(state).encode()  # floats as repr: exact round trip
        except Exception as e:
            return self._error(f"getFMUState: {e}")

    def set_state(self, blob: bytes) -> tuple[int, bytes]:
        try:
            state = json.loads(blob.decode())
            if not isinstance(state, dict) or state.get("token") != self.unit.build["token"]:
                raise ValueError("the state is not one of this FMU's")
            self.unit.set_state(state["unit"])
            self.refused = list(state["refused"])
            return OK, EMPTY
        except Exception as e:
            return self._error(f"setFMUState: {e}")
