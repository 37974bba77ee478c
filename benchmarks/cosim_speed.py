"""Benchmark: armrobot's co-simulation master — plant FMU + `pd` controller FMU at a 1 ms step.

For each plant model (FMI 2.0): 1 s of a minimum-jerk reach to the study's target 2,
tracked by the `pd` controller FMU (kp 40, kd 1.5) through `armrobot.cosim` (gauss-seidel
and jacobi, every output recorded), beside each FMU alone in a bare fmpy loop at the same
step (the plant: sinusoidal torques set, every output read; the pd FMU: its inputs set,
its outputs read). Prints µs per 1 ms step of the master's steps (`Run.wall["steps"]`:
the loop, without instantiation) against the two FMUs alone, their ratio (the master's
overhead; the figure the master is judged by, target ≤ 2) and what the master adds per
step, beside the master's own FMU calls in a bare loop (its floor); then the whole run
as a user sees it (instantiation, initial exchange, steps and freeing, in s per
simulated s). Medians of BENCH_REPEAT runs (default 3) — the machine is
shared, timings are noisy. JSON goes to ``out/cosim_bench.json``. Run with
``.venv/bin/python benchmarks/cosim_speed.py``.
"""

from __future__ import annotations

import json
import math
import os
import platform
import statistics
import tempfile
import time
from ctypes import c_double
from pathlib import Path

from fmpy import read_model_description

from armrobot.controllers.pd import PD
from armrobot.controllers.table import minimum_jerk_reference
from armrobot.cosim.components import load
from armrobot.cosim.master import Run
from armrobot.cosim.system import FMU, ComponentSpec, System
from armrobot.cosim.wiring import wire_by_name
from armrobot.fmu.builder import build_fmu
from armrobot.fmu.controllers import build_controller_fmu
from suite import fmpy_runs  # benchmarks/: run as a script, its folder is on the path

REPEAT = int(os.environ.get("BENCH_REPEAT", 3))
MODELS = (("kinarm-exo-4link", "none"), ("kinarm-exo", "none"), ("kinarm-exo-4link", "passive"),
          ("kinarm-exo", "passive"))
ORDERINGS = ("gauss-seidel", "jacobi")
H, SPAN = 1e-3, 1.0
STEPS = round(SPAN / H)


def alone(path: Path, inputs: list[str] | None = None, values=None) -> float:
    """µs per step of an FMU in a bare fmpy loop (`inputs` set to `values(t)`, every output read)."""
    extra = {} if inputs is None else {"inputs": inputs, "values": values}
    return statistics.median(fmpy_runs(path, H, read=True, span=SPAN, **extra)) / STEPS * 1e6


def pd_alone(controller: Path) -> float:
    """µs per step of the pd FMU alone: its angles and rates set (a slow ramp), its torques read."""
    inputs = [v.name for v in read_model_description(str(controller)).modelVariables if v.causality == "input"]
    return alone(controller, inputs, lambda t: [0.01 * t] * len(inputs))


def bare_calls(plant: Path, controller: Path) -> float:
    """µs per step of the master's own FMU calls (armrobot.cosim.components: doStep, one read
    of every output, one write of the inputs, per FMU) in a plain Gauss–Seidel loop: the
    floor of the master's steps, what it adds beyond them is its own Python."""
    specs = [ComponentSpec("plant", str(plant), FMU), ComponentSpec("pd", str(controller), FMU)]
    runs = []
    for _ in range(REPEAT):
        components = [load(s) for s in specs]
        try:
            calls = []
            for c in components:
                c.start(0.0)
                outputs, inputs = (c_double * len(c.outputs()))(), (c_double * len(c.inputs()))()
                calls.append((c.do_step, c.reader(c.outputs(), outputs), c.writer(c.inputs(), inputs)))
            t0 = time.perf_counter()
            for k in range(STEPS):
                for step, read, write in calls:
                    write()
                    step(k * H, H)
                    read()
            runs.append((time.perf_counter() - t0) / STEPS * 1e6)
        finally:
            for c in components:
                c.close()
    return statistics.median(runs)


def through_master(plant: Path, controller: Path, ordering: str) -> tuple[float, float]:
    """µs per step of the master's steps, and wall s per simulated s of the whole run
    (instantiation, initial exchange, steps, freeing), plant + controller FMU."""
    specs = [ComponentSpec("plant", str(plant), FMU), ComponentSpec("pd", str(controller), FMU)]
    system = System("bench", specs, wire_by_name(specs))
    steps, whole = [], []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        run = Run(system)
        try:
            run.simulate(SPAN, H, ordering)
        finally:
            run.close()
        whole.append((time.perf_counter() - t0) / SPAN)
        steps.append(run.wall["steps"] / STEPS * 1e6)
    return statistics.median(steps), statistics.median(whole)


def main() -> None:
    print(f"machine: {platform.processor() or platform.machine()}, python {platform.python_version()}; "
          f"{REPEAT} repetitions, medians; µs per 1 ms step")
    reference = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=SPAN)
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        controller = build_controller_fmu(PD(reference, 40.0, 1.5), Path(tmp) / "pd.fmu")
        c = pd_alone(controller)
        print(f"pd FMU alone: {c:5.1f}")
        for robot, arm in MODELS:
            name = robot + ("+arm" if arm != "none" else "")
            plant = build_fmu(robot, Path(tmp) / f"{name.replace('+', '_')}.fmu", arm=arm)
            a, b = alone(plant), bare_calls(plant, controller)
            figures[name] = {"plant_alone_us": a, "pd_alone_us": c, "bare_calls_us": b}
            print(f"{name:20s} plant FMU alone {a:5.1f}, + pd FMU alone {c:4.1f} = {a + c:5.1f}; the master's FMU "
                  f"calls bare {b:5.1f}")
            for ordering in ORDERINGS:
                m, whole = through_master(plant, controller, ordering)
                figures[name][ordering] = {"master_steps_us": m, "overhead": m / (a + c), "added_us": m - a - c,
                                           "whole_run_rtf": whole}
                print(f"{'':20s} {ordering:12s} master's steps {m:5.1f}: overhead ×{m / (a + c):4.2f} "
                      f"({m - a - c:+5.1f}), {m - b:+5.1f} over its calls bare; whole run {whole:6.3f} s/s "
                      f"({1 / whole:5.1f}× real time)")
    out = Path("out")
    out.mkdir(exist_ok=True)
    (out / "cosim_bench.json").write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
