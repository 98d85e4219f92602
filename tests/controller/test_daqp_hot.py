"""The hot-started daqp of the QP controller (``daqp_hot.c``) against CasADi's conic daqp."""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np
import pytest

from components.body.anthropometrics import seated_posture
from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from components.controller.qp_controller import (
    DIAGNOSTIC_OUTPUTS, MEMORY_OFFSET, STATES, WORKING_SET_INDEX, _solver, build_qp_controller, hot_daqp,
    qp_controller_spec)
from components.controller.qp_law import MEMORY, N_ROWS, N_VARIABLES
from cosim.fmu import FmuComponent
from cosim.fmus import default_fmu_dir

from components.controller.closed_loop import plant_step

SAMPLE_PERIOD_S = 1e-3
FEET_BACK_KNEE_RAD = 1.95
#: Hot and cold solutions agree to this, relative to max(1, |z|).
AGREEMENT = 1e-9
N_CONSTRAINTS = N_VARIABLES + N_ROWS


def problem_of(body, law, x, u, p, t):
    """The QP the step builds from state ``x`` and measurement ``u`` at time ``t``."""
    q, dq = u[0:3], u[3:6]
    memory = np.array(x[MEMORY_OFFSET:MEMORY_OFFSET + len(MEMORY)])
    first = x[4] < 0.5
    if first:
        memory[1] = body.position("seat", q)[1]
    time_s = 0.0 if first else t - x[5]
    return [np.array(v) for v in law.problem(q, dq, time_s, memory, p)]


def conic_solution(solver, problem):
    out = solver(h=problem[0], g=problem[1], a=problem[2], lba=problem[3], uba=problem[4],
                 lbx=problem[5], ubx=problem[6])
    return {k: np.array(v).ravel() for k, v in out.items()}


def hot_solution(problem, working_set):
    x, lam_a, lam_x, ws, info = (np.array(v).ravel() for v in hot_daqp()(*problem, working_set))
    return {"x": x, "lam_a": lam_a, "lam_x": lam_x, "ws": float(ws[0]), "status": info[0],
            "iterations": info[1], "mode": info[2]}


def relative_difference(a, b):
    return float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))


@pytest.fixture(scope="module")
def closed_loop(body, law, step, parameters):
    """1.5 s of the nominal closed loop through seat-off, with the hot-started step in charge:
    every sample's QP and the working set the step carried into it."""
    q0 = seated_posture(body.params, seat_height_m=0.40, knee_angle_rad=FEET_BACK_KNEE_RAD)
    p = parameters()
    plant = plant_step(body, SAMPLE_PERIOD_S / 5)
    seat = body.position("seat", q0)
    anchor = np.array([seat[0], seat[1] + 0.55 * body.total_mass_kg * 9.81 / 2e5, 0.0])
    s = np.concatenate([q0, np.zeros(3)])
    x = np.array([state.start for state in STATES])
    samples, released = [], False
    for k in range(1500):
        t = k * SAMPLE_PERIOD_S
        samples.append((problem_of(body, law, x, s, p, t), x[WORKING_SET_INDEX]))
        x_next, y = (np.array(v).ravel() for v in step(x, s, p, t))
        released |= y[3 + [o.name for o in DIAGNOSTIC_OUTPUTS].index("seat_active")] < 0.5
        x = x_next
        for _ in range(5):
            s = np.array(plant(s, y[:3], anchor)[0]).ravel()
    assert released, "the loop should pass seat-off"
    assert x[3] == 0, "no failed solve expected along the nominal loop"
    return samples


def test_hot_started_solves_equal_cold_ones_along_the_closed_loop(law, closed_loop):
    conic = _solver(law, "daqp", None)
    worst, modes, iterations = 0.0, [], []
    for problem, working_set in closed_loop:
        hot = hot_solution(problem, working_set)
        cold = conic_solution(conic, problem)
        assert hot["status"] == 1
        worst = max(worst, relative_difference(hot["x"], cold["x"]))
        modes.append(hot["mode"])
        iterations.append(hot["iterations"])
    assert worst <= AGREEMENT
    modes = np.array(modes)
    # Only the first sample starts cold; the hot start is accepted in (nearly) every sample
    # and then costs about one iteration instead of one per active constraint.
    assert modes[0] == 0 and np.mean(modes[1:] == 1) > 0.98
    assert np.median(iterations[1:]) <= 2


