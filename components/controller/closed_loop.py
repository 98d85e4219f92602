"""Closed-loop check of a controller step on the symbolic body with a spring-damper seat.

The loop the controller's tests and its benchmark close around a controller step, not the
plant of the project: the feet are welded, the seat is a penalty contact
(normal spring-damper, tangential stick spring limited by Coulomb friction) and the equations
of motion are integrated with fixed-step RK4 between controller samples (zero-order hold).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from components.body.symbolic import SymbolicBody
from components.controller.qp_controller import STATES

SEAT_STIFFNESS_N_M = 2e5
SEAT_DAMPING_N_S_M = 3e3
SEAT_FRICTION = 0.8


def plant_step(body: SymbolicBody, dt: float) -> ca.Function:
    """RK4 step ``(s (6,), tau (3,), anchor (3,)) -> (s_next, seat_force (2,))``.

    ``anchor = (x0, y_surface, _)``: the stick point of the tangential spring and the seat
    surface height.
    """
    s = ca.SX.sym("s", 6)
    tau = ca.SX.sym("tau", 3)
    anchor = ca.SX.sym("anchor", 3)

    def seat_force(state):
        q, dq = state[:3], state[3:]
        pos = body.points["seat"].value(q)
        vel = body.points["seat"].jacobian(q) @ dq
        depth = anchor[1] - pos[1]
        normal = ca.fmax(0.0, SEAT_STIFFNESS_N_M * depth - SEAT_DAMPING_N_S_M * vel[1])
        normal = ca.if_else(depth > 0, normal, 0.0)
        tangential = -SEAT_STIFFNESS_N_M * (pos[0] - anchor[0]) - SEAT_DAMPING_N_S_M * vel[0]
        limit = SEAT_FRICTION * normal
        tangential = ca.fmin(ca.fmax(tangential, -limit), limit)
        return ca.vertcat(tangential, normal)

    def rhs(state):
        q, dq = state[:3], state[3:]
        f = seat_force(state)
        ddq = ca.solve(body.M(q), body.G(q) + tau - body.N(q, dq) + body.points["seat"].jacobian(q).T @ f)
        return ca.vertcat(dq, ddq)

    k1 = rhs(s)
    k2 = rhs(s + dt / 2 * k1)
    k3 = rhs(s + dt / 2 * k2)
    k4 = rhs(s + dt * k3)
    s_next = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("plant_rk4", [s, tau, anchor], [s_next, seat_force(s)])


@dataclass
class ClosedLoopResult:
    """Samples at the controller rate: time (n,), q, dq (n, 3), tau (n, 3), seat force (n, 2)
    (tangential, normal), ground wrench (n, 3), controller outputs y (n, ny) and states x (n, nx)."""

    time: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    seat_force: np.ndarray
    ground: np.ndarray
    y: np.ndarray
    x: np.ndarray


def simulate(body: SymbolicBody, step: ca.Function, p, q0, duration_s=3.0, sample_period_s=1e-3,
             substeps=5, x0=None, seat_preload_bw=0.55) -> ClosedLoopResult:
    """Run ``step`` (the controller, ``(x, u, p, t) -> (x_next, y)``) against the plant."""
    dt = sample_period_s / substeps
    plant = plant_step(body, dt)
    q0 = np.asarray(q0, float)
    seat0 = body.position("seat", q0)
    weight = body.total_mass_kg * body.params.gravity_m_s2
    # Start near static equilibrium on the seat: the surface sits above the seat point.
    anchor = np.array([seat0[0], seat0[1] + seat_preload_bw * weight / SEAT_STIFFNESS_N_M, 0.0])
    s = np.concatenate([q0, np.zeros(3)])
    x = np.array([s.start for s in STATES]) if x0 is None else np.asarray(x0, float)
    n = int(round(duration_s / sample_period_s))
    out = {k: [] for k in ("time", "q", "dq", "tau", "seat", "ground", "y", "x")}
    for k in range(n):
        t = k * sample_period_s
        out["x"].append(np.copy(x))
        x_next, y = step(x, s, p, t)
        x = np.array(x_next).ravel()
        y = np.array(y).ravel()
        tau = y[:3]
        _, f = plant(s, tau, anchor)
        f = np.array(f).ravel()
        ddq = body.forward_dynamics(s[:3], s[3:], tau, f)
        ground = body.ground_wrench(s[:3], s[3:], ddq, f)
        for key, val in (("time", t), ("q", s[:3]), ("dq", s[3:]), ("tau", tau), ("seat", f), ("ground", ground), ("y", y)):
            out[key].append(np.copy(val))
        for _ in range(substeps):
            s = np.array(plant(s, tau, anchor)[0]).ravel()
        if not np.all(np.isfinite(s)) or abs(s[3:]).max() > 100:
            break
    return ClosedLoopResult(*(np.array(out[k]) for k in ("time", "q", "dq", "tau", "seat", "ground", "y", "x")))


def rise_metrics(body: SymbolicBody, result: ClosedLoopResult) -> dict[str, float]:
    """Rise time, seat-off time, peak forces (body weights) and peak torques of a run.

    Onset: CoM speed first above 0.05 m/s. Seat-off: seat normal force last above 1 N.
    End: head within 2 cm of standing height with CoM speed below 0.05 m/s, from then on.
    """
    m = body.total_mass_kg
    weight = m * body.params.gravity_m_s2
    com_v = np.array([body.jacobian("com", q) @ dq for q, dq in zip(result.q, result.dq)])
    speed = np.linalg.norm(com_v, axis=1)
    head = np.array([body.position("head", q)[1] for q in result.q])
    head_standing = body.position("head", np.zeros(3))[1]
    t = result.time
    moving = np.nonzero(speed > 0.05)[0]
    onset = t[moving[0]] if moving.size else np.nan
    loaded = np.nonzero(result.seat_force[:, 1] > 1.0)[0]
    seat_off = t[loaded[-1] + 1] if loaded.size and loaded[-1] + 1 < t.size else np.nan
    done = (np.abs(head - head_standing) < 0.02) & (speed < 0.05)
    not_done = np.nonzero(~done)[0]
    end = t[not_done[-1] + 1] if not_done.size and not_done[-1] + 1 < t.size else (t[0] if not not_done.size else np.nan)
    rise = end - onset
    after_off = t >= (seat_off if np.isfinite(seat_off) else np.inf)
    return dict(
        onset_s=onset, seat_off_s=seat_off, end_s=end, rise_time_s=rise,
        seat_off_fraction=(seat_off - onset) / rise if rise > 0 else np.nan,
        peak_vertical_bw=float((result.ground[:, 1] + result.seat_force[:, 1]).max() / weight),
        peak_foot_vertical_bw=float(result.ground[:, 1].max() / weight),
        peak_tau_abs=np.abs(result.tau).max(axis=0).tolist(),
        peak_knee_extensor_nm_per_kg=float(np.max(-result.tau[:, 1]) / m),
        peak_hip_extensor_nm_per_kg=float(np.max(result.tau[:, 2]) / m),
        final_head_error_m=float(head[-1] - head_standing),
        final_q=result.q[-1].tolist(),
        qp_failures=float(result.y[-1, 3 + 3]),
        cop_range=[float(np.nanmin(np.where(after_off, result.ground[:, 2] / np.maximum(result.ground[:, 1], 1e-9), np.nan))) if after_off.any() else np.nan,
                   float(np.nanmax(np.where(after_off, result.ground[:, 2] / np.maximum(result.ground[:, 1], 1e-9), np.nan))) if after_off.any() else np.nan],
        fell=bool(abs(result.dq[-1]).max() > 50 or result.time[-1] < 0.99 * (t[0] + len(t) * 0)),
    )
