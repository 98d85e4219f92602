"""The PD baseline: LQR gains at standing, a planned path whose ZMP stays in the foot, same ports
as the QP controller, C equals CasADi."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from components.controller.pd_controller import (
    DIAGNOSTIC_OUTPUTS, PD_PARAMETERS, PLAN_NAMES, STATES, build_pd_controller, closed_loop_poles, lqr_gain,
    make_step, pd_controller_spec, plan_rise, planned_motion, planned_start)
from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from cosim.component import ComponentError
from cosim.fmu import FmuComponent
from cosim.fmus import default_fmu_dir

from components.controller.closed_loop import rise_metrics, simulate

SAMPLE_PERIOD_S = 1e-3


@pytest.fixture(scope="module")
def pd_fmu():
    return build_pd_controller(default_fmu_dir())


@pytest.fixture(scope="module")
def plan(body, seated_q):
    return plan_rise(body, seated_q)


def test_planned_zmp_stays_inside_the_foot_after_seat_off(body, seated_q, plan):
    """The ground wrench of the planned motion, from SymbolicBody's Newton–Euler balance with
    no seat force, has its CoP between heel and toe from the planned seat-off to standing."""
    assert plan.converged and plan.zmp_margin_m > 0.01
    motion = planned_motion(body, seated_q, plan.parameters)
    after = motion["time"] >= motion["seat_off_s"]
    wrench = np.array([body.ground_wrench(q, dq, ddq) for q, dq, ddq in
                       zip(motion["q"][after], motion["dq"][after], motion["ddq"][after])])
    assert wrench[:, 1].min() > 0.2 * body.total_mass_kg * body.params.gravity_m_s2
    cop = wrench[:, 2] / wrench[:, 1]
    assert cop.min() > body.heel[0] + 0.01 and cop.max() < body.toe[0] - 0.01
    np.testing.assert_allclose(cop, motion["zmp_x"][after], atol=1e-9)
    # The thigh leaves the chair upwards and the path ends upright at rest.
    seat_y = motion["seat_y"][after]
    assert np.all(np.diff(seat_y) >= -1e-9) and seat_y[-1] - seat_y[0] > 0.3
    np.testing.assert_allclose(motion["q"][-1], 0.0, atol=1e-9)
    np.testing.assert_allclose(motion["dq"][-1], 0.0, atol=1e-9)
    # Before seat-off only the hip moves: the seat point is fixed to the ankle and the knee.
    np.testing.assert_allclose(motion["q"][~after, :2] - seated_q[:2], 0.0, atol=1e-12)


def test_planned_path_is_twice_differentiable_across_seat_off(body, seated_q, plan):
    """Position, velocity and acceleration are continuous where the flexion meets the rise (the
    feedforward torque has no jump at the planned seat-off), and consistent with each other."""
    motion = planned_motion(body, seated_q, plan.parameters, sample_period_s=1e-4)
    k = int(np.searchsorted(motion["time"], motion["seat_off_s"]))
    for key, tolerance in (("q", 1e-3), ("dq", 2e-3), ("ddq", 5e-2)):
        jump = np.abs(motion[key][k + 1] - motion[key][k - 1])
        assert jump.max() < tolerance, key
    t = motion["time"]
    np.testing.assert_allclose(np.gradient(motion["q"], t, axis=0)[1:-1], motion["dq"][1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(motion["dq"], t, axis=0)[1:-1], motion["ddq"][1:-1], atol=5e-2)


def test_spec_defaults_are_the_plan_of_its_model(body):
    """The FMU's path defaults are the plan of its model from the body's own seated start."""
    spec = pd_controller_spec(seat_height_m=0.40, trunk_angle_rad=0.0, ankle_behind_knee_m=0.12)
    start = planned_start(body.params, seat_height_m=0.40, trunk_angle_rad=0.0, ankle_behind_knee_m=0.12)
    plan = plan_rise(body, start)
    starts = {port.name: port.start for port in spec.parameters}
    for name in PLAN_NAMES:
        assert starts[name] == pytest.approx(plan.parameters[name], rel=1e-3, abs=1e-3), name
    assert "planned ZMP margin" in spec.description


def test_the_planned_start_is_the_start_the_body_simulates():
    from components.body.plant import BodyPlant

    given = dict(mass_kg=68.0, height_m=1.62, seat_height_knee_fraction=1.15, ankle_behind_knee_m=0.04)
    plant = BodyPlant(given)
    start = planned_start(plant.params, **{k: v for k, v in given.items() if k not in ("mass_kg", "height_m")})
    # the body's start differs from it only by the seat's static compression
    np.testing.assert_allclose(plant.outputs[:3], start, atol=0.03)
    np.testing.assert_allclose(plant.outputs[1:3], start[1:], atol=1e-12)


def test_lqr_gain_stabilises_standing_in_continuous_and_sampled_time(body):
    gain = lqr_gain(body)
    poles = closed_loop_poles(body, gain)
    assert np.all(poles.real < 0)
    # Zero-order hold at 1 ms, one sample of computation delay ignored: |eig(Φ − Γ K)| < 1.
    m0 = body.mass_matrix(np.zeros(3))
    a = np.block([[np.zeros((3, 3)), np.eye(3)], [np.zeros((3, 3)), np.zeros((3, 3))]])
    b = np.vstack([np.zeros((3, 3)), np.linalg.inv(m0)])
    big = scipy.linalg.expm(np.block([[a, b], [np.zeros((3, 9))]]) * SAMPLE_PERIOD_S)
    phi, gamma = big[:6, :6], big[:6, 6:]
    assert np.abs(np.linalg.eigvals(phi - gamma @ gain)).max() < 1


def test_pd_fmu_has_the_controller_ports_and_equals_casadi(pd_fmu, body, seated_q):
    component = FmuComponent(pd_fmu, "pd")
    names = {v.name: v for v in component.variables}
    for port in JOINT_STATE_INPUTS:
        assert names[port.name].causality == "input"
    for port in TORQUE_OUTPUTS:
        assert names[port.name].causality == "output"
    component.setup(0.0, {})
    step = make_step(body, lqr_gain(body))
    p = [port.start for port in pd_controller_spec().parameters]
    in_refs = np.array([component.reference(port.name) for port in JOINT_STATE_INPUTS])
    out_refs = np.array([component.reference(port.name) for port in TORQUE_OUTPUTS])
    x = np.zeros(len(STATES))
    tau = np.empty(3)
    rng = np.random.default_rng(3)
    for k in range(300):
        u = np.concatenate([seated_q, np.zeros(3)]) + rng.normal(0, 0.05, 6)
        component.set_real(in_refs, u)
        component.do_step(k * SAMPLE_PERIOD_S, SAMPLE_PERIOD_S)
        component.get_real(out_refs, tau)
        x_next, y = step(x, u, p, k * SAMPLE_PERIOD_S)
        x = np.array(x_next).ravel()
        np.testing.assert_allclose(tau, np.array(y).ravel()[:3], rtol=1e-12, atol=1e-12)
    component.terminate()


def test_pd_bad_gain_scale_fails_initialisation(pd_fmu):
    component = FmuComponent(pd_fmu, "pd-bad")
    with pytest.raises(ComponentError, match="invalid parameters: gain_scale must be"):
        component.setup(0.0, {"gain_scale": -1.0})


@pytest.mark.slow
def test_pd_baseline_rises_on_the_symbolic_body(body, seated_q):
    step = make_step(body, lqr_gain(body))
    result = simulate(body, step, [r.default for r in PD_PARAMETERS], seated_q, duration_s=3.0,
                      x0=np.zeros(len(STATES)))
    metrics = rise_metrics(body, result)
    assert np.isfinite(metrics["rise_time_s"]) and abs(metrics["final_head_error_m"]) < 0.01


def test_cop_limiter_keeps_the_model_cop_in_the_foot_after_seat_off(body, seated_q, plan):
    """Off the planned path (perturbed states), the ankle torque the step outputs gives, through the
    model's own forward dynamics and Newton–Euler balance, a CoP within the limiter's margin;
    without the limiter some of those CoPs leave the foot."""
    step = make_step(body, lqr_gain(body))
    values = {p.name: p.default for p in PD_PARAMETERS} | plan.parameters
    margin = values["cop_margin_m"]
    motion = planned_motion(body, seated_q, plan.parameters)
    x = np.concatenate([[1.0, 0.0], seated_q, np.zeros(len(STATES) - 5)])
    rng = np.random.default_rng(7)
    outside = {0.0: 0, 1.0: 0}
    checked = 0
    for k in rng.choice(np.nonzero(motion["time"] > motion["seat_off_s"] + 0.01)[0], 60):
        state = np.concatenate([motion["q"][k], motion["dq"][k]]) + rng.normal(0, [0.03] * 3 + [0.3] * 3)
        for limiter in (0.0, 1.0):
            p = [values[r.name] if r.name != "cop_limiter" else limiter for r in PD_PARAMETERS]
            y = np.array(step(x, state, p, motion["time"][k])[1]).ravel()
            tau = y[:3]
            if np.any(np.abs(tau) >= np.array([values["tau_max_ankle"], values["tau_max_knee"], values["tau_max_hip"]])):
                continue  # a saturated torque is not the limiter's
            wrench = body.ground_wrench(state[:3], state[3:], body.forward_dynamics(state[:3], state[3:], tau))
            cop = wrench[2] / wrench[1]
            out = cop < body.heel[0] + margin - 1e-6 or cop > body.toe[0] - margin + 1e-6
            outside[limiter] += out
            checked += limiter == 1.0
    assert checked > 30
    assert checked > 30
    assert outside[1.0] == 0
    assert outside[0.0] > 0


def test_the_planned_reference_is_the_same_whatever_the_blas_threads():
    """The FMU must build the same in every process (sweep workers run single-threaded BLAS)."""
    import os
    import subprocess
    import sys

    code = ("from components.controller.pd_controller import pd_controller_spec; "
            "s = pd_controller_spec(mass_kg=92.0, height_m=1.93, knee_angle_rad=1.95); "
            "print(repr([p.start for p in s.parameters]))")
    outputs = set()
    for threads in ("1", "2"):
        env = dict(os.environ, OMP_NUM_THREADS=threads, OPENBLAS_NUM_THREADS=threads, MKL_NUM_THREADS=threads)
        outputs.add(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                   check=True).stdout)
    assert len(outputs) == 1


SATURATED = [port.name for port in DIAGNOSTIC_OUTPUTS].index("torque_saturated")


def _seated_wrench(body, q, dq, tau):
    """Feet's ground wrench of the body with its seat point held by the chair, from NumPy alone."""
    m, jac = body.mass_matrix(q), body.jacobian("seat", q)
    kkt = np.block([[m, -jac.T], [jac, np.zeros((2, 2))]])
    rhs = np.concatenate([body.gravity(q) + tau - body.bias(q, dq), -body.drift("seat", q, dq)])
    solution = np.linalg.solve(kkt, rhs)
    return body.ground_wrench(q, dq, solution[:3], seat_force=solution[3:]), solution[3:]


