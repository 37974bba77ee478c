"""Sphinx directives that write armrobot's reference tables from the code at build time, so
that no table in the documentation is typed by hand and none can go stale.

``fmu-variables``: the plant FMU's variables of one ``--arm`` option, from the table the FMU
is built from (:func:`armrobot.fmu.unit.value_references`), with their value references.
"""

from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import Directive, directives

ARMS = ("none", "passive", "active")
COLUMNS = ("value reference", "variable", "causality", "type", "unit", "start", "min", "max", "description")


def table(header: tuple[str, ...], rows: list[tuple[str, ...]], code_columns: tuple[int, ...] = ()) -> nodes.table:
    """A docutils table of `rows` under `header`; the cells of `code_columns` as inline code."""
    group = nodes.tgroup(cols=len(header))
    group += [nodes.colspec(colwidth=1) for _ in header]

    def row(cells, code=()):
        line = nodes.row()
        for k, text in enumerate(cells):
            entry = nodes.entry()
            entry += nodes.paragraph("", "", nodes.literal(text, text) if k in code and text else nodes.Text(text))
            line += entry
        return line

    head = nodes.thead()
    head += row(header)
    body = nodes.tbody()
    body += [row(r, code_columns) for r in rows]
    group += [head, body]
    return nodes.table("", group, classes=["fmu-variables"])


def _number(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return f"{x:.10g}"
    return "" if x is None else str(x)


def fmu_variable_rows(arm: str, side: str = "right") -> list[tuple[str, ...]]:
    """One row per variable of the plant FMU built with ``--arm arm``, in value-reference order."""
    from armrobot.fmu.unit import value_references

    rows = []
    for ref, v in value_references({"arm": arm, "side": side}).items():
        causality = v.causality + (" (tunable)" if v.tunable else "")
        start = _number(v.start) if v.causality in ("input", "parameter") else ""
        rows.append((str(ref), v.name, causality, v.kind, v.unit, start, _number(v.low), _number(v.high),
                     v.description))
    return rows


class FmuVariables(Directive):
    """``{fmu-variables}`` with ``:arm: none|passive|active``: the variables of that build."""

    option_spec = {"arm": lambda a: directives.choice(a, ARMS)}

    def run(self):
        return [table(COLUMNS, fmu_variable_rows(self.options.get("arm", "none")), code_columns=(1,))]


def setup(app):
    app.add_directive("fmu-variables", FmuVariables)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
