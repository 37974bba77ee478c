"""Rollback of the plant FMU holding the stepping plant (``--plant full``) is bit-exact: the
steps after setFMUstate equal those first taken from the saved state, in FMI 2.0 and 3.0, for
the robot alone and with the arm, also through a serialised state.

The stepping plant carries an acceleration map from step to step (the accelerations per unit
load, refreshed when the pose has moved): a state without it resumes with the map of the
latest pose and drifts off by ~1e-7 rad, which these tests catch."""

from __future__ import annotations

import pytest

from armrobot.fmu.builder import build_fmu

from .test_fmu import Instance

# states taken after 50 and 53 steps of 10 ms, each replayed up to step 153: two poses, as a state
# taken right where the map is refreshed resumes exactly even without it (the arm's at 50)
BEFORE, LATER, END = 50, 53, 153
OUTPUTS = ("robot.motor1.phi", "robot.motor1.w", "robot.motor2.phi", "robot.motor2.w")


@pytest.fixture(scope="module", params=[(fmi, model) for fmi in (2, 3) for model in ("kinarm-exo-4link",
                                                                                      "kinarm-exo-4link+arm")],
                ids=lambda p: f"fmi{p[0]}-{p[1]}")
def full_plant(request, tmp_path_factory):
    fmi, model = request.param
    out = tmp_path_factory.mktemp("rollback") / f"plant_fmi{fmi}.fmu"
    return build_fmu(model, out, fmi=fmi, plant="full")


def _steps(f: Instance, start: int, count: int, extra: tuple[str, ...] = ()) -> list[list[float]]:
    """`count` communication steps of 10 ms from step `start` with torques that change every step
    (each change moves the start accelerations through the acceleration map); the outputs after each."""
    out = []
    for k in range(start, start + count):
        t = k * 0.01
        f.set("robot.motor1.tau", 0.3 * (1.0 - 2.0 * ((k // 7) % 2)) + 0.05 * t)
        f.set("robot.motor2.tau", 0.1 * (1.0 - 2.0 * ((k // 5) % 2)))
        f.fmu.doStep(t, 0.01)
        out.append(list(f.get(*OUTPUTS, *extra)))
    return out


def test_rollback_of_the_full_plant_is_bit_exact(full_plant):
    f = Instance(full_plant)
    extra = ("arm.elbow_flexion.phi", "interaction.force.x") if "elbow_flexion" in str(f.vr) else ()
    calls = ((f.fmu.getFMUState, f.fmu.setFMUState, f.fmu.serializeFMUState, f.fmu.deserializeFMUState,
              f.fmu.freeFMUState) if f.fmi3 else
             (f.fmu.getFMUstate, f.fmu.setFMUstate, f.fmu.serializeFMUstate, f.fmu.deSerializeFMUstate,
              f.fmu.freeFMUstate))
    get, put, serialize, deserialize, free = calls
    try:
        _steps(f, 0, BEFORE)
        state = get()
        first = _steps(f, BEFORE, LATER - BEFORE, extra)
        later = get()
        first += _steps(f, LATER, END - LATER, extra)
        put(state)
        assert _steps(f, BEFORE, END - BEFORE, extra) == first  # exact, not close
        restored = deserialize(serialize(later))
        _steps(f, END, 10)  # further on first: the restored state must not depend on it
        put(restored)
        assert _steps(f, LATER, END - LATER, extra) == first[LATER - BEFORE:]
        for s in (state, later, restored):
            free(s)
    finally:
        f.close()
