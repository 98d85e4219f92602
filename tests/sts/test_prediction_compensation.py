"""The standing-stability prediction with the QP's state predictor in the loop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from components.controller.qp_controller import STATES, qp_controller_spec
from components.controller.qp_law import JOINT_LIMIT_RATE
from components.sts import prediction
from cosim.scenario import validate

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
MAX_LATENCY_S = 0.1


def _scenario(period_s: float, latency_s: float = 0.0, estimate_s: float | None = None) -> dict:
    raw = yaml.safe_load((SCENARIOS / "sts_nominal.yaml").read_text())
    options = {"mass_kg": 92.0, "height_m": 1.93, "sample_period_s": period_s}
    controller = {"fmu": "builtin:qp_controller", "options": options, "period_s": period_s}
    if estimate_s is not None:
        options["max_latency_compensation_s"] = MAX_LATENCY_S
        controller["parameters"] = {"latency_compensation_s": estimate_s}
    raw["components"]["controller"] = controller
    raw["links"]["feedback"]["latency_s"] = latency_s
    return validate(raw, "test").model_dump(mode="json", by_alias=True)


@pytest.mark.parametrize("period_s, latency_s, estimate_s", [(0.002, 0.013, 0.04), (0.01, 0.05, 0.02),
                                                              (0.005, 0.02, None)])
def test_the_reduced_map_has_the_spectral_radius_of_the_full_one(period_s, latency_s, estimate_s):
    loop = prediction.standing_loop(_scenario(period_s, latency_s, estimate_s))
    full = np.max(np.abs(np.linalg.eigvals(prediction.period_map(loop))))
    reduced = np.max(np.abs(np.linalg.eigvals(prediction.reduced_period_map(loop))))
    assert prediction.reduced_period_map(loop).shape[0] < prediction.period_map(loop).shape[0]
    assert abs(full - reduced) < 1e-9


def test_the_compensated_gains_are_those_of_the_predictive_step():
    """Chain rule (the law's gain times the predictor's Jacobians) against a forward difference
    of the whole predictive step, in the measured state and in every remembered command."""
    period, estimate = 0.005, 0.02
    spec = qp_controller_spec(mass_kg=92.0, height_m=1.93, sample_period_s=period,
                              max_latency_compensation_s=MAX_LATENCY_S)
    x, p = prediction._standing_inputs(spec)
    p[-1] = estimate
    component = _scenario(period, 0.0, estimate)["components"]["controller"]
    gain, history_gain = prediction.compensated_gains(component)

    def torque(state, memory):
        return np.array(spec.step(memory, state, p, prediction.STANDING_TIME_S)[1]).ravel()[0:3]

    # The law's gain is that of a flexing knee (its knee barrier q̈ + 2ω q̇ + ω² q ≥ 0 holds
    # with equality at standing, see controller_gain): each difference steps to the side where
    # the barrier of the predicted knee opens.
    predictor = prediction._predictor(92.0, 1.93, "de_leva", period, MAX_LATENCY_S)
    phi, gamma = predictor.linearisation(estimate)
    rate = JOINT_LIMIT_RATE
    barrier = rate**2 * np.hstack([phi[1], gamma[1]]) + 2 * rate * np.hstack([phi[4], gamma[4]])
    sides = np.where(barrier < 0, -1.0, 1.0) * prediction.QP_GAIN_STEP
    base = torque(np.zeros(6), x)
    by_state = np.column_stack([(torque(sides[i] * e, x) - base) / sides[i] for i, e in enumerate(np.eye(6))])
    # to 1e-3: at standing the law is only piecewise linear (the knee barrier), and its own
    # gain is differenced input by input, so a combination of inputs meets it at 4e-4
    np.testing.assert_allclose(by_state, gain, rtol=1e-3, atol=1e-2)
    commands = history_gain.shape[1] // 3
    assert commands == round(estimate / period) + 1  # the commands over the horizon L + T
    columns = []
    for i in range(commands):
        for j in range(3):
            memory = x.copy()
            eps = sides[6 + 3 * i + j]
            memory[len(STATES) + 4 * i + j] += eps
            columns.append((torque(np.zeros(6), memory) - base) / eps)
    np.testing.assert_allclose(np.column_stack(columns), history_gain, rtol=1e-4, atol=1e-4)
    assert np.max(np.abs(history_gain)) > 1e-2


def test_an_exact_estimate_more_than_doubles_the_stable_latency():
    """Linear prediction at a 5 ms period: plain QP against the predictor told the latency."""
    plain = prediction.max_stable_latency_steps(prediction.standing_loop(_scenario(0.005)), 100)

    def exact(steps):
        return prediction.standing_loop(_scenario(0.005, 0.0, steps * 1e-3)).with_latency(steps)

    compensated = prediction.max_stable_latency_steps(exact(0), 100, loop_at=exact)
    assert plain is not None and plain > 0
    assert compensated >= 2 * plain + 10


def test_the_estimate_rule_follows_the_grid():
    latencies = [0.0, 0.02, 0.04]

    def group(estimates):
        return pd.DataFrame({"latency_s": latencies,
                             "scenario": [_scenario(0.005, lat, est) for lat, est in zip(latencies, estimates)]})

    assert prediction.estimate_rule(group([0.02, 0.02, 0.02]), "latency_s") is None
    assert prediction.estimate_rule(group([None] * 3), "latency_s") is None
    high = prediction.estimate_rule(group([1.5 * v for v in latencies]), "latency_s")
    assert high(0.06) == pytest.approx(0.09)
    with pytest.raises(ValueError, match="no affine rule"):
        prediction.estimate_rule(group([0.0, 0.03, 0.0]), "latency_s")
