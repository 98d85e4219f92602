"""Torque generators: the envelope against the published table, activation against the first-order
solution, and energy bookkeeping along a rise on contact feet."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from drive import column, make_body
from scipy.integrate import solve_ivp

from components.body import actuators
from components.body.actuators import SIGNS, TorqueGenerators
from components.body.ports import INPUT_NAMES, OUTPUT_NAMES

MASS_KG, HEIGHT_M, G = 92.0, 1.93, 9.81
JOINT_INDEX = {"ankle": 0, "knee": 1, "hip": 2}


def published_rows():
    """The table's rows for young men, read from the data file with the csv module."""
    lines = [line for line in actuators.TABLE_FILE.read_text().splitlines() if line and not line.startswith("#")]
    return [row for row in csv.DictReader(lines) if row["sex"] == "male" and row["age"] == "18-25"]


def published_torque(row, theta, omega):
    """Anderson et al. (2007): c1 m h g cos(c2 (θ − c3)) times their concentric factor, one leg."""
    c1, c2, c3, c4, c5 = (float(row[k]) for k in ("c1", "c2", "c3", "c4", "c5"))
    velocity = (2 * c4 * c5 + omega * (c5 - 3 * c4)) / (2 * c4 * c5 + omega * (2 * c5 - 4 * c4))
    return c1 * MASS_KG * HEIGHT_M * G * math.cos(c2 * (theta - c3)) * velocity


def body_state(joint, theta, omega):
    """Body angles and velocities (3,) putting ``joint`` at anatomical θ and velocity ω."""
    q, dq = np.zeros(3), np.zeros(3)
    j = JOINT_INDEX[joint]
    q[j], dq[j] = SIGNS[j] * theta, SIGNS[j] * omega
    return q, dq


@pytest.mark.parametrize("strength", [1.0, 0.5])
def test_envelope_equals_the_published_surface_on_a_grid(strength):
    """Every joint and direction, θ around the peak, concentric velocities up to 3 rad/s: the
    generator's limit is twice (both legs) ``strength`` times the published one-leg torque."""
    envelope = actuators.envelope_function()
    scale = actuators.envelope_scale(strength, MASS_KG, HEIGHT_M, G)
    for row in published_rows():
        c2, c3 = float(row["c2"]), float(row["c3"])
        for theta in c3 + np.linspace(-0.9, 0.9, 7) * (math.pi / 2) / c2:
            for omega in (0.0, 0.5, 1.5, 3.0):
                # Concentric for the row's direction: extension lowers θ, flexion raises it.
                body_omega = -omega if row["direction"] == "extension" else omega
                q, dq = body_state(row["joint"], theta, body_omega)
                e, f = (np.asarray(v).ravel() for v in envelope(q, dq, scale))
                got = (e if row["direction"] == "extension" else f)[JOINT_INDEX[row["joint"]]]
                expected = 2 * strength * max(published_torque(row, theta, omega), 0.0)
                assert got == pytest.approx(expected, rel=1e-12, abs=1e-9), (row["joint"], row["direction"], theta, omega)


def test_c4_and_c5_are_the_velocities_at_75_and_50_percent():
    """The meaning the paper gives them, checked on the generator's own curve."""
    for row in published_rows():
        c4, c5 = float(row["c4"]), float(row["c5"])
        assert actuators.velocity_factor(np.array(c4), c4, c5) == pytest.approx(0.75, rel=1e-12)
        assert actuators.velocity_factor(np.array(c5), c4, c5) == pytest.approx(0.5, rel=1e-12)
        # Eccentric: above isometric, continuous at 0, bounded by the plateau.
        eccentric = actuators.velocity_factor(np.array([-1e-6, -2.0, -50.0]), c4, c5)
        assert 1.0 < eccentric[0] < 1.0 + 1e-5 and eccentric[1] > 1.0
        assert eccentric[2] <= actuators.ECCENTRIC_PLATEAU


def test_peak_isometric_torques_of_the_nominal_subject():
    """Spot values by hand: knee extension at its optimum, 2 × 0.163 × 92 × 1.93 × 9.81 N·m."""
    envelope = actuators.envelope_function()
    scale = actuators.envelope_scale(1.0, MASS_KG, HEIGHT_M, G)
    q, dq = body_state("knee", 1.133, 0.0)
    e, _ = envelope(q, dq, scale)
    assert float(e[1]) == pytest.approx(2 * 0.163 * 92 * 1.93 * 9.81, rel=1e-12)  # 567.8 N·m
    q, dq = body_state("hip", 0.932, 0.0)
    e, _ = envelope(q, dq, scale)
    assert float(e[2]) == pytest.approx(560.9, abs=0.1)


