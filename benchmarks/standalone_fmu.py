"""The standalone plant FMU's figures (`make bench`), in the repository's C importer
(tests/native/fmu_importer.c): no Python in the process.

* real-time factor at a 1 ms communication step, the motor torques set and every output read
  each step (with the arm: the interaction force and torque too), FMI 2.0 and 3.0: the robot
  alone (target >= 2000x) and with the passive arm (target >= 1000x); beside it, measured in
  the same run, the Python-hosted FMU of the same reduced plant in the same importer (the
  FMU the standalone one replaces) and the ratio of the two;
* instantiate + set parameters + initialise + terminate + free (target <= 5 ms);
* the FMU archive with the binaries of every platform (target <= 3 MB).

Medians of REPEAT runs (``BENCH_REPEAT``, default 9) of SPAN simulated seconds, each run a fresh
instance in one importer process; wall-clock figures, with the process's CPU time beside them
(which other work on a shared machine distorts less). JSON to out/bench_standalone.json.
"""

from __future__ import annotations

import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.c_importer drives the importer

from armrobot.fmu import platforms as P  # noqa: E402
from benchmarks.common import machine, verdict, write_results  # noqa: E402
from armrobot.fmu.builder import build_fmu  # noqa: E402
from tests import c_importer as C  # noqa: E402

REPEAT = int(os.environ.get("BENCH_REPEAT", 9))
SPAN = 10.0  # simulated s per timed run
H = 1e-3
MODELS = {"kinarm-exo-4link": "none", "kinarm-exo": "none", "kinarm-exo-4link+arm": "passive",
          "kinarm-exo+arm": "passive"}
TARGET_RTF = {"none": 2000.0, "passive": 1000.0}
TARGET_LIFECYCLE_MS = 5.0
TARGET_ARCHIVE_MB = 3.0


def _plan(fmu: C.Unpacked, **timing) -> C.Plan:
    inputs = {n: ("tri", 0.3 / (k + 1), 0.5 + 0.2 * k)
              for k, n in enumerate(v.name for v in fmu.md.modelVariables if v.causality == "input")}
    return C.Plan(inputs=inputs, steps=int(round(SPAN / H)) if "time_runs" in timing else 0, h=H, **timing)


def _medians(runs: list[tuple[float, float]]) -> tuple[float, float]:
    return statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs)


def steps(exe: Path, fmu: C.Unpacked, env: dict) -> dict:
    """Real-time factor (wall, CPU) and µs per step of REPEAT timed runs."""
    got = C.run(exe, P.HOST, fmu, _plan(fmu, time_runs=REPEAT), env=env, timeout=3600)
    wall, cpu = _medians(got.times["steps"])
    return {"rtf": SPAN / wall, "rtf_cpu": SPAN / cpu, "us_per_step": wall / (SPAN / H) * 1e6,
            "python_modules": len(got.python_modules)}


def lifecycle(exe: Path, fmu: C.Unpacked) -> dict:
    got = C.run(exe, P.HOST, fmu, _plan(fmu, lifecycle_runs=max(REPEAT, 20)), env={})
    wall, cpu = _medians(got.times["lifecycle"])
    return {"ms": wall * 1e3, "cpu_ms": cpu * 1e3}


def main() -> None:
    results = {"machine": machine(), "repeat": REPEAT, "span_s": SPAN}
    print(f"machine: {results['machine']}; medians of {REPEAT} runs of {SPAN:g} s at {H * 1e3:g} ms, "
          "in the C importer (no Python)")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        exe = C.build_importer(P.HOST, work)
        results["models"] = {}
        for model, arm in MODELS.items():
            robot = model.split("+")[0]
            row = results["models"][model] = {}
            for fmi in (2, 3):
                name = f"{robot.replace('-', '_')}_{arm}_{fmi}"
                path = build_fmu(robot, work / f"{name}.fmu", arm=arm, fmi=fmi, platforms="all", runtime="c")
                fmu = C.Unpacked(path, work / name)
                size = path.stat().st_size / 1e6
                r = row[f"fmi{fmi}"] = {"archive_mb": size, **steps(exe, fmu, env={}),
                                        "lifecycle": lifecycle(exe, fmu)}
                if fmi == 2:  # the FMU it replaces, same importer, same plan, measured right after
                    hosted = build_fmu(robot, work / f"{name}_hosted.fmu", arm=arm, fmi=2, platforms="host",
                                       runtime="python")
                    r["python_hosted"] = steps(exe, C.Unpacked(hosted, work / f"{name}_hosted"),
                                               env={"PATH": "/usr/bin:/bin"})
                target = TARGET_RTF[arm]
                print(f"{model:22s} FMI {fmi}: {r['rtf']:7.0f}x real time ({r['us_per_step']:6.2f} µs/step; CPU time "
                      f"{r['rtf_cpu']:7.0f}x), target {target:g}x {verdict(r['rtf'] >= target)}; instantiate..free "
                      f"{r['lifecycle']['ms']:6.3f} ms (target {TARGET_LIFECYCLE_MS:g}, "
                      f"{verdict(r['lifecycle']['ms'] <= TARGET_LIFECYCLE_MS)}); archive, all platforms "
                      f"{size:5.2f} MB (target {TARGET_ARCHIVE_MB:g}, {verdict(size <= TARGET_ARCHIVE_MB)})")
                if "python_hosted" in r:
                    h = r["python_hosted"]
                    print(f"{'':22s}        the Python-hosted FMU of the same plant: {h['rtf']:7.0f}x real time "
                          f"({h['us_per_step']:6.2f} µs/step); standalone / hosted speed {r['rtf'] / h['rtf']:5.1f}")
                if r["python_modules"]:
                    print(f"{'':22s}        WARNING: {r['python_modules']} Python libraries were mapped")
    write_results("bench_standalone.json", results)


if __name__ == "__main__":
    main()
