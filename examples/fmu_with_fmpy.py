"""Drive the plant FMU from fmpy with a Python PD controller, step by step.

    .venv/bin/armrobot build-fmu --model kinarm-exo --arm passive --fmi 2 --out KinarmPlant.fmu
    .venv/bin/python examples/fmu_with_fmpy.py KinarmPlant.fmu

The controller moves motor 1 (the upper arm) to 20° and motor 2 (the forearm's global
angle) to 120°, i.e. the elbow to 100°; it reads and writes FMU variables by name only.
"""

import math
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def main(path: str, stop: float = 1.0, h: float = 0.002) -> None:
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    goal = {"robot.motor1": math.radians(20.0), "robot.motor2": math.radians(120.0)}
    t = 0.0
    while t < stop - 1e-12:
        names = [f"{m}.{x}" for m in goal for x in ("phi", "w")]
        now = dict(zip(names, fmu.getReal([vr[n] for n in names])))
        for m, target in goal.items():  # PD control, torques in N·m
            fmu.setReal([vr[f"{m}.tau"]], [20.0 * (target - now[f"{m}.phi"]) - 2.0 * now[f"{m}.w"]])
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
    out = ["robot.shoulder.phi", "robot.elbow.phi", "robot.hand.x", "robot.hand.y"]
    values = dict(zip(out, fmu.getReal([vr[n] for n in out])))
    print(f"t = {t:.3f} s: shoulder {math.degrees(values[out[0]]):.2f}°, elbow {math.degrees(values[out[1]]):.2f}°, "
          f"hand at ({values[out[2]]:.3f}, {values[out[3]]:.3f}) m")
    fmu.terminate()
    fmu.freeInstance()


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "KinarmPlant.fmu")
