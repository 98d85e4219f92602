"""The QP controller's latency compensation (state predictor): exactness, FMU and state."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from components.body.anthropometrics import seated_posture
from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from components.controller.predictor import StatePredictor, history_length
from components.controller.qp_controller import (
    DIAGNOSTIC_OUTPUTS, MEMORY_OFFSET, STATES, build_qp_controller, make_step, qp_controller_spec)
from cosim.component import ComponentError
from cosim.fmu import FmuComponent
from cosim.fmus import default_fmu_dir

from components.controller.closed_loop import plant_step

FEET_BACK_KNEE_RAD = 1.95
MAX_LATENCY_S = 0.1
OUTPUTS = [port.name for port in TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS]
INPUTS = [port.name for port in JOINT_STATE_INPUTS]


def constrained_acceleration(body, q, dq, tau, seated):
    """q̈ of the body on welded feet, the seat point held still when ``seated`` (KKT system).

    An independent statement of the law's contact assumption: Lagrange multipliers of
    ``J_s q̈ = −J̇_s q̇`` solved with the mass matrix in one linear system.
    """
    m = body.mass_matrix(q)
    rhs = body.gravity(q) + tau - body.bias(q, dq)
    if not seated:
        return np.linalg.solve(m, rhs)
    js = body.jacobian("seat", q)
    kkt = np.block([[m, -js.T], [js, np.zeros((2, 2))]])
    return np.linalg.solve(kkt, np.concatenate([rhs, -body.drift("seat", q, dq)]))[:3]


def start_posture(body):
    return seated_posture(body.params, seat_height_m=0.40, knee_angle_rad=FEET_BACK_KNEE_RAD)


def holding_torque(body, q):
    """Torques that hold ``q`` at rest on a seat force normal to the seat (the smallest such)."""
    gravity = body.gravity(q)
    normal = body.jacobian("seat", q)[1]
    return -gravity + normal * (normal @ gravity) / (normal @ normal)


@pytest.mark.parametrize("period_s, latency_s, piece_s", [(0.002, 0.04, 0.002), (0.005, 0.0375, 0.0025)])
def test_prediction_equals_the_internal_model_run_forward_over_the_delay(body, parameters, period_s, latency_s,
                                                                         piece_s):
    """Closed loop on the controller's own model (the law's contacts), no disturbance.

    The plant is integrated by DOP853 to 1e-12 in pieces of ``piece_s``; the controller reads
    the state ``latency_s`` old and its torque acts one period later, as in the co-simulation
    (Jacobi). At every sample the state predicted from the delayed measurement and the step's
    own history equals the plant's state when the new torque takes effect, to 1e-9, through
    the seat release. The second case has a latency that is no whole number of periods.
    """
    predictor = StatePredictor(body, period_s, MAX_LATENCY_S)
    step = make_step(body, "daqp", predictor=predictor)
    p = np.append(parameters(), latency_s)
    pieces = int(round(period_s / piece_s))
    lag = int(round(latency_s / piece_s))
    q0 = start_posture(body)
    record = [np.concatenate([q0, np.zeros(3)])]  # the plant's state every piece_s
    x = np.array([port.start for port in STATES + predictor.states])
    history_at_start = np.array(predictor.history_at_start(holding_torque(body, q0))).ravel()
    acting = (history_at_start[0:3], 1.0)  # before the first sample: held at rest on the seat
    checks, released = [], False
    for k in range(int(round(1.3 / period_s))):
        now = k * pieces
        measured = record[max(0, now - lag)]
        history = history_at_start if k == 0 else x[len(STATES):]
        checks.append((now + pieces, measured, history))
        seated_plan = float(x[MEMORY_OFFSET] > 0.5)
        released |= not seated_plan
        x_next, y = step(x, measured, p, k * period_s)
        x, y = np.array(x_next).ravel(), np.array(y).ravel()
        assert y[OUTPUTS.index("qp_status")] == 0
        torque, seated = acting
        for _ in range(pieces):
            sol = solve_ivp(lambda t, z: np.concatenate([z[3:], constrained_acceleration(body, z[:3], z[3:], torque,
                                                                                         seated)]),
                            (0.0, piece_s), record[-1], method="DOP853", rtol=1e-12, atol=1e-12)
            record.append(sol.y[:, -1])
        acting = (y[0:3], seated_plan)  # the torque sent now acts over the next period
    worst = 0.0
    for target, measured, history in checks[:-1]:
        q_hat, dq_hat = predictor.predict(measured[:3], measured[3:], history, latency_s)
        predicted = np.concatenate([np.array(q_hat).ravel(), np.array(dq_hat).ravel()])
        worst = max(worst, float(np.max(np.abs(predicted - record[target]))))
    assert released, "the check should cover the seat release"
    assert np.max(np.abs(record[-1][3:])) > 0.3, "the body should be moving"
    assert worst < 1e-9


def test_the_history_has_room_for_the_longest_estimate():
    assert history_length(1e-3, 0.1) == 102
    assert history_length(0.02, 0.1) == 7
    assert history_length(0.003, 0.0375) == 14


def test_the_prediction_follows_the_model_not_the_measurement(body):
    """Under the seated holding torques the seated model stays at rest, and a torque moves it."""
    predictor = StatePredictor(body, 1e-3, MAX_LATENCY_S)
    q0 = start_posture(body)
    history = np.array(predictor.history_at_start(holding_torque(body, q0))).ravel()
    q_hat, dq_hat = predictor.predict(q0, np.zeros(3), history, 0.05)
    assert np.max(np.abs(np.array(q_hat).ravel() - q0)) < 1e-12
    assert np.max(np.abs(np.array(dq_hat).ravel())) < 1e-10
    history[2] += 20.0  # the newest command: 20 N.m more hip extension over the last period
    _, dq_hat = predictor.predict(q0, np.zeros(3), history, 0.05)
    # from rest, over one period h: Δq̇ ≈ h (M⁻¹ − M⁻¹J_sᵀ(J_s M⁻¹ J_sᵀ)⁻¹J_s M⁻¹) Δτ
    m_inv = np.linalg.inv(body.mass_matrix(q0))
    js = body.jacobian("seat", q0)
    constrained = m_inv - m_inv @ js.T @ np.linalg.solve(js @ m_inv @ js.T, js @ m_inv)
    expected = 1e-3 * constrained @ np.array([0.0, 0.0, 20.0])
    assert np.abs(expected[2]) > 1e-4
    np.testing.assert_allclose(np.array(dq_hat).ravel(), expected, rtol=1e-2, atol=1e-6)


@pytest.fixture(scope="module")
def plain_fmu(body):
    return build_qp_controller(default_fmu_dir(), mass_kg=body.params.mass_kg, height_m=body.params.height_m)


@pytest.fixture(scope="module")
def predictive_fmu(body):
    return build_qp_controller(default_fmu_dir(), mass_kg=body.params.mass_kg, height_m=body.params.height_m,
                               max_latency_compensation_s=MAX_LATENCY_S)


def start(path, parameters=None, name="ctrl"):
    component = FmuComponent(path, name)
    component.setup(0.0, parameters or {})
    return component


def delayed_closed_loop(body, components, steps, latency_samples, n=1500):
    """Run FMUs side by side on one plant (the first in charge), its state fed back late.

    ``steps``: CasADi ``(step, x, p)`` shadows evaluated on the same inputs. Returns the
    outputs (n, ny) of every component and shadow, and whether the seat was released.
    """
    q0 = start_posture(body)
    plant = plant_step(body, 2e-4)
    seat = body.position("seat", q0)
    anchor = np.array([seat[0], seat[1] + 0.55 * body.total_mass_kg * 9.81 / 2e5, 0.0])
    s = np.concatenate([q0, np.zeros(3)])
    past = [s.copy()]
    refs = [(np.array([c.reference(v) for v in INPUTS]), np.array([c.reference(v) for v in OUTPUTS])) for c in components]
    rows = [[] for _ in components] + [[] for _ in steps]
    shadows = [list(entry) for entry in steps]
    for k in range(n):
        t = k * 1e-3
        u = past[max(0, len(past) - 1 - latency_samples)]
        for i, (component, (in_refs, out_refs)) in enumerate(zip(components, refs)):
            y = np.empty(len(OUTPUTS))
            component.set_real(in_refs, u)
            component.do_step(t, 1e-3)
            component.get_real(out_refs, y)
            rows[i].append(y)
        for j, shadow in enumerate(shadows):
            x_next, y = shadow[0](shadow[1], u, shadow[2], t)
            shadow[1] = np.array(x_next).ravel()
            rows[len(components) + j].append(np.array(y).ravel())
        for _ in range(5):
            s = np.array(plant(s, rows[0][-1][:3], anchor)[0]).ravel()
        past.append(s.copy())
    return [np.array(r) for r in rows]


def test_zero_compensation_is_the_plain_qp_bit_for_bit(body, plain_fmu, predictive_fmu):
    """No latency, estimate 0: the FMU built with a predictor computes what the plain one does."""
    plain, predictive = start(plain_fmu, name="plain"), start(predictive_fmu, name="predictive")
    a, b = delayed_closed_loop(body, [plain, predictive], [], 0)
    assert np.any(a[:, OUTPUTS.index("seat_active")] < 0.5), "the comparison should cover the seat release"
    np.testing.assert_array_equal(a, b)
    shifted = start(predictive_fmu, {"latency_compensation_s": 0.001}, name="shifted")
    (c,) = delayed_closed_loop(body, [shifted], [], 0, n=300)
    assert np.max(np.abs(c[:, :3] - a[:300, :3])) > 0, "an estimate above 0 must change the torques"


def test_generated_c_equals_the_casadi_step_with_the_predictor(body, predictive_fmu, parameters):
    """40 ms late feedback, estimate 40 ms: the FMU and the CasADi step agree exactly."""
    spec = qp_controller_spec(body.params.mass_kg, body.params.height_m, max_latency_compensation_s=MAX_LATENCY_S)
    p = np.array([port.start for port in spec.parameters])
    p[-1] = 0.04
    x0 = np.array([port.start for port in spec.states])
    fmu = start(predictive_fmu, {"latency_compensation_s": 0.04}, name="c-vs-casadi")
    y_fmu, y_casadi = delayed_closed_loop(body, [fmu], [(spec.step, x0, p)], 40)
    assert np.any(y_fmu[:, OUTPUTS.index("seat_active")] < 0.5)
    assert y_fmu[-1, OUTPUTS.index("qp_failures")] == 0
    np.testing.assert_array_equal(y_fmu, y_casadi)


def test_fmu_state_with_a_full_command_history_restores_exactly(body, predictive_fmu):
    history = [port.name for port in qp_controller_spec(max_latency_compensation_s=MAX_LATENCY_S).states
               if port.name.startswith("sent_")]
    component = start(predictive_fmu, {"latency_compensation_s": 0.08}, name="state")
    in_refs = np.array([component.reference(n) for n in INPUTS])
    out_refs = np.array([component.reference(n) for n in OUTPUTS])
    history_refs = np.array([component.reference(n) for n in history])
    q0 = start_posture(body)
    rng = np.random.default_rng(3)
    n = 700
    ramp = np.linspace(0, 1, n)[:, None]
    q = q0 + ramp * (np.zeros(3) - q0) * 0.3 + 1e-3 * rng.normal(size=(n, 3))
    inputs = np.hstack([q, np.gradient(q, 1e-3, axis=0)])

    def run(c, first, last):
        rows, y = [], np.empty(len(OUTPUTS))
        for k in range(first, last):
            c.set_real(in_refs, inputs[k])
            c.do_step(k * 1e-3, 1e-3)
            c.get_real(out_refs, y)
            rows.append(y.copy())
        return np.array(rows)

    run(component, 0, 400)
    kept = np.empty(len(history))
    component.get_real(history_refs, kept)
    torques = kept.reshape(-1, 4)[:, :3]
    assert len(torques) == 102 and np.all(np.abs(torques).sum(axis=1) > 0), "the history should be full"
    assert len(np.unique(torques[:, 2])) > 90, "the commands of the history should differ"
    fmu = component._slave
    saved = fmu.getFMUstate()
    serialised = fmu.serializeFMUstate(saved)
    continuation = run(component, 400, n)
    fmu.setFMUstate(saved)
    np.testing.assert_array_equal(run(component, 400, n), continuation)
    other = start(predictive_fmu, {"latency_compensation_s": 0.08}, name="state-copy")
    other._slave.setFMUstate(other._slave.deSerializeFMUstate(serialised))
    np.testing.assert_array_equal(run(other, 400, n), continuation)
    fresh = start(predictive_fmu, {"latency_compensation_s": 0.08}, name="state-fresh")
    assert np.max(np.abs(run(fresh, 400, n)[:50, :3] - continuation[:50, :3])) > 1e-3, \
        "without the history the same inputs should give other torques"
    fmu.freeFMUstate(saved)
    for c in (component, other, fresh):
        c.terminate()


def test_an_estimate_beyond_the_history_fails_initialisation(predictive_fmu):
    with pytest.raises(ComponentError, match="invalid parameters: latency_compensation_s must be >= 0 and <= 0.1"):
        start(predictive_fmu, {"latency_compensation_s": 0.2}, name="too-long")
    with pytest.raises(ComponentError, match="sample_period_s"):
        start(predictive_fmu, {"sample_period_s": 0.002}, name="other-period")


def test_bad_predictor_options_are_named():
    with pytest.raises(ValueError, match="latency_compensation_s"):
        qp_controller_spec(max_latency_compensation_s=0.05, parameters={"latency_compensation_s": 0.06})
    with pytest.raises(ValueError, match="latency_compensation_s"):
        qp_controller_spec(parameters={"latency_compensation_s": 0.02})


def test_outputs_stay_finite_for_hostile_states_and_histories(body, parameters):
    """Random finite states (angles to ±4π, velocities to ±200 rad/s, a tenth scaled by 1e8),
    random histories (torques to ±1e4 N.m) and the longest estimate: no output is ever NaN or
    infinite (a prediction that overflows falls back to the measurement)."""
    predictor = StatePredictor(body, 0.005, MAX_LATENCY_S)
    step = make_step(body, "daqp", predictor=predictor)
    p = np.append(parameters(), MAX_LATENCY_S)
    rng = np.random.default_rng(17)
    x0 = np.array([port.start for port in STATES + predictor.states])
    x0[4] = 1.0  # started: the history is used as it is
    fallbacks = 0
    for i in range(200):
        u = np.concatenate([rng.uniform(-4 * np.pi, 4 * np.pi, 3), rng.uniform(-200, 200, 3)])
        if i % 10 == 0:
            u *= 1e8
        x = x0.copy()
        x[len(STATES):] = rng.uniform(-1e4, 1e4, len(predictor.states))
        x_next, y = step(x, u, p, 1.0)
        assert np.all(np.isfinite(np.array(y))) and np.all(np.isfinite(np.array(x_next)))
        q_hat, dq_hat = predictor.predict(u[:3], u[3:], x[len(STATES):], MAX_LATENCY_S)
        fallbacks += not np.all(np.abs(np.concatenate([np.array(q_hat).ravel(), np.array(dq_hat).ravel()])) < 1e6)
    assert fallbacks > 0, "some of these predictions should overflow and fall back"
