"""Run the plant FMU in a second FMI importer: libcosim (Open Simulation Platform), via
libcosimpy (installed with armrobot's test extras: pip install libcosimpy).

    .venv/bin/armrobot build-fmu --model kinarm-exo-4link --fmi 2 --out KinarmPlant.fmu
    .venv/bin/python examples/fmu_with_libcosim.py KinarmPlant.fmu

libcosim steps the FMU every 10 ms; a constant 0.2 N·m on motor 1 swings the upper arm
while motor 2 is free. Prints the motor angles every 0.1 s.
"""

import math
import sys

from libcosimpy.CosimExecution import CosimExecution
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
from libcosimpy.CosimManipulator import CosimManipulator
from libcosimpy.CosimObserver import CosimObserver
from libcosimpy.CosimSlave import CosimLocalSlave


def main(path: str, stop: float = 1.0, h: float = 0.01) -> None:
    log_output_level(CosimLogLevel.WARNING)  # libcosim's own debug chatter off
    execution = CosimExecution.from_step_size(step_size=int(round(h * 1e9)))  # ns
    plant = execution.add_local_slave(local_slave=CosimLocalSlave(fmu_path=path, instance_name="plant"))
    manipulator, observer = CosimManipulator.create_override(), CosimObserver.create_last_value()
    execution.add_manipulator(manipulator=manipulator)
    execution.add_observer(observer=observer)
    vr = {(v.name.decode() if isinstance(v.name, bytes) else v.name): v.reference
          for v in execution.slave_variables(slave_index=plant)}
    manipulator.slave_real_values(slave_index=plant, variable_references=[vr["robot.motor1.tau"]], values=[0.2])
    angles = [vr["robot.motor1.phi"], vr["robot.motor2.phi"]]
    for k in range(1, int(round(stop / h)) + 1):
        execution.step()
        if k % 10 == 0:
            phi1, phi2 = observer.last_real_values(slave_index=plant, variable_references=angles)
            print(f"t = {k * h:.2f} s: L1Ang {math.degrees(phi1):7.2f}°, L2Ang {math.degrees(phi2):7.2f}°")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "KinarmPlant.fmu")
