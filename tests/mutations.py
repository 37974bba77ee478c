"""The mutation check: does the test suite see small deliberate errors in the code?

Run by hand (it is not collected by pytest, and `make test` does not run it):

    .venv/bin/python tests/mutations.py            # every mutation, a few minutes
    .venv/bin/python tests/mutations.py --only friction-sign coriolis

For each mutation it copies the checkout (its tracked and untracked, not ignored, files) to a
scratch folder (once, at the start), makes the one small edit in a fresh copy of that, rebuilds
the C plant of the copy when a C file is edited, and runs the mutation's chosen fast subset of
the tests from the copy, with the copy's code imported in place of the checkout's (a
``sitecustomize`` on PYTHONPATH re-points the editable install's finder). The checkout itself is
never edited: the files the mutations edit are hashed before and after each, and the run stops
if one changed. The subsets are first run unmutated (the
baseline: they must pass, so that a failure is the mutation's). Then a table: the mutation,
the file and line it edits, the tests that failed. Exit status 1 if a mutation went unseen.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.machinery
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str      # relative to the checkout
    old: str       # occurs exactly once in the file
    new: str
    tests: tuple[str, ...]  # pytest node ids or files: the fast subset that should see it
    what: str


MUTATIONS = (
    Mutation("friction-sign", "plant/native/reduced.c",
             "return -p[0] * qd - p[1] * tanh(qd / p[2]);", "return -p[0] * qd + p[1] * tanh(qd / p[2]);",
             ("tests/test_reduced_in_process.py::test_coulomb_friction_in_c_brakes_as_the_same_torque_taken_off_the_motor",
              "tests/test_reduced.py::test_retuned_friction_acts_as_a_description_with_those_values"),
             "the Coulomb friction of the C plant pushes along the motion"),
    Mutation("mass-1pct", "models/robots/kinarm_exo_4link.py",
             'return p[f"L{i}_M"], p[f"L{i}_I"]', 'return p[f"L{i}_M"] * (1.01 if i == 1 else 1.0), p[f"L{i}_I"]',
             ("tests/test_dynamics.py::test_four_link_inverse_dynamics_matches_sympy_closed_form",
              "tests/test_reduced.py::test_reduced_inverse_dynamics_matches_the_sympy_closed_form",
              "tests/test_dynamics.py::test_with_the_exact_rates_given_the_spline_is_not_used"),
             "the 4-link's upper link L1 1 % heavier than its parameter L1_M"),
    Mutation("swapped-motor", "models/robots/kinarm_exo_4link.py",
             'actuators=(Actuator("motor1", "shoulder", p["MOTOR1_I"], "M1Tor", "L1Ang"),\n'
             '                   Actuator("motor2", "crank", p["MOTOR2_I"], "M2Tor", "L2Ang")),',
             'actuators=(Actuator("motor1", "crank", p["MOTOR1_I"], "M1Tor", "L1Ang"),\n'
             '                   Actuator("motor2", "shoulder", p["MOTOR2_I"], "M2Tor", "L2Ang")),',
             ("tests/test_dynamics.py::test_four_link_inverse_dynamics_matches_sympy_closed_form",
              "tests/test_reduced.py::test_reduced_inverse_dynamics_matches_the_sympy_closed_form"),
             "the 4-link's motor 1 drives the crank and motor 2 the shoulder"),
    Mutation("off-by-one-step", "plant/native/reduced.c",
             "for (double s = 0.0; s < n; s += 1.0) {", "for (double s = 0.0; s <= n; s += 1.0) {",
             ("tests/test_reduced_in_process.py", "tests/test_reduced_fmu.py"),
             "the C plant's step takes one internal RK4 step more than its step count"),
    Mutation("missing-coriolis", "plant/native/reduced.c",
             "double half = 0.5 * (d11 * w1 * w1 + 2.0 * d12 * w1 * w2 + d22 * w2 * w2);",
             "double half = 0.5 * (d11 * w1 * w1 + d22 * w2 * w2);",
             ("tests/test_reduced_in_process.py::test_a_forward_run_in_c_is_the_python_rk4_bit_for_bit",
              "tests/test_reduced_in_process.py::test_a_forward_run_in_c_equals_the_full_closed_chain"),
             "the C plant's velocity-product terms lose the Coriolis (θ1'θ2') part"),
    Mutation("wrong-mirror", "models/mirror.py",
             "axis=as_vector3((-S if c.kind == ROTATION else S) @ np.asarray(c.axis))",
             "axis=as_vector3((S if c.kind == ROTATION else S) @ np.asarray(c.axis))",
             ("tests/test_dynamics.py::test_four_link_inverse_dynamics_matches_sympy_closed_form",
              "tests/test_plant.py::test_exudyn_kinematics_match_numpy_tree_kinematics"),
             "a mirrored rotation axis is reflected as a vector, not as a pseudo-vector"),
    Mutation("time-offset-1e-6", "plant/reduced_plant.py",
             "middles = _reduced_series(reduced, loads, times, grid[:-1] + h / 2)",
             "middles = _reduced_series(reduced, loads, times, grid[:-1] + h / 2 + 1e-6)",
             ("tests/test_reduced_in_process.py", "tests/test_reduced.py"),
             "the reduced forward step reads its mid-step torques 1 µs late"),
    Mutation("reader-unit-slip", "data/c3dfile.py",
             '"deg/s": math.pi / 180,', '"deg/s": 1.0,',
             ("tests/test_trials.py",),
             "a c3d channel declared in deg/s is read as rad/s"),
    Mutation("dropped-output", "plant/control.py",
             'ROBOT_JOINTS = ("shoulder", "elbow")', 'ROBOT_JOINTS = ("shoulder",)',
             ("tests/test_fmu.py::test_every_output_equals_an_independent_evaluation_of_the_same_state",),
             "the robot's elbow angle and rate are no longer outputs"),
    Mutation("jacobi-gauss-seidel", "cosim/master.py",
             'ordering == "jacobi", row, history', 'ordering != "jacobi", row, history',
             ("tests/test_cosim.py::test_jacobi_equals_libcosim_and_fmpy_runs_the_system_as_a_jacobi_loop_from_zero",
              "tests/test_cosim_schedule.py::test_a_multi_rate_run_records_what_a_hand_written_loop_gives"),
             "the master runs Gauss-Seidel when Jacobi is asked for, and the other way round"),
)

SITE = '''"""Written by tests/mutations.py: the editable install's finder imports this copy of armrobot."""
import sys

