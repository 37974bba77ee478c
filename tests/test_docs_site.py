"""The documentation says what the code does: the README's shape and links, the generated FMU
variable tables against the modelDescription.xml of FMUs built here, and every error family of
the code in the troubleshooting page. (`make docs` itself fails on any warning or broken link.)"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

import armrobot

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
import armrobot_docs  # noqa: E402  (the site's table generator)


def test_the_readme_is_short_and_gives_the_two_set_up_commands():
    text = README.read_text()
    assert len(text.splitlines()) <= 200
    setup = text[text.index("## Set up"):text.index("## One example per job")]
    assert "make run" in setup and "make test" in setup and "load average" in setup


def test_every_relative_link_of_the_readme_and_of_the_pages_exists():
    """GitHub shows the README and the pages as they are: their relative links must lead somewhere."""
    missing = []
    for page in [README, *sorted((ROOT / "docs").glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if "://" not in target and not (page.parent / target).exists():
                missing.append(f"{page.relative_to(ROOT)}: {target}")
    assert not missing, missing


@pytest.mark.parametrize("arm", armrobot_docs.ARMS)
def test_the_fmu_variable_tables_are_those_of_a_built_fmu(arm, tmp_path):
    """The oracle is the FMU itself: its modelDescription.xml as fmpy reads it."""
    from fmpy import read_model_description

    path = armrobot.build_fmu("kinarm-exo-4link", tmp_path / f"{arm}.fmu", arm=arm, platforms="host")
    built = [(str(v.valueReference), v.name, v.causality, v.unit or "") for v in
             read_model_description(path).modelVariables if v.name != "time"]
    documented = [(ref, name, causality.split()[0], unit) for ref, name, causality, _, unit, *_ in
                  armrobot_docs.fmu_variable_rows(arm)]
    assert documented == built
    starts = {v.name: v.start for v in read_model_description(path).modelVariables if v.start is not None}
    for ref, name, causality, kind, unit, start, *_ in armrobot_docs.fmu_variable_rows(arm):
        if start and kind == "real":
            assert float(start) == pytest.approx(float(starts[name]), rel=1e-9), name


def _error_families() -> set[str]:
    """Every class of armrobot's sources that derives, directly or through another, from
    ArmrobotError (read from the sources, so a new family cannot be missed)."""
    bases: dict[str, str] = {}
    for path in ROOT.glob("*/**/*.py"):
        if path.relative_to(ROOT).parts[0] in ("tests", "docs", "benchmarks", "examples", ".venv", "build"):
            continue
        for name, base in re.findall(r"^class (\w+)\((?:\w+\.)?(\w+)\)", path.read_text(), re.M):
            bases[name] = base
    families = {"ArmrobotError"}
    while True:
        more = {name for name, base in bases.items() if base in families} - families
        if not more:
            return families
        families |= more


def test_every_error_family_of_the_code_is_in_the_troubleshooting_page():
    families = _error_families()
    assert {"TrialError", "OutputError", "CosimError", "NotStandalone", "OsimImportError", "StepRefused"} <= families
    page = (ROOT / "docs" / "troubleshooting.md").read_text()
    assert not [name for name in sorted(families) if f"`{name}`" not in page]
