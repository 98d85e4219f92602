"""After lift-off the plate's CoP is the ZMP of the inertial and gravity wrenches (paper II-D)."""

import numpy as np
import scipy.signal
from forceplate_harness import IDEAL, SAMPLE_PERIOD_S, held

MASS_KG = 92.0
INERTIA_KGM2 = 12.0  # about the CoM
GRAVITY = np.array([0.0, -9.81])
OMEGA = 2 * np.pi * 0.5  # a slow sway, well inside the 5 Hz pass band


def swaying_body(t: np.ndarray):
    """A rigid body standing on its feet: CoM position and acceleration (n, 2), angular
    acceleration (n,), from a smooth prescribed motion."""
    com = np.column_stack([0.03 + 0.04 * np.sin(OMEGA * t), 1.0 + 0.05 * (1 - np.cos(OMEGA * t))])
    com_acc = np.column_stack([-0.04 * OMEGA**2 * np.sin(OMEGA * t),
                               0.05 * OMEGA**2 * np.cos(OMEGA * t)])
    angular_acc = -0.1 * OMEGA**2 * np.sin(OMEGA * t)
    return com, com_acc, angular_acc


def cross_z(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]


def inertial_minus_gravity_wrench(t: np.ndarray):
    """``W_i->sbj - W_gr->sbj`` at O: force (n, 2) and moment (n,), from the paper's
    ``R_i = m a_G``, ``M_i^O = m OG x a_G + dH/dt``, ``R_gr = m g``, ``M_gr^O = m OG x g``."""
    com, com_acc, angular_acc = swaying_body(t)
    gravity = np.tile(GRAVITY, (len(t), 1))
    force = MASS_KG * com_acc - MASS_KG * gravity
    moment = (MASS_KG * cross_z(com, com_acc) + INERTIA_KGM2 * angular_acc
              - MASS_KG * cross_z(com, gravity))
    return force, moment


def zmp_x(force: np.ndarray, moment: np.ndarray) -> np.ndarray:
    """``OZ = n x M^O / (R . n)`` with ``n = +y``: the point of y = 0 where the moment of the
    inertial minus gravity wrench vanishes.

    The paper prints the ZMP with ``M x n`` and the CoP with ``n x M``; solving
    ``(M^O - OZ x R) x n = 0`` for ``OZ`` in the plane gives ``n x M``, the sign that makes
    the ZMP equal the CoP after lift-off as the paper states.
    """
    return moment / force[:, 1]


def test_cop_equals_zmp_of_the_inertial_wrench_after_lift_off(plate):
    n = 800
    t = np.arange(n) * SAMPLE_PERIOD_S
    force, moment = inertial_minus_gravity_wrench(t)
    # After lift-off the chair wrench is zero and eq. (1) gives the ground wrench.
    inputs = np.column_stack([force, moment, np.zeros((n, 3))])
    parameters = {**IDEAL, "plate_origin_x": -0.2, "plate_origin_y": -0.04}
    out = plate.run(held(inputs), n, parameters)
    assert np.all(out["cop_valid"] == 1.0)

    # Exactly: the CoP is the ZMP of the wrench as the plate's causal filter delivers it.
    sos = scipy.signal.butter(6, 5.0, fs=100.0, output="sos")
    zi = scipy.signal.sosfilt_zi(sos)
    force_y_seen, _ = scipy.signal.sosfilt(sos, force[:, 1], zi=zi * force[0, 1])
    moment_seen, _ = scipy.signal.sosfilt(sos, moment, zi=zi * moment[0])
    np.testing.assert_allclose(out["cop_x"], moment_seen / force_y_seen, rtol=0, atol=1e-12)

    # Within filter lag: the CoP follows the true ZMP late by the filter's group delay.
    b, a = scipy.signal.sos2tf(sos)
    _, delay_samples = scipy.signal.group_delay((b, a), w=[OMEGA * SAMPLE_PERIOD_S])
    lag_s = delay_samples[0] * SAMPLE_PERIOD_S
    late_force, late_moment = inertial_minus_gravity_wrench(t - lag_s)
    settled = t > 1.0
    lag_error = out["cop_x"][settled] - zmp_x(late_force, late_moment)[settled]
    raw_error = out["cop_x"][settled] - zmp_x(force, moment)[settled]
    assert np.max(np.abs(lag_error)) < 2e-4  # m
    assert np.max(np.abs(raw_error)) > 10 * np.max(np.abs(lag_error))
