"""The standalone plant FMU away from Python and away from this platform (issue 17).

- In the repository's own C importer (tests/native/fmu_importer.c) with an empty environment:
  no Python library is mapped into the process (a Python-hosted FMU shows that the check sees
  one), FMU states, their serialisation and reset repeat the run bit for bit, and every output
  equals fmpy's run of the same FMU bit for bit.
- The Windows binary under wine64 in the importer cross-built for Windows, and the Linux arm64
  binary under qemu-aarch64: every output within 1e-12 of this machine's.
- Every binary (ELF, PE, Mach-O for x86-64 and arm64) is of its platform's format and CPU,
  exports every function FMI requires of a co-simulation FMU (the list read from the
  standard's own header, as fmpy ships it) and needs no library but the system's; read with
  LIEF and, for ELF and PE, with binutils beside it.
- The FMU rebuilt from its own sources/ (its build description) by clang (zig cc) steps bit for
  bit as the shipped gcc binary.

The FMUs are built once per module for every platform: the first build on a machine warms
Zig's caches (Windows' C runtime takes minutes), later ones take seconds.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from armrobot.fmu import platforms as P
from armrobot.fmu.archive import fmi_headers
from armrobot.fmu.builder import build_fmu

from . import c_importer as C

# (model, arm): the robot alone, and the robot with the passive arm (interaction wrench outputs)
MODELS = [("kinarm-exo-4link", "none"), ("kinarm-exo", "passive")]
CASES = [(m, a, fmi) for m, a in MODELS for fmi in (2, 3)]
CASE_IDS = [f"{m}-{a}-fmi{fmi}" for m, a, fmi in CASES]
STEPS = 300
LINUX_EXACT = "x86_64-linux"


def _parameters(fmu: C.Unpacked) -> dict:
    """Every kind of parameter set away from its start value: the side (a string), start angles
    and rates, friction on (a boolean) with a retuned coefficient, a solver step of half the
    communication step, and the subject for an arm."""
    chosen = {"side": "left", "robot.shoulder.phi_start": 0.35, "robot.elbow.phi_start": 1.25,
              "robot.shoulder.w_start": 0.4, "robot.elbow.w_start": -0.3, "robot.friction.enabled": True,
              "robot.motor1.friction.viscous": 0.05, "solver.step_size": 5e-4, "arm.subject.height": 1.7,
              "arm.subject.mass": 70.0}
    return {k: v for k, v in chosen.items() if k in fmu.variables}


def _inputs(fmu: C.Unpacked) -> dict:
    """Every input driven by a triangle wave (basic arithmetic only: the same bits on every
    platform), each its own amplitude and period."""
    names = [v.name for v in fmu.md.modelVariables if v.causality == "input"]
    return {n: ("tri", 0.4 / (k + 1), 0.37 + 0.11 * k) for k, n in enumerate(names)}


def _plan(fmu: C.Unpacked, state_at: int = STEPS // 3, reset: bool = True) -> C.Plan:
    return C.Plan(parameters=_parameters(fmu), inputs=_inputs(fmu), steps=STEPS, h=1e-3, state_at=state_at,
                  reset=reset)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("platforms")


@pytest.fixture(scope="module")
def fmu_of(work):
    """(model, arm, fmi) -> the standalone FMU for every platform, unpacked; built on first use."""
    built: dict = {}

    def get(model: str, arm: str, fmi: int) -> C.Unpacked:
        key = (model, arm, fmi)
        if key not in built:
            name = f"{model.replace('-', '_')}_{arm}_{fmi}"
            path = build_fmu(model, work / f"{name}.fmu", arm=arm, fmi=fmi, platforms="all", runtime="c")
            built[key] = C.Unpacked(path, work / name)
        return built[key]

    return get


@pytest.fixture(scope="module")
def importer(work):
    """platform -> the C importer compiled for it; compiled on first use."""
    built: dict = {}

    def get(platform: str) -> Path:
        if platform not in built:
            built[platform] = C.build_importer(platform, work)
        return built[platform]

    return get


@pytest.fixture(scope="module")
def linux_runs(fmu_of, importer):
    """(model, arm, fmi) -> the importer's run on this machine, empty environment."""
    done: dict = {}

    def get(model: str, arm: str, fmi: int) -> C.Result:
        if (model, arm, fmi) not in done:
            fmu = fmu_of(model, arm, fmi)
            done[model, arm, fmi] = C.run(importer(P.HOST), P.HOST, fmu, _plan(fmu), env={})
        return done[model, arm, fmi]

    return get


