"""The benchmark suite (`make bench`): every speed figure of the plant, OpenSim beside it.

* in process: µs per 1 ms step and real-time factor of the stepping plant (full; its planar
  loops closed in their plane, and beside it every loop closed in 3-D) and of the exact
  reduced plant (RK4 in C, the loop of ``armrobot.forward``; beside it the Python reference of
  the same steps), 4 models (``python benchmarks/suite.py --in-process``: only these);
* ``armrobot.inverse`` and ``armrobot.forward`` of a 10 s motion at 1 kHz on the default
  (reduced) plant, and on the full closed chain (1 s measured, per 10 s), each model;
* the importer's floor: fmpy driving a C FMU that does almost nothing, same call pattern;
* the plant FMU in fmpy (FMI 2.0) at 1 ms and 10 ms communication steps, every output read
  each step (interaction wrench included), and its ratio to the in-process cost and to the
  floor, with either plant inside; beside the standalone (C) FMU, the Python-hosted FMU of the
  same reduced plant;
* ``armrobot verify`` on the 96 bundled trials, ``--jobs 2``, ``--robot own`` and
  ``--robot kinarm-exo``: wall time, CPU time and peak memory (largest process);
* the same 4-link in OpenSim (built through OpenSim's API from the description,
  ``armrobot.export.opensim_model``) at matched accuracy: motor angles within 1.5e-7 rad
  of a converged reference over 1 s, and its cost over the reduced plant's (ratio ≥ 1:
  the reduced plant is faster).

Repetitions, medians, ratios printed; JSON written to ``out/bench.json`` (outside git).
Timing on a shared machine is noisy: medians of REPEAT runs, of CPU time in one process (verify:
wall and CPU time of all its processes).
"""

from __future__ import annotations

import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import armrobot
from armrobot.data.reach import kinarm_reach
from armrobot.models import model
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper, _reduced_series, reduced_forward
from armrobot.plant.replay import initial_state
from armrobot.plant.stepping import SteppingPlant
from armrobot.plant.system import Plant

from common import cpu_clock, machine, verdict, write_results

REPEAT = int(os.environ.get("BENCH_REPEAT", 3))

MODELS = ("kinarm-exo-4link", "kinarm-exo", "kinarm-exo-4link+arm", "kinarm-exo+arm")
TARGET_US = {"kinarm-exo-4link": 20, "kinarm-exo": 100, "kinarm-exo-4link+arm": 50, "kinarm-exo+arm": 160}
TARGET_REDUCED_US = 0.5  # a step of the reduced plant in C (in process)
TARGET_API_MS = {"inverse": {False: 50, True: 100}, "forward": {False: 10, True: 20}}  # 10 s at 1 kHz; by arm
TARGET_OVER_FLOOR = {False: 1.15, True: 1.25}  # the plant FMU's step in fmpy over the floor's, by arm
H = 1e-3
PLANTS = ("full", "reduced")


def _torques(t: float) -> tuple[float, float]:
    return 0.3 * math.sin(2 * math.pi * t), 0.1 * math.cos(2 * math.pi * t)


def _motors(plant: Plant) -> tuple[str, str]:
    """The robot's motor actuators (``motor1``, ``motor2``, prefixed ``robot.`` with an arm)."""
    m1, m2 = sorted(a.name for a in plant.description.actuators if a.name.endswith(("motor1", "motor2")))
    return m1, m2


def _stepper(plant: Plant, kind: str, h: float = H, planar: bool = True):
    """The stepping plant (``full``; `planar`: its planar loops closed in their plane) or the
    exact reduced plant (``reduced``) of `plant`."""
    return SteppingPlant(plant, h, planar) if kind == "full" else ReducedStepper(ReducedPlant.of(plant), h)


