"""Memory: a plant built and dropped leaves nothing behind (batch replays build one plant, or
one FMU instance, per trial; a test bench instantiates for hours).

The leak these tests guard against: in Exudyn 1.13 an item holding a symbolic user function
(the stepping plant's passive moments and friction) kept its whole system alive after the
last Python reference to it went (~140 KB a passive-arm FMU instance). Oracles: weak
references (the objects are gone or not) and tracemalloc's count of blocks allocated by
Exudyn's Python code, never time or RSS.
"""

from __future__ import annotations

import gc
import tracemalloc
import weakref
from dataclasses import replace

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import armrobot.plant.stepping as stepping
from armrobot.fmu.builder import build_fmu
from armrobot.models import model
from armrobot.models.forces import JointFriction
from armrobot.plant.assembly import loop_constraints
from armrobot.plant.reduced import derive
from armrobot.plant.reduced_plant import ReducedPlant, ReducedStepper
from armrobot.plant.system import Plant

PASSIVE = "kinarm-exo-4link+arm"


@pytest.fixture
def symbolic_functions(monkeypatch) -> list[weakref.ref]:
    """Weak references to every symbolic user function the stepping plants create."""
    made: list[weakref.ref] = []
    create = stepping.CreateSymbolicUserFunction

    def recording(*args, **kwargs):
        function = create(*args, **kwargs)
        made.append(weakref.ref(function))
        return function

    monkeypatch.setattr(stepping, "CreateSymbolicUserFunction", recording)
    return made


def _cycle(description) -> list[weakref.ref]:
    """What an FMU instance does with its plant, in process: build, assemble, step the reduced
    plant, evaluate the weld wrench on the stepping plant's system; weak references to each object."""
    plant = Plant(description)
    loops = loop_constraints(plant)
    fast = ReducedStepper(ReducedPlant(derive(description)[0], plant))
    q = plant.default_coordinates()
    fast.set_state(q, np.zeros(plant.n))
    fast.advance(0.005)
    fast.weld_wrench("interaction")
    evaluator = fast._evaluator()
    return [weakref.ref(x) for x in (plant, loops, loops.system, fast, evaluator, evaluator.mbs, loops.system.mbs)]


def test_a_dropped_plant_frees_its_exudyn_systems_and_symbolic_functions(symbolic_functions):
    description = model(PASSIVE, passive_moments=True)
    assert description.passive_moments  # the elements with symbolic user functions
    alive = _cycle(description)
    gc.collect()
    assert len(symbolic_functions) == 2 * len(description.passive_moments)  # the loops' system and the evaluator's
    assert [r for r in alive if r() is not None] == []
    assert [r for r in symbolic_functions if r() is not None] == []


def test_friction_elements_are_freed_too(symbolic_functions):
    robot = model("kinarm-exo-4link")
    description = replace(robot, frictions=tuple(JointFriction(f"{a.name}_friction", a.coordinate, 0.03, 0.06)
                                                 for a in robot.actuators))
    fast = stepping.SteppingPlant(Plant(description))
    fast.set_friction(description.frictions[0].name, 0.1, 0.2)  # retuned in place, still the same elements
    del fast
    gc.collect()
    assert symbolic_functions and [r for r in symbolic_functions if r() is not None] == []


def _exudyn_blocks(snapshot: tracemalloc.Snapshot) -> int:
    """Memory blocks allocated by Exudyn's Python code (its symbolic functions' arguments among them)."""
    return sum(s.count for s in snapshot.statistics("filename") if "/exudyn/" in s.traceback[0].filename)


def _fmu_cycle(unzipped: str, md) -> None:
    """One instance: instantiate, initialise, one step, the weld wrench read, terminate, free."""
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="plant")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(0.0, 1e-3)
    fmu.getReal([v.valueReference for v in md.modelVariables if v.name.startswith("interaction.")])
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("plant", ["reduced", "full"])
def test_passive_arm_fmu_instances_leave_no_exudyn_objects(tmp_path, plant):
    path = build_fmu("kinarm-exo-4link", tmp_path / "plant.fmu", arm="passive", plant=plant)
    md, unzipped = read_model_description(path), extract(path)
    _fmu_cycle(unzipped, md)  # imports and first-use caches
    gc.collect()
    tracemalloc.start()
    try:
        before = _exudyn_blocks(tracemalloc.take_snapshot())
        for _ in range(4):
            _fmu_cycle(unzipped, md)
            gc.collect()
        grown = _exudyn_blocks(tracemalloc.take_snapshot()) - before
    finally:
        tracemalloc.stop()
    # before the fix: ~100 blocks a cycle (6 passive moments × 2 systems × their arguments)
    assert grown < 20, f"{grown} blocks allocated by Exudyn's Python code survived 4 instances"
