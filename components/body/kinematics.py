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

import math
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
        self._mass_list, self._inertia_list = [float(m) for m in masses], [float(i) for i in inertias]
        self.coms = coms
        self.joints = joints
        self.total_mass_kg = params.total_mass_kg
        self.static_mass_kg = 0.0 if floating_foot else params.foot_mass_kg
        self.static_com = np.array([params.foot_com_x_m, params.foot_com_y_m])
        # Plain floats: the same sums also run on CasADi scalars, which NumPy scalars would
        # turn into object arrays.
        self._static_moment = (float(self.static_mass_kg * self.static_com[0]),
                               float(self.static_mass_kg * self.static_com[1]))
        self.first_segment = 1 if floating_foot else 0
        self.gravity = np.array([0.0, -params.gravity_m_s2])

    @property
    def bodies(self) -> int:
        """Number of moving bodies."""
        return len(self.masses)

    def frames(self, z, dz=None, ddz=None) -> list[tuple[float, ...]]:
        """Per moving body: ``(cos, sin, omega, alpha, px, py, vx, vy, ax, ay)`` of its frame.

        The frame's origin is the body's proximal joint; scalar arithmetic, as these small
        chains are evaluated every communication step and NumPy's per-call cost dominates.
        """
        n = self.n
        z = [float(v) for v in z]
        dz = [0.0] * n if dz is None else [float(v) for v in dz]
        ddz = [0.0] * n if ddz is None else [float(v) for v in ddz]
        return self.frames_of(z, dz, ddz, math.cos, math.sin)

    def frames_of(self, z, dz, ddz, cos, sin) -> list[tuple]:
        """:meth:`frames` for sequences of any scalar type with ``cos`` and ``sin`` of that type.

        Floats with :mod:`math` give :meth:`frames`; CasADi ``SX`` scalars with ``casadi.cos``
        and ``casadi.sin`` give the same kinematics as an expression graph, so the compiled
        outputs (:mod:`components.body.output_function`) share these formulas.

        Parameters
        ----------
        z, dz, ddz : sequences of n scalars
            Generalised coordinates, velocities and accelerations (m or rad, per s, per s2).
        cos, sin : callables on one scalar
        """
        px, py = 0.0, self.params.ankle_height_m
        vx = vy = ax = ay = 0.0
        theta = omega = alpha = 0.0
        frames = []
        if self.floating_foot:
            px, py, vx, vy, ax, ay = z[0], py + z[1], dz[0], dz[1], ddz[0], ddz[1]
            theta, omega, alpha = z[2], dz[2], ddz[2]
            frames.append((cos(theta), sin(theta), omega, alpha, px, py, vx, vy, ax, ay))
            z, dz, ddz = z[3:], dz[3:], ddz[3:]
        c = s = None
        for k in range(3):
            if k > 0:
                # The joint sits at the end of the previous segment (along its axis).
                length = self.joints[self.first_segment + k][1]
                dx, dy = -s * length, c * length
                px, py = px + dx, py + dy
                vx, vy = vx - omega * dy, vy + omega * dx
                ax, ay = ax - alpha * dy - omega * omega * dx, ay + alpha * dx - omega * omega * dy
            theta, omega, alpha = theta + z[k], omega + dz[k], alpha + ddz[k]
            c, s = cos(theta), sin(theta)
            frames.append((c, s, omega, alpha, px, py, vx, vy, ax, ay))
        return frames

    @staticmethod
    def point_from(frame: tuple[float, ...], local: tuple[float, float]) -> tuple[float, ...]:
        """``(px, py, vx, vy, ax, ay)`` of a point at ``local`` (m) in a frame of :meth:`frames`."""
        c, s, omega, alpha, px, py, vx, vy, ax, ay = frame
        dx, dy = c * local[0] - s * local[1], s * local[0] + c * local[1]
        w2 = omega * omega
        return (px + dx, py + dy, vx - omega * dy, vy + omega * dx,
                ax - alpha * dy - w2 * dx, ay + alpha * dx - w2 * dy)

    def point(self, point: BodyPoint, z, dz=None, ddz=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration of a body-fixed point, each (2,) in m, m/s, m/s2."""
        x = self.point_from(self.frames(z, dz, ddz)[point.body], point.local_m)
        return np.array(x[0:2]), np.array(x[2:4]), np.array(x[4:6])

    def point_jacobian(self, point: BodyPoint, z) -> np.ndarray:
        """``(2, n)`` Jacobian of a body-fixed point (velocity is linear in ``dz``)."""
        return np.column_stack([self.point(point, z, np.eye(self.n)[k])[1] for k in range(self.n)])

    def com_point(self, body: int) -> BodyPoint:
        """The CoM of moving body ``body`` as a :class:`BodyPoint`."""
        return BodyPoint(body, self.coms[body])

    def generalized_gravity(self, z) -> np.ndarray:
        """``(n,)`` generalised gravity forces (right-hand side of the equations of motion), N m or N."""
        return sum(m * self.point_jacobian(self.com_point(i), z).T @ self.gravity for i, m in enumerate(self.masses))

    def motion(self, z, dz, ddz, frames=None) -> ChainMotion:
        """Whole-body CoM kinematics and centroidal angular momentum at ``(z, dz, ddz)``.

        ``frames`` from :meth:`frames` of the same state may be passed to save their cost.
        """
        frames = self.frames(z, dz, ddz) if frames is None else frames
        gx, gy, vx, vy, ax, ay, momentum, rate = self.motion_of(frames)
        return ChainMotion(np.array([gx, gy]), np.array([vx, vy]), np.array([ax, ay]), momentum, rate)

    def motion_of(self, frames) -> tuple:
        """:meth:`motion` from frames of any scalar type (see :meth:`frames_of`), as scalars.

        Returns
        -------
        tuple
            ``(gx, gy, vx, vy, ax, ay, momentum, rate)``: CoM (m), its velocity (m/s) and
            acceleration (m/s2), angular momentum about the CoM (kg m2/s) and its rate
            (kg m2/s2).
        """
        points = [self.point_from(f, local) for f, local in zip(frames, self.coms)]
        total = self.total_mass_kg
        sums = [0.0] * 6
        for m, x in zip(self._mass_list, points):
            for i in range(6):
                sums[i] += m * x[i]
        gx = (sums[0] + self._static_moment[0]) / total
        gy = (sums[1] + self._static_moment[1]) / total
        momentum = rate = 0.0
        for m, inertia, x, f in zip(self._mass_list, self._inertia_list, points, frames):
            rx, ry = x[0] - gx, x[1] - gy
            momentum += m * (rx * x[3] - ry * x[2]) + inertia * f[2]
            # d/dt of the sum: the terms (v_i - v_G) x m_i v_i add up to zero.
            rate += m * (rx * x[5] - ry * x[4]) + inertia * f[3]
        return (gx, gy, sums[2] / total, sums[3] / total, sums[4] / total, sums[5] / total, momentum, rate)
