"""Symbolic (CasADi SX) model of the planar 3-R body: kinematics, Lagrangian dynamics, task maps.

The model follows ``docs/conventions.md``: world origin O at the ankle's ground projection, x
anterior, y up, angles about +z, relative joint angles ``q = (q_ankle, q_knee, q_hip)`` with the
zero configuration upright. The feet are welded to the ground; their mass counts in the
whole-body CoM but never moves. The equations of motion are the paper's eq. (2)::

    M(q) q̈ + N(q, q̇) = G(q) + Γ + Jcᵀ λ

with Γ the joint torques (the generalised forces of relative angles are the joint torques
themselves) and λ a force applied at a contact point.

Every quantity is a :class:`casadi.Function` of ``q`` (and ``dq`` where needed) so that the
controller can embed it in generated C code; thin NumPy helpers evaluate them for analysis and
tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from components.body.anthropometrics import BodyParameters

#: Points whose position, Jacobian and J̇q̇ the model exposes, in the order of ``points``.
POINT_NAMES = ("ankle", "knee", "hip", "head", "seat", "com", "shank_com", "thigh_com", "hat_com", "heel", "toe")


def _axis(angle: ca.SX) -> ca.SX:
    """Unit vector along a segment at absolute ``angle`` (rad), proximal to distal (2,)."""
    return ca.vertcat(-ca.sin(angle), ca.cos(angle))


def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """z component of the cross product of two planar vectors."""
    return a[0] * b[1] - a[1] * b[0]


@dataclass(frozen=True)
class PointTask:
    """Functions of one task quantity ``x``: value, Jacobian and the drift term J̇ q̇.

    Attributes
    ----------
    value : casadi.Function
        ``(q) -> x``.
    jacobian : casadi.Function
        ``(q) -> J`` with ``ẋ = J q̇``.
    drift : casadi.Function
        ``(q, dq) -> J̇ q̇`` so that ``ẍ = J q̈ + J̇ q̇``.
    """

    value: ca.Function
    jacobian: ca.Function
    drift: ca.Function


class SymbolicBody:
    """CasADi model of the body built from a :class:`BodyParameters`.

    Parameters
    ----------
    params : BodyParameters
        The shared anthropometric description.

    Attributes
    ----------
    params : BodyParameters
    q, dq : casadi.SX (3,)
        Symbols of the joint angles (rad) and velocities (rad/s) used by every expression.
    total_mass_kg : float
        Whole-body mass, feet included.
    M : casadi.Function
        ``(q) -> (3, 3)`` mass matrix, kg·m².
    N : casadi.Function
        ``(q, dq) -> (3,)`` Coriolis and centrifugal terms, N·m.
    G : casadi.Function
        ``(q) -> (3,)`` gravity generalised forces (on the right-hand side of eq. 2), N·m.
    energy : casadi.Function
        ``(q, dq) -> (kinetic, potential)`` in J, potential zero at y = 0.
    points : dict of str to PointTask
        Planar points (2 rows): ankle, knee, hip, head vertex, seat contact, whole-body CoM,
        segment CoMs, and the (fixed) heel and toe.
    angular_momentum : PointTask
        The centroidal row (1 row): angular momentum about the CoM ``L = A(q) q̇`` (kg·m²/s);
        ``value`` is not a position here, so it is ``(q, dq) -> L``; ``jacobian`` is A(q)
        and ``drift`` is Ȧ q̇, giving ``L̇ = A q̈ + Ȧ q̇``.
    momentum_at_origin : PointTask
        Linear momentum and angular momentum about O stacked (3 rows:
        ``p_x, p_y`` in kg·m/s, ``H_O`` in kg·m²/s), same convention as ``angular_momentum``.
    heel, toe : numpy.ndarray (2,)
        Fixed foot contact points on the ground, m.
    """

    def __init__(self, params: BodyParameters):
        self.params = params
        q = ca.SX.sym("q", 3)
        dq = ca.SX.sym("dq", 3)
        self.q, self.dq = q, dq
        g = params.gravity_m_s2
        shank, thigh, hat = params.segments

        angles = [q[0], q[0] + q[1], q[0] + q[1] + q[2]]
        axes = [_axis(a) for a in angles]
        ankle = ca.vertcat(0.0, params.ankle_height_m)
        knee = ankle + shank.length_m * axes[0]
        hip = knee + thigh.length_m * axes[1]
        head = hip + hat.length_m * axes[2]
        # Seat side of the thigh: the thigh axis turned by −90°, i.e. below a horizontal thigh.
        below_thigh = ca.vertcat(-ca.cos(angles[1]), -ca.sin(angles[1]))
        seat = hip - params.seat_contact_from_hip_m * axes[1] + params.seat_contact_offset_m * below_thigh

        proximal = [ankle, knee, hip]
        segment_coms = [p + s.com_from_proximal_m * a for p, s, a in zip(proximal, params.segments, axes)]
        masses = [s.mass_kg for s in params.segments]
        self.total_mass_kg = float(sum(masses) + params.foot_mass_kg)
        foot_com = ca.vertcat(params.foot_com_x_m, params.foot_com_y_m)
        com = (sum((m * c for m, c in zip(masses, segment_coms)), ca.SX.zeros(2)) + params.foot_mass_kg * foot_com) / self.total_mass_kg

        # Absolute angular velocities are linear in dq with constant coefficients.
        omega_rows = [ca.DM([[1, 0, 0]]), ca.DM([[1, 1, 0]]), ca.DM([[1, 1, 1]])]
        com_jacobians = [ca.jacobian(c, q) for c in segment_coms]

        mass_matrix = ca.SX.zeros(3, 3)
        for m, jac, seg, w in zip(masses, com_jacobians, params.segments, omega_rows):
            mass_matrix += m * jac.T @ jac + seg.inertia_com_kgm2 * w.T @ w
        mass_matrix = 0.5 * (mass_matrix + mass_matrix.T)
        kinetic = 0.5 * dq.T @ mass_matrix @ dq
        potential = g * (sum((m * c[1] for m, c in zip(masses, segment_coms)), 0) + params.foot_mass_kg * params.foot_com_y_m)

        # Lagrange: d/dt(∂T/∂q̇) − ∂T/∂q = M q̈ + (∂(M q̇)/∂q) q̇ − ∂T/∂q.
        bias = ca.jacobian(mass_matrix @ dq, q) @ dq - ca.gradient(kinetic, q)
        gravity = -ca.gradient(potential, q)

        self.M = ca.Function("mass_matrix", [q], [mass_matrix], ["q"], ["M"])
        self.N = ca.Function("bias", [q, dq], [ca.simplify(bias)], ["q", "dq"], ["N"])
        self.G = ca.Function("gravity", [q], [gravity], ["q"], ["G"])
        self.energy = ca.Function("energy", [q, dq], [kinetic, potential], ["q", "dq"], ["kinetic", "potential"])

        # Heel and toe are welded to the ground: constant, with zero Jacobians and drifts.
        heel = ca.vertcat(params.heel_x_m, 0.0) + 0 * q[0]
        toe = ca.vertcat(params.toe_x_m, 0.0) + 0 * q[0]
        exprs = dict(ankle=ankle, knee=knee, hip=hip, head=head, seat=seat, com=com,
                     shank_com=segment_coms[0], thigh_com=segment_coms[1], hat_com=segment_coms[2],
                     heel=heel, toe=toe)
        self.points = {name: self._position_task(name, exprs[name]) for name in POINT_NAMES}

        # Absolute velocities of the moving bodies (feet contribute nothing: they are at rest).
        velocities = [jac @ dq for jac in com_jacobians]
        omegas = [w @ dq for w in omega_rows]
        inertias = [s.inertia_com_kgm2 for s in params.segments]
        centroidal = sum((m * _cross(c - com, v) + i * w for m, c, v, i, w in zip(masses, segment_coms, velocities, inertias, omegas)), 0)
        linear = sum((m * v for m, v in zip(masses, velocities)), ca.SX.zeros(2))
        about_origin = sum((m * _cross(c, v) + i * w for m, c, v, i, w in zip(masses, segment_coms, velocities, inertias, omegas)), 0)
        self.angular_momentum = self._momentum_task("angular_momentum_com", centroidal)
        self.momentum_at_origin = self._momentum_task("momentum_at_origin", ca.vertcat(linear, about_origin))

        self.heel = np.array([params.heel_x_m, 0.0])
        self.toe = np.array([params.toe_x_m, 0.0])
        self.kinematics = ca.Function(
            "kinematics", [q], [ankle, knee, hip, head, seat, com], ["q"], ["ankle", "knee", "hip", "head", "seat", "com"]
        )

    def _position_task(self, name: str, position: ca.SX) -> PointTask:
        q, dq = self.q, self.dq
        jac = ca.jacobian(position, q)
        drift = ca.jacobian(jac @ dq, q) @ dq
        return PointTask(
            value=ca.Function(f"{name}_position", [q], [position], ["q"], ["x"]),
            jacobian=ca.Function(f"{name}_jacobian", [q], [jac], ["q"], ["J"]),
            drift=ca.Function(f"{name}_drift", [q, dq], [drift], ["q", "dq"], ["Jdot_dq"]),
        )

    def _momentum_task(self, name: str, momentum: ca.SX) -> PointTask:
        q, dq = self.q, self.dq
        # The momentum is linear in dq, so its Jacobian w.r.t. dq is the momentum matrix A(q).
        matrix = ca.jacobian(momentum, dq)
        drift = ca.jacobian(matrix @ dq, q) @ dq
        return PointTask(
            value=ca.Function(f"{name}", [q, dq], [momentum], ["q", "dq"], ["L"]),
            jacobian=ca.Function(f"{name}_matrix", [q], [matrix], ["q"], ["A"]),
            drift=ca.Function(f"{name}_drift", [q, dq], [drift], ["q", "dq"], ["Adot_dq"]),
        )

    # ----------------------------------------------------------------- NumPy-friendly helpers

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), (3, 3) kg·m², for ``q`` (3,) rad."""
        return np.array(self.M(q))

    def bias(self, q, dq) -> np.ndarray:
        """N(q, q̇), (3,) N·m, for ``q`` (3,) rad and ``dq`` (3,) rad/s."""
        return np.array(self.N(q, dq)).ravel()

    def gravity(self, q) -> np.ndarray:
        """G(q), (3,) N·m (right-hand side of eq. 2)."""
        return np.array(self.G(q)).ravel()

    def position(self, point: str, q) -> np.ndarray:
        """Position (2,) m of ``point`` (one of :data:`POINT_NAMES`) at ``q`` (3,) rad."""
        return np.array(self.points[point].value(q)).ravel()

    def jacobian(self, point: str, q) -> np.ndarray:
        """Jacobian (2, 3) m/rad of ``point``."""
        return np.array(self.points[point].jacobian(q))

    def drift(self, point: str, q, dq) -> np.ndarray:
        """J̇ q̇ (2,) m/s² of ``point``."""
        return np.array(self.points[point].drift(q, dq)).ravel()

    def positions(self, q) -> dict[str, np.ndarray]:
        """Ankle, knee, hip, head vertex, seat contact and whole-body CoM, each (2,) m."""
        out = self.kinematics(q=q)
        return {k: np.array(v).ravel() for k, v in out.items()}

    def centroidal_momentum(self, q, dq) -> float:
        """Angular momentum about the whole-body CoM, kg·m²/s."""
        return float(self.angular_momentum.value(q, dq))

    def forward_dynamics(self, q, dq, tau, seat_force=(0.0, 0.0)) -> np.ndarray:
        """q̈ (3,) rad/s² from eq. (2) for torques ``tau`` (3,) N·m and a seat force (2,) N.

        ``seat_force`` is the world-frame force of the chair on the subject at the seat point.
        """
        rhs = self.gravity(q) + np.asarray(tau, float) - self.bias(q, dq) + self.jacobian("seat", q).T @ np.asarray(seat_force, float)
        return np.linalg.solve(self.mass_matrix(q), rhs)

    def ground_wrench(self, q, dq, ddq, seat_force=(0.0, 0.0)) -> np.ndarray:
        """Ground wrench on the feet ``(fx, fy, mz at O)`` (3,) N, N, N·m from the motion.

        Newton–Euler on the whole body: rate of momentum = gravity + seat + ground wrench.
        """
        rate = np.array(self.momentum_at_origin.jacobian(q)) @ np.asarray(ddq, float)
        rate += np.array(self.momentum_at_origin.drift(q, dq)).ravel()
        m, g = self.total_mass_kg, self.params.gravity_m_s2
        com = self.position("com", q)
        gravity = np.array([0.0, -m * g, -m * g * com[0]])
        seat = self.position("seat", q)
        f = np.asarray(seat_force, float)
        chair = np.array([f[0], f[1], seat[0] * f[1] - seat[1] * f[0]])
        return rate - gravity - chair
