"""Exudyn's body against an independent Lagrangian: mass matrix, bias forces, CoM, momentum."""

import numpy as np
import pytest
from reference_lagrangian import reference

from components.body.anthropometrics import BodyParameters
from components.body.contact import ContactSettings
from components.body.exudyn_model import ExudynBody

FREE = ContactSettings(seat_contact=False, joint_limits=False)


def random_states(n, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        z = rng.uniform(-1.5, 1.5, n)
        dz = rng.uniform(-3.0, 3.0, n)
        if n == 6:
            z[:3] = rng.uniform(-0.2, 0.2, 3)
            z[1] = 1.0 + rng.uniform(0.0, 0.5)  # lifted: heel and toe contacts open
        yield z, dz


def free_body(foot_model):
    body = ExudynBody(BodyParameters.from_subject(92.0, 1.93), FREE, foot_model=foot_model)
    body.initialize(np.zeros(3), static=False, foot_pose=(0.0, 1.0, 0.0))
    body.set_torques(np.zeros(3))
    return body


@pytest.mark.parametrize("foot_model", ["welded", "contact"])
def test_mass_matrix_and_bias_forces_match_the_lagrangian(foot_model):
    body = free_body(foot_model)
    ref = reference(floating=foot_model == "contact")
    for z, dz in random_states(body.n, 10, seed=1):
        body.set_state(z, dz)
        mass = body.mass_matrix()
        expected_mass = ref.mass_matrix(z)
        assert np.abs(mass - expected_mass).max() <= 1e-9 * np.abs(expected_mass).max()
        # Exudyn's right-hand side with zero torques and no contacts is G - N.
        rhs = body.right_hand_side()
        expected_rhs = ref.gravity(z) - ref.bias(z, dz)
        assert np.abs(rhs - expected_rhs).max() <= 1e-9 * np.abs(expected_rhs).max()


@pytest.mark.parametrize("foot_model", ["welded", "contact"])
def test_com_and_centroidal_angular_momentum_match_the_lagrangian(foot_model):
    body = free_body(foot_model)
    ref = reference(floating=foot_model == "contact")
    rng = np.random.default_rng(7)
    for z, dz in random_states(body.n, 10, seed=2):
        ddz = rng.uniform(-10.0, 10.0, body.n)
        motion = body.chain.motion(z, dz, ddz)
        com, com_v = ref.com(z, dz)
        scale = np.abs(com).max()
        assert np.abs(motion.com - com).max() <= 1e-9 * scale
        assert np.abs(motion.com_velocity - com_v).max() <= 1e-9 * np.abs(com_v).max()
        com_a = ref.com_acceleration(z, dz, ddz)
        assert np.abs(motion.com_acceleration - com_a).max() <= 1e-9 * np.abs(com_a).max()
        momentum = ref.centroidal_momentum(z, dz)
        assert abs(motion.angular_momentum_com - momentum) <= 1e-9 * abs(momentum)
        rate = ref.centroidal_momentum_rate(z, dz, ddz)
        assert abs(motion.angular_momentum_com_rate - rate) <= 1e-9 * abs(rate)


def test_generalized_gravity_of_the_output_kinematics_matches_the_lagrangian():
    body = free_body("contact")
    ref = reference(floating=True)
    for z, _ in random_states(6, 5, seed=3):
        assert np.allclose(body.chain.generalized_gravity(z), ref.gravity(z), rtol=1e-10, atol=1e-9)
