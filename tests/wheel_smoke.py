"""Wheel smoke test (run by `make test`): armrobot as a user gets it from `pip install`.

Builds the wheel from the checkout (any setuptools warning fails it), installs it into a
fresh virtual environment outside the checkout with its declared dependencies from the
registry (nothing borrowed from the development environment, so a missing dependency or
a package missing from the wheel shows), then, from a folder outside the checkout, runs
`armrobot dof --all`, `build-fmu` of an arm model, `build-controller-fmu` (compiled from
the shipped C sources), `verify` of one bundled trial, and steps the plant FMU in fmpy.
Prints one line per stage with its duration; exits 1 on failure.

Usage: python tests/wheel_smoke.py [--keep]   (--keep leaves the temporary folder)
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHECKOUT = Path(__file__).resolve().parents[1]
# setuptools' own complaints; distutils' "byte-compiling is disabled" only echoes PYTHONDONTWRITEBYTECODE
WARNING = re.compile(r"warning", re.I)
NOT_A_PACKAGING_WARNING = re.compile(r"byte-compiling is disabled")

STEP_FMU = """
import sys, numpy as np, fmpy
r = fmpy.simulate_fmu(sys.argv[1], stop_time=0.05, output_interval=0.01,
                      output=['robot.motor1.phi', 'robot.hand.x', 'interaction.force.y'])
assert len(r) >= 5 and all(np.isfinite(r[n]).all() for n in r.dtype.names), r
print(f"fmpy stepped {len(r) - 1} communication steps; robot.hand.x = {r['robot.hand.x'][-1]:.4f} m")
"""


class SmokeFailure(Exception):
    """A stage failed; the message says which and why."""


def run(stage: str, cmd: list[str], cwd: Path, env: dict | None = None) -> str:
    """Run `cmd` in `cwd`; return its output, or raise SmokeFailure with the tail of it."""
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    output = p.stdout + p.stderr
    if p.returncode != 0:
        raise SmokeFailure(f"{stage}: exit {p.returncode}\n" + "\n".join(output.splitlines()[-25:]))
    print(f"wheel smoke: {stage}: ok ({time.perf_counter() - t0:.1f} s)", flush=True)
    return output


def smoke(tmp: Path) -> None:
    """Every stage, in `tmp` (outside the checkout)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPATH")}
    log = run("build the wheel", [sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", "-w", str(tmp / "dist"),
                                  str(CHECKOUT)], tmp, env)
    warnings = [line.strip() for line in log.splitlines()
                if WARNING.search(line) and not NOT_A_PACKAGING_WARNING.search(line)]
    if warnings:
        raise SmokeFailure(f"build the wheel: {len(warnings)} warning line(s), e.g. {warnings[0]}")
    wheel = next((tmp / "dist").glob("armrobot-*.whl"))
    venv = tmp / "venv"
    run("fresh venv", [sys.executable, "-m", "venv", str(venv)], tmp, env)
    python, armrobot = venv / "bin" / "python", venv / "bin" / "armrobot"
    run("install the wheel and its dependencies",  # --no-compile: no .pyc for ~500 MB of dependencies
        [str(python), "-m", "pip", "install", "--quiet", "--no-compile", str(wheel)], tmp, env)
    work = tmp / "work"
    work.mkdir()
    where = run("import", [str(python), "-c", "import armrobot, armrobot.models.arms; print(armrobot.__file__)"],
                work, env).strip()
    if Path(where).resolve().is_relative_to(CHECKOUT):
        raise SmokeFailure(f"import: armrobot came from the checkout ({where}), not the wheel")
    audit = run("armrobot dof --all", [str(armrobot), "dof", "--all"], work, env)
    print("  " + audit.strip().splitlines()[-1])
    run("armrobot build-fmu (arm model)", [str(armrobot), "build-fmu", "--model", "kinarm-exo", "--arm", "passive",
                                           "--out", "arm.fmu"], work, env)
    # the controller FMUs compile from C sources that ship as package data (fmu/native/controllers)
    run("armrobot build-controller-fmu pd", [str(armrobot), "build-controller-fmu", "pd", "--out", "pd.fmu"], work, env)
    trial = Path(where).parent / "data" / "bundled" / "cond2_target1_out_rep1.c3d"
    run("armrobot verify (one bundled trial)", [str(armrobot), "verify", str(trial), "--out", "verify"], work, env)
    # the report's page (template, script, style) ships as package data, plotly.js with the plotly dependency
    run("armrobot view (one bundled trial)", [str(armrobot), "view", "kinarm-exo+arm", "--trial", str(trial), "--out",
                                               "v.html"], work, env)
    if not (work / "verify" / "report.html").is_file() or "armrobot-data" not in (work / "v.html").read_text():
        raise SmokeFailure("verify or view: no complete replay report (report.html, v.html)")
    print("  " + run("FMU stepped in fmpy", [str(python), "-c", STEP_FMU, "arm.fmu"], work, env).strip())


def main() -> int:
    """Run the smoke test in a temporary folder; 0 when every stage passed."""
    t0 = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="armrobot-wheel-smoke-"))
    try:
        smoke(tmp)
    except SmokeFailure as e:
        print(f"wheel smoke: FAILED: {e}", file=sys.stderr)
        return 1
    finally:
        took = time.perf_counter() - t0
        if "--keep" not in sys.argv:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"wheel smoke: passed in {took:.0f} s (clean-up {time.perf_counter() - t0 - took:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
