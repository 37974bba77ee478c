"""Tables 4 and 5 (item 9 of the new user's report): every column header carries its unit."""

from __future__ import annotations

import pytest

from armrobot.verification.report import table

STATS = {m: {"mean": 0.5, "sd": 0.1, "n": 24} for m in ("rmse", "pct_rmse", "r")}


@pytest.mark.parametrize("section, unit", [("verification", "deg"), ("validation", "N·m")])
def test_table_headers_carry_units_and_columns_line_up(section, unit):
    title, head, rule, *rows = table({section: {"1": {"shoulder": STATS, "elbow": STATS}}}, section)
    for column in (f"RMSE ({unit})", f"study ({unit})", "%RMSE (% range)", "R (Pearson)", "study R"):
        assert column in head, column
    assert len(rows) == 2 and all(len(r) == len(head) == len(rule) for r in rows)
    # each number ends where its header ends (right-aligned columns)
    for column, value in ((f"study ({unit})", "0.06" if section == "verification" else "0.07"),
                          ("R (Pearson)", "0.5000 ± 0.1000")):
        end = head.index(column) + len(column)
        assert rows[0][:end].endswith(value), (column, rows[0])