for _name, _module in list(sys.modules.items()):
    if _name.startswith("__editable__") and "armrobot" in _name and hasattr(_module, "MAPPING"):
        for _key, _path in list(_module.MAPPING.items()):
            _module.MAPPING[_key] = _path.replace({original!r}, {copy!r}, 1)
'''


def checkout_files() -> list[str]:
    listed = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-co", "--exclude-standard", "-z"],
                            check=True, capture_output=True).stdout.decode().split("\0")
    return [f for f in listed if f and (ROOT / f).is_file()]


def digest(paths: list[str]) -> str:
    """A hash of the checkout's files that the mutations edit (in their copies only)."""
    h = hashlib.sha256()
    for f in paths:
        h.update(f.encode() + b"\0" + (ROOT / f).read_bytes())
    return h.hexdigest()


def line_of(m: Mutation) -> int:
    text = (ROOT / m.path).read_text()
    if text.count(m.old) != 1:
        raise SystemExit(f"{m.name}: {m.path} holds {text.count(m.old)} copies of the text to mutate (must be 1)")
    return text[: text.index(m.old)].count("\n") + 1


def snapshot(files: list[str], scratch: Path) -> Path:
    """The checkout's files as they are now, with its built C plant, copied once: every mutation
    starts from this copy, so that editing the checkout while the check runs changes nothing."""
    pristine = scratch / "pristine"
    for f in files:
        (pristine / f).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / f, pristine / f)
    for built in (ROOT / "plant").glob("_reduced_c*"):  # the unmutated C plant, rebuilt below if C changes
        shutil.copy2(built, pristine / "plant" / built.name)
    return pristine


def make_copy(pristine: Path, scratch: Path) -> Path:
    """A fresh copy of the snapshot to run in, and the sitecustomize that makes Python import it."""
    copy = scratch / "src"
    if copy.exists():
        shutil.rmtree(copy)
    shutil.copytree(pristine, copy)
    site = scratch / "site"
    site.mkdir(exist_ok=True)
    (site / "sitecustomize.py").write_text(SITE.format(original=str(ROOT), copy=str(copy)))
    return copy


def environment(scratch: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(scratch / "site")] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    env["ARMROBOT_CACHE"] = str(scratch / "cache")  # FMU binaries of the mutated sources stay in the scratch folder
    env.pop("PYTEST_ADDOPTS", None)
    return env


def rebuild_c(copy: Path, env: dict[str, str]) -> None:
    """Compile the copy's C plant as setup.py's REDUCED_C does (its sources and flags)."""
    sys.path.insert(0, str(copy))
    try:
        from setup import REDUCED_C
    finally:
        sys.path.pop(0)
        sys.modules.pop("setup", None)
    suffix = importlib.machinery.EXTENSION_SUFFIXES[0]
    for built in (copy / "plant").glob("_reduced_c*"):
        built.unlink()
    compiler = sysconfig.get_config_var("CC").split()[0] or "cc"
    subprocess.run([compiler, "-shared", "-fPIC", *REDUCED_C.extra_compile_args, *REDUCED_C.sources,
                    "-o", f"plant/_reduced_c{suffix}", "-lm"], cwd=copy, env=env, check=True, capture_output=True)


def imported_from(copy: Path, env: dict[str, str]) -> None:
    """Refuse to go on unless the copy's armrobot (and its C plant) is what Python imports there."""
    probe = ("import armrobot.plant, armrobot.plant.c_plant as c; print(armrobot.plant.__file__); "
             "print(c.library()._name)")
    out = subprocess.run([sys.executable, "-c", probe], cwd=copy, env=env, check=True, capture_output=True,
                         text=True).stdout.split()
    if not all(Path(p).resolve().is_relative_to(copy.resolve()) for p in out):
        raise SystemExit(f"the scratch copy is not what Python imports: {out}")


def run_tests(copy: Path, env: dict[str, str], tests: tuple[str, ...]) -> tuple[list[str], float, str]:
    began = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-rfE", "-p", "no:cacheprovider", *tests],
                          cwd=copy, env=env, capture_output=True, text=True)
    failed = sorted({m.group(2) for m in re.finditer(r"^(FAILED|ERROR) (\S+)", done.stdout, re.M)})
    if done.returncode not in (0, 1) and not failed:  # not a test failure: collection or usage error
        failed = [f"<pytest exit {done.returncode}>"]
    tail = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else done.stderr.strip()[-200:]
    return failed, time.perf_counter() - began, tail


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", metavar="NAME", choices=[m.name for m in MUTATIONS])
    parser.add_argument("--no-baseline", action="store_true", help="skip the unmutated run of the subsets")
    parser.add_argument("--keep", action="store_true", help="keep the scratch folder")
    args = parser.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.only or m.name in args.only]
    targets = sorted({m.path for m in chosen})
    before = digest(targets)
    lines = {m.name: line_of(m) for m in chosen}
    scratch = Path(tempfile.mkdtemp(prefix="armrobot-mutations-"))
    rows = []
    try:
        env = environment(scratch)
        pristine = snapshot(checkout_files(), scratch)
        if not args.no_baseline:
            copy = make_copy(pristine, scratch)
            imported_from(copy, env)
            subset = tuple(dict.fromkeys(t for m in chosen for t in m.tests))
            failed, seconds, tail = run_tests(copy, env, subset)
            print(f"baseline (unmutated): {tail} in {seconds:.0f} s", flush=True)
            if failed:
                raise SystemExit(f"the unmutated subsets fail, a mutation's failures would mean nothing: {failed}")
        for m in chosen:
            copy = make_copy(pristine, scratch)
            target = copy / m.path
            target.write_text(target.read_text().replace(m.old, m.new, 1))
            if m.path.endswith((".c", ".h")):
                rebuild_c(copy, env)
            imported_from(copy, env)
            failed, seconds, tail = run_tests(copy, env, m.tests)
            rows.append((m, failed))
            print(f"{m.name}: {len(failed)} failed in {seconds:.0f} s ({tail})", flush=True)
            if digest(targets) != before:
                raise SystemExit(f"a file the mutations edit changed in the checkout during the run: stopped "
                                 f"(only its copies may be edited): {', '.join(targets)}")
    finally:
        if args.keep:
            print(f"scratch folder kept: {scratch}")
        else:
            shutil.rmtree(scratch, ignore_errors=True)
    print()
    print(f"{'mutation':22} {'file:line':38} tests that failed")
    for m, failed in rows:
        print(f"{m.name:22} {m.path + ':' + str(lines[m.name]):38} {', '.join(failed) if failed else 'NONE: NOT CAUGHT'}")
        print(f"{'':22} {'':38} ({m.what})")
    missed = [m.name for m, failed in rows if not failed]
    if missed:
        print(f"\nnot caught: {', '.join(missed)}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
