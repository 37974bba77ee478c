"""The master's schedule against a hand-written loop over fmpy's public API (an independent
route): plant FMU at the master step, the pd FMU at twice it, Gauss–Seidel and Jacobi,
FMI 2.0 and 3.0, connections in the system's order and reversed — every recorded column
bit for bit."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from armrobot.controllers.pd import PD
from armrobot.controllers.table import minimum_jerk_reference
from armrobot.cosim.master import simulate
from armrobot.cosim.system import FMU, ComponentSpec, System
from armrobot.cosim.wiring import wire_by_name
from armrobot.fmu.builder import build_fmu
from armrobot.fmu.controllers import build_controller_fmu

H, STEPS, EVERY = 0.001, 60, 2  # master step (s), steps, the pd FMU's step in master steps
REFERENCE = minimum_jerk_reference((0.0, math.pi / 2), (0.3, 1.2), duration=0.3)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("schedule")
    return {fmi: (build_fmu("kinarm-exo-4link", folder / f"plant{fmi}.fmu", fmi=fmi),
                  build_controller_fmu(PD(REFERENCE), folder / f"pd{fmi}.fmu", fmi)) for fmi in (2, 3)}


class Slave:
    """An FMU through fmpy's public calls, by variable name (Real / Float64 only)."""

    def __init__(self, path, name):
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.refs = {v.name: v.valueReference for v in self.md.modelVariables}
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.folder = extract(str(path))
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.fmu = cls(guid=self.md.guid, unzipDirectory=self.folder,
                       modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, names):
        refs = [self.refs[n] for n in names]
        return dict(zip(names, self.fmu.getFloat64(refs) if self.fmi3 else self.fmu.getReal(refs)))

    def set(self, values):
        refs, numbers = [self.refs[n] for n in values], list(values.values())
        (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(refs, numbers)

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def by_hand(plant_path, pd_path, connections, ordering):
    """The documented schedule written out: initial exchange (plant outputs, then the pd's
    direct feedthrough), then per master step the due components step from their last
    time, their outputs passed on after each step (Gauss–Seidel) or after all (Jacobi)."""
    slaves = {"plant": Slave(plant_path, "plant"), "pd": Slave(pd_path, "pd")}
    every = {"plant": 1, "pd": EVERY}
    held = {}  # (component, output) -> the value last read

    def read(name):
        held.update({(name, o): x for o, x in slaves[name].get(slaves[name].outputs).items()})

    def push(name):
        for destination in slaves:
            values = {c.end[1]: held[c.start] for c in connections if c.start[0] == name and c.end[0] == destination}
            if values:
                slaves[destination].set(values)

    try:
        for name in ("plant", "pd"):  # the pd's torques depend on the plant's angles directly
            read(name)
            push(name)
        columns = [(n, o) for n, s in slaves.items() for o in s.outputs]
        rows = [[held[c] for c in columns]]
        last = {n: 0.0 for n in slaves}
        for k in range(STEPS):
            due = [n for n in slaves if (k + 1) % every[n] == 0]
            for n in due:
                slaves[n].fmu.doStep(last[n], every[n] * H)
                last[n] = (k + 1) * H
                if ordering == "gauss-seidel":
                    read(n)
                    push(n)
            if ordering == "jacobi":
                for n in due:
                    read(n)
                for n in due:
                    push(n)
            rows.append([held[c] for c in columns])
    finally:
        for s in slaves.values():
            s.close()
    return [f"{n}.{o}" for n, o in columns], np.array(rows)


@pytest.mark.parametrize("fmi, ordering, reverse", [(2, "jacobi", False), (2, "gauss-seidel", True),
                                                    (3, "jacobi", True), (3, "gauss-seidel", False)])
def test_a_multi_rate_run_records_what_a_hand_written_loop_gives(fmus, fmi, ordering, reverse):
    plant, pd = fmus[fmi]
    specs = [ComponentSpec("plant", str(plant), FMU), ComponentSpec("pd", str(pd), FMU, step_size=EVERY * H)]
    connections = wire_by_name(specs)
    if reverse:  # a destination's inputs then lie out of order among the source's values
        connections = connections[::-1]
    result = simulate(System("s", specs, connections), STEPS * H, H, ordering)
    names, expected = by_hand(plant, pd, connections, ordering)
    assert sorted(result.names) == sorted(names)
    for k, name in enumerate(names):
        assert np.array_equal(result.column(name), expected[:, k]), name
    tau = result.column("pd.robot.motor1.tau")
    assert np.array_equal(tau[1::2], tau[0:-1:2]) and not np.array_equal(tau[2::2], tau[1::2])  # held between steps
    assert np.ptp(result.column("plant.robot.motor1.phi")) > 0  # it moved


def test_a_second_simulate_of_a_run_frees_the_first_instance_and_gives_the_same_values(fmus):
    from armrobot.cosim.master import Run

    plant, pd = fmus[2]
    specs = [ComponentSpec("plant", str(plant), FMU), ComponentSpec("pd", str(pd), FMU)]
    run = Run(System("s", specs, wire_by_name(specs)))
    try:
        first = run.simulate(0.02, H)
        folder = run.components["plant"]._unzipped
        second = run.simulate(0.02, H)
        assert not Path(folder).exists()  # it was left behind, with an instance never freed
        assert np.array_equal(first.values, second.values) and first.names == second.names
    finally:
        run.close()
