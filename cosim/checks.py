"""Checks of a system's connections, done before the first step (one clear line each)."""

from __future__ import annotations

from graphlib import CycleError, TopologicalSorter

from . import types
from .components import Component
from .system import Connection, CosimError


def check(components: dict[str, Component], connections: list[Connection],
          bound: set[tuple[str, str]] = frozenset()) -> tuple[list[tuple[str, str]], list[str]]:
    """Raise CosimError for the first problem: a connection naming no component or
    variable, a causality, type or unit mismatch (types as :func:`.types.widens` allows: no
    silent narrowing), an input fed twice, an algebraic loop between direct-feedthrough
    outputs. Returns the ports, (component, variable), in an order in which values can be
    passed on once at the start, and the warnings: each unconnected input, which keeps its
    start value (or, when in `bound`, the value its parameter binding gives it)."""
    fed: dict[tuple[str, str], Connection] = {}
    for c in connections:
        start, end = _port(components, c, c.start, "output"), _port(components, c, c.end, "input")
        for port in (start, end):
            if port.type not in types.KNOWN:
                raise CosimError(f"connection {c}: {port.type} variables are not supported")
        if not types.widens(start.type, end.type):
            raise CosimError(f"connection {c}: type mismatch, {start.type} output to {end.type} input "
                             "(only the same type or a wider one, which holds every value exactly)")
        if start.items and end.items and start.items != end.items:
            raise CosimError(f"connection {c}: the two Enumerations have different items")
        if start.unit and end.unit and start.unit != end.unit:
            raise CosimError(f"connection {c}: units differ, {start.unit!r} output to {end.unit!r} input")
        if c.end in fed:
            raise CosimError(f"input {'.'.join(c.end)} is connected twice: {fed[c.end]} and {c}")
        fed[c.end] = c
    warnings = []
    for name, comp in components.items():
        for i in comp.inputs():
            if (name, i) not in fed:
                start = comp.ports[i].start
                keeps = ("the value of its parameter binding" if (name, i) in bound else
                         f"its start value {start}" if start is not None else "its start value")
                warnings.append(f"input {name}.{i} is not connected: it keeps {keeps}")
    return order(components, connections), warnings


def _port(components: dict[str, Component], c: Connection, end: tuple[str, str], causality: str):
    component, variable = end
    if component not in components:
        raise CosimError(f"connection {c}: no component {component!r}")
    port = components[component].ports.get(variable)
    if port is None:
        raise CosimError(f"connection {c}: component {component} has no variable {variable!r}")
    if port.causality != causality:
        raise CosimError(f"connection {c}: {component}.{variable} is {port.causality}, not {causality}")
    return port


def order(components: dict[str, Component], connections: list[Connection]) -> list[tuple[str, str]]:
    """Ports in dependency order (an output after the inputs it depends on directly, an
    input after the output that feeds it); an algebraic loop raises CosimError."""
    graph: dict[tuple[str, str], set] = {}
    for c in connections:
        graph.setdefault(c.end, set()).add(c.start)
    for name, comp in components.items():
        for out, inputs in comp.feedthrough.items():
            graph.setdefault((name, out), set()).update((name, i) for i in inputs)
    try:
        return list(TopologicalSorter(graph).static_order())
    except CycleError as e:
        loop = " -> ".join(".".join(p) for p in reversed(e.args[1]))
        raise CosimError(f"algebraic loop between direct-feedthrough outputs: {loop}") from None
