"""The paper's quantities from full-body joint trajectories: CoM, H_G and W_i − W_gr at O.

As for the 3-R model (:mod:`components.body.analysis.dynamics`), the reconstructed coordinates
are filtered without lag (6th-order 5 Hz Butterworth, forwards and backwards) and
differentiated; then, frame by frame, Pinocchio's centroidal momentum and its time
derivative (``computeCentroidalMomentumTimeVariation``) give m·a_G and dH_G/dt, and

    R   = m a_G − m g
    M^O = OG × (m a_G − m g) + dH_G/dt

is the inertial − gravity wrench (eq. 1) that a plate under subject and chair reads. The
results are given in 3-D (lab frame) and in the sagittal frame of the 3-R analysis
(``force_x`` anterior, ``force_y`` up, ``moment_z_ankle`` about the lateral axis at O).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from components.body.analysis.sagittal import SagittalFrame
from components.forceplate.offline import process_motion_recording

from .model import FullBodyModel


@dataclass(frozen=True)
class FullBodyMotion:
    """Filtered full-body motion and what the model derives from it, one row per frame.

    Attributes
    ----------
    time_s : (n,) s
    q, dq, ddq : (n, nq)
    com_lab_m : (n, 3) m
    force_lab_n, moment_lab_o_nm : (n, 3)
        Inertial − gravity wrench, the moment at O (lab frame).
    momentum_lab : (n, 3) kg.m2/s
        Angular momentum about the CoM (lab frame).
    com_m : (n, 2) m
        CoM in the sagittal frame (x anterior, y up, from O).
    wrench : (n, 3) N, N, N.m
        ``force_x, force_y, moment_z_ankle`` in the sagittal frame.
    angular_momentum_com : (n,) kg.m2/s
        About the CoM, lateral (+z) component.
    """

    time_s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    com_lab_m: np.ndarray
    force_lab_n: np.ndarray
    moment_lab_o_nm: np.ndarray
    momentum_lab: np.ndarray
    com_m: np.ndarray
    wrench: np.ndarray
    angular_momentum_com: np.ndarray


def centroidal_wrench(model: FullBodyModel, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                      origin_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """CoM, inertial − gravity force and moment at ``origin_m``, and H_G, at one state (lab frame)."""
    m, d = model.model, model.data
    pin.computeCentroidalMomentumTimeVariation(m, d, q, dq, ddq)
    com = d.com[0].copy()
    gravity = m.gravity.linear
    mass = d.mass[0]
    force = d.dhg.linear - mass * gravity
    moment = np.cross(com - origin_m, force) + d.dhg.angular
    return com, force, moment, d.hg.angular.copy()


def unwrap_rotations(model: FullBodyModel, q: np.ndarray) -> np.ndarray:
    """``q`` with revolute coordinates made continuous (no 2π jumps) before filtering."""
    q = np.array(q, float)
    revolute = np.array([not j.prismatic for j in model.params.joints])
    q[:, revolute] = np.unwrap(q[:, revolute], axis=0)
    return q


def inverse_dynamics(model: FullBodyModel, time_s: np.ndarray, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
                     frame: SagittalFrame) -> FullBodyMotion:
    """Model quantities of a motion given with its derivatives (no filtering)."""
    n = len(q)
    com = np.empty((n, 3))
    force = np.empty((n, 3))
    moment = np.empty((n, 3))
    momentum = np.empty((n, 3))
    for i in range(n):
        com[i], force[i], moment[i], momentum[i] = centroidal_wrench(model, q[i], dq[i], ddq[i], frame.origin_m)
    wrench = np.column_stack([frame.project_vector(force), moment @ frame.lateral])
    return FullBodyMotion(np.asarray(time_s, float), q, dq, ddq, com, force, moment, momentum, frame.project(com), wrench,
                          momentum @ frame.lateral)


def motion_quantities(model: FullBodyModel, time_s: np.ndarray, q_raw: np.ndarray, rate_hz: float, frame: SagittalFrame,
                      cutoff_hz: float = 5.0, order: int = 6) -> FullBodyMotion:
    """Filter the reconstructed coordinates (zero phase), differentiate, apply the model."""
    q, dq, ddq = process_motion_recording(unwrap_rotations(model, q_raw), rate_hz, cutoff_hz, order)
    return inverse_dynamics(model, time_s, q, dq, ddq, frame)
