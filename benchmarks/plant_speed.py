"""Benchmark: build, assembly, mixed and forward dynamics of every bundled model.

Prints wall-clock figures (s) and the peak resident memory of this process;
run with `.venv/bin/python benchmarks/plant_speed.py`.
"""

from __future__ import annotations

import platform
import resource
import time

import numpy as np

from armrobot.data.reach import kinarm_reach
from armrobot.models import library
from armrobot.plant.replay import initial_state, motion_from_torques, motor_torques, trial_start
from armrobot.plant.system import Plant


def main() -> None:
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()} {platform.release()}, "
          f"python {platform.python_version()}")
    reach = kinarm_reach()
    t = reach["time"]
    angles = {k: reach[f"Right_{k}"] for k in ("L1Ang", "L2Ang")}
    for name in library.names():
        t0 = time.perf_counter()
        plant = Plant(library.model(name))
        t1 = time.perf_counter()
        _, torques = motor_torques(plant, t, angles)
        t2 = time.perf_counter()
        start = initial_state(plant, *trial_start(t, angles, None))
        _, out = motion_from_torques(plant, t, {a.name: torques[a.name] for a in plant.description.actuators}, start)
        t3 = time.perf_counter()
        rmse = max(np.degrees(np.sqrt(np.mean((out[k] - angles[k]) ** 2))) for k in angles)
        print(f"{name:18s} coordinates {plant.n:3d}  build {t1 - t0:6.3f} s  mixed (1 s at 1 kHz) {t2 - t1:6.2f} s  "
              f"forward (1 s, 1 ms steps) {t3 - t2:6.2f} s  round-trip RMSE {rmse:.1e} deg")
    print(f"peak resident memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
