"""The seated start from lab quantities: seat height and foot placement, for the population's range."""

import math

import numpy as np
import pytest

from components.body.anthropometrics import (BodyParameters, knee_height_m, seat_contact_point, seated_posture,
                                             seated_posture_from_feet)
from components.body.plant import BodyPlant

HEIGHTS = (1.45, 1.75, 2.05)
MASSES = (40.0, 140.0)
SEATS = (0.35, 0.60)
FEET = (0.0, 0.15)


def _knee(params, q):
    return np.array([0.0, params.ankle_height_m]) + params.shank.length_m * np.array([-math.sin(q[0]), math.cos(q[0])])


@pytest.mark.parametrize("height", HEIGHTS)
@pytest.mark.parametrize("fraction", (0.8, 1.0, 1.25))
@pytest.mark.parametrize("behind", FEET)
def test_the_posture_has_what_the_lab_measured(height, fraction, behind):
    params = BodyParameters.from_subject(70.0, height)
    seat = fraction * knee_height_m(params)
    q = seated_posture_from_feet(params, seat, behind, trunk_angle_rad=-0.2)
    assert seat_contact_point(params, q)[1] == pytest.approx(seat, abs=1e-12)
    assert _knee(params, q)[0] == pytest.approx(behind, abs=1e-12), "the ankle is that far behind the knee"
    assert q.sum() == pytest.approx(-0.2, abs=1e-12)


@pytest.mark.parametrize("height", HEIGHTS)
@pytest.mark.parametrize("mass", MASSES)
@pytest.mark.parametrize("seat", SEATS)
@pytest.mark.parametrize("behind", FEET)
def test_every_subject_of_the_range_sits_at_rest_on_every_chair_of_the_range(height, mass, seat, behind):
    plant = BodyPlant(dict(mass_kg=mass, height_m=height, seat_height_m=seat, ankle_behind_knee_m=behind))
    weight = mass * 9.81
    seat_force = plant.body.initial_contact_forces["seat"]
    assert 0.3 * weight < seat_force < weight, "the chair carries part of the weight, the feet the rest"
    q = plant.outputs[:3]
    posture = seated_posture_from_feet(plant.params, seat, behind, trunk_angle_rad=-0.1,
                                       seat_sphere_radius_m=plant.body.contacts[0].radius_m)
    assert np.allclose(q, posture, atol=0.06), "only the seat's compression (up to 1 cm at 140 kg) moves the posture"
    assert np.allclose(plant.outputs[6:9], 0.0, atol=1e-6), "at rest: no joint acceleration"


def test_seat_height_as_a_fraction_of_the_knee_height():
    plant = BodyPlant(dict(mass_kg=70.0, height_m=1.70, seat_height_knee_fraction=1.1))
    assert plant.parameters["seat_height_m"] == pytest.approx(1.1 * knee_height_m(plant.params))


@pytest.mark.parametrize("seat, behind, message, fix", [
    (0.90, 0.10, "lower seat_height_m to at most", lambda s, b, limit: (limit - 1e-3, b)),
    (0.12, 0.15, "raise seat_height_m to at least", lambda s, b, limit: (limit + 1e-3, b)),
    (0.45, 0.60, "decrease ankle_behind_knee_m", lambda s, b, limit: (s, 0.9 * limit)),
])
def test_an_impossible_start_says_what_to_change_and_which_way(seat, behind, message, fix):
    params = BodyParameters.from_subject(70.0, 1.60)
    with pytest.raises(ValueError) as info:
        seated_posture_from_feet(params, seat, behind)
    text = str(info.value)
    assert message in text and "\n" not in text
    limit = float(text.split("at most " if "at most" in text else "at least ")[1].split()[0]) if "seat_height_m to" in text \
        else float(text.split(" to ")[1].split()[0])
    seated_posture_from_feet(params, *fix(seat, behind, limit))  # the suggested change works


def test_the_knee_angle_error_points_to_a_knee_angle_that_works():
    params = BodyParameters.from_subject(110.0, 1.75)
    with pytest.raises(ValueError) as info:
        seated_posture(params, 0.45, knee_angle_rad=1.95)
    text = str(info.value)
    assert "choose a smaller knee_angle_rad" in text and "\n" not in text
    low, high = (float(v) for v in text.split("takes ")[1].split(" rad")[0].split("-"))
    seated_posture(params, 0.45, knee_angle_rad=0.5 * (low + high))
