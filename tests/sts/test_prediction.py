"""The linear standing-stability prediction of the latency x sampling sweep."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody
from components.sts import prediction
from cosim.scenario import validate

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
PERIODS_S = (0.001, 0.002, 0.005, 0.01, 0.02)


def _scenario(fmu: str, period_s: float = 0.001, latency_s: float = 0.0) -> dict:
    """The nominal sit-to-stand scenario with the controller ``fmu`` at ``period_s``, resolved."""
    raw = yaml.safe_load((SCENARIOS / "sts_nominal.yaml").read_text())
    raw["components"]["controller"] = {"fmu": fmu, "options": {"mass_kg": 92.0, "height_m": 1.93,
                                                               "sample_period_s": period_s}, "period_s": period_s}
    raw["links"]["feedback"]["latency_s"] = latency_s
    return validate(raw, "test").model_dump(mode="json", by_alias=True)


@pytest.fixture(scope="module")
def pd_loop() -> prediction.StandingLoop:
    return prediction.standing_loop(_scenario("builtin:pd_controller"))


@pytest.fixture(scope="module")
def qp_loop() -> prediction.StandingLoop:
    return prediction.standing_loop(_scenario("builtin:qp_controller"))


def test_plant_matrix_is_the_finite_difference_jacobian_of_the_forward_dynamics():
    body = SymbolicBody(BodyParameters.from_subject(92.0, 1.93))
    a, b, tau0 = prediction.plant_linearisation(body)

    def xdot(x, tau):
        return np.concatenate([x[3:], body.forward_dynamics(x[:3], x[3:], tau)])

    eps = 1e-6
    x0 = np.zeros(6)
    fd_a = np.column_stack([(xdot(x0 + eps * e, tau0) - xdot(x0 - eps * e, tau0)) / (2 * eps) for e in np.eye(6)])
    fd_b = np.column_stack([(xdot(x0, tau0 + eps * e) - xdot(x0, tau0 - eps * e)) / (2 * eps) for e in np.eye(3)])
    np.testing.assert_allclose(a, fd_a, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(b, fd_b, rtol=1e-6, atol=1e-9)
    # standing without torque feedback is an inverted pendulum: unstable
    assert np.max(np.linalg.eigvals(a).real) > 1.0


def test_pd_gain_is_gravity_compensation_plus_its_lqr_gain(pd_loop):
    from components.controller.pd_controller import lqr_gain
    from components.controller.qp_controller import controller_body

    model = controller_body(92.0, 1.93)
    q = model.q
    import casadi as ca

    stiffness = np.array(ca.Function("dg", [q], [ca.jacobian(model.G(q), q)])(np.zeros(3)))
    expected = -np.hstack([stiffness, np.zeros((3, 3))]) - lqr_gain(model)
    np.testing.assert_allclose(pd_loop.gain, expected, rtol=1e-9, atol=1e-6)


def test_qp_gain_by_differentiation_equals_a_difference_of_the_step(qp_loop):
    """The default step's hot-started daqp is an external CasADi cannot differentiate, so the
    loop's gain is a difference of the step; the conic daqp step differentiates."""
    from components.controller.qp_controller import qp_controller_spec

    spec = qp_controller_spec(mass_kg=92.0, height_m=1.93, solver="daqp_conic")
    derivative = prediction.controller_gain(spec)
    np.testing.assert_allclose(qp_loop.gain, derivative, rtol=1e-4, atol=1e-2)


def test_qp_gain_is_a_stabilising_feedback_without_delay(qp_loop):
    closed = qp_loop.a + qp_loop.b @ qp_loop.gain
    assert np.max(np.linalg.eigvals(closed).real) < 0.0


def test_pd_is_stable_at_1_ms_without_latency_and_unstable_with_an_absurd_one(pd_loop):
    loop = prediction.StandingLoop(pd_loop.a, pd_loop.b, pd_loop.gain, 0.001, 0.001, 0)
    assert prediction.spectral_radius(loop) < 1.0
    # 100 ms: more than ten times the predicted boundary (the matrix grows with the delay in
    # periods, so a 1 s delay at 1 ms would be a 9000-state eigenproblem for the same answer)
    assert prediction.spectral_radius(loop.with_latency(100)) > 1.0
    # at a 20 ms period a full second of latency is affordable, and unstable as well
    slow = prediction.StandingLoop(pd_loop.a, pd_loop.b, pd_loop.gain, 0.001, 0.02, 1000)
    assert prediction.spectral_radius(slow) > 1.0


def test_fractional_latency_lies_between_its_whole_period_neighbours(qp_loop):
    """At a 5 ms period, 7 ms of latency is 1.4 periods: its pole radius is between those of
    5 and 10 ms (the exact inter-sample model, not a rounding of the delay)."""
    loop = prediction.StandingLoop(qp_loop.a, qp_loop.b, qp_loop.gain, 0.001, 0.005, 0)
    r5, r7, r10 = (prediction.spectral_radius(loop.with_latency(n)) for n in (5, 7, 10))
    assert min(r5, r10) < r7 < max(r5, r10)