def test_cold_solves_equal_casadis_conic_daqp(law, closed_loop):
    conic = _solver(law, "daqp", None)
    for problem, _ in closed_loop[::25]:
        cold = hot_solution(problem, 0.0)
        assert cold["mode"] == 0
        reference = conic_solution(conic, problem)
        for key in ("x", "lam_a", "lam_x"):
            np.testing.assert_allclose(cold[key], reference[key], rtol=0, atol=1e-12 * max(1.0, np.abs(reference[key]).max()))


def test_any_incoming_working_set_gives_the_cold_solution(law, closed_loop):
    """Working sets of other samples, random codes, and codes that make no sense here."""
    conic = _solver(law, "daqp", None)
    rng = np.random.default_rng(5)
    codes = [ws for _, ws in closed_loop[::50]]
    codes += [float(rng.integers(1, 2 ** (2 * N_CONSTRAINTS))) for _ in range(20)]
    codes += [float(2 ** (2 * N_CONSTRAINTS) - 1), -3.0, 2.5, float("nan"), float("inf"), 2.0 ** 60]
    worst = 0.0
    for problem, _ in closed_loop[::150]:
        reference = conic_solution(conic, problem)["x"]
        for code in codes:
            hot = hot_solution(problem, code)
            assert hot["status"] == 1
            worst = max(worst, relative_difference(hot["x"], reference))
    # codes that make no sense for a state: a few steps more than cold, 2e-9 apart at most
    assert worst <= 10 * AGREEMENT
    problem = closed_loop[700][0]
    for meaningless in (-3.0, 2.5, float("nan"), float("inf"), 2.0 ** 60):
        assert hot_solution(problem, meaningless)["mode"] == 0


def test_the_working_set_out_is_the_active_set_of_the_solution(law, closed_loop):
    for problem, _ in closed_loop[::100]:
        hot = hot_solution(problem, 0.0)
        code = int(hot["ws"])
        assert hot["ws"] == code and 0 < code < 2 ** (2 * N_CONSTRAINTS)
        lam = np.concatenate([hot["lam_x"], hot["lam_a"]])
        lower = np.concatenate([problem[5].ravel(), problem[3].ravel()])
        upper = np.concatenate([problem[6].ravel(), problem[4].ravel()])
        for i in range(N_CONSTRAINTS):
            active, at_lower = (code >> 2 * i) & 1, (code >> (2 * i + 1)) & 1
            if lower[i] == upper[i]:
                assert not active  # equalities are never coded
            elif active:
                assert lam[i] != 0 and (lam[i] < 0) == bool(at_lower)
            else:
                assert lam[i] == 0 and not at_lower


def test_a_solve_is_a_pure_function_of_its_inputs(closed_loop):
    """The same call gives the same bits after any other calls in between."""
    problem, working_set = closed_loop[900]
    first = hot_solution(problem, working_set)
    for other, ws in closed_loop[::97]:
        hot_solution(other, ws)
    again = hot_solution(problem, working_set)
    for key in ("x", "lam_a", "lam_x"):
        np.testing.assert_array_equal(again[key], first[key])
    assert again["ws"] == first["ws"] and again["mode"] == first["mode"]


@pytest.fixture(scope="module")
def qp_fmu():
    return build_qp_controller(default_fmu_dir())


def fmu_run(component, in_refs, out_refs, inputs, first_sample=0):
    rows, y = [], np.empty(len(out_refs))
    for k, u in enumerate(inputs, start=first_sample):
        component.set_real(in_refs, u)
        component.do_step(k * SAMPLE_PERIOD_S, SAMPLE_PERIOD_S)
        component.get_real(out_refs, y)
        rows.append(y.copy())
    return np.array(rows)


def rising_inputs(body, n, seed=0):
    """Joint states of a slow synthetic rise (no plant needed: the controller is open loop here)."""
    q0 = seated_posture(body.params, seat_height_m=0.40, knee_angle_rad=FEET_BACK_KNEE_RAD)
    rng = np.random.default_rng(seed)
    s = np.linspace(0, 1, n)[:, None]
    q = q0 + s * (np.zeros(3) - q0) * 0.3 + 1e-3 * rng.normal(size=(n, 3))
    dq = np.gradient(q, SAMPLE_PERIOD_S, axis=0)
    return np.hstack([q, dq])


