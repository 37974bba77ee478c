"""Systems wired by name: every input is fed by the one output of the same name elsewhere."""

from __future__ import annotations

from pathlib import Path

from .components import load
from .system import FMU, PYTHON, ComponentSpec, Connection, CosimError, System


def wire_by_name(specs: list[ComponentSpec]) -> list[Connection]:
    """Connections from each output to the inputs of the same name in other components; an
    input with several such outputs is an error naming it, one with none stays unconnected
    (it keeps its start value; the master warns of it)."""
    components = {}
    try:
        for s in specs:
            components[s.name] = load(s)
        producers: dict[str, list[str]] = {}
        for name, comp in components.items():
            for o in comp.outputs():
                producers.setdefault(o, []).append(name)
        out = []
        for name, comp in components.items():
            for i in comp.inputs():
                sources = [p for p in producers.get(i, []) if p != name]
                if not sources:
                    continue
                if len(sources) > 1:
                    raise CosimError(f"input {name}.{i}: several components have an output {i!r} "
                                     f"({', '.join(sources)})")
                out.append(Connection((sources[0], i), (name, i)))
        return out
    finally:
        for c in components.values():
            c.close()


def system_of(fmus: list[str | Path], pythons: list[tuple[str, dict]] | None = None, name: str = "system",
              stop_time: float | None = None, step_size: float | None = None) -> System:
    """A system of FMU files (named by their file stem) and Python controllers
    (``module:Class`` with keyword parameters, named by the class in lower case), wired by name."""
    specs = [ComponentSpec(Path(f).stem, str(Path(f).resolve()), FMU) for f in fmus]
    specs += [ComponentSpec(source.rpartition(":")[2].lower(), source, PYTHON, dict(params))
              for source, params in (pythons or [])]
    names = [s.name for s in specs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CosimError(f"two components would be called {twice[0]!r}; rename one of the files")
    return System(name, specs, wire_by_name(specs), 0.0, stop_time, step_size)


def system_with(fmus: list[str | Path], pythons: list[tuple[str, dict]] | None = None, name: str = "system",
                stop_time: float | None = None, step_size: float | None = None,
                values: list[str] = ()) -> tuple[System, dict[str, str]]:
    """:func:`system_of`, then `values` (``COMPONENT.VARIABLE=VALUE`` items, each checked against
    the component's modelDescription) as parameter values, and the stop time and master step it
    leaves open from the FMUs' DefaultExperiment. Returns the system and
    :func:`.system.with_fmu_experiment`'s record of what it filled."""
    from .system import parse_parameters, with_fmu_experiment

    system = system_of(fmus, pythons, name, stop_time, step_size)
    for item in values:
        target, _, value = item.partition("=")
        component, _, variable = target.partition(".")
        if not value or not variable:
            raise CosimError(f"--set {item!r}: expected COMPONENT.VARIABLE=VALUE")
        spec = system.component(component)
        parsed = parse_parameters([f"{variable}={value}"], f"--set {item}")
        if spec.kind == FMU:
            loaded = load(spec)
            try:
                loaded.checked_parameter(variable, parsed[variable])
            except CosimError as e:
                raise CosimError(f"--set {item}: component {spec.name}: {e}") from None
            finally:
                loaded.close()
        spec.parameters.update(parsed)
    return system, with_fmu_experiment(system)