@pytest.mark.parametrize("which", ["pd", "qp"])
def test_boundary_never_grows_with_the_period(which, pd_loop, qp_loop):
    """A longer period never tolerates more latency, nor more total delay (latency + period)."""
    base = {"pd": pd_loop, "qp": qp_loop}[which]
    limits = []
    for period in PERIODS_S:
        loop = prediction.StandingLoop(base.a, base.b, base.gain, 0.001, period, 0)
        steps = prediction.max_stable_latency_steps(loop, 100)
        limits.append(-1 if steps is None else steps)
    assert limits[0] > 0
    assert all(later <= earlier for earlier, later in zip(limits, limits[1:]))
    total = [steps + round(period / 0.001) for steps, period in zip(limits, PERIODS_S) if steps >= 0]
    assert all(later <= earlier for earlier, later in zip(total, total[1:]))


def test_knee_stop_adds_its_spring_and_damper_to_the_knee_row():
    scenario = _scenario("builtin:pd_controller")
    free, b = prediction.body_plant(scenario["components"]["body"])
    stop, _ = prediction.body_plant(scenario["components"]["body"], knee_stop=True)
    np.testing.assert_allclose(stop[3:, 1] - free[3:, 1], -5.0e3 * b[3:, 1])
    np.testing.assert_allclose(stop[3:, 4] - free[3:, 4], -100.0 * b[3:, 1])


def test_stability_is_lost_once_as_the_latency_grows(pd_loop, qp_loop):
    """One stable window from zero latency: the boundary search's scan finds the only edge."""
    for base in (pd_loop, qp_loop):
        loop = prediction.StandingLoop(base.a, base.b, base.gain, 0.001, 0.005, 0)
        edge = prediction.max_stable_latency_steps(loop, 60)
        assert prediction.stability_windows(loop, 60) == [(0, edge)]


def test_hook_returns_points_and_a_boundary_per_period_and_controller():
    import pandas as pd

    rows = []
    for label, fmu in (("QP", "builtin:qp_controller"), ("PD", "builtin:pd_controller")):
        for period in (0.005, 0.02):
            for latency in (0.0, 0.03):
                rows.append({"period_s": period, "latency_s": latency, "controller": label,
                             "scenario": _scenario(fmu, period, latency)})
    grid = pd.DataFrame(rows)
    points, boundary = prediction.standing_stability(grid, period_axis="period_s", latency_axis="latency_s")
    assert list(points.index) == list(grid.index)
    assert points["stable"].dtype == bool
    np.testing.assert_allclose(points["loop_delay_s"], grid["period_s"] + grid["latency_s"])
    assert set(boundary.columns) == {"period_s", "controller", "latency_s", "latency_s_knee_on_stop"}
    # the stop's undelayed damper only helps: the closed side tolerates at least as much
    assert (boundary["latency_s_knee_on_stop"].fillna(-1) >= boundary["latency_s"].fillna(-1)).all()
    assert len(boundary) == 4
    # without latency both controllers stand stably at 5 ms; 30 ms is beyond either boundary
    fast = grid["period_s"] == 0.005
    assert points.loc[fast & (grid["latency_s"] == 0.0), "stable"].all()
    assert not points.loc[fast & (grid["latency_s"] == 0.03), "stable"].any()


def test_tiny_sweep_of_the_sit_to_stand_file_runs_serially(tmp_path):
    """2 latencies x 1 period x both controllers of the real sweep file, serial executor
    (about 15 s with the FMU builds on the 2-core machine)."""
    from cosim.sweep import run_sweep
    from cosim.sweep.maps import draw_maps

    spec = yaml.safe_load((SCENARIOS / "sweep_latency_sampling.yaml").read_text())
    spec["base"] = str(SCENARIOS / spec["base"])
    spec["axes"]["period_s"]["values"] = [0.005]
    spec["axes"]["latency_s"]["values"] = [0.0, 0.05]
    sweep_file = tmp_path / "tiny.yaml"
    sweep_file.write_text(yaml.safe_dump(spec))
    report = run_sweep(sweep_file, tmp_path / "store", executor="serial")
    assert report.planned == 4 and report.complete + report.failed == 4
    import pandas as pd

    table = pd.read_parquet(tmp_path / "store" / "table.parquet")
    # boolean summary metrics stay booleans in the table, also next to a failed run's gap
    assert str(table["stood_up"].dtype) in ("bool", "boolean")
    files = draw_maps(tmp_path / "store")
    assert any(f.name == "map_success.png" for f in files)
    assert (tmp_path / "store" / "maps" / "boundary.csv").is_file()