def test_seated_share_keeps_the_feet_cop_in_the_foot_along_the_flexion(body, seated_q, plan):
    """On the planned flexion the chair's share of the load, by the lever law, leaves the feet a
    wrench whose CoP is the seated margin inside heel and toe (Newton–Euler with the chair's force
    at the seat point), with the feet pushing and both contacts inside their friction cones;
    at the start it is the share that holds the posture with the smallest torques."""
    from components.controller.pd_controller import seated_chair_share

    values = {p.name: p.default for p in PD_PARAMETERS} | plan.parameters
    margin = values["seated_cop_margin_m"]
    motion = planned_motion(body, seated_q, plan.parameters)
    seated = motion["time"] < motion["seat_off_s"]
    weight = body.total_mass_kg * body.params.gravity_m_s2
    normal = body.jacobian("seat", seated_q)[1]
    holding = -(normal @ body.gravity(seated_q)) / (normal @ normal) / weight
    for k in np.nonzero(seated)[0][::10]:
        q, dq, ddq = motion["q"][k], motion["dq"][k], motion["ddq"][k]
        for scheduled in (0.0, 0.5 * holding, holding):
            share, force = (np.array(v).ravel() for v in seated_chair_share(body, q, dq, ddq, scheduled, margin))
            assert 0.0 <= share[0] <= 1.0
            wrench = body.ground_wrench(q, dq, ddq, seat_force=force)
            assert wrench[1] > 0.05 * weight and abs(wrench[0]) < 0.6 * wrench[1] and abs(force[0]) <= 0.6 * force[1] + 1e-9
            cop = wrench[2] / wrench[1]
            assert body.heel[0] + margin - 1e-9 <= cop <= body.toe[0] - margin + 1e-9, (k, scheduled, cop)
    # at rest the scheduled share of the smallest holding torques is kept when it is inside the band
    share, _ = seated_chair_share(body, seated_q, np.zeros(3), np.zeros(3), holding, margin)
    assert float(share) == pytest.approx(holding, rel=1e-12)


