"""The Exudyn plant and the controller's CasADi model (components/body/symbolic.py) agree."""

import numpy as np
import pytest

from components.body.anthropometrics import BodyParameters, seat_contact_point
from components.body.contact import ContactSettings
from components.body.exudyn_model import ExudynBody

symbolic = pytest.importorskip("components.body.symbolic")


@pytest.fixture(scope="module")
def models():
    params = BodyParameters.from_subject(92.0, 1.93)
    body = ExudynBody(params, ContactSettings(seat_contact=False, joint_limits=False))
    body.initialize(np.zeros(3), static=False)
    body.set_torques(np.zeros(3))
    return body, symbolic.SymbolicBody(params)


def test_mass_matrix_bias_and_gravity_agree(models):
    body, model = models
    rng = np.random.default_rng(11)
    for _ in range(10):
        q, dq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-3.0, 3.0, 3)
        body.set_state(q, dq)
        mass = model.mass_matrix(q)
        assert np.abs(body.mass_matrix() - mass).max() <= 1e-9 * np.abs(mass).max()
        rhs = model.gravity(q) - model.bias(q, dq)
        assert np.abs(body.right_hand_side() - rhs).max() <= 1e-9 * np.abs(rhs).max()


def test_com_and_centroidal_momentum_agree(models):
    body, model = models
    rng = np.random.default_rng(12)
    for _ in range(10):
        q, dq = rng.uniform(-1.5, 1.5, 3), rng.uniform(-3.0, 3.0, 3)
        motion = body.chain.motion(q, dq, np.zeros(3))
        assert np.allclose(motion.com, model.position("com", q), rtol=0, atol=1e-12)
        momentum = model.centroidal_momentum(q, dq)
        assert abs(motion.angular_momentum_com - momentum) <= 1e-9 * abs(momentum)
        assert np.allclose(body.chain.point(body.head_point, q)[0], model.position("head", q), atol=1e-12)
        assert np.allclose(seat_contact_point(body.params, q), model.position("seat", q), atol=1e-12)
