"""Hip-chair contact: unilateral, regularised Coulomb friction, lift-off; contact feet."""

import exudyn as exu
import numpy as np
import pytest
from drive import JointPD, column, make_body, run
from reference_lagrangian import reference

from components.body.anthropometrics import BodyParameters, seated_posture

MU, FRICTION_VELOCITY = 0.6, 0.01


def seat_gap(body):
    plant = body.plant
    seat = next(c for c in plant.body._contacts if c.name == "seat")
    return plant.body.contact_gap(seat, plant.body.state()[0])


def seat_slip_speed(body):
    obj = body.plant.body._contact_objects["seat"]
    return float(np.linalg.norm(body.plant.body.mbs.GetObjectOutput(obj, exu.OutputVariableType.Velocity)[:2]))


def test_dropped_onto_the_seat_settles_without_passing_through():
    params = BodyParameters.from_subject(92.0, 1.93)
    seated = seated_posture(params, 0.45, -0.1)
    above = seated + np.array([0.0, -0.2, 0.2])  # knees extended: the buttock well above the seat
    target = seated + np.array([0.0, 0.1, -0.1])  # asks for more than the seat allows
    ref = reference()
    body = make_body({"start_seated": False, "start_at_rest": False, "q_ankle_start": above[0],
                      "q_knee_start": above[1], "q_hip_start": above[2]})
    assert seat_gap(body) > 0.04
    controller = JointPD(lambda t: target, lambda q: -0.7 * ref.gravity(q), kp=(400.0, 400.0, 800.0),
                         kd=(60.0, 60.0, 80.0))
    gaps = []
    _, rows = run(body, controller, 1.5, record=lambda b: gaps.append(seat_gap(b)))
    assert min(gaps) > -0.03, "the buttock went through the seat"
    assert rows[-1, column("chair_contact")] == 1.0
    # Settled vertically; tangentially the regularised friction lets the PD's residual push
    # creep slower than the regularisation velocity.
    assert np.ptp(gaps[-100:]) < 1e-4, "not settled"
    assert seat_slip_speed(body) < FRICTION_VELOCITY
    normal = rows[-100:, column("chair_normal_force")]
    assert normal.min() > 100.0 and np.ptp(normal) < 1.0


def _tangential_push(body, fraction_of_cone):
    """Torques whose static balance needs a seat tangential force of ``fraction_of_cone * mu N``."""
    ref = reference()
    z0 = body.plant.body.state()[0]
    normal = body.plant.outputs[column("chair_normal_force")]
    _, point = body.plant.body.contact_force("seat")
    demand = fraction_of_cone * MU * normal
    extra = -ref.thigh_wrench_generalized_force(z0, [demand, 0.0], -point[1] * demand)
    return body.static_torques + extra, demand


def test_friction_holds_inside_the_cone():
    body = make_body({"friction_coefficient": MU, "friction_velocity_m_s": FRICTION_VELOCITY})
    tau, demand = _tangential_push(body, 0.5)
    speeds = []
    _, rows = run(body, lambda t, q, dq: tau, 0.3, record=lambda b: speeds.append(seat_slip_speed(b)))
    tangential = rows[:, column("chair_tangential_force")]
    ratio = np.abs(tangential / rows[:, column("chair_normal_force")])
    assert np.abs(tangential[-100:] - demand).max() < 0.02 * demand
    assert ratio.max() < 0.55 * MU
    # Regularised Coulomb: the buttock creeps, slower than the regularisation velocity.
    assert max(speeds) < 0.6 * FRICTION_VELOCITY
    assert np.abs(rows[-1, 0:3] - rows[0, 0:3]).max() < 0.01


def test_friction_slips_beyond_the_cone_at_mu_times_normal():
    body = make_body({"friction_coefficient": MU, "friction_velocity_m_s": FRICTION_VELOCITY})
    tau, _ = _tangential_push(body, 1.5)
    speeds = []
    _, rows = run(body, lambda t, q, dq: tau, 0.1, record=lambda b: speeds.append(seat_slip_speed(b)))
    seated = rows[:, column("chair_contact")] == 1.0
    assert seated.all()
    ratio = np.abs(rows[:, column("chair_tangential_force")] / rows[:, column("chair_normal_force")])
    sliding = np.array(speeds) > FRICTION_VELOCITY
    assert sliding[20:].all() and speeds[-1] > 10 * FRICTION_VELOCITY
    assert np.abs(ratio[sliding] - MU).max() < 1e-9


def test_lift_off_when_the_normal_force_would_become_negative():
    ref = reference()
    body = make_body()
    z0 = body.plant.body.state()[0]
    normal0 = body.plant.outputs[column("chair_normal_force")]
    _, point = body.plant.body.contact_force("seat")
    # Joint torques that take over s * N0 of the seat's vertical support, s ramping 0 -> 1.5.
    lift = ref.thigh_wrench_generalized_force(z0, [0.0, normal0], point[0] * normal0)
    ramp_s = 0.5

    def controller(t, q, dq):
        return body.static_torques + min(1.5, 1.5 * t / ramp_s) * lift - 20.0 * dq

    gaps = []
    times, rows = run(body, controller, 0.6, record=lambda b: gaps.append(seat_gap(b)))
    normal = rows[:, column("chair_normal_force")]
    assert normal.min() >= 0.0, "the seat pulled"
    share = np.minimum(1.5 * times / ramp_s, 1.5)
    loaded = share < 0.8
    assert np.abs(normal[loaded] - normal0 * (1.0 - share[loaded])).max() < 0.1 * normal0
    off = np.nonzero(rows[:, column("chair_contact")] == 0.0)[0]
    assert off.size and np.all(np.diff(off) == 1), "contact must open once and stay open"
    assert share[off[0]] > 0.9
    assert np.all(np.array(gaps)[off[0] + 10:] > 0.0)
    assert np.all(normal[off] == 0.0) and np.all(rows[off, column("chair_fx")] == 0.0)