@pytest.mark.parametrize("direction", ["rise", "fall"])
def test_activation_step_response_is_the_first_order_solution(direction):
    """A step of the request at a fixed joint state: the activation follows the solution of
    da/dt = (u − a)/τ (solve_ivp, independently), with τ = 15 ms rising and 50 ms falling, and
    the applied torque is the limit times the mean activation over each step."""
    h = 1e-3
    gen = TorqueGenerators("generators", 1.0, MASS_KG, HEIGHT_M, G)
    q, dq = np.array([-0.5, 1.9, -1.6]), np.zeros(3)
    e, f = (np.asarray(v).ravel() for v in actuators.envelope_function()(q, dq, gen.scale))
    low, high = 0.1, 0.8
    start, target = (low, high) if direction == "rise" else (high, low)
    request = lambda fraction: np.array([0.0, -fraction * e[1], 0.0])  # noqa: E731 - knee extension
    gen.start(request(start), q, dq)
    assert gen.activation[2] == pytest.approx(start, rel=1e-12)
    tau = 0.015 if direction == "rise" else 0.050
    times = np.arange(1, 101) * h
    reference = solve_ivp(lambda t, a: (target - a) / tau, (0, times[-1]), [start], t_eval=times,
                          rtol=1e-11, atol=1e-13).y[0]
    activation, torque = [], []
    for _ in times:
        torque.append(gen.step(request(target), q, dq, h)[1])
        activation.append(gen.activation[2])
    np.testing.assert_allclose(activation, reference, rtol=0, atol=1e-9)
    # Mean over [t - h, t] of the exponential, times the knee extension limit (negative torque).
    previous = np.concatenate([[start], reference[:-1]])
    mean = target + (previous - target) * (tau / h) * (1 - math.exp(-h / tau))
    np.testing.assert_allclose(torque, -mean * e[1], rtol=1e-9)
    # The other direction never activates; the torque rate is that of the activation.
    assert gen.activation[3] == 0.0
    assert np.max(np.abs(np.diff(torque))) <= abs(target - start) * e[1] * h / tau * 1.0001


def test_a_request_beyond_the_limit_saturates_and_reports_a_negative_margin():
    body = make_body({"mass_kg": MASS_KG, "height_m": HEIGHT_M, "knee_angle_rad": 1.95}, actuator="generators")
    inputs = np.array([body.reference(n) for n in INPUT_NAMES])
    outputs = np.array([body.reference(n) for n in OUTPUT_NAMES])
    values = np.zeros(len(outputs))
    body.get_real(outputs, values)
    assert values[column("tau_actual_knee")] == pytest.approx(body.static_torques[1])
    for k in range(300):
        before = values.copy()  # the torque of a step comes from the envelope at its start
        body.set_real(inputs, np.array([0.0, -5000.0, 0.0]))
        body.do_step(k * 1e-3, 1e-3)
        body.get_real(outputs, values)
    q, dq = before[0:3], before[3:6]
    e, _ = (np.asarray(v).ravel() for v in actuators.envelope_function()(q, dq, body.plant.actuator.scale))
    assert values[column("torque_margin_knee")] < 0.0
    assert values[column("activation_knee")] == pytest.approx(-1.0, abs=1e-3)  # extension, fully on
    assert abs(values[column("tau_actual_knee")]) <= 1.0001 * e[1]


def test_the_ideal_actuator_applies_the_request_and_reports_it_against_the_envelope():
    body = make_body({"mass_kg": MASS_KG, "height_m": HEIGHT_M, "knee_angle_rad": 1.95})
    inputs = np.array([body.reference(n) for n in INPUT_NAMES])
    outputs = np.array([body.reference(n) for n in OUTPUT_NAMES])
    values = np.zeros(len(outputs))
    request = body.static_torques + np.array([0.0, -2000.0, 0.0])
    body.set_real(inputs, request)
    body.do_step(0.0, 1e-3)
    body.get_real(outputs, values)
    assert values[column("tau_actual_knee")] == request[1]
    assert values[column("torque_margin_knee")] < -1.0 and values[column("activation_knee")] < -2.0


def absolute_rate(chain, body: int, dz: np.ndarray) -> float:
    """Absolute angular velocity of ``body``: the sum of the relative rates from the ground up
    (a floating foot's pitch is coordinate 2, the joints follow)."""
    return float(dz[2] + dz[3:3 + body].sum()) if chain.floating_foot else float(dz[:body + 1].sum())