def test_seated_cop_limiter_keeps_the_held_body_cop_in_the_foot(body, seated_q, plan):
    """Seated, off the path (perturbed velocities, torques), the step's ankle torque gives the body
    whose seat point the chair holds a feet CoP inside the seated margin (checked with an
    independent NumPy solve of the constrained dynamics); without the limiter some leave the foot."""
    step = make_step(body, lqr_gain(body))
    values = {p.name: p.default for p in PD_PARAMETERS} | plan.parameters
    margin = values["seated_cop_margin_m"]
    motion = planned_motion(body, seated_q, plan.parameters)
    x = np.concatenate([[1.0, 0.0], seated_q, np.zeros(len(STATES) - 5)])
    rng = np.random.default_rng(11)
    outside = {0.0: 0, 1.0: 0}
    checked = 0
    seated = np.nonzero((motion["time"] > values["onset_s"]) & (motion["time"] < motion["seat_off_s"] - 0.01))[0]
    for k in rng.choice(seated, 40):
        state = np.concatenate([motion["q"][k] + rng.normal(0, 0.02, 3), motion["dq"][k] + rng.normal(0, 0.5, 3)])
        for limiter in (0.0, 1.0):
            p = [values[r.name] if r.name != "cop_limiter" else limiter for r in PD_PARAMETERS]
            y = np.array(step(x, state, p, motion["time"][k])[1]).ravel()
            if y[3 + SATURATED]:
                continue  # a saturated torque is not the limiter's
            wrench, _ = _seated_wrench(body, state[:3], state[3:], y[:3])
            checked += limiter == 1.0
            outside[limiter] += not (body.heel[0] + margin - 1e-6 <= wrench[2] / wrench[1] <= body.toe[0] - margin + 1e-6)
    assert checked > 30
    assert outside[1.0] == 0
    assert outside[0.0] > 0


def test_pd_outputs_finite_torques_for_any_finite_state(body):
    """Random finite postures, velocities and times, seated and after: the seated constrained
    solve, the lever-law share and the limiters never give a non-finite torque."""
    step = make_step(body, lqr_gain(body)).map(2000)
    rng = np.random.default_rng(5)
    x = np.tile(np.concatenate([[1.0, 0.0, -0.1, 1.6, -1.5], np.zeros(len(STATES) - 5)])[:, None], (1, 2000))
    u = np.vstack([rng.uniform(-3.0, 3.0, (3, 2000)), rng.uniform(-20.0, 20.0, (3, 2000))])
    p = np.tile(np.array([r.default for r in PD_PARAMETERS])[:, None], (1, 2000))
    y = np.array(step(x, u, p, rng.uniform(0.0, 4.0, (1, 2000)))[1])
    assert np.isfinite(y[:3]).all()
