"""Seated at rest: the chair and the feet carry the weight; passive motion conserves energy."""

import numpy as np
import pytest
from drive import column, make_body, run
from reference_lagrangian import reference

from components.body.anthropometrics import BodyParameters
from components.body.contact import ContactSettings
from components.body.exudyn_model import ExudynBody


@pytest.mark.parametrize("foot_model, integrator", [("welded", "rk4"), ("contact", "rk4"),
                                                   ("welded", "generalized_alpha")])
def test_seated_at_rest_ground_plus_chair_carry_the_weight(foot_model, integrator):
    body = make_body(foot_model=foot_model, integrator=integrator)
    params = body.plant.params
    weight = params.total_mass_kg * params.gravity_m_s2
    tau = body.static_torques
    preload = body.plant.body.initial_contact_forces["seat"]
    assert body.plant.outputs[column("chair_normal_force")] == pytest.approx(preload, rel=1e-9)
    _, rows = run(body, lambda t, q, dq: tau, 0.5)
    # Started in static equilibrium: no jump in the contact force.
    assert np.abs(rows[:, column("chair_normal_force")] - preload).max() <= 1e-6 * preload
    vertical = rows[:, column("ground_fy")] + rows[:, column("chair_fy")]
    assert np.abs(vertical - weight).max() <= 1e-6 * weight
    assert np.abs(rows[:, column("ground_fx")] + rows[:, column("chair_fx")]).max() <= 1e-6 * weight
    # Seated with the thighs on the seat, the chair takes about three quarters of the weight.
    chair_share = rows[:, column("chair_fy")] / weight
    assert 0.65 < chair_share.min() and chair_share.max() < 0.85
    assert np.abs(rows[:, 3:9]).max() < 1e-8, "the held posture moved"
    assert rows[:, column("chair_contact")].min() == 1.0 and rows[:, column("cop_valid")].max() == 0.0
    assert np.all(rows[:, column("cop_x")] == 0.0) and np.all(rows[:, column("zmp_x")] == 0.0)


def test_passive_motion_conserves_energy_with_rk4_at_1_ms():
    ref = reference()
    body = ExudynBody(BodyParameters.from_subject(92.0, 1.93), ContactSettings(seat_contact=False, joint_limits=False),
                      integrator="rk4", internal_step_s=1e-3)
    # Hanging below the ankle and swinging: a triple pendulum with speeds up to ~10 rad/s.
    body.initialize(np.array([np.pi - 0.6, 0.5, -0.4]), static=False)
    body.set_torques(np.zeros(3))
    z, dz, _ = body.state()
    initial = ref.energy(z, dz)
    drift, fastest = 0.0, 0.0
    for k in range(1, 3001):
        body.advance_to(k * 1e-3)
        z, dz, _ = body.state()
        drift = max(drift, abs(ref.energy(z, dz) - initial))
        fastest = max(fastest, np.abs(dz).max())
    assert fastest > 5.0, "the test motion should not be trivial"
    assert drift <= 1e-6 * abs(initial)
