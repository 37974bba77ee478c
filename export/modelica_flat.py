"""The reduced plant as one flat, self-contained Modelica model (built-in types and functions only).

The model holds the exact reduced equations of :mod:`armrobot.plant.reduced` in the two
independent coordinates θ1, θ2 (rad), written as scalar equations so that every Modelica
tool reads it the same way (no MSL, no matrix literals, no vector ``der()``, no
array-returning functions):

    Δ = σ1 θ1 + σ2 θ2,   M̄_ij = a_ij + b_ij cos Δ + c_ij sin Δ,
    c = M̄'(Δ) θ' (σ·θ') - ½ σ (θ'ᵀ M̄' θ'),   g_i = gravity coefficients · basis,
    M̄ θ'' = B τ + g - c + Σ friction and passive moments (each on its own coordinate),

with inputs ``motor1_tau``, ``motor2_tau`` (N·m, Kinarm's convention), outputs
``motor1_phi``, ``motor2_phi`` (rad, Kinarm L1Ang / L2Ang) and ``motor1_w``, ``motor2_w``
(rad/s). Every coefficient is a named, documented parameter written with repr() (exact).
"""

from __future__ import annotations

import re
from pathlib import Path

from armrobot.errors import ArmrobotError, write_file
from armrobot.models.description import ModelDescription
from armrobot.models.forces import JointFriction, PassiveMoment
from armrobot.plant import channels
from armrobot.plant.control import MOTOR_OUTPUTS
from armrobot.plant.reduced import ReducedEquations, derive

MOTORS = tuple(MOTOR_OUTPUTS)  # motor1, motor2
GRAVITY_BASIS = ("1", "cos(theta1)", "sin(theta1)", "cos(theta2)", "sin(theta2)", "cos(delta)", "sin(delta)")
GRAVITY_NAMES = ("0", "cos1", "sin1", "cos2", "sin2", "cosD", "sinD")


def model_name(desc: ModelDescription) -> str:
    """A Modelica identifier for the reduced model of `desc`, e.g. ``KinarmExo4linkArmReduced``."""
    words = [w for w in re.split(r"[^A-Za-z0-9]+", desc.name) if w]
    side = "Left" if desc.side == "left" else ""
    name = "".join(w[:1].upper() + w[1:] for w in words) + side + "Reduced"
    return name if name[0].isalpha() else "M" + name


def _real(x: float) -> str:
    return repr(float(x))


class _Writer:
    """Lines of the model, parameter declarations first."""

    def __init__(self):
        self.parameters: list[str] = []
        self.variables: list[str] = []
        self.equations: list[str] = []

    def parameter(self, name: str, value: float, unit: str, doc: str) -> None:
        unit_attr = f'(unit="{unit}")' if unit else ""
        self.parameters.append(f'  parameter Real {name}{unit_attr} = {_real(value)} "{doc}";')

    def variable(self, declaration: str, doc: str) -> None:
        self.variables.append(f'  {declaration} "{doc}";')

    def equation(self, text: str) -> None:
        self.equations.append(f"  {text};")


def _motor_maps(desc: ModelDescription, eq: ReducedEquations) -> dict[str, dict]:
    """For each motor: its angle output as k0 + k1 θ1 + k2 θ2 (rad) and its torque's reduced
    generalised force per N·m on θ1, θ2 (through the actuator's coordinate and S)."""
    pre = channels.robot_prefix(desc)
    out = {}
    for motor, output in MOTOR_OUTPUTS.items():
        o = desc.output(pre + output)
        k0, k1, k2 = o.offset, 0.0, 0.0
        for name, w in o.terms.items():
            i = eq.names.index(name)
            s1, s2 = eq.S[i]
            k0 += w * (eq.q_ref[i] - s1 * eq.theta_ref[0] - s2 * eq.theta_ref[1])
            k1, k2 = k1 + w * s1, k2 + w * s2
        actuator = desc.actuator(pre + motor)
        gain = float(channels.loads_from_channel_torques(desc, {actuator.name: 1.0})[actuator.name])
        s1, s2 = eq.row(actuator.coordinate)
        out[motor] = {"output": o.name, "k": (k0, k1, k2), "b": (gain * s1, gain * s2), "actuator": actuator}
    return out


