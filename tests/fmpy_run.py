"""One run of a co-simulation FMU in fmpy, needing nothing but fmpy and the standard library:
the test venv calls :func:`run` in process (the reference of tests/test_standalone_importers.py),
and a fresh venv holding fmpy alone runs this file as a script.

    python fmpy_run.py FMU EXPERIMENT.json   ->   prints {"rows": [[hex, ...], ...], "modules": [...]}

The experiment (tests/standalone_fmus.py writes it): ``step`` (s), ``steps``, ``parameters``
(name -> number or boolean), ``inputs`` (names), ``table`` (one row of input values per step,
float.hex), ``outputs`` (names), ``clock`` (:data:`CLOCKS`: how the communication points are
computed, as fmpy, OMSimulator or libcosim do). Each step sets the row's inputs, steps and reads
every output; the values come back as float.hex, exact. As a script it also prints the files
the process mapped while the FMU ran (``/proc/self/maps``), e.g. a libpython the FMU loaded.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile


# (t_k, h_k) of step k at communication step h: k h and h (fmpy); t_k + h - t_k with t_k summed
# (OMSimulator's fixed-step master); differences of integer nanoseconds (libcosim)
CLOCKS = ("multiples", "accumulated", "nanoseconds")


def communication_points(h: float, steps: int, clock: str = "multiples"):
    t, ns = 0.0, round(h * 1e9)
    for k in range(steps):
        if clock == "multiples":
            yield k * h, h
        elif clock == "accumulated":
            step = (t + h) - t
            yield t, step
            t += step
        elif clock == "nanoseconds":
            yield k * ns / 1e9, (k + 1) * ns / 1e9 - k * ns / 1e9
        else:
            raise ValueError(f"clock {clock!r} is not one of {CLOCKS}")


def initialised(fmu: str, name: str, parameters: dict | None = None, folder: str | None = None):
    """(slave, value references by name, FMI 3?) of `fmu`, unpacked in `folder` (None: unpacked here
    into a new temporary folder), instantiated and initialised at t = 0 with `parameters` (name ->
    number or boolean) set in Initialization Mode."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmi3 = md.fmiVersion.startswith("3")
    folder = folder or extract(fmu)
    slave = (FMU3Slave if fmi3 else FMU2Slave)(guid=md.guid, unzipDirectory=folder,
                                              modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    try:
        if fmi3:
            slave.enterInitializationMode(startTime=0.0)
        else:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
        for key, value in (parameters or {}).items():
            if isinstance(value, bool):
                slave.setBoolean([vr[key]], [value])
            else:
                (slave.setFloat64 if fmi3 else slave.setReal)([vr[key]], [value])
        slave.exitInitializationMode()
    except Exception:
        slave.freeInstance()
        raise
    return slave, vr, fmi3


def run(fmu: str, experiment: dict, while_loaded=None) -> list[list[float]]:
    """The rows of outputs of `experiment`; `while_loaded()` is called after the last step, the FMU
    still loaded."""
    from fmpy import extract

    folder = extract(fmu, unzipdir=tempfile.mkdtemp())
    try:
        slave, vr, fmi3 = initialised(fmu, "plant", experiment["parameters"], folder)
        set_real = slave.setFloat64 if fmi3 else slave.setReal
        get_real = slave.getFloat64 if fmi3 else slave.getReal
        try:
            inputs = [vr[n] for n in experiment["inputs"]]
            outputs = [vr[n] for n in experiment["outputs"]]
            rows = []
            points = communication_points(experiment["step"], len(experiment["table"]),
                                          experiment.get("clock", "multiples"))
            for row, (t, h) in zip(experiment["table"], points):
                set_real(inputs, [float.fromhex(x) for x in row])
                slave.doStep(t, h)
                rows.append(list(get_real(outputs)))
            if while_loaded:
                while_loaded()
            slave.terminate()
        finally:
            slave.freeInstance()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return rows


def mapped_files() -> set[str]:
    with open("/proc/self/maps") as f:
        return {line.split(None, 5)[5].strip() for line in f if len(line.split(None, 5)) == 6}


if __name__ == "__main__":
    import fmpy  # noqa: F401  (what fmpy maps itself is not the FMU's)

    before, loaded = mapped_files(), set()
    rows = run(sys.argv[1], json.loads(open(sys.argv[2]).read()), lambda: loaded.update(mapped_files()))
    print(json.dumps({"rows": [[x.hex() for x in r] for r in rows], "modules": sorted(sys.modules),
                      "mapped_while_running": sorted(loaded - before)}))