def in_process(name: str, span: float = 1.0, kind: str = "full", planar: bool = True) -> float:
    """Median µs per 1 ms step of the stepping plant (or of the reduced plant: ``reduced`` the call
    of ``armrobot.forward``'s route, its RK4 loop in C; ``reduced-c`` that C loop alone, its loads
    given; ``reduced-python`` the Python reference of the same steps), the loads changed every step."""
    plant = Plant(model(name))
    m1, m2 = _motors(plant)
    q0, v0 = initial_state(plant, {"L1Ang": 0.0, "L2Ang": math.pi / 2})
    n = int(round(span / H))
    if kind in ("reduced", "reduced-c"):
        reduced = ReducedPlant.of(plant)
        t = np.linspace(0.0, span, n + 1)
        loads = dict(zip((m1, m2), np.array([_torques(x) for x in t]).T))
        c, x0 = reduced.native(), reduced.reduced_state(q0, v0)
        ends, middles = _reduced_series(reduced, loads, t, t), _reduced_series(reduced, loads, t, t[:-1] + H / 2)
        runs = []
        for _ in range(REPEAT):
            t0 = cpu_clock()
            if kind == "reduced":
                reduced_forward(reduced, t, loads, q0, v0, H)
            else:  # the C loop alone, its loads at the steps' ends and middles given
                for _ in range(10):
                    c.forward(x0, H, 0.0, ends, middles)
            runs.append((cpu_clock() - t0) / (n if kind == "reduced" else 10 * n) * 1e6)
        return statistics.median(runs)
    fast = _stepper(plant, "full" if kind == "full" else "reduced", planar=planar)
    runs = []
    for _ in range(REPEAT):
        fast.set_loads({})
        fast.set_state(q0, v0)
        t0 = cpu_clock()
        for k in range(n):
            a, b = _torques((k + 1) * H)
            fast.set_loads({m1: a, m2: b})
            fast.advance(H, 1)
        runs.append((cpu_clock() - t0) / n * 1e6)
    return statistics.median(runs)


def api_runs(name: str, span: float = 10.0, plant: str | None = None, repeat: int = REPEAT) -> dict:
    """Median CPU ms of ``armrobot.inverse`` (a reach's angles, `span` s at 1 kHz) and of
    ``armrobot.forward`` (its torques back), on `name`'s plant `plant` (None: the default, reduced),
    the plant built once beforehand (as a session reuses it)."""
    target = Plant(model(name, passive_moments=name.endswith("+arm")))
    out_and_back = [kinarm_reach(side="right"), kinarm_reach((30.0, 0.0), (65.0, 90.0), side="right")]
    n = int(round(span * 1000))
    t = np.arange(n + 1) * 1e-3
    # reaches out and back, back to back (each starts and ends at rest: the motion stays smooth), 1 s each
    angles = {k: np.concatenate([out_and_back[0][f"Right_{k}"][:1]] + [out_and_back[j % 2][f"Right_{k}"][1:]
                                                                       for j in range(int(round(span)))])[: t.size]
              for k in ("L1Ang", "L2Ang")}
    armrobot.inverse(target, t[:50], {k: v[:50] for k, v in angles.items()}, plant=plant)  # the plant's first use
    out = {"inverse": [], "forward": []}
    for _ in range(repeat):
        t0 = cpu_clock()
        torques = armrobot.inverse(target, t, angles, plant=plant)
        t1 = cpu_clock()
        armrobot.forward(target, t, {k: torques[f"{k}_torque"] for k in ("motor1", "motor2")}, plant=plant)
        t2 = cpu_clock()
        out["inverse"].append((t1 - t0) * 1e3)
        out["forward"].append((t2 - t1) * 1e3)
    return {k: statistics.median(v) for k, v in out.items()}


