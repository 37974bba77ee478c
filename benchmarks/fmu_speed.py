"""Benchmark: the plant FMUs in fmpy — build, instantiate + initialise, stepping.

For each robot and arm option (FMI 2.0): 1 s of simulated time with 10 ms
communication steps (1 ms internal steps), a sinusoidal torque on both motors.
Prints wall-clock figures, the real-time factor and the resident memory an instance
adds; run with `.venv/bin/python benchmarks/fmu_speed.py`.
"""

from __future__ import annotations

import math
import platform
import resource
import tempfile
import time
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from armrobot.fmu.builder import build_fmu
from armrobot.models import library


def _rss_mib() -> float:
    return int(Path("/proc/self/statm").read_text().split()[1]) * resource.getpagesize() / 2**20


def main(stop: float = 1.0, h: float = 0.01) -> None:
    print(f"machine: {platform.processor() or platform.machine()}, {platform.system()} {platform.release()}, "
          f"python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        for robot in library.ROBOTS:
            for arm in ("none", "passive"):
                t0 = time.perf_counter()
                path = build_fmu(robot, Path(tmp) / f"{robot}_{arm}.fmu", arm=arm)
                t1 = time.perf_counter()
                md = read_model_description(path)
                vr = {v.name: v.valueReference for v in md.modelVariables}
                rss = _rss_mib()
                fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path),
                                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
                fmu.instantiate()
                fmu.setupExperiment(startTime=0.0)
                fmu.enterInitializationMode()
                fmu.exitInitializationMode()
                t2 = time.perf_counter()
                steps = int(round(stop / h))
                for k in range(steps):
                    fmu.setReal([vr["robot.motor1.tau"], vr["robot.motor2.tau"]],
                                [0.3 * math.sin(2 * math.pi * k * h), 0.1 * math.cos(2 * math.pi * k * h)])
                    fmu.doStep(k * h, h)
                    fmu.getReal([vr["robot.motor1.phi"], vr["robot.motor2.phi"]])
                t3 = time.perf_counter()
                grown = _rss_mib() - rss
                fmu.terminate()
                fmu.freeInstance()
                print(f"{robot:17s} arm {arm:8s} build {t1 - t0:5.2f} s  instantiate+initialise {t2 - t1:5.2f} s  "
                      f"{steps} doSteps {t3 - t2:5.2f} s ({(t3 - t2) / steps * 1e3:5.1f} ms each, "
                      f"real-time factor {(t3 - t2) / stop:4.2f})  instance +{grown:.0f} MiB")
    print(f"peak resident memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
