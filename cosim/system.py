"""A co-simulation system: components, connections by name, and its default experiment."""

from __future__ import annotations

from dataclasses import dataclass, field

from armrobot.errors import ArmrobotError

FMU, PYTHON = "fmu", "python"


class CosimError(ArmrobotError):
    """A system that cannot run, or a run that stopped; the message names component, variable and time."""


class CosimWarning(UserWarning):
    """Something a system runs with but a user should know, e.g. an unconnected input or a
    parameter binding that names no variable (``strict`` makes it an error)."""


@dataclass
class ComponentSpec:
    """One component: an FMU file (`source` a path) or a Python controller (`source`
    ``module:Class``, built with `parameters` as keyword arguments). `step_size` (s), when
    given, is the component's own communication step, an integer multiple of the master's."""

    name: str
    source: str
    kind: str = FMU
    parameters: dict = field(default_factory=dict)
    step_size: float | None = None


@dataclass(frozen=True)
class Connection:
    """Output `start` = (component, variable) feeds input `end` = (component, variable)."""

    start: tuple[str, str]
    end: tuple[str, str]

    def __str__(self) -> str:
        return f"{'.'.join(self.start)} -> {'.'.join(self.end)}"


@dataclass
class System:
    """Components in stepping order, connections, and the default experiment (s)."""

    name: str
    components: list[ComponentSpec]
    connections: list[Connection]
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None

    def component(self, name: str) -> ComponentSpec:
        """The component called `name`."""
        for c in self.components:
            if c.name == name:
                return c
        raise CosimError(f"system {self.name}: no component {name!r}")


def parse_parameters(items: list[str], where: str) -> dict:
    """``key=value`` items as a dict; values are numbers when they parse as numbers, else strings."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise CosimError(f"{where}: parameter {item!r} is not key=value")
        out[key] = _value(value)
    return out


def _value(text: str):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return {"true": True, "false": False}.get(text.lower(), text)


def with_fmu_experiment(system: System) -> dict[str, str]:
    """Fill the stop time and master step (s) that `system` leaves open from its FMUs' own
    DefaultExperiment (a plant FMU declares one; controller FMUs do not), each from the first
    FMU in stepping order that declares it, so that the system file runs without options.
    Returns ``{"stop_time" | "step_size": component name}`` of the values it filled."""
    from fmpy import read_model_description

    filled: dict[str, str] = {}
    for spec in system.components:
        if spec.kind != FMU or (system.stop_time is not None and system.step_size is not None):
            continue
        experiment = read_model_description(spec.source).defaultExperiment
        for field_name, value in (("stop_time", getattr(experiment, "stopTime", None)),
                                  ("step_size", getattr(experiment, "stepSize", None))):
            if getattr(system, field_name) is None and value is not None and float(value) > 0:
                setattr(system, field_name, float(value))
                filled[field_name] = spec.name
    return filled
