"""A second implementation of the full-body tree's dynamics, independent of Pinocchio.

Forward kinematics written out from :class:`FullBodyParameters` (rotation matrices by
Rodrigues' formula), velocities and accelerations by CasADi's algorithmic differentiation,
and the dynamics two ways: the Lagrangian (d/dt ∂T/∂q̇ − ∂T/∂q + ∂V/∂q) and the whole-body
Newton–Euler balance (rates of change of linear momentum and of angular momentum about a fixed
point). Only the parameters are shared with the code under test.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from components.fullbody.parameters import FullBodyParameters


def _rotation(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = ca.SX(np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]))
    return ca.SX.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


class ReferenceTree:
    """CasADi functions of (q, dq, ddq) for a :class:`FullBodyParameters` in a lab frame.

    Parameters
    ----------
    params : FullBodyParameters
    vertical_axis : int
        Lab axis opposite to gravity.
    """

    def __init__(self, params: FullBodyParameters, vertical_axis: int = 1):
        n = params.n_dof
        q, dq, ddq = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n)
        g = np.zeros(3)
        g[vertical_axis] = -params.gravity_m_s2
        pose = {}
        k = 0
        bodies = []  # (mass, com world, R, inertia diag)
        for seg in params.segments:
            R, p = (ca.SX.eye(3), ca.SX.zeros(3)) if not seg.parent else pose[seg.parent]
            p = p + R @ ca.SX(np.asarray(seg.origin_m))
            for joint in seg.joints:
                if joint.prismatic:
                    p = p + R @ ca.SX(np.asarray(joint.axis, float)) * q[k]
                else:
                    R = R @ _rotation(joint.axis, q[k])
                k += 1
            pose[seg.name] = (R, p)
            if seg.mass_kg > 0:
                bodies.append((seg.mass_kg, p + R @ ca.SX(np.asarray(seg.com_m)), R, np.diag(seg.inertia_kgm2)))
        self.origins = ca.Function("origins", [q], [ca.horzcat(*[pose[s.name][1] for s in params.segments]).T])
        self.segment_names = tuple(s.name for s in params.segments)

        kinetic = 0
        potential = 0
        linear = ca.SX.zeros(3)
        angular = ca.SX.zeros(3)  # about the lab origin
        mass = 0
        com = ca.SX.zeros(3)
        for m, c, R, inertia in bodies:
            v = ca.jtimes(c, q, dq)
            Rdot = ca.reshape(ca.jtimes(ca.reshape(R, 9, 1), q, dq), 3, 3)
            W = Rdot @ R.T
            omega = ca.vertcat(W[2, 1], W[0, 2], W[1, 0])
            I_world = R @ ca.SX(inertia) @ R.T
            kinetic += 0.5 * m * ca.dot(v, v) + 0.5 * ca.dot(omega, I_world @ omega)
            potential += -m * ca.dot(ca.SX(g), c)
            linear += m * v
            angular += ca.cross(c, m * v) + I_world @ omega
            mass += m
            com += m * c
        com = com / mass
        p_T = ca.gradient(kinetic, dq)
        tau = ca.jtimes(p_T, dq, ddq) + ca.jtimes(p_T, q, dq) - ca.gradient(kinetic, q) + ca.gradient(potential, q)
        self.mass = float(mass)
        self.gravity = g
        self.lagrangian_forces = ca.Function("tau", [q, dq, ddq], [tau])
        self.momentum = ca.Function("momentum", [q, dq], [linear, angular, com])
        self.energy = ca.Function("energy", [q, dq], [kinetic, potential])
        # Rates of change of the momenta along a motion (q, dq, ddq): the inertial wrench.
        state, rate = ca.vertcat(q, dq), ca.vertcat(dq, ddq)
        self.momentum_rate = ca.Function("momentum_rate", [q, dq, ddq],
                                         [ca.jtimes(linear, state, rate), ca.jtimes(angular, state, rate), com])

    def inertial_minus_gravity(self, q, dq, ddq, point) -> tuple[np.ndarray, np.ndarray]:
        """Force and moment about ``point`` of the inertial − gravity wrench (Newton–Euler, whole body)."""
        dl, dk, com = (np.asarray(x, float).ravel() for x in self.momentum_rate(q, dq, ddq))
        point = np.asarray(point, float)
        force = dl - self.mass * self.gravity
        # dK_point/dt = dK_0/dt − point × dL/dt for a fixed point; gravity acts at the CoM.
        moment = dk - np.cross(point, dl) - np.cross(com - point, self.mass * self.gravity)
        return force, moment
