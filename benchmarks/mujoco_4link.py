"""MuJoCo beside armrobot on the Kinarm 4-link at a 1 ms step (`make bench`; issue 18's MuJoCo target).

The same motion in both: a smooth 3 s reach (three minimum-jerk moves, shoulder 0 → 30 → 10 → 0
deg, elbow 90 → 65 → 120 → 90 deg) whose motor torques come from armrobot's inverse dynamics
(``armrobot.inverse``), applied open loop from the same assembled start state, linear between
their 1 kHz samples. Printed, measured side by side in one run (medians of BENCH_REPEAT
interleaved repeats, the machine named):

* the reference: armrobot's reduced plant at a 10 µs RK4 step, checked converged (against 5 µs)
  and against the full Exudyn closed chain at a 20 µs step (they must agree within 1e-8 rad);
* armrobot at 1 ms: the C stepper's time per step and the public ``armrobot.forward``'s time per
  simulated second, and the max motor angle error (L1Ang, L2Ang, rad) against the reference;
* MuJoCo (MJCF generated from the same description, :mod:`armrobot.export.mujoco`; RK4 at 1 ms, the loop an
  equality ``connect``): its defaults, then a sweep of the connect's time constant for the most
  accurate stable setting, with the load held over each step at its mid-step value (MuJoCo holds
  ``ctrl`` over a step) and applied exactly (an integrator actuator: ``ctrl`` = the load's rate);
  time per step of ``mujoco.mj_step`` in a Python loop and of ``mujoco.rollout`` (its C loop);
* the ratios, and whether the issue's goal (≥ 10× faster at ≥ 100× smaller error) is met.

JSON to out/bench_mujoco.json (outside git). ``--quick``: one repeat, no full-plant cross-check.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import mujoco
import mujoco.rollout
import numpy as np

from armrobot.export.mujoco import Solver, mjcf

import armrobot
from armrobot.data.reach import minimum_jerk
from armrobot.plant import channels
from armrobot.plant.dynamics import forward_dynamics
from armrobot.plant.reduced_plant import _reduced_series, reduced_forward, use
from armrobot.plant.replay import ANGLE_OUTPUTS, initial_state
from armrobot.plant.system import Plant

MODEL = "kinarm-exo-4link"
H = 1e-3
REFERENCE_STEP, CONVERGED_STEP, FULL_STEP = 1e-5, 5e-6, 2e-5
FULL_AGREEMENT = 1e-8  # rad: the reduced reference against the full closed chain
REPEAT = int(os.environ.get("BENCH_REPEAT", 5))
# shoulder, elbow (deg) of the reach's via points, one minimum-jerk move of 1 s between each two
VIA_DEG = ((0.0, 90.0), (30.0, 65.0), (10.0, 120.0), (0.0, 90.0))
# the most accurate connect that RK4 at 1 ms keeps stable (the sweep in main() finds it again):
# impedance at MuJoCo's cap (mjMAXIMP 0.9999), time constant 0.4 ms, critically damped; refsafe
# off, else MuJoCo raises the time constant to 2 steps
STIFF = Solver(solref=(4e-4, 1.0), solimp=(0.9999, 0.9999, 0.001, 0.5, 2.0), refsafe=False)
SWEEP_TIMECONST = (2e-3, 1e-3, 7e-4, 5e-4, 4e-4, 3e-4)


@dataclass
class Case:
    """One open-loop motion: the plant, torque samples (Kinarm channels, N·m) and the start."""

    plant: Plant
    times: np.ndarray
    torques: dict[str, np.ndarray]  # motor1, motor2 (armrobot.forward's convention "kinarm")
    start: tuple[dict[str, float], dict[str, float]]  # L1Ang, L2Ang (rad) and rates (rad/s)

    @cached_property
    def loads(self) -> dict[str, np.ndarray]:
        """Generalised actuator loads (N·m) by actuator name (what the plants and MuJoCo's motors take)."""
        return channels.loads_from_channel_torques(self.plant.description, self.torques)

    @cached_property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """The assembled full start state (q, q') in the plant's coordinates."""
        return initial_state(self.plant, *self.start)

    def angles(self, values: dict[str, np.ndarray]) -> np.ndarray:
        """L1Ang, L2Ang (rad), shape (samples, 2), of coordinate values by name."""
        out = channels.angles(self.plant.description, values, list(ANGLE_OUTPUTS))
        return np.column_stack([out[k] for k in ANGLE_OUTPUTS])

    def motion_angles(self, q: np.ndarray) -> np.ndarray:
        """L1Ang, L2Ang (rad) of full coordinates q (samples × plant.n)."""
        return self.angles({n: q[:, i] for i, n in enumerate(self.plant.names)})


def reach_case(span: float = 3.0, rate_hz: float = 1000.0, desc=None) -> Case:
    """The reach through :data:`VIA_DEG` (the first `span` s of it) and its inverse-dynamics torques."""
    desc = desc or armrobot.model(MODEL)
    plant = Plant(desc)
    via = np.radians(VIA_DEG)
    parts = [minimum_jerk(via[k], via[k + 1], 1.0, rate_hz) for k in range(len(via) - 1)]
    t = np.concatenate([p[0][1 if k else 0:] + k for k, p in enumerate(parts)])
    q, v, a = (np.vstack([p[i][1 if k else 0:] for k, p in enumerate(parts)]) for i in (1, 2, 3))
    keep = t <= span + 1e-12
    t, q, v, a = t[keep], q[keep], v[keep], a[keep]

    def kinarm(x: np.ndarray) -> dict[str, np.ndarray]:  # shoulder, elbow -> L1Ang, L2Ang = shoulder + elbow
        return {"L1Ang": x[:, 0], "L2Ang": x[:, 0] + x[:, 1]}

    torques = armrobot.inverse(plant, t, kinarm(q), kinarm(v), kinarm(a))
    start = ({k: float(x[0]) for k, x in kinarm(q).items()}, {k: float(x[0]) for k, x in kinarm(v).items()})
    return Case(plant, t, {k: torques[f"{k}_torque"] for k in ("motor1", "motor2")}, start)


def armrobot_angles(case: Case, step: float, plant: str = "reduced") -> np.ndarray:
    """L1Ang, L2Ang (rad) at the samples: armrobot's reduced plant (RK4 in C) or the full Exudyn plant at `step` (s)."""
    use(case.plant, plant)
    try:
        q0, v0 = case.state
        if plant == "reduced":
            motion = reduced_forward(case.plant.reduced, case.times, case.loads, q0, v0, step)
        else:
            motion = forward_dynamics(case.plant, case.times, case.loads, q0, v0, step)
    finally:
        use(case.plant, None)
    return case.motion_angles(motion.q)


class MujocoRun:
    """The case's MJCF in MuJoCo: state from armrobot's coordinates, controls for steps of the model's timestep."""

    def __init__(self, case: Case, solver: Solver = STIFF, ramp: bool = True, desc=None):
        self.case, self.ramp = case, ramp
        self.model = mujoco.MjModel.from_xml_string(mjcf(desc or case.plant.description, solver, ramp))
        self.data = mujoco.MjData(self.model)
        self.h = float(self.model.opt.timestep)
        self.joints = [self.model.joint(j).name for j in range(self.model.njnt)]
        self.qpos = np.array([self.model.jnt_qposadr[j] for j in range(self.model.njnt)])
        self.qvel = np.array([self.model.jnt_dofadr[j] for j in range(self.model.njnt)])
        names = [self.model.actuator(k).name for k in range(self.model.nu)]
        grid = case.times[0] + self.h * np.arange(int(round((case.times[-1] - case.times[0]) / self.h)) + 1)
        loads = case.loads
        U = np.column_stack([np.interp(grid, case.times, loads[n]) for n in names])
        # ramp: the activation is the load, ctrl its rate over each step; else the load at mid-step, held
        self.first = U[0]
        self.controls = np.diff(U, axis=0) / self.h if ramp else 0.5 * (U[:-1] + U[1:])
        self.steps = len(self.controls)

    def reset(self) -> None:
        """The case's start state (and, with ramps, the first load as the activation)."""
        mujoco.mj_resetData(self.model, self.data)
        q0, v0 = self.case.state
        index = self.case.plant.index
        self.data.qpos[self.qpos] = [q0[index[n]] for n in self.joints]
        self.data.qvel[self.qvel] = [v0[index[n]] for n in self.joints]
        if self.ramp:
            self.data.act[:] = self.first
        mujoco.mj_forward(self.model, self.data)

    def run(self) -> np.ndarray:
        """qpos after every step (steps+1 × nq), stepping with mj_step (NaN where MuJoCo found the state diverged
        and reset it: :attr:`diverged`); :attr:`max_gap` the loop's largest gap (m)."""
        self.reset()
        m, d = self.model, self.data
        out = np.empty((self.steps + 1, m.nq))
        out[0] = d.qpos
        self.max_gap = self.loop_gap()
        for k in range(self.steps):
            d.ctrl[:] = self.controls[k]
            mujoco.mj_step(m, d)
            out[k + 1] = d.qpos
            self.max_gap = max(self.max_gap, self.loop_gap())
        self.diverged = any(w.number for w in d.warning)  # MuJoCo found a bad qpos, qvel or qacc and reset
        if self.diverged:
            out[:] = np.nan
        return out

    def motion(self) -> np.ndarray:
        """L1Ang, L2Ang (rad) after every step of :meth:`run`."""
        return self.angles(self.run())

    def angles(self, qpos: np.ndarray) -> np.ndarray:
        """L1Ang, L2Ang (rad) of qpos rows (locked coordinates at their values)."""
        values = {c.name: np.full(len(qpos), c.default) for c in self.case.plant.coordinates if c.locked}
        values.update({n: qpos[:, a] for n, a in zip(self.joints, self.qpos)})
        return self.case.angles(values)

    def loop_gap(self) -> float:
        """Distance (m) between the sites of every connect / weld, the largest, in the current state."""
        gaps = [np.linalg.norm(self.data.site_xpos[self.model.eq_obj1id[e]] - self.data.site_xpos[self.model.eq_obj2id[e]])
                for e in range(self.model.neq) if self.model.eq_objtype[e] == mujoco.mjtObj.mjOBJ_SITE]
        return float(max(gaps, default=0.0))

    def time_step_loop(self) -> float:
        """µs per step of mj_step in a Python loop that sets ctrl before each step (nothing read)."""
        self.reset()
        m, d, controls = self.model, self.data, self.controls
        t0 = time.perf_counter()
        for k in range(self.steps):
            d.ctrl[:] = controls[k]
            mujoco.mj_step(m, d)
        return (time.perf_counter() - t0) / self.steps * 1e6

    def time_rollout(self) -> float:
        """µs per step of mujoco.rollout (its C loop, one thread), the states of every step written."""
        self.reset()
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        t0 = time.perf_counter()
        mujoco.rollout.rollout(self.model, self.data, state[None], self.controls[None])
        return (time.perf_counter() - t0) / self.steps * 1e6

    def rollout_angles(self) -> np.ndarray:
        """L1Ang, L2Ang (rad) after every step, from mujoco.rollout (the same steps as :meth:`run`)."""
        self.reset()
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, state, spec)
        states, _ = mujoco.rollout.rollout(self.model, self.data, state[None], self.controls[None])
        qpos = states[0][:, 1:1 + self.model.nq]  # FULLPHYSICS: time, qpos, qvel, act, ...
        return self.angles(np.vstack([state[1:1 + self.model.nq], qpos]))


