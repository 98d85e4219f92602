"""Planar kinematics and momenta of the body chain in NumPy, for outputs and initialisation.

The Exudyn model integrates the dynamics; this module only maps a state (and its
acceleration) to the quantities the body reports: whole-body CoM, its velocity and
acceleration, angular momentum about the CoM and its rate, and points on the segments.

Generalised coordinates ``z`` follow the foot model:

- ``welded``: ``z = (q_ankle, q_knee, q_hip)``, the feet never move.
- ``contact``: ``z = (x, y, phi, q_ankle, q_knee, q_hip)`` with ``(x, y)`` the displacement of
  the ankle from its nominal position ``(0, ankle_height)`` and ``phi`` the foot's absolute
  angle (0 flat, about +z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.body.anthropometrics import BodyParameters


@dataclass(frozen=True)
class BodyPoint:
    """A point fixed on one body of the chain.

    Attributes
    ----------
    body : int
        Index into :attr:`PlanarChain.bodies` (0 is the foot when it floats).
    local_m : (2,) m
        Position in the body frame, from the body's proximal joint, in the zero configuration.
    """

    body: int
    local_m: tuple[float, float]


@dataclass
class ChainMotion:
    """Whole-body quantities at one instant; arrays are (2,) planar vectors in the world frame.

    Attributes
    ----------
    com, com_velocity, com_acceleration : (2,) m, m/s, m/s2
        Whole-body CoM, feet included.
    angular_momentum_com : float, kg m2/s
    angular_momentum_com_rate : float, kg m2/s2
    """

    com: np.ndarray
    com_velocity: np.ndarray
    com_acceleration: np.ndarray
    angular_momentum_com: float
    angular_momentum_com_rate: float


def _perp(v: np.ndarray) -> np.ndarray:
    """``e_z × v`` for a planar vector."""
    return np.array([-v[1], v[0]])


def _rotate(angle: float, v) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


class PlanarChain:
    """Foot (fixed or floating), shank, thigh and HAT as a planar serial chain.

    Parameters
    ----------
    params : BodyParameters
    floating_foot : bool
        False for the ``welded`` foot model, True for ``contact``.

    Attributes
    ----------
    n : int
        Number of generalised coordinates (3 or 6).
    masses : (nb,) kg
        Masses of the moving bodies (foot first when it floats).
    inertias : (nb,) kg m2
        Centroidal inertias of the moving bodies.
    """

    def __init__(self, params: BodyParameters, floating_foot: bool):
        self.params = params
        self.floating_foot = floating_foot
        self.n = 6 if floating_foot else 3
        h = params.ankle_height_m
        segments = params.segments
        masses = [s.mass_kg for s in segments]
        inertias = [s.inertia_com_kgm2 for s in segments]
        coms = [(0.0, s.com_from_proximal_m) for s in segments]
        # Joint of each moving body from its parent's joint, in the parent frame.
        joints = [(0.0, 0.0), (0.0, segments[0].length_m), (0.0, segments[1].length_m)]
        if floating_foot:
            masses.insert(0, params.foot_mass_kg)
            inertias.insert(0, params.foot_inertia_com_kgm2)
            coms.insert(0, (params.foot_com_x_m, params.foot_com_y_m - h))
            joints.insert(0, (0.0, 0.0))
        self.masses = np.array(masses)
        self.inertias = np.array(inertias)
        self.coms = coms
        self.joints = joints
        self.total_mass_kg = params.total_mass_kg
        self.static_mass_kg = 0.0 if floating_foot else params.foot_mass_kg
        self.static_com = np.array([params.foot_com_x_m, params.foot_com_y_m])
        self.first_segment = 1 if floating_foot else 0
        self.gravity = np.array([0.0, -params.gravity_m_s2])

    @property
    def bodies(self) -> int:
        """Number of moving bodies."""
        return len(self.masses)

    def _frames(self, z, dz, ddz):
        """Per moving body: angle, angular velocity and acceleration, joint position/velocity/acceleration."""
        z = np.asarray(z, float)
        dz = np.zeros(self.n) if dz is None else np.asarray(dz, float)
        ddz = np.zeros(self.n) if ddz is None else np.asarray(ddz, float)
        ankle = np.array([0.0, self.params.ankle_height_m])
        if self.floating_foot:
            p, v, a = ankle + z[0:2], dz[0:2].copy(), ddz[0:2].copy()
            theta, omega, alpha = z[2], dz[2], ddz[2]
            rel = z[3:6]
            drel, ddrel = dz[3:6], ddz[3:6]
        else:
            p, v, a = ankle, np.zeros(2), np.zeros(2)
            theta = omega = alpha = 0.0
            rel, drel, ddrel = z, dz, ddz
        frames = []
        if self.floating_foot:
            frames.append((theta, omega, alpha, p, v, a))
        for k in range(3):
            if k > 0:
                # The joint sits at the end of the previous segment.
                d = _rotate(theta, self.joints[self.first_segment + k])
                p = p + d
                v = v + omega * _perp(d)
                a = a + alpha * _perp(d) - omega**2 * d
            theta, omega, alpha = theta + rel[k], omega + drel[k], alpha + ddrel[k]
            frames.append((theta, omega, alpha, p, v, a))
        return frames

    def point(self, point: BodyPoint, z, dz=None, ddz=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of a body-fixed point, each (2,) in m, m/s, m/s2."""
        theta, omega, alpha, p, v, a = self._frames(z, dz, ddz)[point.body]
        d = _rotate(theta, point.local_m)
        return p + d, v + omega * _perp(d), a + alpha * _perp(d) - omega**2 * d

    def point_jacobian(self, point: BodyPoint, z) -> np.ndarray:
        """``(2, n)`` Jacobian of a body-fixed point (velocity is linear in ``dz``)."""
        return np.column_stack([self.point(point, z, np.eye(self.n)[k])[1] for k in range(self.n)])

    def com_point(self, body: int) -> BodyPoint:
        """The CoM of moving body ``body`` as a :class:`BodyPoint`."""
        return BodyPoint(body, self.coms[body])

    def angle_jacobian(self, body: int) -> np.ndarray:
        """``(n,)`` map from ``dz`` to the absolute angular velocity of ``body``."""
        row = np.zeros(self.n)
        if self.floating_foot:
            row[2] = 1.0
            row[3:3 + body] = 1.0
        else:
            row[:body + 1] = 1.0
        return row

    def generalized_gravity(self, z) -> np.ndarray:
        """``(n,)`` generalised gravity forces (right-hand side of the equations of motion), N m or N."""
        return sum(m * self.point_jacobian(self.com_point(i), z).T @ self.gravity for i, m in enumerate(self.masses))

    def motion(self, z, dz, ddz) -> ChainMotion:
        """Whole-body CoM kinematics and centroidal angular momentum at ``(z, dz, ddz)``."""
        frames = self._frames(z, dz, ddz)
        positions, velocities, accelerations = [], [], []
        for (theta, omega, alpha, p, v, a), local in zip(frames, self.coms):
            d = _rotate(theta, local)
            positions.append(p + d)
            velocities.append(v + omega * _perp(d))
            accelerations.append(a + alpha * _perp(d) - omega**2 * d)
        m = self.masses
        total = self.total_mass_kg
        com = (m @ np.array(positions) + self.static_mass_kg * self.static_com) / total
        com_v = m @ np.array(velocities) / total
        com_a = m @ np.array(accelerations) / total
        momentum = rate = 0.0
        for mi, ii, c, vel, acc, frame in zip(m, self.inertias, positions, velocities, accelerations, frames):
            r = c - com
            momentum += mi * (r[0] * vel[1] - r[1] * vel[0]) + ii * frame[1]
            # d/dt of the sum: the terms (v_i − v_G) × m_i v_i add up to zero.
            rate += mi * (r[0] * acc[1] - r[1] * acc[0]) + ii * frame[2]
        return ChainMotion(com, com_v, com_a, float(momentum), float(rate))
