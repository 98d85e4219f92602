"""The paper's quantities from joint trajectories: filtered motion, W_i − W_gr, H_G, ZMP.

Joint angles are low-pass filtered without lag and differentiated
(:func:`components.forceplate.offline.process_motion_recording`, 6th order, 5 Hz, as in
II-A/II-C); the model then gives, frame by frame, the whole-body CoM, the angular momentum
about it (Fig. 5) and the inertial − gravity wrench at O, which is what a plate under the
subject and the chair measures (eq. 1, Fig. 4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.body.symbolic import SymbolicBody
from components.forceplate.offline import centre_of_pressure, process_motion_recording

#: Below this vertical load (fraction of body weight) the ZMP is not computed.
ZMP_MIN_FORCE_FRACTION = 0.2


@dataclass(frozen=True)
class MotionQuantities:
    """Filtered motion and what the model derives from it, one row per frame.

    Attributes
    ----------
    time_s : (n,) s
    q, dq, ddq : (n, 3) rad, rad/s, rad/s2
        Filtered joint angles and their derivatives.
    com_m, com_velocity_m_s, com_acceleration_m_s2 : (n, 2)
        Whole-body CoM (feet included) in the sagittal frame.
    angular_momentum_com : (n,) kg.m2/s
        About the CoM, +z.
    wrench : (n, 3) N, N, N.m
        Inertial − gravity wrench on the subject: ``force_x``, ``force_y`` and the moment
        about +z at O (``moment_z_ankle``); equals the plate's reading (ground + chair).
    head_m, hip_m : (n, 2) m
        Model head vertex and hip joint centre.
    """

    time_s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    com_m: np.ndarray
    com_velocity_m_s: np.ndarray
    com_acceleration_m_s2: np.ndarray
    angular_momentum_com: np.ndarray
    wrench: np.ndarray
    head_m: np.ndarray
    hip_m: np.ndarray

    @property
    def hat_angle(self) -> np.ndarray:
        """Absolute HAT angle (n,) rad, < 0 leaning forward."""
        return self.q.sum(axis=1)


def _over_samples(function, *columns: np.ndarray) -> np.ndarray:
    """``function`` (a CasADi Function of per-sample vectors) on every row of ``columns``.

    Returns (n, rows, cols) for a matrix output, (n, rows) for a vector, (n,) for a scalar.
    """
    n = len(columns[0])
    out = np.array(function.map(n)(*[np.asarray(c, float).T for c in columns]))
    rows, cols = function.size1_out(0), function.size2_out(0)
    blocks = out.reshape(rows, n, cols).transpose(1, 0, 2)
    return blocks[:, 0, 0] if rows == cols == 1 else (blocks[:, :, 0] if cols == 1 else blocks)


def inverse_dynamics(body: SymbolicBody, time_s: np.ndarray, q: np.ndarray, dq: np.ndarray,
                     ddq: np.ndarray) -> MotionQuantities:
    """Model quantities of a motion given with its derivatives (no filtering).

    Every sample at once through the model's CasADi functions (``Function.map``).

    Parameters
    ----------
    body : SymbolicBody
    time_s : (n,) s
    q, dq, ddq : (n, 3) rad, rad/s, rad/s2
    """
    q, dq, ddq = (np.asarray(v, float) for v in (q, dq, ddq))
    com_point = body.points["com"]
    com = _over_samples(com_point.value, q)
    jac = _over_samples(com_point.jacobian, q)
    com_v = np.einsum("nij,nj->ni", jac, dq)
    com_a = np.einsum("nij,nj->ni", jac, ddq) + _over_samples(com_point.drift, q, dq)
    momentum = _over_samples(body.angular_momentum.value, q, dq)
    # With no chair force, the "ground wrench" of the model is the whole inertial − gravity
    # wrench: the force the plate under subject and chair reads (SymbolicBody.ground_wrench).
    origin = body.momentum_at_origin
    rate = np.einsum("nij,nj->ni", _over_samples(origin.jacobian, q), ddq) + _over_samples(origin.drift, q, dq)
    m, g = body.total_mass_kg, body.params.gravity_m_s2
    wrench = rate - np.column_stack([np.zeros(len(q)), np.full(len(q), -m * g), -m * g * com[:, 0]])
    head = _over_samples(body.points["head"].value, q)
    hip = _over_samples(body.points["hip"].value, q)
    return MotionQuantities(np.asarray(time_s, float), q, dq, ddq, com, com_v, com_a, momentum, wrench, head, hip)


def motion_quantities(body: SymbolicBody, time_s: np.ndarray, q_raw: np.ndarray, rate_hz: float,
                      cutoff_hz: float = 5.0, order: int = 6) -> MotionQuantities:
    """Filter the reconstructed angles (zero phase), differentiate, and apply the model.

    Parameters
    ----------
    body : SymbolicBody
    time_s : (n,) s
    q_raw : (n, 3) rad
        Reconstructed joint angles.
    rate_hz, cutoff_hz : float
    order : int
        Butterworth order of one pass (the paper's 6).
    """
    q, dq, ddq = process_motion_recording(q_raw, rate_hz, cutoff_hz, order)
    return inverse_dynamics(body, time_s, q, dq, ddq)


def zero_moment_point(wrench: np.ndarray, off_seat: np.ndarray, weight_n: float) -> tuple[np.ndarray, np.ndarray]:
    """ZMP on the ground from the inertial − gravity wrench, only while off the seat.

    Parameters
    ----------
    wrench : (n, 3) N, N, N.m
        ``force_x, force_y, moment_z_ankle``.
    off_seat : (n,) bool
        Frames after seat-off and before the next seat contact: the feet are the only contact.
    weight_n : float
        Body weight, N (the ZMP needs a vertical load above ``ZMP_MIN_FORCE_FRACTION`` of it).

    Returns
    -------
    zmp_x : (n,) m
        0 where undefined.
    zmp_valid : (n,) float
        1 where defined.
    """
    zmp, valid = centre_of_pressure(wrench[:, 1], wrench[:, 2], ZMP_MIN_FORCE_FRACTION * weight_n)
    valid = valid * np.asarray(off_seat, float)
    return np.where(valid > 0.5, zmp, 0.0), valid