def _force_element(w: _Writer, k: int, element, eq: ReducedEquations) -> None:
    """Parameters, variables and equations of force element k on its own coordinate."""
    i = eq.names.index(element.coordinate)
    s1, s2 = eq.S[i]
    p = f"force{k}"
    where = f"{element.name} on {element.coordinate}"
    w.parameter(f"{p}_q0", eq.q_ref[i] - s1 * eq.theta_ref[0] - s2 * eq.theta_ref[1], "",
                f"{where}: coordinate = {p}_q0 + {p}_s1*theta1 + {p}_s2*theta2 (rad)")
    w.parameter(f"{p}_s1", s1, "", f"{where}: coordinate rate per unit rate of theta1")
    w.parameter(f"{p}_s2", s2, "", f"{where}: coordinate rate per unit rate of theta2")
    w.variable(f'Real {p}_q(unit="rad")', f"coordinate of {where}")
    w.variable(f'Real {p}_qd(unit="rad/s")', f"rate of {where}")
    w.variable(f'Real {p}_m(unit="N.m")', f"moment of {where}")
    w.equation(f"{p}_q = {p}_q0 + {p}_s1*theta1 + {p}_s2*theta2")
    w.equation(f"{p}_qd = {p}_s1*w1 + {p}_s2*w2")
    if isinstance(element, PassiveMoment):
        for field, unit, doc in (("q_low", "rad", "lower range end"), ("q_high", "rad", "upper range end"),
                                 ("k_low", "N.m", "stiffness at the lower end"),
                                 ("k_high", "N.m", "stiffness at the upper end"),
                                 ("rate", "1/rad", "exponential rate"), ("damping", "N.m.s/rad", "damping")):
            w.parameter(f"{p}_{field}", getattr(element, field), unit, f"{where}: {doc}")
        w.equation(f"{p}_m = {p}_k_low*exp(-{p}_rate*({p}_q - {p}_q_low)) - {p}_k_high*exp(-{p}_rate*({p}_q_high - "
                   f"{p}_q)) - {p}_damping*{p}_qd")
    elif isinstance(element, JointFriction):
        for field, unit, doc in (("viscous", "N.m.s/rad", "viscous coefficient"), ("coulomb", "N.m", "Coulomb level"),
                                 ("smoothing", "rad/s", "tanh smoothing rate")):
            w.parameter(f"{p}_{field}", getattr(element, field), unit, f"{where}: {doc}")
        w.equation(f"{p}_m = -{p}_viscous*{p}_qd - {p}_coulomb*tanh({p}_qd/{p}_smoothing)")
    else:
        raise ArmrobotError(f"flat Modelica model: force element {element.name!r} of an unknown kind")


