"""Compiling an FMU's C sources for every FMI platform, from this machine.

This machine's own platform (Linux x86-64) is compiled with the system C compiler (``cc``);
the others are cross-compiled with Zig's C compiler (the ``ziglang`` package, a clang for
every target): Windows x86-64, macOS x86-64 and arm64, Linux arm64. Compiled binaries are
kept in a cache keyed by the sources, the flags and the compiler (``$ARMROBOT_CACHE``, else
``$XDG_CACHE_HOME/armrobot``, else ``~/.cache/armrobot``), so that building another FMU of
the same sources costs a copy.

The plant's numbers must not depend on the compiler: no fused multiply-add
(``-ffp-contract=off``), no ``-ffast-math``, and sin/cos called as written (GCC merges a pair
into one sincos call). With the platform's own libm, the Linux binaries step bit for bit as
armrobot's Python does; Windows and macOS libms may differ in the last bit.
"""

from __future__ import annotations

import functools
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from armrobot.errors import ArmrobotError
from armrobot.progress import on_terminal


@dataclass(frozen=True)
class Platform:
    """One FMI platform: its FMI 3.0 and FMI 2.0 folder names (None: FMI 2.0 has none), Zig's
    target and the shared library's suffix."""

    name: str
    fmi2: str | None
    zig: str
    suffix: str


PLATFORMS = {p.name: p for p in (
    Platform("x86_64-linux", "linux64", "x86_64-linux-gnu", ".so"),
    Platform("aarch64-linux", None, "aarch64-linux-gnu", ".so"),
    Platform("x86_64-windows", "win64", "x86_64-windows-gnu", ".dll"),
    Platform("x86_64-darwin", "darwin64", "x86_64-macos", ".dylib"),
    Platform("aarch64-darwin", None, "aarch64-macos", ".dylib"),
)}
HOST = "x86_64-linux"
CHOICES = ("all", "host")  # --platforms: every platform of the FMI version, or this machine's only
FLAGS = ["-O3", "-std=c11", "-Wall", "-ffp-contract=off", "-fno-builtin-sin", "-fno-builtin-cos",
         "-fvisibility=hidden"]


def folder(p: Platform, fmi: int) -> str | None:
    """The binaries/ folder of platform `p` in an FMI `fmi` FMU (None: FMI 2.0 has no name for it)."""
    return p.fmi2 if fmi == 2 else p.name


def chosen(platforms: str | list[str] | tuple[str, ...], fmi: int) -> list[Platform]:
    """The platforms `platforms` names ('all', 'host' or platform names) that FMI `fmi` has a folder for."""
    if platforms == "all":
        names = list(PLATFORMS)
    elif platforms == "host":
        names = [host()]
    else:
        names = [platforms] if isinstance(platforms, str) else list(platforms)
        unknown = [n for n in names if n not in PLATFORMS]
        if unknown or not names:
            raise ArmrobotError(f"build-fmu: --platforms {', '.join(unknown) or '(none)'} is not one of "
                                f"{', '.join(CHOICES + tuple(PLATFORMS))}")
    out = [PLATFORMS[n] for n in names if folder(PLATFORMS[n], fmi) is not None]
    if not out:
        raise ArmrobotError(f"build-fmu: FMI {fmi}.0 has no binaries folder for {', '.join(names)}")
    return out


def host() -> str:
    """This machine's platform, which armrobot builds FMUs on."""
    if sys.platform != "linux" or platform.machine() != "x86_64":
        raise ArmrobotError(f"build-fmu: FMUs are built on Linux x86-64 only, not {sys.platform} {platform.machine()}")
    return HOST


def _cache() -> Path | None:
    root = os.environ.get("ARMROBOT_CACHE") or (Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
                                                / "armrobot")
    path = Path(root) / "binaries"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # no cache: every build compiles
    return path


def _compiler(p: Platform) -> list[str]:
    """The command that compiles for `p`: cc for this machine, Zig for the others."""
    if p.name == HOST:
        cc = shutil.which("cc") or shutil.which("gcc")
        if cc:
            return [cc]
    try:
        import ziglang  # noqa: F401  (the package only carries the compiler)
    except ImportError:
        raise ArmrobotError(f"build-fmu: cross-compiling for {p.name} needs Zig's C compiler: pip install ziglang "
                            "(or --platforms host for this machine only)") from None
    return [sys.executable, "-m", "ziglang", "cc", "-target", p.zig]


@functools.lru_cache(maxsize=None)
def _identity(command: tuple[str, ...]) -> str:
    """The compiler's version text (part of the cache key)."""
    probe = [*command[:4], "--version"] if "ziglang" in command else [*command, "--version"]
    done = subprocess.run(probe, capture_output=True, text=True)
    # clang's InstalledDir is where this venv keeps it: the same compiler in another venv is the same
    return "".join(line for line in (done.stdout + done.stderr).splitlines(True) if not line.startswith("InstalledDir:"))


def compile_library(p: Platform, sources: list[Path], includes: list[Path], name: str,
                    libraries: tuple[str, ...] = ("m", "dl")) -> bytes:
    """The shared library of `sources` (C files) for platform `p`, as bytes, linked with
    `libraries` on Linux (macOS and Windows have them in their C runtime); `name` only names it
    in messages. Cached (see the module docstring)."""
    command = _compiler(p)
    # stripped, and named as no path of this machine (a dylib records its install name)
    link = ["-shared", "-s"] + (["-fPIC", "-Wl,--no-undefined"] + [f"-l{x}" for x in libraries] if p.suffix == ".so"
                                else ["-Wl,-install_name,@rpath/armrobot.dylib"] if p.suffix == ".dylib" else [])
    flags = FLAGS + [f"-I{i}" for i in includes]
    key = hashlib.sha256()  # of what the binary is made of: not of where the files lie
    # the compiler by what it is, not by which Python runs it: a fresh venv's Zig is the same Zig
    compiler = ["zig", *command[3:]] if "ziglang" in command else command
    for part in (p.name, " ".join(compiler), _identity(tuple(command)), " ".join(FLAGS + link)):
        key.update(part.encode() + b"\0")
    for s in sources:
        key.update(s.name.encode() + b"\0" + s.read_bytes() + b"\0")
    for i in includes:
        for h in sorted(i.glob("*.h")):
            key.update(h.name.encode() + b"\0" + h.read_bytes() + b"\0")
    cache = _cache()
    cached = cache / f"{key.hexdigest()[:32]}{p.suffix}" if cache else None
    if cached is not None and cached.is_file():
        return cached.read_bytes()
    if "ziglang" in command and on_terminal():  # a first cross-build (Zig builds its C runtime too) takes minutes
        print(f"build-fmu: compiling {name} for {p.name} with Zig's C compiler (a platform's first build takes "
              "minutes, later ones come from the cache; --platforms host skips it) …", file=sys.stderr, flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"{name}{p.suffix}"
        done = subprocess.run(command + flags + [str(s) for s in sources] + link + ["-o", str(out)],
                              capture_output=True, text=True, cwd=tmp)
        if done.returncode != 0 or not out.is_file():
            last = (done.stderr.strip().splitlines() or ["no message"])[-1]
            raise ArmrobotError(f"build-fmu: compiling {name} for {p.name} failed: {last}")
        data = out.read_bytes()
    if cached is not None:
        partial = cached.with_name(f"{cached.name}.{os.getpid()}.partial")
        try:
            partial.write_bytes(data)
            partial.replace(cached)  # atomic: a concurrent build reads a whole file or none
        except OSError:
            partial.unlink(missing_ok=True)
    return data
