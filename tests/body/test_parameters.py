"""Anthropometric scaling, the seated posture, and errors that name the bad parameter."""

import math

import numpy as np
import pytest

from components.body.anthropometrics import BodyParameters, seat_contact_point, seated_posture
from components.body.component import BodyComponent
from components.body.exudyn_model import ExudynBody


@pytest.mark.parametrize("table", ["de_leva", "winter"])
@pytest.mark.parametrize("mass_kg, height_m", [(92.0, 1.93), (60.0, 1.60), (110.0, 2.05)])
def test_segments_add_up_to_the_subject(table, mass_kg, height_m):
    p = BodyParameters.from_subject(mass_kg, height_m, table)
    assert math.isclose(p.total_mass_kg, mass_kg, rel_tol=1e-12)
    upright = p.ankle_height_m + p.shank.length_m + p.thigh.length_m + p.hat.length_m
    assert math.isclose(upright, height_m, rel_tol=1e-12)
    assert p.heel_x_m < 0.0 < p.foot_com_x_m < p.toe_x_m
    for segment in p.segments:
        assert 0.0 < segment.com_from_proximal_m < segment.length_m and segment.inertia_com_kgm2 > 0.0
    # The HAT (with the crossed arms) is more than half the body; its CoM is in the trunk.
    assert 0.5 < p.hat.mass_kg / mass_kg < 0.7
    assert 0.3 < p.hat.com_from_proximal_m / p.hat.length_m < 0.5


def test_mass_scales_linearly_and_lengths_with_height():
    a = BodyParameters.from_subject(80.0, 1.80)
    b = BodyParameters.from_subject(160.0, 1.80)
    c = BodyParameters.from_subject(80.0, 1.20)
    assert math.isclose(b.thigh.mass_kg, 2 * a.thigh.mass_kg)
    assert math.isclose(c.thigh.length_m, a.thigh.length_m * 1.20 / 1.80)
    assert math.isclose(c.hat.inertia_com_kgm2, a.hat.inertia_com_kgm2 * (1.20 / 1.80) ** 2)


def test_paper_subject_seated_on_a_45_cm_chair():
    p = BodyParameters.from_subject(92.0, 1.93)
    q = seated_posture(p, 0.45, trunk_angle_rad=-0.1)
    assert math.isclose(seat_contact_point(p, q)[1], 0.45, abs_tol=1e-12)
    assert math.isclose(q[0] + q[1], math.pi / 2, abs_tol=1e-12), "thighs flat"
    assert math.isclose(q.sum(), -0.1, abs_tol=1e-12)
    assert 1.4 < q[1] < 1.9 and -1.9 < q[2] < -1.4  # the conventions' seated values


@pytest.mark.parametrize("make, message", [
    (lambda: BodyParameters.from_subject(0.0, 1.8), "mass_kg"),
    (lambda: BodyParameters.from_subject(-70.0, 1.8), "mass_kg"),
    (lambda: BodyParameters.from_subject(float("nan"), 1.8), "mass_kg"),
    (lambda: BodyParameters.from_subject(70.0, 0.9), "height_m"),
    (lambda: BodyParameters.from_subject(70.0, 2.6), "height_m"),
    (lambda: BodyParameters.from_subject(70.0, 1.8, "zatsiorsky"), "table"),
    (lambda: seated_posture(BodyParameters.from_subject(92.0, 1.93), 0.80), "seat_height_m"),
    (lambda: seated_posture(BodyParameters.from_subject(92.0, 1.93), 0.45, knee_angle_rad=0.3), "knee_angle_rad"),
])
def test_bad_anthropometric_input_names_the_parameter(make, message):
    with pytest.raises(ValueError, match=message) as info:
        make()
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("parameters, message", [
    ({"mass_kg": -1.0}, "mass_kg"),
    ({"height_m": 3.0}, "height_m"),
    ({"seat_height_m": 0.0}, "seat_height_m"),
    ({"seat_stiffness_n_m": -5.0}, "seat_stiffness_n_m"),
    ({"friction_coefficient": -0.1}, "friction_coefficient"),
    ({"seat_restitution": 1.5}, "seat_restitution"),
    ({"gravity_m_s2": float("inf")}, "gravity_m_s2"),
    ({"seat_height_m": 0.9}, "seat_height_m"),
    ({"start_seated": True, "seat_contact": False}, "start_seated"),
    ({"shoe_size": 44}, "unknown body parameter 'shoe_size'"),
])
def test_bad_component_parameters_name_the_parameter(parameters, message):
    body = BodyComponent()
    with pytest.raises(ValueError, match=message):
        body.setup(0.0, parameters)


@pytest.mark.parametrize("options, message", [
    ({"foot_model": "glued"}, "foot_model"),
    ({"integrator": "euler"}, "integrator"),
    ({"internal_step_s": 0.0}, "internal_step_s"),
    ({"table": "x"}, "table"),
])
def test_bad_component_options_name_the_option(options, message):
    with pytest.raises(ValueError, match=message):
        BodyComponent(**options).setup(0.0, {})


def test_torques_only_are_inputs_during_simulation():
    from cosim.component import ComponentError

    body = BodyComponent()
    body.setup(0.0, {})
    with pytest.raises(ComponentError, match="mass_kg"):
        body.set_real(np.array([body.reference("mass_kg")]), np.array([70.0]))
    assert isinstance(body.plant.body, ExudynBody)
