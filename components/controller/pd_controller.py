"""PD baseline: joint-space tracking of a minimum-jerk sit-to-stand path, gravity compensated.

The path has two minimum-jerk segments from the posture measured at the first sample: the
trunk flexes by ``trunk_flexion_rad`` (legs still) so that the CoM comes over the feet, then
every joint goes to upright standing. The torque is::

    τ = −r(t) G(q) + M(q) q̈_ref + gain_scale · K [q_ref − q; q̇_ref − q̇]

with K (3, 6) the LQR gain of the gravity-compensated model linearised at upright standing
(``M₀ δq̈ = u``), computed with python-control at build time, and r(t) a minimum-jerk ramp
from 0 to 1 over the flexion segment (the chair carries the seated body). Same port contract
as the QP controller; limits saturate the torque.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import control
import numpy as np

from components.body.symbolic import SymbolicBody
from components.controller.parameters import TORQUE_LIMIT_PER_KG, Parameter, check_defaults, validity_code
from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from components.controller.qp_controller import controller_body
from components.controller.references import minimum_jerk
from cosim.fmus.spec import FmuSpec, Port

PD_PARAMETERS: tuple[Parameter, ...] = (
    Parameter("onset_s", "s", 0.2, "start of the movement (time since the first sample)", 0.0),
    Parameter("flexion_duration_s", "s", 0.8, "trunk flexion segment", 0.0, True),
    Parameter("rise_duration_s", "s", 1.4, "rise segment, flexed posture to upright", 0.0, True),
    Parameter("trunk_flexion_rad", "rad", 1.0, "extra hip flexion of the first segment", 0.0),
    Parameter("gain_scale", "", 1.0, "multiplies the LQR gain matrix", 0.0),
    Parameter("tau_max_ankle", "N.m", 200.0, "ankle torque limit (both legs)", 0.0, True),
    Parameter("tau_max_knee", "N.m", 300.0, "knee torque limit (both legs)", 0.0, True),
    Parameter("tau_max_hip", "N.m", 300.0, "hip torque limit (both legs)", 0.0, True),
)
_INDEX = {p.name: i for i, p in enumerate(PD_PARAMETERS)}

STATES = (
    Port("started", "", 0.0, "1 after the first sample"),
    Port("start_time", "s", 0.0, "time of the first sample"),
    Port("q_start_ankle", "rad", 0.0, "posture at the first sample"),
    Port("q_start_knee", "rad", 0.0, "posture at the first sample"),
    Port("q_start_hip", "rad", 0.0, "posture at the first sample"),
)
DIAGNOSTIC_OUTPUTS = (
    Port("q_ref_ankle", "rad", 0.0, "reference posture"),
    Port("q_ref_knee", "rad", 0.0, "reference posture"),
    Port("q_ref_hip", "rad", 0.0, "reference posture"),
    Port("tracking_error", "rad", 0.0, "norm of q_ref - q"),
    Port("torque_saturated", "", 0.0, "1 if a torque limit clipped the command"),
    Port("invalid_parameter_index", "", 0.0, "0 if the parameters are valid, else 1 + index of the first invalid one"),
    Port("parameter_error", "", 0.0, "0 if valid, else NaN: the FMU then refuses initialisation"),
)


def lqr_gain(body: SymbolicBody, position_tolerance_rad: float = 0.05, velocity_tolerance_rad_s: float = 3.0,
             torque_budget_nm: float = 60.0) -> np.ndarray:
    """LQR gain K (3, 6), N·m/rad and N·m·s/rad, of ``M₀ δq̈ = u`` at upright standing.

    Weights by Bryson's rule: Q = diag(1/tolerance²), R = I/torque_budget².
    """
    m0 = body.mass_matrix(np.zeros(3))
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), np.zeros((3, 3))]])
    b = np.vstack([np.zeros((3, 3)), np.linalg.inv(m0)])
    q = np.diag([1 / position_tolerance_rad**2] * 3 + [1 / velocity_tolerance_rad_s**2] * 3)
    r = np.eye(3) / torque_budget_nm**2
    k, _, _ = control.lqr(control.ss(a, b, np.eye(6), np.zeros((6, 3))), q, r)
    return np.asarray(k)


def closed_loop_poles(body: SymbolicBody, gain: np.ndarray) -> np.ndarray:
    """Poles (6,) 1/s of the linearised loop at standing with gain ``gain`` (3, 6)."""
    m0 = body.mass_matrix(np.zeros(3))
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), np.zeros((3, 3))]])
    b = np.vstack([np.zeros((3, 3)), np.linalg.inv(m0)])
    return np.linalg.eigvals(a - b @ gain)


def reference(time_s, q_start, p):
    """Reference (q, q̇, q̈), each (3,), of the two-segment path at ``time_s`` after start."""
    onset, t1, t2 = p[_INDEX["onset_s"]], p[_INDEX["flexion_duration_s"]], p[_INDEX["rise_duration_s"]]
    via = q_start + ca.vertcat(0.0, 0.0, -p[_INDEX["trunk_flexion_rad"]])
    first = minimum_jerk(time_s - onset, q_start, via, t1)
    second = minimum_jerk(time_s - onset - t1, via, ca.DM.zeros(3), t2)
    in_second = time_s >= onset + t1
    return tuple(ca.if_else(in_second, b, a) for a, b in zip(first, second))


def make_step(body: SymbolicBody, gain: np.ndarray) -> ca.Function:
    """``(x, u, p, t) -> (x_next, y)`` of the PD baseline; ``gain`` (3, 6) from :func:`lqr_gain`."""
    x = ca.MX.sym("x", len(STATES))
    u = ca.MX.sym("u", 6)
    p = ca.MX.sym("p", len(PD_PARAMETERS))
    t = ca.MX.sym("t")
    q, dq = u[0:3], u[3:6]
    first = x[0] < 0.5
    start = ca.if_else(first, t, x[1])
    q_start = ca.if_else(first, q, x[2:5])
    q_ref, dq_ref, ddq_ref = reference(t - start, q_start, p)
    feedback = p[_INDEX["gain_scale"]] * (ca.DM(gain) @ ca.vertcat(q_ref - q, dq_ref - dq))
    # Gravity compensation fades in over the flexion segment: seated at rest the chair, not
    # the joints, carries the body (full compensation at t = 0 would lift it off at once).
    ramp, _, _ = minimum_jerk(t - start - p[_INDEX["onset_s"]], 0.0, 1.0, p[_INDEX["flexion_duration_s"]])
    command = -ramp * body.G(q) + body.M(q) @ ddq_ref + feedback
    limit = ca.vertcat(p[_INDEX["tau_max_ankle"]], p[_INDEX["tau_max_knee"]], p[_INDEX["tau_max_hip"]])
    tau = ca.fmin(ca.fmax(command, -limit), limit)
    code = validity_code(p, PD_PARAMETERS)
    tau = ca.if_else(code > 0, ca.DM.zeros(3), tau)
    saturated = ca.if_else(ca.mmax(ca.fabs(command) - limit) > 0, 1, 0)
    x_next = ca.vertcat(1.0, start, q_start)
    y = ca.vertcat(tau, q_ref, ca.norm_2(q_ref - q), saturated, code, ca.if_else(code > 0, float("nan"), 0.0))
    return ca.Function("pd_controller_step", [x, u, p, t], [x_next, y], ["x", "u", "p", "t"], ["x_next", "y"])


def pd_controller_spec(mass_kg: float = 75.0, height_m: float = 1.75, table: str = "de_leva", body=None,
                       sample_period_s: float = 1e-3, parameters: dict[str, float] | None = None,
                       position_tolerance_rad: float = 0.05, velocity_tolerance_rad_s: float = 3.0,
                       torque_budget_nm: float = 60.0, model_name: str = "pd_controller") -> FmuSpec:
    """The :class:`FmuSpec` of the PD baseline (LQR weights are build-time options)."""
    model = controller_body(mass_kg, height_m, table, body)
    gain = lqr_gain(model, position_tolerance_rad, velocity_tolerance_rad_s, torque_budget_nm)
    defaults = {name: per_kg * model.total_mass_kg for name, per_kg in TORQUE_LIMIT_PER_KG.items()}
    defaults.update(parameters or {})
    check_defaults(defaults, PD_PARAMETERS)
    ports = tuple(r.port(defaults.get(r.name)) for r in PD_PARAMETERS)
    poles = closed_loop_poles(model, gain)
    return FmuSpec(
        model_name=model_name,
        step=make_step(model, gain),
        inputs=JOINT_STATE_INPUTS,
        outputs=TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS,
        parameters=ports,
        states=STATES,
        sample_period_s=sample_period_s,
        description=(f"PD sit-to-stand baseline, LQR gains at standing (slowest pole "
                     f"{np.abs(poles.real).min():.1f} 1/s), internal model {model.params.mass_kg:g} kg"),
    )


def build_pd_controller(out_dir: Path, **options) -> Path:
    """Build the PD baseline FMU into ``out_dir``; ``options`` go to :func:`pd_controller_spec`."""
    from cosim.fmus import build_fmu

    return build_fmu(pd_controller_spec(**options), out_dir)
