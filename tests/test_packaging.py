"""Packaging rules (setup.py): subpackages and data files found by rule, no hand-kept list."""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _setup_module():
    spec = importlib.util.spec_from_file_location("armrobot_setup_rules", ROOT / "setup.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # setup() itself runs only as __main__
    return module


def _tree(tmp_path: Path, files: list[str]) -> Path:
    for f in files:
        (tmp_path / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f).write_text("")
    return tmp_path


def test_every_code_folder_of_the_checkout_is_a_subpackage():
    found = _setup_module().package_folders()
    assert found["armrobot.models.arms"] == "models/arms"  # the subpackage the hand list once missed
    tops = [p for p in ROOT.iterdir() if (p / "__init__.py").is_file() and p.name not in ("tests", "armrobot")]
    assert {"models", "plant", "data", "controllers", "fmu", "verification"} <= {p.name for p in tops}
    for init in (i for top in tops for i in top.rglob("__init__.py")):
        folder = init.parent.relative_to(ROOT)
        assert found[".".join(("armrobot",) + folder.parts)] == folder.as_posix()
    assert not any(name.startswith("armrobot.tests") for name in found)


def test_new_folders_are_found_without_editing_a_list(tmp_path):
    root = _tree(tmp_path, ["armrobot/__init__.py", "cosim/__init__.py", "export/__init__.py",
                            "export/modelica/__init__.py", "export/templates/x.json", "tests/__init__.py",
                            "docs/index.md", "models/__init__.py", "models/loose/__init__.py.txt",
                            "orphan/inner/__init__.py"])
    rules = _setup_module()
    found = rules.package_folders(root)
    assert found == {"armrobot": "armrobot", "armrobot.cosim": "cosim", "armrobot.export": "export",
                     "armrobot.export.modelica": "export/modelica", "armrobot.models": "models"}
    assert rules.package_data(found, root) == {"armrobot.export": ["templates/x.json"]}


def test_data_and_native_sources_ship_by_suffix():
    rules = _setup_module()
    data = rules.package_data(rules.package_folders())
    assert sum(f.startswith("bundled/") and f.endswith(".c3d") for f in data["armrobot.data"]) == 96
    assert {"native/python/bridge.c", "native/plant/unit.c", "native/plant/model.h", "native/fmi2.c",
            "native/fmi3.c", "native/unit.h"} <= set(data["armrobot.fmu"])
    assert {"native/reduced.c", "native/reduced.h"} <= set(data["armrobot.plant"])  # the standalone FMU's plant
    assert "schema.json" in data["armrobot.models"]
    assert "kinarm_exo_params.json" in data["armrobot.models.robots"]


def test_pyproject_keeps_no_package_list_and_uses_an_spdx_license():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "packages" not in project.get("tool", {}).get("setuptools", {})
    assert isinstance(project["project"]["license"], str)  # the table form is deprecated
    assert {"dask", "distributed"} <= {d.split(">")[0].split("[")[0] for d in project["project"]["dependencies"]}
