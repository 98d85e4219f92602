"""An independent Lagrangian of the planar body, derived here with CasADi for the tests.

It shares nothing with the body's code but :class:`BodyParameters` (the numbers): positions
are written out segment by segment, the mass matrix is the Hessian of the kinetic energy in
the velocities, and the bias forces follow from Lagrange's equations.

Coordinates: welded ``(qa, qk, qh)``; floating ``(x, y, phi, qa, qk, qh)`` with ``(x, y)`` the
ankle displacement and ``phi`` the foot angle.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from components.body.anthropometrics import BodyParameters


class ReferenceBody:
    """M(q), N(q, dq), G(q), energy, CoM and centroidal momentum of the body, as functions."""

    def __init__(self, params: BodyParameters, floating: bool):
        self.params = params
        self.floating = floating
        n = self.n = 6 if floating else 3
        q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
        g, h = params.gravity_m_s2, params.ankle_height_m
        if floating:
            x, y, phi = q[0], q[1], q[2]
            qa, qk, qh = q[3], q[4], q[5]
        else:
            x = y = phi = ca.SX(0)
            qa, qk, qh = q[0], q[1], q[2]

        def direction(angle):
            return ca.vertcat(-ca.sin(angle), ca.cos(angle))

        def rotate(angle, vx, vy):
            return ca.vertcat(ca.cos(angle) * vx - ca.sin(angle) * vy, ca.sin(angle) * vx + ca.cos(angle) * vy)

        def rate(expr):
            return ca.jtimes(expr, q, dq)

        shank, thigh, hat = params.segments
        a_shank, a_thigh, a_hat = phi + qa, phi + qa + qk, phi + qa + qk + qh
        ankle = ca.vertcat(x, h + y)
        knee = ankle + shank.length_m * direction(a_shank)
        hip = knee + thigh.length_m * direction(a_thigh)
        bodies = [
            (shank.mass_kg, shank.inertia_com_kgm2, ankle + shank.com_from_proximal_m * direction(a_shank), a_shank),
            (thigh.mass_kg, thigh.inertia_com_kgm2, knee + thigh.com_from_proximal_m * direction(a_thigh), a_thigh),
            (hat.mass_kg, hat.inertia_com_kgm2, hip + hat.com_from_proximal_m * direction(a_hat), a_hat),
        ]
        foot_com = ankle + rotate(phi, params.foot_com_x_m, params.foot_com_y_m - h)
        if floating:
            bodies.insert(0, (params.foot_mass_kg, params.foot_inertia_com_kgm2, foot_com, phi))
        # Welded feet stay at rest, but their mass counts in the CoM and the potential energy.
        static = [] if floating else [(params.foot_mass_kg, foot_com)]
        total = params.total_mass_kg

        kinetic, potential = ca.SX(0), ca.SX(0)
        for m, inertia, c, angle in bodies:
            v = rate(c)
            kinetic += 0.5 * m * ca.dot(v, v) + 0.5 * inertia * rate(angle) ** 2
            potential += m * g * c[1]
        for m, c in static:
            potential += m * g * c[1]
        mass_matrix, _ = ca.hessian(kinetic, dq)
        # Lagrange: d/dt(dT/ddq) - dT/dq + dV/dq = Q  =>  M ddq + N = G + Q.
        bias = ca.jtimes(ca.gradient(kinetic, dq), q, dq) - ca.gradient(kinetic, q)
        gravity = -ca.gradient(potential, q)

        com = sum((m * c for m, _, c, _ in bodies), ca.SX.zeros(2)) + sum((m * c for m, c in static), ca.SX.zeros(2))
        com = com / total
        com_v = rate(com)
        com_a = ca.jtimes(com_v, q, dq) + ca.jtimes(com_v, dq, ddq)
        centroidal = ca.SX(0)
        for m, inertia, c, angle in bodies:
            r, v = c - com, rate(c)
            centroidal += m * (r[0] * v[1] - r[1] * v[0]) + inertia * rate(angle)
        centroidal_rate = ca.jtimes(centroidal, q, dq) + ca.jtimes(centroidal, dq, ddq)
        omega_thigh = ca.jacobian(rate(a_thigh), dq)

        self._mass = ca.Function("M", [q], [mass_matrix])
        self._bias = ca.Function("N", [q, dq], [bias])
        self._gravity = ca.Function("G", [q], [gravity])
        self._energy = ca.Function("E", [q, dq], [kinetic + potential])
        self._com = ca.Function("com", [q, dq], [com, com_v])
        self._com_a = ca.Function("com_a", [q, dq, ddq], [com_a])
        self._centroidal = ca.Function("L", [q, dq], [centroidal])
        self._centroidal_rate = ca.Function("Ldot", [q, dq, ddq], [centroidal_rate])
        self._thigh = ca.Function("thigh", [q], [knee, ca.jacobian(knee, q), omega_thigh])
        self._hip = ca.Function("hip", [q], [hip])

    def mass_matrix(self, q) -> np.ndarray:
        return np.array(self._mass(q))

    def bias(self, q, dq) -> np.ndarray:
        return np.array(self._bias(q, dq)).ravel()

    def gravity(self, q) -> np.ndarray:
        return np.array(self._gravity(q)).ravel()

    def energy(self, q, dq) -> float:
        return float(self._energy(q, dq))

    def com(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        c, v = self._com(q, dq)
        return np.array(c).ravel(), np.array(v).ravel()

    def com_acceleration(self, q, dq, ddq) -> np.ndarray:
        return np.array(self._com_a(q, dq, ddq)).ravel()

    def centroidal_momentum(self, q, dq) -> float:
        return float(self._centroidal(q, dq))

    def centroidal_momentum_rate(self, q, dq, ddq) -> float:
        return float(self._centroidal_rate(q, dq, ddq))

    def inertial_minus_gravity_wrench(self, q, dq, ddq) -> np.ndarray:
        """(R_x, R_y, M_O): m (a_G - g) and its moment at O plus dH_G/dt (paper eq. 1)."""
        m = self.params.total_mass_kg
        c, _ = self.com(q, dq)
        force = m * (self.com_acceleration(q, dq, ddq) - np.array([0.0, -self.params.gravity_m_s2]))
        moment = c[0] * force[1] - c[1] * force[0] + self.centroidal_momentum_rate(q, dq, ddq)
        return np.array([force[0], force[1], moment])

    def thigh_wrench_generalized_force(self, q, force, moment_at_origin) -> np.ndarray:
        """Generalised force (n,) of a wrench (force (2,) N, moment at O N m) on the thigh."""
        knee, jac_knee, omega = (np.array(v) for v in self._thigh(q))
        knee, omega = knee.ravel(), omega.ravel()
        # Velocity of the thigh-fixed point at O: v_knee + omega e_z x (O - knee).
        lever = -knee
        jac_origin = jac_knee + np.outer([-lever[1], lever[0]], omega)
        return jac_origin.T @ np.asarray(force) + omega * moment_at_origin

    def hip(self, q) -> np.ndarray:
        return np.array(self._hip(q)).ravel()


@functools.lru_cache(maxsize=None)
def reference(mass_kg: float = 92.0, height_m: float = 1.93, floating: bool = False) -> ReferenceBody:
    """Cached reference model of a subject (default: the paper's, 92 kg and 1.93 m)."""
    return ReferenceBody(BodyParameters.from_subject(mass_kg, height_m), floating)