def flat_model(desc: ModelDescription, equations: ReducedEquations | None = None,
               start: tuple[float, float] | None = None) -> tuple[str, str]:
    """(model name, Modelica text) of the reduced plant of `desc`, at rest at `start` (θ, rad;
    default: the description's defaults). Raises NotReducible when the check fails."""
    eq = equations or derive(desc)[0]
    theta0 = eq.theta_ref if start is None else start
    name, w = model_name(desc), _Writer()
    c1, c2 = eq.coordinates
    w.parameter("sigma1", eq.sigma[0], "", "coefficient of theta1 in delta = sigma1*theta1 + sigma2*theta2")
    w.parameter("sigma2", eq.sigma[1], "", "coefficient of theta2 in delta")
    for entry, row in zip(("m11", "m12", "m22"), eq.mass):
        for suffix, value, what in zip(("0", "c", "s"), row, ("constant term", "coefficient of cos(delta)",
                                                              "coefficient of sin(delta)")):
            w.parameter(f"{entry}_{suffix}", value, "kg.m2", f"reduced mass matrix {entry.upper()}: {what}")
    for i, row in enumerate(eq.gravity, start=1):
        for suffix, value, basis in zip(GRAVITY_NAMES, row, GRAVITY_BASIS):
            w.parameter(f"g{i}_{suffix}", value, "N.m", f"gravity on theta{i}: coefficient of {basis}")
    motors = _motor_maps(desc, eq)
    for motor, m in motors.items():
        k0, k1, k2 = m["k"]
        w.parameter(f"{motor}_phi0", k0, "rad", f"{motor}_phi = {motor}_phi0 + {motor}_k1*theta1 + {motor}_k2*theta2 "
                                               f"(Kinarm {m['output']})")
        w.parameter(f"{motor}_k1", k1, "", f"{motor} angle per rad of theta1")
        w.parameter(f"{motor}_k2", k2, "", f"{motor} angle per rad of theta2")
        for j, b in enumerate(m["b"], start=1):
            w.parameter(f"{motor}_b{j}", b, "", f"generalised force on theta{j} per N.m of {motor}_tau "
                                                f"(actuator {m['actuator'].name} on {m['actuator'].coordinate})")
    w.parameter("theta1_start", theta0[0], "rad", f"initial {c1}")
    w.parameter("theta2_start", theta0[1], "rad", f"initial {c2}")
    for motor in MOTORS:
        w.variable(f'input Real {motor}_tau(unit="N.m")', f"{motor} torque, Kinarm's convention")
    for motor in MOTORS:
        w.variable(f'output Real {motor}_phi(unit="rad")', f"{motor} angle (Kinarm {motors[motor]['output']})")
        w.variable(f'output Real {motor}_w(unit="rad/s")', f"{motor} speed")
    w.variable('Real theta1(unit="rad", start=theta1_start, fixed=true)', f"coordinate {c1}")
    w.variable('Real theta2(unit="rad", start=theta2_start, fixed=true)', f"coordinate {c2}")
    w.variable('Real w1(unit="rad/s", start=0.0, fixed=true)', f"rate of {c1}")
    w.variable('Real w2(unit="rad/s", start=0.0, fixed=true)', f"rate of {c2}")
    for v, doc in (("delta", "the angle the mass matrix depends on (rad)"), ("m11", "M11 (kg.m2)"), ("m12", "M12"),
                   ("m22", "M22"), ("dm11", "dM11/ddelta"), ("dm12", "dM12/ddelta"), ("dm22", "dM22/ddelta"),
                   ("half", "half of w' dM/ddelta w"), ("c1", "velocity-product term on theta1 (N.m)"),
                   ("c2", "velocity-product term on theta2 (N.m)"), ("g1", "gravity on theta1 (N.m)"),
                   ("g2", "gravity on theta2 (N.m)"), ("r1", "net generalised force on theta1 (N.m)"),
                   ("r2", "net generalised force on theta2 (N.m)"), ("det", "determinant of M")):
        w.variable(f"Real {v}", doc)
    w.equation("delta = sigma1*theta1 + sigma2*theta2")
    for entry in ("m11", "m12", "m22"):
        w.equation(f"{entry} = {entry}_0 + {entry}_c*cos(delta) + {entry}_s*sin(delta)")
        w.equation(f"d{entry} = {entry}_s*cos(delta) - {entry}_c*sin(delta)")
    w.equation("half = 0.5*(dm11*w1*w1 + 2.0*dm12*w1*w2 + dm22*w2*w2)")
    w.equation("c1 = (dm11*w1 + dm12*w2)*(sigma1*w1 + sigma2*w2) - sigma1*half")
    w.equation("c2 = (dm12*w1 + dm22*w2)*(sigma1*w1 + sigma2*w2) - sigma2*half")
    for i in (1, 2):
        w.equation(f"g{i} = " + " + ".join(f"g{i}_{s}" + ("" if b == "1" else f"*{b}")
                                           for s, b in zip(GRAVITY_NAMES, GRAVITY_BASIS)))
    elements = desc.passive_moments + desc.frictions
    for k, element in enumerate(elements, start=1):
        _force_element(w, k, element, eq)
    for j in (1, 2):
        forces = "".join(f" + force{k}_s{j}*force{k}_m" for k in range(1, len(elements) + 1))
        w.equation(f"r{j} = motor1_b{j}*motor1_tau + motor2_b{j}*motor2_tau + g{j} - c{j}{forces}")
    w.equation("det = m11*m22 - m12*m12")
    w.equation("der(theta1) = w1")
    w.equation("der(theta2) = w2")
    w.equation("der(w1) = (m22*r1 - m12*r2)/det")
    w.equation("der(w2) = (m11*r2 - m12*r1)/det")
    for motor in MOTORS:
        w.equation(f"{motor}_phi = {motor}_phi0 + {motor}_k1*theta1 + {motor}_k2*theta2")
        w.equation(f"{motor}_w = {motor}_k1*w1 + {motor}_k2*w2")
    doc = (f"Exact reduced plant of {desc.name} ({desc.side} side) in the coordinates {c1}, {c2}; generated by "
           f"armrobot; equivalence check worst relative residual {eq.worst_residual:.1e} ({eq.worst_term})")
    text = "\n".join([f'model {name} "{doc}"', *w.parameters, *w.variables, "equation", *w.equations,
                      f"end {name};", ""])
    return name, text


def write_flat(desc: ModelDescription, out_dir: str | Path, force: bool = False) -> Path:
    """Write the flat model of `desc` to ``out_dir/<ModelName>.mo`` (kept unless `force`); returns its path."""
    name, text = flat_model(desc)
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ArmrobotError(f"{out_dir}: is a file, not a folder")
    return write_file(out_dir / f"{name}.mo", lambda temporary: temporary.write_text(text), force)
