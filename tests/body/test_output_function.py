"""The compiled outputs equal the quantity-by-quantity reference, through seat-off and at random states."""

import numpy as np
import pytest
from drive import JointPD, column, make_body, rise_reference, run
from reference_lagrangian import reference

from components.body.ports import OUTPUT_NAMES, OUTPUTS

EPS = np.finfo(float).eps


def compiled_and_reference(body):
    """Both evaluations of the outputs at the body's current state, (len(OUTPUT_NAMES),) each."""
    plant = body.plant
    plant.update_outputs()
    compiled = plant.outputs.copy()
    plant.update_outputs_reference()
    expected = plant.outputs.copy()
    plant.update_outputs()
    return compiled, expected


def tolerance(body):
    """Relative tolerance: 1e-12, or rounding amplified by the mass matrix's conditioning.

    The floating foot's mass matrix (foot angle and ankle angle move almost the same
    inertia) has a condition number of ~2e4, so two correct solves for the accelerations
    differ by that many ulps.
    """
    return max(1e-12, 100 * EPS * np.linalg.cond(body.plant.body.mass_matrix()))


def scales(body):
    """(len(OUTPUT_NAMES),) natural size of each output: the weight for forces, the weight
    times the height for moments, 1 otherwise (the ground wrench is a difference of such
    terms, so its own value is no measure of its rounding)."""
    params = body.plant.params
    weight = params.total_mass_kg * params.gravity_m_s2
    by_unit = {"N": weight, "N.m": weight * params.height_m}
    return np.array([by_unit.get(unit, 1.0) for _, unit, _ in OUTPUTS])


def worst_relative_error(compiled, expected, body):
    return float((np.abs(compiled - expected) / np.maximum(np.abs(expected), scales(body))).max())


@pytest.mark.parametrize("integrator", ["rk4", "generalized_alpha"])
def test_compiled_outputs_equal_the_reference_through_seat_off(integrator):
    ref = reference()
    body = make_body(integrator=integrator)
    q0 = body.plant.outputs[0:3].copy()
    controller = JointPD(rise_reference(q0), lambda q: -ref.gravity(q))
    errors = []
    _, rows = run(body, controller, 1.6, record=lambda b: errors.append(worst_relative_error(*compiled_and_reference(b), b)))
    assert rows[0, column("chair_contact")] == 1.0 and rows[-1, column("cop_valid")] == 1.0, \
        "the motion must cover both the seated and the standing branch of every output"
    assert max(errors) <= 1e-12


@pytest.mark.parametrize("foot_model", ["welded", "contact"])
def test_compiled_outputs_equal_the_reference_at_random_states(foot_model):
    """Random coordinates and velocities, seat loaded or not, feet pressed or lifted."""
    rng = np.random.default_rng(7)
    body = make_body(foot_model=foot_model)
    exudyn_body = body.plant.body
    z0, _, _ = exudyn_body.state()
    n = exudyn_body.n
    seen = set()
    for _ in range(200):
        z = z0 + rng.normal(0.0, 0.02, n)
        dz = rng.normal(0.0, 0.5, n)
        exudyn_body.set_state(z, dz)
        try:
            compiled, expected = compiled_and_reference(body)
        except RuntimeError:
            continue  # a contact sphere pushed through its plane: no outputs to compare
        seen.add(expected[column("chair_contact")])
        assert worst_relative_error(compiled, expected, body) <= tolerance(body), \
            dict(zip(OUTPUT_NAMES, np.abs(compiled - expected)))
    assert seen == {0.0, 1.0}, "both seated and lifted states must occur"


def test_compiled_outputs_raise_as_the_reference_does():
    body = make_body()
    exudyn_body = body.plant.body
    z, dz, _ = exudyn_body.state()
    seat = next(c for c in exudyn_body.contacts if c.name == "seat")
    # Sink the buttock through the seat by lowering the whole chain (the ankle angle alone
    # moves the hip down and forward).
    for _ in range(100):
        if exudyn_body.contact_gap(seat, z) <= -0.95 * seat.radius_m:
            break
        z = z + np.array([0.0, 0.02, -0.02])
    exudyn_body.set_state(z, dz)
    with pytest.raises(RuntimeError, match="seat contact penetration"):
        body.plant.update_outputs()
    body.plant.reference_outputs = True
    with pytest.raises(RuntimeError, match="seat contact penetration"):
        body.plant.update_outputs()


@pytest.mark.parametrize("foot_model", ["welded", "contact"])
def test_contact_points_from_the_kinematics_are_those_exudyn_reports(foot_model):
    """The compiled outputs place each contact force at the middle of the penetration below
    the sphere's centre instead of reading Exudyn's ``Position`` output every step."""
    rng = np.random.default_rng(3)
    body = make_body(foot_model=foot_model)
    exudyn_body = body.plant.body
    z0, _, _ = exudyn_body.state()
    for _ in range(50):
        z = z0 + rng.normal(0.0, 0.01, exudyn_body.n)
        exudyn_body.set_state(z, np.zeros(exudyn_body.n))
        frames = exudyn_body.chain.frames(z)
        for contact in exudyn_body.contacts:
            _, reported = exudyn_body.contact_force(contact.name)
            assert np.allclose(exudyn_body.contact_point_of(contact, frames), reported, rtol=0.0, atol=1e-13)
