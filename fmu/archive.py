"""Writing an FMU archive: its binaries for the chosen platforms, its C sources with their
build description, its resources; shared by the plant and controller FMUs.

``sources/`` holds every C file the binaries are compiled from, flat, so that an importer
compiles the FMU for a platform it has no binary for: FMI 3.0's
``sources/buildDescription.xml`` lists them, FMI 2.0's modelDescription lists them in
``<SourceFiles>`` (see :func:`source_files`). The FMI headers are the importer's, as the
standard has it.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from armrobot.errors import ArmrobotError, atomic_write

from . import platforms as P

NATIVE = Path(__file__).resolve().parent / "native"
REDUCED = Path(__file__).resolve().parents[1] / "plant" / "native"  # the plant's C (one implementation)
# the plant FMU's C files by kind: the FMI layer and a unit (standalone C, or Python-hosted)
FMI_LAYER = [NATIVE / "instance.c", NATIVE / "resources.c", NATIVE / "instance.h", NATIVE / "resources.h",
             NATIVE / "unit.h"]
STANDALONE = [NATIVE / "plant" / n for n in ("unit.c", "model.c", "text.c", "model.h", "text.h")] + [
    REDUCED / "reduced.c", REDUCED / "reduced.h"]
PYTHON_HOSTED = [NATIVE / "python" / n for n in ("bridge.c", "python_api.c", "python_api.h")]


def model_identifier(out: Path) -> str:
    """The FMU file's stem as a C identifier (the binary's name)."""
    name = re.sub(r"\W", "_", out.stem)
    return name if re.match(r"[A-Za-z_]", name) else f"armrobot_{name}"


def fmi_headers() -> Path:
    """The FMI 2.0 / 3.0 headers that ship with fmpy (the binaries are compiled against them)."""
    import fmpy

    folder = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (folder / "fmi2Functions.h").is_file():
        raise ArmrobotError(f"build-fmu: the FMI headers are missing from fmpy ({folder})")
    return folder


def source_files(files: list[Path]) -> list[str]:
    """The names of the C files (not headers) among `files`, as sources/ holds them."""
    return [f.name for f in files if f.suffix == ".c"]


def build_description(identifier: str, files: list[Path], libraries: tuple[str, ...] = ("m",)) -> bytes:
    """sources/buildDescription.xml (FMI 3.0): one C11 source file set, linked with `libraries`."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = SubElement(root, "BuildConfiguration", {"modelIdentifier": identifier})
    fileset = SubElement(config, "SourceFileSet", {"language": "C11"})
    for name in source_files(files):
        SubElement(fileset, "SourceFile", {"name": name})
    for name in libraries:
        SubElement(config, "Library", {"name": name})
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def binaries(files: list[Path], fmi: int, identifier: str, chosen: list[P.Platform],
             libraries: tuple[str, ...] = ("m", "dl")) -> dict[str, bytes]:
    """binaries/<platform>/<identifier>.<suffix> -> the library compiled from `files` (C files and
    headers, which may lie in several folders), for each platform in `chosen`, linked with
    `libraries` on Linux."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        staged = Path(tmp)
        for f in files:  # flat, as sources/ holds them, so that the binaries are built as an importer would
            shutil.copy(f, staged / f.name)
        sources = [staged / n for n in source_files(files)]
        for p in chosen:
            data = P.compile_library(p, sources, [staged, fmi_headers()], identifier, libraries)
            out[f"binaries/{P.folder(p, fmi)}/{identifier}{p.suffix}"] = data
    return out


def write(out: Path, entries: dict[str, bytes | str]) -> Path:
    """The FMU archive `out` of `entries` (path in the archive -> content), written whole or not at all."""
    with atomic_write(out) as partial, zipfile.ZipFile(partial, "w", zipfile.ZIP_DEFLATED) as fmu:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=(2026, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16  # as a tool unpacks them
            fmu.writestr(info, data)
    return out


def sources(files: list[Path], fmi: int, identifier: str) -> dict[str, bytes]:
    """sources/ entries of `files` (and, for FMI 3.0, the build description)."""
    entries = {f"sources/{f.name}": f.read_bytes() for f in files}
    if fmi == 3:
        entries["sources/buildDescription.xml"] = build_description(identifier, files)
    return entries
