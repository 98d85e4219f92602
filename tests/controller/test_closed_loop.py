"""Closed loop on the symbolic body with a spring-damper seat: does the subject rise?"""

from __future__ import annotations

import numpy as np
import pytest

from components.body.anthropometrics import seated_posture
from components.controller.parameters import PARAMETER_INDEX, VARIANT_PAPER
from components.controller.qp_controller import DIAGNOSTIC_OUTPUTS

from components.controller.closed_loop import rise_metrics, simulate

OUT = {port.name: 3 + i for i, port in enumerate(DIAGNOSTIC_OUTPUTS)}
#: Knee flexion of the rising tests (rad): feet placed behind the knees, as people do before
#: rising (the scenarios use the same angle). With the thighs flat and the shanks nearly
#: vertical the default law keeps the subject seated: the trunk reaches its flexion limit
#: before the CoM is over the foot, and the law does not unload the seat before then.
FEET_BACK_KNEE_RAD = 1.95


@pytest.fixture(scope="module")
def feet_back_q(body, seated_q):
    seat_height = body.position("seat", seated_q)[1]
    return seated_posture(body.params, seat_height_m=seat_height, knee_angle_rad=FEET_BACK_KNEE_RAD)


def test_planned_seat_force_obeys_signorini_and_the_cone_at_every_sample(body, step, parameters, feet_back_q):
    p = parameters()
    result = simulate(body, step, p, feet_back_q, duration_s=1.5)
    normal = result.y[:, OUT["seat_normal_force"]]
    tangential = result.y[:, OUT["seat_tangential_force"]]
    mu = p[PARAMETER_INDEX["seat_friction"]]
    weight = body.total_mass_kg * body.params.gravity_m_s2
    assert normal.min() >= -1e-9 * weight
    assert np.all(np.abs(tangential) <= mu * normal + 1e-9 * weight)
    assert result.y[:, OUT["qp_failures"]].max() == 0
    # Released once, never planned again afterwards.
    released = np.nonzero(result.y[:, OUT["seat_active"]] < 0.5)[0]
    # (to daqp's rounding: the edge coefficients are bounded to [0, 0] once released)
    assert released.size and np.all(np.abs(normal[released[0] + 1:]) <= 1e-9 * weight)


@pytest.mark.slow
def test_default_law_rises_like_a_human(body, step, parameters, feet_back_q):
    result = simulate(body, step, parameters(), feet_back_q, duration_s=3.5)
    m = rise_metrics(body, result)
    print(m)
    assert m["qp_failures"] == 0
    assert 1.2 <= m["rise_time_s"] <= 3.0
    assert 0.2 <= m["seat_off_fraction"] <= 0.5
    assert 1.0 <= m["peak_vertical_bw"] <= 1.6
    assert abs(m["final_head_error_m"]) < 0.01
    # Quiet standing at the end: upright, CoM over the ankle.
    assert np.abs(m["final_q"]).max() < 0.03
    heel, toe = body.params.heel_x_m, body.params.toe_x_m
    assert heel - 1e-3 <= m["cop_range"][0] and m["cop_range"][1] <= toe + 1e-3


@pytest.mark.slow
def test_paper_faithful_law_does_not_unload_the_seat(body, step, parameters, seated_q):
    """As published (bilateral feet, eq. 12), the seat force stays internal: no rise."""
    result = simulate(body, step, parameters(variant=VARIANT_PAPER), seated_q, duration_s=3.0)
    assert result.seat_force[:, 1].min() > 0.3 * body.total_mass_kg * body.params.gravity_m_s2
    head = np.array([body.position("head", q)[1] for q in result.q])
    assert head.max() < body.position("head", np.zeros(3))[1] - 0.3