def max_error(angles: np.ndarray, reference: np.ndarray) -> float:
    """Largest |difference| (rad) over samples and both angles; inf where a run diverged."""
    d = np.abs(np.asarray(angles) - reference)
    return float(d.max()) if np.all(np.isfinite(d)) else float("inf")


def time_c_stepper(case: Case) -> float:
    """µs per 1 ms RK4 step of armrobot's C stepper (``CPlant.forward``) over the case, loads at each step's ends and middle."""
    use(case.plant, "reduced")
    reduced = case.plant.reduced
    c = reduced.native()
    steps = int(round((case.times[-1] - case.times[0]) / H))
    grid = case.times[0] + H * np.arange(steps + 1)
    # the reduced loads at each step's ends and middle, as reduced_forward hands them to the C stepper
    ends, middles = (_reduced_series(reduced, case.loads, case.times, at) for at in (grid, grid[:-1] + H / 2))
    x0 = reduced.reduced_state(*case.state)
    use(case.plant, None)
    t0 = time.perf_counter()
    _, outcome = c.forward(x0, H, float(grid[0]), ends, middles)
    elapsed = time.perf_counter() - t0
    assert outcome.kind == 0, "the reach left a coordinate's range"
    return elapsed / steps * 1e6


def time_forward_api(case: Case) -> tuple[float, np.ndarray]:
    """ms per simulated s of ``armrobot.forward`` (the public route: default plant, RK4 at 1 ms), and its angles."""
    t0 = time.perf_counter()
    out = armrobot.forward(case.plant, case.times, case.torques, start=case.start, max_step=H)
    elapsed = time.perf_counter() - t0
    return elapsed / (case.times[-1] - case.times[0]) * 1e3, np.column_stack([out[k] for k in ANGLE_OUTPUTS])