def _bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("model,arm,fmi", CASES, ids=CASE_IDS)
def test_the_c_importer_runs_the_fmu_with_no_python_and_equals_fmpy_bit_for_bit(fmu_of, linux_runs, model, arm, fmi):
    fmu = fmu_of(model, arm, fmi)
    got = linux_runs(model, arm, fmi)
    assert got.python_modules == [], got.python_modules
    assert got.checks == {"state": ("OK", STEPS - STEPS // 3), "serialized-state": ("OK", STEPS - STEPS // 3),
                          "reset": ("OK", STEPS)}
    assert got.strings == {fmu.variables["side"].valueReference: "left"}
    n_out = len(fmu.outputs())
    assert got.rows.shape == (STEPS + 1, 1 + len(_inputs(fmu)) + n_out)
    reference = C.fmpy_rows(fmu, _plan(fmu), got.rows)
    assert np.array_equal(_bits(got.rows), _bits(reference))
    motors = [1 + len(_inputs(fmu)) + fmu.outputs().index(n) for n in ("robot.motor1.phi", "robot.motor2.phi")]
    assert np.ptp(got.rows[:, motors], axis=0).min() > 1e-3  # the arm moved: equal rows are not a constant
    if arm != "none":
        force = 1 + len(_inputs(fmu)) + fmu.outputs().index("interaction.force.x")
        assert np.ptp(got.rows[:, force]) > 1e-3


def test_the_active_arm_fmu_with_all_four_inputs_equals_fmpy_bit_for_bit(work, importer):
    path = build_fmu("kinarm-exo-4link+arm", work / "active.fmu", arm="active", fmi=3, platforms="host", runtime="c")
    fmu = C.Unpacked(path, work / "active")
    assert len(_inputs(fmu)) == 4
    got = C.run(importer(P.HOST), P.HOST, fmu, _plan(fmu), env={})
    assert got.python_modules == [] and got.checks["reset"] == ("OK", STEPS)
    assert np.array_equal(_bits(got.rows), _bits(C.fmpy_rows(fmu, _plan(fmu), got.rows)))


def test_the_python_check_sees_libpython_in_a_python_hosted_fmu(work, importer):
    """The negative control of the check above: the Python-hosted FMU starts libpython in the
    importer, and the importer reports it."""
    path = build_fmu("kinarm-exo-4link", work / "hosted.fmu", fmi=2, platforms="host", runtime="python")
    fmu = C.Unpacked(path, work / "hosted")
    plan = C.Plan(inputs=_inputs(fmu), steps=5)
    got = C.run(importer(P.HOST), P.HOST, fmu, plan, env={"PATH": "/usr/bin:/bin"})
    assert any(Path(m).name.startswith("libpython") for m in got.python_modules), got.python_modules


def test_the_importers_older_form_prints_what_fmi2_importer_c_printed(fmu_of, importer, work):
    """tests/native/fmi2_importer.c (the FMI 2.0 importer the Python-hosted FMU's tests compile)
    and fmu_importer.c's form for those tests, on the same FMU: the same text."""
    old = work / "fmi2_importer"
    subprocess.run(["cc", "-std=c11", "-D_DEFAULT_SOURCE", "-O1", "-o", str(old),
                    str(Path(__file__).parent / "native" / "fmi2_importer.c"), "-ldl", "-lm", "-lpthread"], check=True)
    fmu = fmu_of("kinarm-exo-4link", "none", 2)
    vr = [str(fmu.variables[n].valueReference) for n in ("robot.motor1.tau", "robot.motor2.tau", "robot.motor1.phi",
                                                         "robot.motor2.phi")]
    args = [str(fmu.binary()), (fmu.folder / "resources").as_uri(), fmu.token, "100", "0.001", *vr]
    printed = [subprocess.run([str(exe), *args], capture_output=True, text=True, env={}, check=True).stdout
               for exe in (old, importer(P.HOST))]
    assert printed[0] == printed[1] and len(printed[0].splitlines()) == 100
    twin = C.Unpacked(fmu.path, work / "second_copy")  # --parallel: two copies instantiated at once
    copies = [str(x) for f in (fmu, twin) for x in (f.binary(), (f.folder / "resources").as_uri())]
    for exe in (old, importer(P.HOST)):
        assert subprocess.run([str(exe), "--parallel", *copies, fmu.token], env={}).returncode == 0


def _emulated(platform: str, fmu_of, importer, linux_runs, model: str, arm: str, fmi: int) -> None:
    why = C.debian_packages(platform)
    if why:
        pytest.skip(why)
    fmu = fmu_of(model, arm, fmi)
    got = C.run(importer(platform), platform, fmu, _plan(fmu), env=C.emulator_env(), timeout=600)
    linux = linux_runs(model, arm, fmi)
    assert got.checks == linux.checks and got.strings == linux.strings
    assert got.python_modules == []
    n_in = len(_inputs(fmu))
    assert np.array_equal(_bits(got.rows[:, :1 + n_in]), _bits(linux.rows[:, :1 + n_in]))  # same time and inputs
    np.testing.assert_allclose(got.rows, linux.rows, rtol=0, atol=1e-12)


@pytest.mark.parametrize("model,arm,fmi", CASES, ids=CASE_IDS)
def test_the_windows_binary_under_wine_gives_the_linux_results(fmu_of, importer, linux_runs, model, arm, fmi):
    """FMI 2 passes the resources as file:///Z:/..., FMI 3 as the native path Z:\\...\\."""
    _emulated("x86_64-windows", fmu_of, importer, linux_runs, model, arm, fmi)


@pytest.mark.parametrize("model,arm", MODELS, ids=[f"{m}-{a}" for m, a in MODELS])
def test_the_aarch64_linux_binary_under_qemu_gives_the_linux_results(fmu_of, importer, linux_runs, model, arm):
    """FMI 3 only: FMI 2.0 has no folder for Linux arm64."""
    _emulated("aarch64-linux", fmu_of, importer, linux_runs, model, arm, 3)


# -- the binaries themselves -------------------------------------------------------------------

def header_functions(fmi: int) -> dict[str, str]:
    """Every function the standard's fmi{2,3}Functions.h (as fmpy ships it) declares, with the
    section that declares it: common, Model Exchange, Co-Simulation or Scheduled Execution."""
    out, section = {}, None
    for line in (fmi_headers() / f"fmi{fmi}Functions.h").read_text().splitlines():
        heading = re.match(r"\s*(Common Functions|Functions for (?:FMI2 for )?([\w -]+?))\s*$", line)
        if heading:
            section = "common" if heading.group(1) == "Common Functions" else heading.group(2).strip()
        exported = re.match(rf"\s*FMI{fmi}_Export\s+\w+TYPE\s+(fmi{fmi}\w+)\s*;", line)
        if exported:
            out[exported.group(1)] = section
    return out


def required_functions(fmi: int) -> set[str]:
    """The functions FMI `fmi` requires a co-simulation FMU to export: the common ones and the
    co-simulation ones."""
    return {name for name, section in header_functions(fmi).items() if section in ("common", "Co-Simulation")}


def test_the_required_function_lists_are_the_standards():
    """The header reading checked against names the standard gives: the first and last FMI 2.0
    co-simulation functions, FMI 3.0's co-simulation ones, and no Model Exchange or Scheduled
    Execution function among them."""
    fmi2, fmi3 = required_functions(2), required_functions(3)
    assert len(fmi2) == 34 and {"fmi2GetTypesPlatform", "fmi2DoStep", "fmi2GetStringStatus",
                                "fmi2DeSerializeFMUstate"} <= fmi2
    assert not {"fmi2SetTime", "fmi2GetDerivatives", "fmi2EnterEventMode"} & fmi2
    assert {"fmi3InstantiateCoSimulation", "fmi3DoStep", "fmi3EnterStepMode", "fmi3SerializeFMUState",
            "fmi3GetOutputDerivatives", "fmi3UpdateDiscreteStates"} <= fmi3
    assert not {"fmi3SetTime", "fmi3GetContinuousStates", "fmi3ActivateModelPartition"} & fmi3


# what each platform's binary must be (LIEF's names) and the only libraries it may need
FORMATS = {
    "x86_64-linux": ("ELF", "X86_64"), "aarch64-linux": ("ELF", "AARCH64"), "x86_64-windows": ("PE", "AMD64"),
    "x86_64-darwin": ("MACHO", "X86_64"), "aarch64-darwin": ("MACHO", "ARM64"),
}
SYSTEM_LIBRARIES = {
    "ELF": re.compile(r"(libc|libm|libdl|libpthread|ld-linux[\w-]*)\.so(\.\d+)*$"),
    "PE": re.compile(r"(kernel32|msvcrt|ucrtbase|api-ms-win-crt-[\w-]+)\.dll$", re.I),
    "MACHO": re.compile(r"/usr/lib/libSystem\.B\.dylib$"),
}


def _lief(path: Path):
    lief = pytest.importorskip("lief", reason="lief (a test extra) reads ELF, PE and Mach-O")
    lief.logging.disable()
    return lief, lief.parse(str(path))


def _needed(lief, binary) -> list[str]:
    """The libraries `binary` loads (file names; Mach-O: install names, its own ID left out)."""
    if isinstance(binary, lief.MachO.Binary):
        return [x.name for x in binary.libraries if x.command.name == "LOAD_DYLIB"]
    return [Path(str(x).replace("\\", "/")).name for x in binary.libraries]


def _exports(lief, binary) -> set[str]:
    names = {s.name for s in binary.exported_functions}
    if isinstance(binary, lief.MachO.Binary):  # Mach-O prefixes C names with an underscore
        names = {n[1:] for n in names if n.startswith("_")}
    return names


@pytest.mark.parametrize("fmi", [2, 3])
def test_every_binary_is_its_platforms_format_and_exports_every_required_function(fmu_of, fmi):
    fmu = fmu_of("kinarm-exo", "passive", fmi)
    expected = [p for p in P.PLATFORMS.values() if P.folder(p, fmi)]
    present = sorted(d.name for d in (fmu.folder / "binaries").iterdir())
    assert present == sorted(P.folder(p, fmi) for p in expected)
    required = required_functions(fmi)
    for p in expected:
        lief, binary = _lief(fmu.binary(p.name))
        kind, cpu = FORMATS[p.name]
        assert binary.format.name == kind, (p.name, binary.format)
        if kind == "ELF":
            assert binary.header.machine_type.name == cpu and binary.header.file_type.name == "DYN"
        elif kind == "PE":
            assert binary.header.machine.name == cpu and binary.header.has_characteristic(
                lief.PE.Header.CHARACTERISTICS.DLL)
        else:
            assert binary.header.cpu_type.name == cpu and binary.header.file_type.name == "DYLIB"
            if cpu == "ARM64":  # macOS on Apple silicon loads signed code only (an ad-hoc signature will do)
                assert binary.has_code_signature, p.name
        missing = required - _exports(lief, binary)
        assert not missing, f"{p.name} lacks {sorted(missing)}"
        foreign = [name for name in _needed(lief, binary) if not SYSTEM_LIBRARIES[kind].search(name)]
        assert not foreign, f"{p.name} needs {foreign}"


@pytest.mark.parametrize("fmi", [2, 3])
def test_binutils_see_the_same_exports_in_the_elf_and_pe_binaries(fmu_of, fmi):
    """An independent reader beside LIEF: nm -D for the ELF binaries, objdump -p's export table
    for the Windows DLL."""
    if not (shutil.which("nm") and shutil.which("objdump")):
        pytest.skip("binutils (nm, objdump) missing")
    fmu = fmu_of("kinarm-exo-4link", "none", fmi)
    required = required_functions(fmi)
    for p in P.PLATFORMS.values():
        if not P.folder(p, fmi) or p.suffix == ".dylib":
            continue
        path = fmu.binary(p.name)
        if p.suffix == ".so":
            out = subprocess.run(["nm", "-D", "--defined-only", str(path)], capture_output=True, text=True)
            names = {line.split()[-1] for line in out.stdout.splitlines() if re.search(r"\s[TW]\s", line)}
        else:
            out = subprocess.run(["objdump", "-p", str(path)], capture_output=True, text=True)
            table = out.stdout.split("[Ordinal/Name Pointer] Table", 1)[-1]
            names = set(re.findall(r"\]\s+(fmi\w+)", table))
        assert out.returncode == 0, out.stderr
        assert not required - names, f"{p.name}: {sorted(required - names)}"
        assert names <= set(header_functions(fmi))  # FMI's functions and nothing else


@pytest.mark.parametrize("fmi", [2, 3])
def test_no_binary_holds_a_path_of_the_build_machine(fmu_of, fmi):
    """Issue 17: no path of the build machine anywhere in the archive; the binaries' bytes
    searched for the build's temporary folders and caches."""
    fmu = fmu_of("kinarm-exo-4link", "none", fmi)
    build_paths = re.compile(rb"(/tmp/tmp\w+|/root/|/home/\w+|\.cache/zig|site-packages)")
    found = {}
    for p in P.PLATFORMS.values():
        if P.folder(p, fmi):
            hits = sorted({m.group(0).decode() for m in build_paths.finditer(fmu.binary(p.name).read_bytes())})
            if hits:
                found[p.name] = hits[:3]
    assert not found, found


# -- rebuilt from its sources ------------------------------------------------------------------

def _rebuild(fmu: C.Unpacked, out: Path) -> Path:
    """The binary an importer compiles from the FMU's sources/ as its build description says (fmpy
    reads both FMI 2.0's SourceFiles and FMI 3.0's buildDescription.xml, the latter against the
    schema), with clang (zig cc) for x86-64 Linux and the FMI headers of fmpy."""
    (config,) = fmu.md.buildConfigurations
    assert config.modelIdentifier == fmu.identifier
    sources = fmu.folder / "sources"
    files, includes, defines = [], [sources, fmi_headers()], []
    for fileset in config.sourceFileSets:
        assert fileset.language in (None, "C99", "C11"), fileset.language
        files += [sources / f for f in fileset.sourceFiles]
        includes += [sources / d for d in fileset.includeDirectories]
        defines += [f"-D{d.name}" + (f"={d.value}" if d.value else "") for d in fileset.preprocessorDefinitions
                    if not d.optional]
    libraries = ["m"]  # FMI 2.0 names none; FMI 3.0 lists them
    if fmu.fmi == 3:
        root = ET.parse(sources / "buildDescription.xml").getroot()
        libraries = [x.get("name") for x in root.iter("Library")]
    zig = [sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-gnu"]
    done = subprocess.run(zig + ["-shared", "-fPIC", "-std=c11", "-O2", *defines, *[f"-I{i}" for i in includes],
                                 *map(str, files), *[f"-l{x}" for x in libraries], "-o", str(out)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    return out


def _comment(path: Path) -> str:
    """The compilers named in an ELF file's .comment section."""
    done = subprocess.run(["readelf", "-p", ".comment", str(path)], capture_output=True, text=True)
    return done.stdout


@pytest.mark.parametrize("fmi", [2, 3])
def test_the_fmu_rebuilt_from_its_sources_by_clang_steps_bit_for_bit(fmu_of, importer, linux_runs, work, fmi):
    fmu = fmu_of("kinarm-exo", "passive", fmi)
    shipped = linux_runs("kinarm-exo", "passive", fmi)
    copy = C.Unpacked(fmu.path, work / f"rebuilt_{fmi}")
    binary = copy.binary(P.HOST)
    original = binary.read_bytes()
    _rebuild(copy, binary)
    assert binary.read_bytes() != original
    if shutil.which("readelf"):
        assert "GCC" in _comment(fmu.binary(P.HOST)) and "clang" in _comment(binary).lower()
    got = C.run(importer(P.HOST), P.HOST, copy, _plan(copy), env={})
    assert got.checks == shipped.checks and got.python_modules == []
    assert np.array_equal(_bits(got.rows), _bits(shipped.rows))
