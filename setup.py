"""Packaging rules that pyproject.toml cannot express: the folder -> subpackage map and the FMU binaries.

Subpackages are found, not listed: every top-level folder of the checkout that holds an
``__init__.py`` (except ``tests``) is the subpackage ``armrobot.<folder>``, and so is every
folder below it that holds one (``models/arms`` -> ``armrobot.models.arms``); ``armrobot/``
is the package itself. Data files ship by suffix (``DATA_SUFFIXES``) from wherever they
lie in a package's folder, subfolders without ``__init__.py`` included (``data/bundled``,
``fmu/native``). The folder layout stays as it is: nothing is moved into ``armrobot/``.

The FMU binaries are compiled by `armrobot build-fmu` from the C sources that ship as data
(fmu/native, plant/native): for every FMI platform, with a cache (armrobot.fmu.platforms).
"""

from __future__ import annotations

from pathlib import Path

from setuptools import Extension, setup

ROOT = Path(__file__).resolve().parent
NOT_PACKAGES = {"tests"}                     # top-level folders with an __init__.py that do not ship
# descriptions and parameter sets, bundled trials, FMU sources, the report page's template, script and style
DATA_SUFFIXES = {".json", ".c3d", ".c", ".h", ".html", ".js", ".css"}


def package_folders(root: Path = ROOT) -> dict[str, str]:
    """Package name -> folder (relative, POSIX) for the package and every subpackage found by the rule above."""
    found = {"armrobot": "armrobot"}
    for top in sorted(p for p in root.iterdir() if p.is_dir() and (p / "__init__.py").is_file()):
        if top.name in NOT_PACKAGES or top.name == "armrobot" or top.name.startswith("."):
            continue
        for init in sorted(top.rglob("__init__.py")):
            folder = init.parent.relative_to(root)
            # a folder without __init__.py in between breaks the chain: that branch is data, not code
            if all((root / folder.parents[k] / "__init__.py").is_file() for k in range(len(folder.parts) - 1)):
                found[".".join(("armrobot",) + folder.parts)] = folder.as_posix()
    return found


def package_data(packages: dict[str, str], root: Path = ROOT) -> dict[str, list[str]]:
    """Package name -> its data files (paths relative to its folder), not those of its subpackages."""
    folders = {root / f for f in packages.values()}
    data: dict[str, list[str]] = {}
    for name, folder in packages.items():
        base = root / folder
        for f in sorted(base.rglob("*")):
            owner = next(p for p in (f.parent, *f.parent.parents) if p in folders)
            if f.is_file() and f.suffix in DATA_SUFFIXES and owner == base and "__pycache__" not in f.parts:
                data.setdefault(name, []).append(f.relative_to(base).as_posix())
    return data


# The C plant for in-process work (armrobot.plant.c_plant loads it with ctypes; it is no Python
# module): bit for bit as Python's RK4, so no fused multiply-add and sin/cos called as written.
REDUCED_C = Extension("armrobot.plant._reduced_c", ["plant/native/reduced.c", "plant/native/library.c"],
                      depends=["plant/native/reduced.h"],
                      extra_compile_args=["-std=c11", "-O3", "-ffp-contract=off", "-fno-builtin-sin", "-fno-builtin-cos"])


if __name__ == "__main__":
    PACKAGES = package_folders()
    setup(packages=list(PACKAGES), package_dir=PACKAGES, package_data=package_data(PACKAGES),
          include_package_data=False,  # package_data above is the whole rule; the sdist's file list adds nothing
          ext_modules=[REDUCED_C])