def _contact_feet_standing(q_ankle, start_at_rest=True):
    return make_body({"start_seated": False, "seat_contact": False, "q_ankle_start": q_ankle,
                      "start_at_rest": start_at_rest}, foot_model="contact")


def test_contact_feet_quiet_standing_with_gravity_compensation_stays_put():
    ref = reference(floating=True)
    body = _contact_feet_standing(-0.03)
    weight = body.plant.params.total_mass_kg * body.plant.params.gravity_m_s2
    foot0 = body.plant.body.state()[0][:3].copy()

    def gravity_compensation(t, q, dq):
        return -ref.gravity(body.plant.body.state()[0])[3:]

    _, rows = run(body, gravity_compensation, 1.0)
    assert np.abs(rows[:, column("ground_fy")] - weight).max() <= 1e-6 * weight
    assert np.abs(rows[:, column("com_x")] - rows[0, column("com_x")]).max() < 1e-6
    assert np.abs(body.plant.body.state()[0][:3] - foot0).max() < 1e-6
    cop = rows[:, column("cop_x")]
    assert rows[:, column("cop_valid")].min() == 1.0 and np.abs(cop - rows[0, column("com_x")]).max() < 1e-6


def test_contact_feet_cannot_start_at_rest_with_the_com_past_the_toes():
    with pytest.raises(ValueError, match="heel contact would have to pull"):
        _contact_feet_standing(-0.35)


def test_contact_feet_tip_forward_with_the_com_past_the_toes():
    ref = reference(floating=True)
    lean = np.array([-0.35, 0.0, 0.0])
    body = _contact_feet_standing(lean[0], start_at_rest=False)
    assert body.plant.outputs[column("com_x")] > body.plant.params.toe_x_m
    controller = JointPD(lambda t: lean, lambda q: -ref.gravity(np.r_[0.0, 0.0, 0.0, q])[3:],
                         kp=(300.0, 800.0, 600.0), kd=(10.0, 40.0, 30.0))
    heel = []
    run(body, controller, 0.4, record=lambda b: heel.append(b.plant.body.contact_force("heel")[0][1]))
    foot_angle = body.plant.body.state()[0][2]
    assert foot_angle < -0.05, "the heel should rise (the foot turns about the toes)"
    assert heel[-1] == 0.0


@pytest.mark.parametrize("joint, push_nm", [(1, -100.0), (2, 80.0)])
def test_hyper_extension_stops_are_stiff_one_sided_springs(joint, push_nm):
    """Standing, gravity compensated, a torque pushing knee (or hip) past its limit is held by
    the stop at ``limit + push / stiffness`` (the conventions' signs: knee >= 0, hip <= 0.35)."""
    ref = reference()
    stiffness = 5.0e3
    body = make_body({"start_seated": False, "seat_contact": False, "limit_stiffness_nm_rad": stiffness,
                      "q_knee_start": 0.05, "q_hip_start": 0.30})
    limit = (0.0, 0.0, 0.35)[joint]
    extra = np.zeros(3)
    extra[joint] = push_nm
    _, rows = run(body, lambda t, q, dq: -ref.gravity(q) + extra - 30.0 * dq, 1.5)
    assert rows[-1, joint] == pytest.approx(limit + push_nm / stiffness, abs=2e-4)
    assert abs(rows[-1, 3 + joint]) < 1e-4  # at rest against the stop (the free joints drift)


@pytest.mark.parametrize("foot_model", ["welded", "contact"])
def test_a_limp_collapse_from_standing_onto_the_chair_is_held_by_the_hard_stops(foot_model):
    """No torques from a half-standing posture: the body drops onto the chair at a speed the
    compliant seat alone cannot hold (it used to stop the run at 46 mm of a 50 mm sphere). The
    seat's hard stop engages beyond its layer and the run goes on, the sphere well short of
    crossing the seat."""
    body = make_body({"start_seated": False, "start_at_rest": False, "q_ankle_start": -0.2,
                      "q_knee_start": 0.9, "q_hip_start": -0.5}, foot_model=foot_model)
    _, rows = run(body, lambda t, q, dq: np.zeros(3), 1.5)
    assert np.isfinite(rows).all()
    stop = rows[:, column("seat_stop_force")]
    assert stop.max() > 1e3, "the fall should reach the seat's hard stop"
    layer_and_stop = rows[:, column("chair_normal_force")]
    assert layer_and_stop.max() > stop.max()
    seat = next(c for c in body.plant.body.contacts if c.name == "seat")
    gap = body.plant.body.contact_gap(seat, body.plant.body.state()[0])
    assert gap > -0.9 * seat.radius_m


def test_the_hard_stops_carry_nothing_at_a_seated_start():
    body = make_body({"mass_kg": 92.0, "height_m": 1.93}, foot_model="contact")
    _, rows = run(body, lambda t, q, dq: body.static_torques, 0.2)
    assert np.all(rows[:, column("seat_stop_force")] == 0.0) and np.all(rows[:, column("foot_stop_force")] == 0.0)