def machine() -> str:
    """lscpu's model name, the cores, the load average and the MuJoCo version."""
    try:
        lines = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout.splitlines()
        name = next(line.split(":", 1)[1].strip() for line in lines if line.startswith("Model name"))
    except (OSError, subprocess.CalledProcessError, StopIteration):
        name = platform.processor() or platform.machine()
    load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    return (f"{name}, {os.cpu_count()} cores, load average {load} (1, 5, 15 min); Python {platform.python_version()}, "
            f"MuJoCo {mujoco.__version__}")


def main() -> None:
    quick = "--quick" in sys.argv[1:]
    # the sweep's unstable settings make MuJoCo warn; the table says so, and MUJOCO_LOG.TXT stays unwritten
    mujoco.set_mju_user_warning(lambda message: None)
    repeat = 1 if quick else REPEAT
    results: dict = {"machine": machine(), "repeat": repeat, "step_s": H}
    print(f"MuJoCo beside armrobot, {MODEL}, 1 ms steps; machine: {results['machine']}; medians of {repeat}")
    case = reach_case()
    span = float(case.times[-1] - case.times[0])
    print(f"motion: {span:g} s reach through {VIA_DEG} deg (shoulder, elbow), motor torques from armrobot.inverse "
          f"(peak {max(np.abs(u).max() for u in case.torques.values()):.2f} N·m), open loop from the same start")

    # -- the converged reference ----------------------------------------------------------------
    reference = armrobot_angles(case, REFERENCE_STEP)
    converged = max_error(armrobot_angles(case, CONVERGED_STEP), reference)
    results["reference"] = {"step_s": REFERENCE_STEP, "against_half_step_rad": converged}
    line = f"reference: reduced plant RK4 {REFERENCE_STEP * 1e6:g} µs; against {CONVERGED_STEP * 1e6:g} µs: {converged:.1e} rad"
    if not quick:
        full = max_error(armrobot_angles(case, FULL_STEP, "full"), reference)
        results["reference"]["against_full_rad"] = full
        verdict = "agree" if full <= FULL_AGREEMENT else f"DISAGREE (more than {FULL_AGREEMENT:g})"
        line += f"; against the full Exudyn closed chain at {FULL_STEP * 1e6:g} µs: {full:.1e} rad ({verdict})"
    print(line)

    # -- accuracy at 1 ms -------------------------------------------------------------------------
    ours = max_error(armrobot_angles(case, H), reference)
    _, api_angles = time_forward_api(case)
    api_error = max_error(api_angles, reference)
    print("\nMuJoCo accuracy (RK4, 1 ms; impedance 0.9999 = MuJoCo's cap, critically damped, refsafe off unless said):")
    defaults = max_error(MujocoRun(case, Solver(), False).motion(), reference)
    print(f"  {'MuJoCo defaults (solref 0.02 1, solimp 0.9 0.95 ..., refsafe on), load held at mid-step':88s} "
          f"error {defaults:9.2e} rad")
    sweep = {}
    for tc in SWEEP_TIMECONST:
        sweep[tc] = max_error(MujocoRun(case, replace(STIFF, solref=(tc, 1.0))).motion(), reference)
        print(f"  {f'connect timeconst {tc * 1e3:g} ms, load exact':88s} error {sweep[tc]:9.2e} rad"
              + ("  (diverged)" if not np.isfinite(sweep[tc]) else ""))
    tc = min((t for t in sweep if np.isfinite(sweep[t])), key=sweep.get)
    tuned = replace(STIFF, solref=(tc, 1.0))
    results["mujoco_defaults_error_rad"] = defaults
    results["mujoco_sweep_error_rad"] = {f"{t:g}": e for t, e in sweep.items()}

    variants = {  # the tuned connect, then MuJoCo's other options that might matter
        "tuned, load exact (integrator actuator)": (tuned, True),
        "tuned, load held at mid-step (motor)": (tuned, False),
        "tuned, load exact, jacobian sparse": (replace(tuned, jacobian="sparse"), True),
        "tuned, load exact, solver CG": (replace(tuned, solver="CG"), True),
        "tuned, load exact, cone elliptic, noslip 10": (replace(tuned, cone="elliptic", noslip_iterations=10), True),
        "tuned, load exact, tolerance 0 (no early stop)": (replace(tuned, tolerance=0.0), True),
        # MuJoCo's default integrator, at the stiffest connect it keeps stable (refsafe's 2 steps)
        "Euler, timeconst 2 ms, load exact": (replace(tuned, integrator="Euler", solref=(2 * H, 1.0), refsafe=True), True),
    }
    runs = {k: MujocoRun(case, *v) for k, v in variants.items()}
    errors = {k: max_error(r.motion(), reference) for k, r in runs.items()}
    headline = "tuned, load exact (integrator actuator)"
    rollout_error = max_error(runs[headline].rollout_angles(), reference)

    # -- speed, interleaved repeats --------------------------------------------------------------
    c_us, api, loop, roll = [], [], {k: [] for k in runs}, {k: [] for k in runs}
    for _ in range(repeat):
        c_us.append(time_c_stepper(case))
        api.append(time_forward_api(case)[0])
        for k, r in runs.items():
            loop[k].append(r.time_step_loop())
            roll[k].append(r.time_rollout())
    med = statistics.median
    c_step, api_per_s = med(c_us), med(api)
    results["armrobot"] = {"c_stepper_us_per_step": c_step, "forward_ms_per_simulated_s": api_per_s,
                           "error_rad": ours, "forward_error_rad": api_error}
    results["mujoco"] = {k: {"settings": variants[k][0].describe(), "ramp": variants[k][1], "error_rad": errors[k],
                             "mj_step_us": med(loop[k]), "rollout_us": med(roll[k])} for k in runs}
    results["mujoco"][headline]["rollout_error_rad"] = rollout_error

    print(f"\nMuJoCo tuned: {tuned.describe()}; its loop gap over the run: up to {runs[headline].max_gap:.1e} m; "
          f"rollout's angles against mj_step's: {max_error(runs[headline].rollout_angles(), runs[headline].motion()):.0e} rad")
    print(f"\n{'':56s} {'C loop':>9s} {'Python':>9s} {'max error':>10s}")
    print(f"{'µs per 1 ms step (= ms per simulated s)':56s} {'µs/step':>9s} {'µs/step':>9s} {'rad':>10s}")
    print(f"{'armrobot reduced plant, RK4 (CPlant.forward; forward)':56s} {c_step:9.3f} {api_per_s:9.3f} {ours:10.2e}")
    for k in runs:
        print(f"{'MuJoCo ' + k:56s} {med(roll[k]):9.2f} {med(loop[k]):9.2f} {errors[k]:10.2e}")
    print("C loop: armrobot's C stepper over the run / mujoco.rollout; Python: armrobot.forward (one call, from the "
          "torque samples to the angles) / mj_step in a Python loop. Error: L1Ang, L2Ang against the reference, "
          f"armrobot.forward's {api_error:.2e} rad.")
    mj = results["mujoco"][headline]
    speed_c = mj["rollout_us"] / c_step
    speed_py = mj["mj_step_us"] / api_per_s
    accuracy = mj["error_rad"] / ours if ours > 0 else float("inf")
    results["ratios"] = {"speed_rollout_over_c_stepper": speed_c, "speed_mj_step_loop_over_forward": speed_py,
                         "error_mujoco_over_armrobot": accuracy}
    met = {"C loops": speed_c >= 10 and accuracy >= 100, "Python routes": speed_py >= 10 and accuracy >= 100}
    results["goal_met"] = met
    print(f"\nratios, MuJoCo ({headline}) over armrobot: time {speed_c:.0f}× (C loops), {speed_py:.0f}× (Python "
          f"routes); error {accuracy:.0f}×")
    print("goal ≥ 10× faster at ≥ 100× smaller error: "
          + "; ".join(f"{k} {'MET' if v else 'NOT MET'}" for k, v in met.items())
          + f" (speed {speed_c / 10:.1f}× and {speed_py / 10:.1f}× the goal, error {accuracy / 100:.1f}× the goal)")
    held = errors["tuned, load held at mid-step (motor)"]
    print("MuJoCo's floor: its soft connect lets (1 - impedance) of the unconstrained acceleration through, the "
          "impedance capped at 0.9999, so the loop gives by ~ (1 - d)·timeconst²·acceleration; RK4 at 1 ms diverges "
          f"below a time constant of about 0.4 ms. With the load held over each step (ctrl), the hold's error, "
          f"{held:.1e} rad, dominates.")
    out = Path("out/bench_mujoco.json")
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
