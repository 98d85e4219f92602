"""Longer studies of the body's numerics (``pytest -m slow``)."""

import numpy as np
import pytest
from drive import column, make_body, run
from reference_lagrangian import reference

from components.body.anthropometrics import BodyParameters
from components.body.contact import ContactSettings
from components.body.exudyn_model import ExudynBody

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("internal_step_s, bound", [(1e-3, 1e-5), (5e-4, 1e-6), (2.5e-4, 1e-7)])
def test_energy_drift_of_a_violent_fall_shrinks_with_the_step(internal_step_s, bound):
    """Falling from near upright the HAT whips round at ~70 rad/s: RK4's fifth-order error shows."""
    ref = reference()
    body = ExudynBody(BodyParameters.from_subject(92.0, 1.93), ContactSettings(seat_contact=False, joint_limits=False),
                      internal_step_s=internal_step_s)
    body.initialize(np.array([0.3, 0.5, -0.4]), static=False)
    body.set_torques(np.zeros(3))
    z, dz, _ = body.state()
    initial = ref.energy(z, dz)
    drift = 0.0
    for k in range(1, 3001):
        body.advance_to(k * 1e-3)
        z, dz, _ = body.state()
        drift = max(drift, abs(ref.energy(z, dz) - initial))
    assert drift <= bound * abs(initial)


@pytest.mark.parametrize("integrator, internal_step_s", [("rk4", None), ("generalized_alpha", 1e-3)])
def test_contact_feet_seated_at_rest_for_three_seconds(integrator, internal_step_s):
    body = make_body(foot_model="contact", integrator=integrator, internal_step_s=internal_step_s)
    weight = body.plant.params.total_mass_kg * body.plant.params.gravity_m_s2
    tau = body.static_torques
    _, rows = run(body, lambda t, q, dq: tau, 3.0)
    vertical = rows[:, column("ground_fy")] + rows[:, column("chair_fy")]
    assert np.abs(vertical - weight).max() <= 1e-6 * weight
    assert np.abs(rows[:, 3:6]).max() < 1e-6
