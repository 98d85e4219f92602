"""The full-body dynamics against physics, with a second implementation (tests/fullbody/reference_tree.py).

Pinocchio's RNEA against a CasADi Lagrangian of the same parameters; the wrench at O (the
analysis' route through the centroidal momentum) against the whole-body Newton–Euler balance;
momentum and energy conservation of the free-floating body without gravity under Pinocchio's
ABA; and eq. (1) on a synthetic full-body motion: the inertial − gravity wrench, applied to
the body as the only external wrench with the joint torques, reproduces the motion's
accelerations, virtual DOF included.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from reference_tree import ReferenceTree

from components.body.analysis.sagittal import SagittalFrame
from components.fullbody.dynamics import centroidal_wrench, inverse_dynamics, motion_quantities
from components.fullbody.model import build_model
from components.fullbody.parameters import FullBodyParameters

# A subject unlike the defaults, with unequal sides, so that no symmetry hides an error.
SCALES = {"thigh_r": 1.05, "thigh_l": 0.97, "shank_l": 1.08, "upper_arm_r": 0.9, "pelvis": 1.1, "torso": 0.95}


@pytest.fixture(scope="module")
def params():
    return FullBodyParameters.from_subject(63.0, 1.68, SCALES)


@pytest.fixture(scope="module")
def reference(params):
    return ReferenceTree(params)


def _state(rng, n):
    q = rng.uniform(-0.6, 0.6, n)
    q[:3] = rng.uniform(-1.0, 1.0, 3)
    return q, rng.normal(0.0, 1.5, n), rng.normal(0.0, 4.0, n)


def test_kinematics_agree_with_the_reference(params, reference):
    model = build_model(params)
    rng = np.random.default_rng(1)
    for _ in range(5):
        q, _, _ = _state(rng, params.n_dof)
        ours = model.joint_positions(q)
        theirs = np.asarray(reference.origins(q))
        for k, name in enumerate(reference.segment_names):
            np.testing.assert_allclose(ours[name], theirs[k], atol=1e-12)


def test_rnea_equals_the_lagrangian_of_the_reference(params, reference):
    model = build_model(params)
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(10):
        q, dq, ddq = _state(rng, params.n_dof)
        tau = pin.rnea(model.model, model.data, q, dq, ddq)
        tau_ref = np.asarray(reference.lagrangian_forces(q, dq, ddq)).ravel()
        worst = max(worst, np.max(np.abs(tau - tau_ref)) / np.max(np.abs(tau_ref)))
    print(f"RNEA vs CasADi Lagrangian, 42 generalised forces, 10 random states: {worst:.1e} relative")
    assert worst < 1e-9


def test_wrench_at_a_point_equals_the_whole_body_newton_euler(params, reference):
    model = build_model(params)
    rng = np.random.default_rng(3)
    weight = params.mass_kg * params.gravity_m_s2
    for _ in range(10):
        q, dq, ddq = _state(rng, params.n_dof)
        point = rng.normal(0.0, 0.5, 3)
        com, force, moment, _ = centroidal_wrench(model, q, dq, ddq, point)
        force_ref, moment_ref = reference.inertial_minus_gravity(q, dq, ddq, point)
        np.testing.assert_allclose(force, force_ref, atol=1e-9 * weight)
        np.testing.assert_allclose(moment, moment_ref, atol=1e-9 * weight)
        np.testing.assert_allclose(com, np.asarray(reference.momentum(q, dq)[2]).ravel(), atol=1e-12)
        # eq. (4): the generalised forces of the virtual translations are the wrench's force
        tau = pin.rnea(model.model, model.data, q, dq, ddq)
        np.testing.assert_allclose(tau[:3], force, atol=1e-9 * weight)


def test_free_floating_body_without_gravity_keeps_its_momentum_and_energy(params, reference):
    """ABA with zero torques, RK4 over 1 s; momenta from the reference implementation."""
    floating = params.with_gravity(0.0)
    model = build_model(floating)
    ref = ReferenceTree(floating)
    rng = np.random.default_rng(4)
    q, dq, _ = _state(rng, params.n_dof)
    dq *= 0.3
    tau = np.zeros(params.n_dof)

    def f(x):
        return np.concatenate([x[params.n_dof:], pin.aba(model.model, model.data, x[:params.n_dof], x[params.n_dof:], tau)])

    x = np.concatenate([q, dq])
    start = [np.asarray(v, float).ravel() for v in ref.momentum(q, dq)[:2]] + [float(ref.energy(q, dq)[0])]
    h = 1e-3
    for _ in range(1000):
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q1, dq1 = x[:params.n_dof], x[params.n_dof:]
    end = [np.asarray(v, float).ravel() for v in ref.momentum(q1, dq1)[:2]] + [float(ref.energy(q1, dq1)[0])]
    moved = np.max(np.abs(q1 - q))
    drift = [np.linalg.norm(end[0] - start[0]) / np.linalg.norm(start[0]),
             np.linalg.norm(end[1] - start[1]) / np.linalg.norm(start[1]), abs(end[2] - start[2]) / start[2]]
    print(f"1 s of free flight (joints moved up to {moved:.2f}): relative drift of linear momentum {drift[0]:.1e}, "
          f"angular momentum {drift[1]:.1e}, kinetic energy {drift[2]:.1e}")
    assert moved > 0.3  # the body did move
    assert max(drift) < 1e-7  # RK4's truncation error, h = 1 ms


def _synthetic_motion(params, rate_hz=100.0, duration_s=3.0):
    """Smooth sinusoids on every DOF: q, exact dq and ddq."""
    rng = np.random.default_rng(5)
    n = params.n_dof
    t = np.arange(0.0, duration_s, 1.0 / rate_hz)
    amplitude = rng.uniform(0.05, 0.4, n)
    amplitude[:3] = rng.uniform(0.02, 0.1, 3)
    omega = 2 * np.pi * rng.uniform(0.3, 1.2, n)
    phase = rng.uniform(0, 2 * np.pi, n)
    offset = rng.uniform(-0.3, 0.3, n)
    s = np.sin(omega * t[:, None] + phase)
    c = np.cos(omega * t[:, None] + phase)
    return t, offset + amplitude * s, amplitude * omega * c, -amplitude * omega**2 * s


def test_eq1_the_wrench_at_o_is_what_the_environment_must_apply(params, reference):
    """Synthetic motion: W_i − W_gr at O, applied on the pelvis with the joint torques, gives back ddq."""
    model = build_model(params)
    t, q, dq, ddq = _synthetic_motion(params)
    frame = SagittalFrame(np.array([0.05, 0.0, 0.1]), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]))
    motion = inverse_dynamics(model, t, q, dq, ddq, frame)
    pelvis = model.segment_joint["pelvis"]
    worst = 0.0
    for i in range(0, len(t), 15):
        tau = pin.rnea(model.model, model.data, q[i], dq[i], ddq[i])
        tau[:6] = 0.0  # the virtual DOF have no actuator: the environment supplies them
        pin.forwardKinematics(model.model, model.data, q[i])
        force, moment_o = motion.force_lab_n[i], motion.moment_lab_o_nm[i]
        at_lab_origin = pin.Force(force, moment_o + np.cross(frame.origin_m, force))
        fext = [pin.Force.Zero() for _ in range(model.model.njoints)]
        fext[pelvis] = model.data.oMi[pelvis].actInv(at_lab_origin)
        accel = pin.aba(model.model, model.data, q[i], dq[i], tau, fext)
        worst = max(worst, np.max(np.abs(accel - ddq[i])))
        force_ref, moment_ref = reference.inertial_minus_gravity(q[i], dq[i], ddq[i], frame.origin_m)
        np.testing.assert_allclose(motion.force_lab_n[i], force_ref, atol=1e-8)
        np.testing.assert_allclose(motion.moment_lab_o_nm[i], moment_ref, atol=1e-8)
    print(f"eq. (1): accelerations recovered from the wrench at O to {worst:.1e} (rad or m)/s2")
    assert worst < 1e-8
    # the sagittal projection is the lab's x, y and z-moment here
    np.testing.assert_allclose(motion.wrench[:, :2], motion.force_lab_n[:, :2])
    np.testing.assert_allclose(motion.wrench[:, 2], motion.moment_lab_o_nm[:, 2])


def test_filtered_and_differentiated_motion_gives_the_exact_wrench(params):
    """The processing chain (5 Hz zero-phase filter, central differences) on a slow synthetic motion."""
    model = build_model(params)
    t, q, dq, ddq = _synthetic_motion(params)
    frame = SagittalFrame(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]))
    exact = inverse_dynamics(model, t, q, dq, ddq, frame)
    processed = motion_quantities(model, t, q, 100.0, frame)
    inner = slice(50, -50)  # away from the filter's edges
    weight = params.mass_kg * params.gravity_m_s2
    force_err = np.max(np.abs(processed.wrench[inner, :2] - exact.wrench[inner, :2])) / weight
    moment_err = np.max(np.abs(processed.wrench[inner, 2] - exact.wrench[inner, 2]))
    print(f"processed vs exact: force {100 * force_err:.2f} %BW, moment {moment_err:.2f} N.m (max)")
    assert force_err < 0.02 and moment_err < 5.0