def test_actuator_work_is_the_change_of_mechanical_energy_plus_contact_dissipation():
    """A rise on contact feet with the generators under the PD baseline (fed the shank angle).

    Over every 0.25 ms step the applied torque is constant, so the actuator work is exactly
    τ · Δq. The work of the contacts on the body is integrated from their forces and the
    velocities of the body's material points at their points of application (trapezoid rule,
    kinematics of the chain). Then actuator work + contact work = Δ(kinetic + gravitational
    energy) to 1e-5 of the actuator work (measured: 6e-7 of 319 J), and the contacts dissipate
    (their work is below minus the change of their elastic energy: 0.34 J)."""
    from components.controller.pd_controller import pd_controller_spec

    spec = pd_controller_spec(mass_kg=MASS_KG, height_m=HEIGHT_M, knee_angle_rad=1.95)
    p = np.array([port.start for port in spec.parameters])
    x = np.array([s.start for s in spec.states])
    body = make_body({"mass_kg": MASS_KG, "height_m": HEIGHT_M, "knee_angle_rad": 1.95}, foot_model="contact",
                     actuator="generators")
    plant = body.plant
    exudyn_body = plant.body
    chain = exudyn_body.chain
    contacts = [c for c in exudyn_body.contacts]
    weight = plant.params.total_mass_kg * plant.params.gravity_m_s2

    def energy():
        z, dz, _ = exudyn_body.state()
        return 0.5 * dz @ exudyn_body.mass_matrix() @ dz + weight * plant.outputs[column("com_y")]

    def contact_power():
        z, dz, _ = exudyn_body.state()
        frames = chain.frames(z)
        total = 0.0
        for c in contacts:
            force, point = exudyn_body.contact_force(c.name)
            centre, centre_velocity, _ = chain.point(c.centre, z, dz)
            omega = absolute_rate(chain, c.centre.body, dz)
            r = np.asarray(point) - np.asarray(centre)[:2]
            velocity = np.asarray(centre_velocity)[:2] + omega * np.array([-r[1], r[0]])
            total += force @ velocity
        del frames
        return total

    def elastic():
        z = exudyn_body.state()[0]
        return sum(0.5 * c.stiffness_n_m * min(exudyn_body.contact_gap(c, z), 0.0) ** 2 for c in contacts)

    h, sub = 1e-3, 4
    e0, elastic0, work, contact_work = energy(), elastic(), 0.0, 0.0
    power = contact_power()
    for k in range(2500):
        out = plant.outputs
        u = np.array([out[column("shank_angle")], out[1], out[2], out[column("shank_angular_velocity")], out[4], out[5]])
        x_next, y = spec.step(x, u, p, k * h)
        x, request = np.array(x_next).ravel(), np.array(y).ravel()[:3]
        for i in range(sub):
            q0 = plant.outputs[0:3].copy()
            plant.step(request, k * h + (i + 1) * h / sub)
            work += plant.outputs[column("tau_actual_ankle"):column("tau_actual_hip") + 1] @ (plant.outputs[0:3] - q0)
            new_power = contact_power()
            contact_work += 0.5 * (power + new_power) * h / sub
            power = new_power
    assert plant.outputs[column("head_y")] > 1.8, "the rise should be complete"
    assert plant.outputs[2] <= exudyn_body.settings.hip_max_rad and plant.outputs[1] >= 0.0  # no joint stop
    change = energy() - e0
    dissipated = -contact_work - (elastic() - elastic0)
    assert work > 300.0  # J: the rise lifts the CoM by ~0.4 m
    assert abs(work + contact_work - change) < 1e-5 * work
    assert dissipated > 0.0


def test_the_inverse_of_the_activation_dynamics_delivers_a_reachable_plan_exactly():
    """A controller's request from :func:`activation_inverse` and its estimate of the
    activations: the generators apply the planned torque over the step whenever the plan moves
    slowly enough to be reached, and the estimate stays equal to the generators' state."""
    import casadi as ca

    from components.body.anthropometrics import BodyParameters

    params = BodyParameters.from_subject(MASS_KG, HEIGHT_M)
    gen = TorqueGenerators("generators", 0.8, params.total_mass_kg, params.height_m, params.gravity_m_s2)
    rng = np.random.default_rng(0)
    q, dq = np.array([-0.5, 1.9, -1.6]), np.array([0.1, -0.3, 0.2])
    gen.start(np.array([10.0, -100.0, 50.0]), q, dq)
    estimate = gen.activation.copy()
    reached = 0
    for _ in range(300):
        plan = gen.torque + rng.normal(0.0, 1.0, 3) * np.array([0.1, 0.8, 0.8])
        plan[0] = rng.normal(0.0, 1.0) if rng.random() < 0.05 else plan[0]  # sign changes too
        request, estimate_next = (np.array(v).ravel() for v in actuators.activation_inverse(
            ca.DM(plan), ca.DM(q), ca.DM(dq), ca.DM(estimate), 1e-3, 0.8, params, 0.015, 0.05))
        applied = gen.step(request, q, dq, 1e-3)
        e, f = (np.asarray(v).ravel() for v in actuators.envelope_function()(q, dq, gen.scale))
        excitation = np.abs(request) / np.where(SIGNS * request < 0, e, f)
        if np.all((excitation > 0) & (excitation < 0.999)):  # the plan was reachable
            np.testing.assert_allclose(applied, plan, rtol=1e-9, atol=1e-9)
            reached += 1
        np.testing.assert_allclose(estimate_next, gen.activation, atol=1e-12)
        estimate = estimate_next
    assert reached > 100  # the sign changes take tens of steps to reach (50 ms deactivation)