def test_fmu_state_with_the_working_set_restores_exactly(qp_fmu, body):
    names = [port.name for port in TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS] + ["qp_working_set"]
    inputs = rising_inputs(body, 600)
    component = FmuComponent(qp_fmu, "state")
    component.setup(0.0, {})
    in_refs = np.array([component.reference(port.name) for port in JOINT_STATE_INPUTS])
    out_refs = np.array([component.reference(n) for n in names])
    fmu = component._slave
    fmu_run(component, in_refs, out_refs, inputs[:300])
    saved = fmu.getFMUstate()
    serialised = fmu.serializeFMUstate(saved)
    continuation = fmu_run(component, in_refs, out_refs, inputs[300:], 300)
    assert np.all(continuation[:, -1] != 0), "the working set should be carried"
    fmu.setFMUstate(saved)
    np.testing.assert_array_equal(fmu_run(component, in_refs, out_refs, inputs[300:], 300), continuation)
    other = FmuComponent(qp_fmu, "state-copy")
    other.setup(0.0, {})
    other._slave.setFMUstate(other._slave.deSerializeFMUstate(serialised))
    np.testing.assert_array_equal(fmu_run(other, in_refs, out_refs, inputs[300:], 300), continuation)
    fmu.freeFMUstate(saved)
    component.terminate()
    other.terminate()


def test_instances_in_parallel_threads_equal_each_alone(qp_fmu, body):
    """Four controllers stepping at once in threads (one communication step of 100 samples
    each time, so the threads are in the solver together) compute what each computes alone."""
    n_threads, samples_per_step, n_steps = 4, 100, 6
    inputs = [rising_inputs(body, 600, seed=i)[::100] for i in range(n_threads)]
    names = [port.name for port in TORQUE_OUTPUTS] + ["qp_working_set", "qp_failures"]

    def run(name, u_rows):
        component = FmuComponent(qp_fmu, name)
        component.setup(0.0, {})
        in_refs = np.array([component.reference(port.name) for port in JOINT_STATE_INPUTS])
        out_refs = np.array([component.reference(n) for n in names])
        rows, y = [], np.empty(len(names))
        h = samples_per_step * SAMPLE_PERIOD_S
        for k, u in enumerate(u_rows):
            component.set_real(in_refs, u)
            component.do_step(k * h, h)
            component.get_real(out_refs, y)
            rows.append(y.copy())
        component.terminate()
        return np.array(rows)

    alone = [run(f"alone{i}", inputs[i]) for i in range(n_threads)]
    results: list = [None] * n_threads

    def work(i):
        results[i] = run(f"thread{i}", inputs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(n_threads)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for i in range(n_threads):
        np.testing.assert_array_equal(results[i], alone[i])
    assert all(np.all(a[:, 3] != 0) and np.all(a[:, 4] == 0) for a in alone)


def test_the_conic_daqp_and_qrqp_solvers_are_still_available(body):
    for solver in ("daqp_conic", "qrqp"):
        spec = qp_controller_spec(solver=solver)
        assert spec.c_sources == ()
        x = np.array([state.start for state in STATES])
        q0 = seated_posture(body.params, seat_height_m=0.40)
        p = np.array([port.start for port in spec.parameters])
        x_next, y = (np.array(v).ravel() for v in spec.step(x, np.concatenate([q0, np.zeros(3)]), p, 0.0))
        assert y[3 + [o.name for o in DIAGNOSTIC_OUTPUTS].index("qp_status")] == 0
        assert x_next[WORKING_SET_INDEX] == 0
    with pytest.raises(ValueError, match="unknown QP solver"):
        qp_controller_spec(solver="osqp")


def test_the_external_declares_the_laws_sizes():
    f = hot_daqp()
    assert f.size_in(0) == (N_VARIABLES, N_VARIABLES) and f.size_in(2) == (N_ROWS, N_VARIABLES)
    assert f.size_out(4) == (3, 1)
    assert isinstance(f, ca.Function)


def test_the_standing_gain_of_the_hot_started_step_is_that_of_the_differentiated_conic():
    """CasADi cannot differentiate the external, so the sweeps' standing prediction differences
    the default step; it must give the gain that differentiating the conic daqp step gives."""
    from components.sts import prediction

    differenced = prediction.controller_gain(qp_controller_spec(mass_kg=92.0, height_m=1.93))
    differentiated = prediction.controller_gain(qp_controller_spec(mass_kg=92.0, height_m=1.93, solver="daqp_conic"))
    np.testing.assert_allclose(differenced, differentiated, rtol=1e-8, atol=1e-5)
