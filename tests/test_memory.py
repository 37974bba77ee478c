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


def _heap_in_use() -> int | None:
    """Bytes the C allocator (glibc's mallinfo2) has handed out and not got back, after a collection;
    None where there is no mallinfo2. Not the resident size: freed memory counts as freed at once."""
    import ctypes
    import ctypes.util

    class MallInfo2(ctypes.Structure):
        _fields_ = [(n, ctypes.c_size_t) for n in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks",
                                                    "fsmblks", "uordblks", "fordblks", "keepcost")]

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c"))
        libc.mallinfo2.restype = MallInfo2
    except (OSError, AttributeError, TypeError):
        return None
    gc.collect()
    info = libc.mallinfo2()
    return info.uordblks + info.hblkhd


def test_the_native_kernel_frees_every_plant_and_a_long_run_allocates_nothing(monkeypatch):
    """The in-process C plant (plant/native/reduced.c): 200 plants built and dropped free their 200
    handles, and the heap ends where it began; 200 forward runs of 2000 steps (400 000 RK4 steps in
    C, the arm's wrench model loaded) leave it where it was. An instance holds ~13 kB: a lost one
    per cycle would add 2.5 MB, its smallest array (~500 bytes) 100 kB, a byte lost per step 400 kB."""
    import armrobot
    from armrobot.plant import c_plant
    from armrobot.plant.reduced_plant import reduced_forward, use
    from armrobot.plant.replay import initial_state

    lib = c_plant.library()
    assert lib is not None
    plant = Plant(model(PASSIVE))
    use(plant)
    freed, free = [], lib.reduced_free
    monkeypatch.setattr(lib, "reduced_free", lambda handle: (freed.append(handle), free(handle)))
    c_plant.CPlant(ReducedStepper(plant.reduced), lib)  # first-use caches
    gc.collect()
    freed.clear()
    start = _heap_in_use()
    if start is None:
        pytest.skip("no glibc mallinfo2 to read the C heap with")
    made = []
    for _ in range(200):
        made.append(c_plant.CPlant(ReducedStepper(plant.reduced), lib)._handle)  # dropped at once
    grown = _heap_in_use() - start
    assert freed == made  # each handle freed as its plant went
    # measured 1.5 to 2.5 kB (Python's own caches); a lost block of 160 bytes a plant would show
    assert grown < 32 * 1024, f"{grown} bytes still allocated after 200 C plants were dropped"

    t = np.linspace(0.0, 2.0, 2001)
    angles = {"L1Ang": 0.2 + 0.3 * np.sin(2.0 * t), "L2Ang": 1.6 + 0.35 * np.sin(1.4 * t + 0.3)}
    torques = armrobot.inverse(plant, t, angles)
    loads = {f"robot.motor{k}": torques[f"motor{k}_torque"] for k in (1, 2)}
    q0, v0 = initial_state(plant, {k: v[0] for k, v in angles.items()}, {"L1Ang": 0.6, "L2Ang": 0.49 * np.cos(0.3)})
    first = reduced_forward(plant.reduced, t, loads, q0, v0, 1e-3)
    start = _heap_in_use()
    same = 0
    for _ in range(200):
        same += np.array_equal(reduced_forward(plant.reduced, t, loads, q0, v0, 1e-3).q, first.q)
    grown = _heap_in_use() - start
    assert same == 200 and np.ptp(first.q[:, plant.index["robot.shoulder"]]) > 0.5
    assert grown < 32 * 1024, f"{grown} bytes still allocated after 400 000 steps in C"  # measured 0 B
