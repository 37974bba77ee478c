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
from operator import itemgetter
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
    """µs per step of the master's own FMU calls (armrobot.cosim.components: per FMU one
    doStep, one read of every output, one write of its inputs) passing the same values in a
    hand-written Gauss–Seidel loop: the floor of the master's steps; what the master adds
    beyond it is its own Python."""
    runs = []
    for _ in range(REPEAT):
        p, c = (load(ComponentSpec(n, str(f), FMU)) for n, f in (("plant", plant), ("pd", controller)))
        try:
            for x in (p, c):
                x.start(0.0)
            p_out, c_out = sorted(p.outputs()), sorted(c.outputs())
            p_values, c_values = (c_double * len(p_out))(), (c_double * len(c_out))()
            p_in, c_in = (c_double * len(p.inputs()))(), (c_double * len(c.inputs()))()
            p_read, c_read = p.reader(p_out, p_values), c.reader(c_out, c_values)
            p_write, c_write = p.writer(p.inputs(), p_in), c.writer(c.inputs(), c_in)
            to_c = itemgetter(*[p_out.index(n) for n in c.inputs()])  # the pd's angles and rates
            to_p = itemgetter(*[c_out.index(n) for n in p.inputs()])  # the plant's torques
            p_read()
            c_in[:] = to_c(p_values)
            c_write()
            c_read()
            p_in[:] = to_p(c_values)
            p_write()
            t0 = time.perf_counter()
            for k in range(STEPS):
                p.do_step(k * H, H)
                p_read()
                c_in[:] = to_c(p_values)
                c_write()
                c.do_step(k * H, H)
                c_read()
                p_in[:] = to_p(c_values)
                p_write()
            runs.append((time.perf_counter() - t0) / STEPS * 1e6)
        finally:
            p.close()
            c.close()
    return statistics.median(runs)


def through_master(plant: Path, controller: Path, ordering: str) -> dict[str, float]:
    """Plant + controller FMU in the master: µs per step of its steps, wall s per simulated
    s of the whole run, and ms of the run's start (instantiation, initial exchange) and of
    the rest (reading the FMUs' descriptions, freeing them, removing their extracted files)."""
    specs = [ComponentSpec("plant", str(plant), FMU), ComponentSpec("pd", str(controller), FMU)]
    system = System("bench", specs, wire_by_name(specs))
    runs = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        run = Run(system)
        try:
            run.simulate(SPAN, H, ordering)
        finally:
            run.close()
        whole = time.perf_counter() - t0
        runs.append({"master_steps_us": run.wall["steps"] / STEPS * 1e6, "whole_run_rtf": whole / SPAN,
                     "start_ms": run.wall["start"] * 1e3, "rest_ms": (whole - sum(run.wall.values())) * 1e3})
    return {key: statistics.median(r[key] for r in runs) for key in runs[0]}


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
                f = through_master(plant, controller, ordering)
                m, whole = f["master_steps_us"], f["whole_run_rtf"]
                figures[name][ordering] = {**f, "overhead": m / (a + c), "added_us": m - a - c}
                print(f"{'':20s} {ordering:12s} master's steps {m:5.1f}: overhead ×{m / (a + c):4.2f} "
                      f"({m - a - c:+5.1f}), {m - b:+5.1f} over its calls bare; whole run {whole:6.3f} s/s "
                      f"({1 / whole:5.1f}× real time; start {f['start_ms']:4.0f} ms, description + freeing "
                      f"{f['rest_ms']:4.0f} ms)")
    out = Path("out")
    out.mkdir(exist_ok=True)
    (out / "cosim_bench.json").write_text(json.dumps(figures, indent=1) + "\n")


if __name__ == "__main__":
    main()