def fmpy_runs(path: Path, comm: float, read: bool = True, span: float = 1.0, inputs: list[str] | None = None,
              values=_torques, reads: int | None = None, repeat: int = REPEAT) -> list[float]:
    """CPU seconds of `repeat` runs of an FMU (FMI 2.0) in a bare fmpy loop over `span` (s) at
    communication step `comm` (s): `values(t)` set on `inputs` (default: the plant's motor
    torques, sinusoidal), one doStep, every output read with `read` (`reads`: that many values,
    the outputs over again as needed: FMI allows a value reference more than once)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    setting = [vr[n] for n in (inputs or ["robot.motor1.tau", "robot.motor2.tau"])]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    if reads is not None:
        outputs = (outputs * reads)[:reads]
    unzipped = extract(str(path))
    runs = []
    for r in range(repeat):
        f = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=f"b{r}")
        f.instantiate()
        f.setupExperiment(startTime=0.0)
        f.enterInitializationMode()
        f.exitInitializationMode()
        n = int(round(span / comm))
        t0 = cpu_clock()
        for k in range(n):
            f.setReal(setting, list(values(k * comm)))
            f.doStep(k * comm, comm)
            if read:
                f.getReal(outputs)
        runs.append(cpu_clock() - t0)
        f.terminate()
        f.freeInstance()
    return runs


def floor_fmu(folder: Path) -> tuple[Path, list[str]]:
    """A C FMU whose step does almost nothing (armrobot's `pd` controller FMU) and its inputs: the
    importer's floor, what any FMU costs in fmpy with the plant loop's calls."""
    from fmpy import read_model_description

    from armrobot.controllers.pd import PD
    from armrobot.fmu.controllers import build_controller_fmu
    from armrobot.verification.synthetic import bundled_dir

    trial = sorted(bundled_dir().glob("cond1_*.c3d"))[0]  # its recorded reach is the PD's reference
    path = build_controller_fmu(PD(trial=str(trial)), folder / "floor_pd.fmu", fmi=2, force=True)
    return path, [v.name for v in read_model_description(str(path)).modelVariables if v.causality == "input"]


def floor_runs(floor: tuple[Path, list[str]], reads: int, span: float = 1.0, repeat: int = REPEAT) -> list[float]:
    """µs per 1 ms step of the floor FMU in fmpy: one setReal, one doStep, one getReal of `reads`
    values (the plant's output count: fmpy's own cost grows with it, ~0.4 µs a value)."""
    path, inputs = floor
    runs = fmpy_runs(path, H, True, span, inputs, lambda t: [0.01 * t] * len(inputs), reads, repeat)
    return [r / (span / H) * 1e6 for r in runs]


def fmu(name: str, folder: Path, floor: tuple[Path, list[str]], span: float = 1.0, kind: str = "full") -> dict:
    """Median µs per internal step of the plant FMU (with the `kind` plant inside) in fmpy at 1 ms
    and 10 ms communication steps, with and without reading the outputs; its ratio to the `floor`
    FMU's step reading as many values, the two run in turns (the median of REPEAT pairs); for the
    reduced plant (standalone, C) also its Python-hosted FMU at 1 ms."""
    from fmpy import read_model_description

    from armrobot.fmu.builder import build_fmu

    robot, arm = (name.split("+")[0], "passive") if "+arm" in name else (name, "none")
    path = build_fmu(robot, folder / f"{name}_{kind}.fmu", arm=arm, fmi=2, plant=kind, platforms="host")
    per_step = lambda path, comm, read: statistics.median(fmpy_runs(path, comm, read, span)) / (span / H) * 1e6  # noqa: E731
    reads = sum(v.causality == "output" for v in read_model_description(str(path)).modelVariables)
    # 1 ms with every output read: in turns with the floor, the same runs giving the figure and the ratio
    pairs = [(fmpy_runs(path, H, True, span, repeat=1)[0] / (span / H) * 1e6, floor_runs(floor, reads, span, 1)[0])
             for _ in range(REPEAT)]
    out = {"1ms": statistics.median(a for a, _ in pairs), "outputs": reads}
    out.update({f"{comm * 1e3:g}ms{'' if read else '_no_outputs'}": per_step(path, comm, read)
                for comm in (1e-3, 1e-2) for read in (True, False) if (comm, read) != (1e-3, True)})
    out["floor_1ms"] = statistics.median(f for _, f in pairs)
    out["over_floor"] = statistics.median(a / f for a, f in pairs)
    if kind == "reduced":  # the FMU the standalone one replaces: the same reduced plant hosted in Python
        hosted = build_fmu(robot, folder / f"{name}_hosted.fmu", arm=arm, fmi=2, plant=kind, platforms="host",
                           runtime="python")
        out["1ms_python_hosted"] = per_step(hosted, 1e-3, True)
    return out


def verify(robot: str) -> dict:
    """Wall time (s), CPU time (s, all its processes: what a loaded machine distorts least) and
    peak memory (MiB, largest process) of verify on the bundled set, and the wall time of each
    stage it reports (the trials, the tables and figures, the replay report)."""
    runs, cpu, peak, stages = [], [], 0.0, {}
    exe = Path(sys.executable).parent / "armrobot"
    for _ in range(REPEAT):
        with tempfile.TemporaryDirectory() as out:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            done = subprocess.run([str(exe), "verify", "--robot", robot, "--jobs", "2", "--out", out, "--force"],
                                  check=True, capture_output=True, text=True)
            runs.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
        peak = max(peak, after.ru_maxrss / 1024)
        for line in done.stdout.splitlines():  # armrobot.progress's lines: "verify: 96 trials in 4.1 s"
            if line.startswith("verify: ") and line.endswith(" s") and " in " in line:
                what, seconds = line[len("verify: "):-2].rsplit(" in ", 1)
                stages.setdefault("trials" if what.endswith(" trials") else what, []).append(float(seconds))
    return {"wall_s": statistics.median(runs), "cpu_s": statistics.median(cpu), "peak_mib": peak, "runs": len(runs),
            "stages_s": {k: statistics.median(v) for k, v in stages.items()}}


def _reference_4link(span: float) -> tuple[np.ndarray, np.ndarray, Plant]:
    plant = Plant(model("kinarm-exo-4link"))
    q0, v0 = initial_state(plant, {"L1Ang": 0.0, "L2Ang": math.pi / 2}, {"L1Ang": 0.3, "L2Ang": -0.2})
    return q0, v0, plant


def accuracy_ours(span: float = 1.0) -> dict:
    """Our motor angle error at 1 ms (full and reduced plant) against a converged (20 µs) run of
    the full plant, free motion."""
    q0, v0, plant = _reference_4link(span)
    ends = {}
    for kind, h in (("full", 2e-5), ("full", H), ("reduced", H)):
        fast = _stepper(plant, kind, h)
        fast.set_state(q0, v0)
        fast.advance(span)
        ends[kind, h] = fast.state()[0]
    motors = [plant.index["shoulder"], plant.index["crank"]]
    reference = ends["full", 2e-5]
    return {"error_rad": float(np.abs(ends["full", H] - reference)[motors].max()),
            "reduced_error_rad": float(np.abs(ends["reduced", H] - reference)[motors].max()),
            "reference": reference[motors].tolist()}


def reduced_matched(reference: list[float], span: float = 1.0, tolerance: float = 1.5e-7) -> dict:
    """The reduced plant's 1 s of the free 4-link at the largest RK4 step (of 1, 2, 5, 10, 20, 50 ms)
    whose motor angles are within `tolerance` (rad) of the converged reference: step, error and
    CPU time (ms per simulated s) — the counterpart of OpenSim at matched accuracy."""
    q0, v0, plant = _reference_4link(span)
    reduced = ReducedPlant.of(plant)
    motors = [plant.index["shoulder"], plant.index["crank"]]
    best = None
    for h in (1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2):
        runs = []
        for _ in range(REPEAT):
            t0 = cpu_clock()
            motion = reduced_forward(reduced, np.array([0.0, span]), {}, q0, v0, h)  # the C loop
            runs.append((cpu_clock() - t0) * 1e3)
        error = float(np.abs(motion.q[-1][motors] - np.array(reference)).max())
        if error <= tolerance:
            best = {"step_s": h, "error_rad": error, "ms_per_s": statistics.median(runs)}
    return best or {"step_s": None}


def opensim(reference: list[float], span: float = 1.0) -> dict:
    """CPU time (ms) of 1 s of the free 4-link in OpenSim at the loosest integrator accuracy
    whose motor angles are within 1.5e-7 rad of our converged reference."""
    import opensim as osim

    from armrobot.export.naming import coordinate_maps
    from armrobot.export.opensim_model import to_opensim

    q0, v0, plant = _reference_4link(span)
    desc = plant.description
    maps = coordinate_maps(desc)
    osim.Logger.setLevelString("warn")
    out = {}
    for accuracy in (1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        runs, error = [], None
        for _ in range(REPEAT):
            m = to_opensim(desc)
            state = m.initSystem()
            cs = m.getCoordinateSet()
            for ours, cm in maps.items():  # the exported coordinates are value = weight·q + offset
                if ours in plant.index and cs.contains(cm.name):
                    cs.get(cm.name).setValue(state, cm.value(float(q0[plant.index[ours]])), False)
                    cs.get(cm.name).setSpeedValue(state, cm.weight * float(v0[plant.index[ours]]))
            m.assemble(state)
            manager = osim.Manager(m)
            manager.setIntegratorAccuracy(accuracy)
            state.setTime(0.0)
            manager.initialize(state)
            t0 = cpu_clock()
            final = manager.integrate(span)
            runs.append((cpu_clock() - t0) * 1e3)
            got = [maps[c].inverse(cs.get(maps[c].name).getValue(final)) for c in ("shoulder", "crank")]
            error = float(np.abs(np.array(got) - np.array(reference)).max())
        out[f"{accuracy:g}"] = {"ms_per_s": statistics.median(runs), "error_rad": error}
    matched = [k for k, v in out.items() if v["error_rad"] <= 1.5e-7]
    return {"by_accuracy": out, "matched_accuracy": matched[0] if matched else None}


def main() -> None:
    results = {"machine": machine(), "repeat": REPEAT}
    print(f"machine: {results['machine']}; medians of {REPEAT}")
    for kind in PLANTS:
        key = "in_process_us" if kind == "full" else "reduced_in_process_us"
        results[key] = {}
        if kind == "full":
            results["in_process_3d_us"] = {}
        else:
            results["reduced_python_us"] = {}
        for name in MODELS:
            us = in_process(name, kind=kind)
            results[key][name] = us
            if kind == "full":  # the same plant with every loop closed in 3-D, measured right after
                us3 = results["in_process_3d_us"][name] = in_process(name, planar=False)
                extra = f"  (target {TARGET_US[name]}; 3-D closures {us3:6.1f} µs/step, planar / 3-D {us / us3:4.2f})"
            else:  # the C loop alone and the Python reference of the same steps, right after
                loop = results.setdefault("reduced_c_loop_us", {})[name] = in_process(name, kind="reduced-c")
                py = results["reduced_python_us"][name] = in_process(name, kind="reduced-python")
                extra = (f"  (of which the C loop {loop:5.2f} µs/step: target {TARGET_REDUCED_US:g}, "
                         f"{verdict(loop <= TARGET_REDUCED_US)}; the Python reference {py:6.1f} µs/step, "
                         f"{py / us:5.0f}× the whole call)")
            print(f"in process  {kind:7s} {name:22s} {us:8.2f} µs/step  {1e3 / us:8.0f}× real time" + extra)
    results["api_ms"] = {}
    for name in MODELS:
        arm = "+arm" in name
        r = results["api_ms"][name] = {"reduced": api_runs(name), "full": api_runs(name, 1.0, "full", 1)}
        for what in ("inverse", "forward"):
            ours, full = r["reduced"][what], r["full"][what] * 10
            target = TARGET_API_MS[what][arm]
            print(f"armrobot.{what:7s} {name:22s} 10 s at 1 kHz: {ours:8.1f} ms (target {target}, "
                  f"{verdict(ours <= target)}); the full closed chain {full / 1e3:7.2f} s per 10 s (1 s measured), "
                  f"{full / ours:6.0f}× longer")
    if "--in-process" in sys.argv[1:]:
        return
    with tempfile.TemporaryDirectory() as folder:
        floor = floor_fmu(Path(folder))
        print("importer floor: fmpy driving a C FMU that does almost nothing (the pd controller) at 1 ms, setReal + "
              "doStep + getReal of as many values as the plant FMU has outputs, run in turns with each FMU")
        for kind in PLANTS:
            key = "fmu_us" if kind == "full" else "reduced_fmu_us"
            results[key] = {}
            for name in MODELS:
                r = fmu(name, Path(folder), floor, kind=kind)
                results[key][name] = r
                base = results["in_process_us" if kind == "full" else "reduced_in_process_us"][name]
                share = (r["1ms"] - r["1ms_no_outputs"]) / r["1ms"]
                over = r["over_floor"]
                aim = (f" (target {TARGET_OVER_FLOOR['+arm' in name]:g}, "
                       f"{verdict(over <= TARGET_OVER_FLOOR['+arm' in name])})" if kind == "reduced" else "")
                print(f"FMU fmpy    {kind:7s} {name:22s} 1 ms {r['1ms']:8.1f} µs/step ({1e3 / r['1ms']:6.1f}× real "
                      f"time, {over:4.2f}× the floor of {r['floor_1ms']:.1f} µs{aim}, {r['1ms'] / base:5.1f}× in process, outputs "
                      f"{100 * share:3.0f} %), 10 ms {r['10ms']:8.1f} µs per 1 ms ({1e3 / r['10ms']:6.1f}× real time)")
                if "1ms_python_hosted" in r:
                    hosted = r["1ms_python_hosted"]
                    print(f"            {'':7s} {'':22s} 1 ms, the Python-hosted FMU of the same plant {hosted:8.1f} "
                          f"µs/step; the standalone FMU is {hosted / r['1ms']:5.1f}× faster")
    acc = accuracy_ours()
    results["accuracy_ours_1ms_rad"] = acc["error_rad"]
    results["accuracy_reduced_1ms_rad"] = acc["reduced_error_rad"]
    print(f"our 4-link at 1 ms: motor angles within {acc['error_rad']:.2g} rad (full) and "
          f"{acc['reduced_error_rad']:.2g} rad (reduced) of the converged reference over 1 s")
    try:
        results["opensim"] = opensim(acc["reference"])
        for k, v in results["opensim"]["by_accuracy"].items():
            print(f"OpenSim 4-link accuracy {k:6s}: {v['ms_per_s']:8.1f} ms per simulated s, error {v['error_rad']:.2g} rad")
        matched = results["opensim"]["matched_accuracy"]
        ours, reduced = (results[k]["kinarm-exo-4link"] for k in ("in_process_us", "reduced_in_process_us"))
        print(f"OpenSim matched accuracy (<= 1.5e-7 rad): {matched}; ours: {ours:.1f} (full), {reduced:.2f} (reduced) "
              "ms per simulated s")
        ours_matched = results["reduced_matched"] = reduced_matched(acc["reference"])
        if matched and ours_matched["step_s"]:
            ratio = results["opensim"]["by_accuracy"][matched]["ms_per_s"] / ours_matched["ms_per_s"]
            results["opensim"]["over_reduced"] = ratio
            print(f"reduced plant at matched accuracy: RK4 step {ours_matched['step_s'] * 1e3:g} ms, error "
                  f"{ours_matched['error_rad']:.2g} rad, {ours_matched['ms_per_s']:.2f} ms per simulated s; OpenSim / "
                  f"reduced plant, 4-link, 1 s: {ratio:.1f} (>= 1: the reduced plant is faster)")
    except Exception as e:  # OpenSim missing or failing must not hide the other figures
        results["opensim"] = {"error": f"{type(e).__name__}: {e}"}
        print(f"OpenSim: not measured ({results['opensim']['error']})")
    results["verify"] = {}
    for robot in ("own", "kinarm-exo"):
        v = verify(robot)
        results["verify"][robot] = v
        stages = ", ".join(f"{k} {t:.1f} s" for k, t in v["stages_s"].items())
        print(f"verify --robot {robot:10s} --jobs 2, 96 trials: {v['wall_s']:6.1f} s wall (target 5, "
              f"{verdict(v['wall_s'] <= 5)}), {v['cpu_s']:6.1f} s CPU, peak {v['peak_mib']:6.0f} MiB (median of "
              f"{v['runs']}); stages: {stages}")
    write_results("bench.json", results)


if __name__ == "__main__":
    main()
