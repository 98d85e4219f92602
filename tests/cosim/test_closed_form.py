"""The master against hand-computed sequences of sampled FMUs.

Conventions under test (docs/master.md): a component stepping over [t_n, t_n + P) samples
its inputs at t_n; under Jacobi its outputs are visible from t_n + P; a link with latency d
steps delivers at step n what its sender published at step n - d (its initial value before
that). Recorded outputs at t_n are the published values at t_n.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.run import run_scenario
from cosim.scenario import validate

TS = 1e-3


def run_dict(data: dict, base: Path):
    scenario = validate(data, "test.yaml")
    return run_scenario(scenario, base, "test.yaml").frame


def integral(k: int, u: float = 1.0, ts: float = TS) -> float:
    """x_k of x_{j+1} = x_j + ts·u from x_0 = 0, summed in the FMU's order (exact in floats)."""
    x = 0.0
    for _ in range(max(k, 0)):
        x = x + ts * u
    return x


def integrator_sequence(n_steps: int, u: float = 1.0) -> np.ndarray:
    """Published output of a 1 ms integrator stepped at every 1 ms step: y(t_n) = x_{n-1}."""
    return np.array([integral(n - 1, u) for n in range(n_steps + 1)])


def test_integrator_alone_holds_each_sample_for_one_step(integrator_fmu, tmp_path):
    frame = run_dict(
        {"step_s": TS, "duration_s": 0.05, "components": {"i": {"fmu": str(integrator_fmu), "inputs": {"u": 1.0}}},
         "record": {"signals": ["i.y"]}}, tmp_path)
    np.testing.assert_array_equal(frame["i.y"].to_numpy(), integrator_sequence(50))
    np.testing.assert_allclose(frame["time"].to_numpy(), np.arange(51) * TS, rtol=0, atol=1e-15)


@pytest.mark.parametrize("latency_steps", [0, 1, 7])
def test_chain_with_latency_is_the_delayed_product(integrator_fmu, gain_fmu, tmp_path, latency_steps):
    frame = run_dict(
        {"step_s": TS, "duration_s": 0.04,
         "components": {"i": {"fmu": str(integrator_fmu), "inputs": {"u": 1.0}},
                        "g": {"fmu": str(gain_fmu), "parameters": {"k": 3.0}}},
         "links": {"chain": {"from": "i.y", "to": "g.u", "latency_s": latency_steps * TS}},
         "record": {"signals": ["i.y", "g.y", "g.u"]}}, tmp_path)
    n = np.arange(41)
    # g reads at step m the integrator's published value at m - d (its initial 0 before that),
    # and its product is visible one step later.
    delivered = np.array([integral(m - latency_steps - 1) for m in n])
    expected_gain = np.concatenate([[0.0], 3.0 * delivered[:-1]])
    np.testing.assert_array_equal(frame["g.u"].to_numpy(), delivered)
    np.testing.assert_array_equal(frame["g.y"].to_numpy(), expected_gain)


def test_slow_component_sees_inputs_at_its_own_instants(integrator_fmu, gain_fmu, tmp_path):
    """A gain with period 3 h: steps at n = 0, 3, 6, ..., visible 3 steps later, held between."""
    frame = run_dict(
        {"step_s": TS, "duration_s": 0.03,
         "components": {"i": {"fmu": str(integrator_fmu), "inputs": {"u": 1.0}},
                        "g": {"fmu": str(gain_fmu), "period_s": 3 * TS}},
         "links": {"chain": {"from": "i.y", "to": "g.u", "latency_s": 2 * TS}},
         "record": {"signals": ["g.y"]}}, tmp_path)
    expected = []
    for n in range(31):
        last_start = 3 * ((n - 3) // 3) if n >= 3 else None
        if last_start is None:
            expected.append(0.0)
        else:
            expected.append(2.0 * integral(last_start - 2 - 1))
    np.testing.assert_array_equal(frame["g.y"].to_numpy(), expected)


def test_integrator_slower_than_master_step_integrates_over_its_period(fmu_dir, tmp_path):
    """A 1 ms integrator driven with a 2.5 ms communication period: samples stay on its grid."""
    from cosim.fmus import build_fmu
    from cosim.fmus.library import sampled_integrator_spec

    fmu = build_fmu(sampled_integrator_spec(1e-3, model_name="integrator_1ms"), fmu_dir)
    frame = run_dict(
        {"step_s": 0.5e-3, "duration_s": 0.02,
         "components": {"i": {"fmu": str(fmu), "period_s": 2.5e-3, "inputs": {"u": 1.0}}},
         "record": {"period_s": 2.5e-3, "signals": ["i.y"]}}, tmp_path)
    # at record time t = 2.5 m ms, the last step [t - 2.5, t) processed samples up to
    # k = ceil(t/Ts) - 1, whose output is y_k = k Ts.
    t = frame["time"].to_numpy()
    k_last = np.ceil(np.round(t / 1e-3, 9)).astype(int) - 1
    expected = [integral(k) if time > 0 else 0.0 for k, time in zip(k_last, t)]
    np.testing.assert_array_equal(frame["i.y"].to_numpy(), expected)


@pytest.mark.parametrize("latency_steps", [0, 3])
def test_feedback_loop_matches_its_difference_equation(integrator_fmu, gain_fmu, tmp_path, latency_steps):
    """Integrator with gain −a in feedback: x_{n+1} = x_n + Ts·u_n, u_n = −a·x_{n−2−d}.

    Components are initialised senders first with their linked inputs at the senders'
    initial outputs, so the history before t0 is x_0 throughout.
    """
    a, x0, steps = 40.0, 1.0, 200
    from cosim.fmus import build_fmu
    from cosim.fmus.library import sampled_integrator_spec

    integrator = build_fmu(sampled_integrator_spec(TS, model_name="integrator_x0", initial_value=x0), integrator_fmu.parent)
    frame = run_dict(
        {"step_s": TS, "duration_s": steps * TS,
         "components": {"plant": {"fmu": str(integrator)}, "ctrl": {"fmu": str(gain_fmu), "parameters": {"k": -a}}},
         "links": {"feedback": {"from": "plant.y", "to": "ctrl.u", "latency_s": latency_steps * TS},
                   "command": {"from": "ctrl.y", "to": "plant.u"}},
         "record": {"signals": ["plant.y"]}}, tmp_path)
    d = latency_steps
    x = [x0]
    published = lambda m: x0 if m <= 0 else x[m - 1]  # noqa: E731 - P_I(m) = x_{m-1}
    for n in range(steps):
        # the controller was initialised with the plant's initial output: u_0 = -a x_0 too
        u = -a * published(n - 1 - d)
        x.append(x[n] + TS * u)
    expected = [published(n) for n in range(steps + 1)]
    np.testing.assert_array_equal(frame["plant.y"].to_numpy(), expected)


def test_gauss_seidel_removes_the_exchange_delay_along_its_order(integrator_fmu, gain_fmu, tmp_path):
    base = {"step_s": TS, "duration_s": 0.02,
            "components": {"i": {"fmu": str(integrator_fmu), "inputs": {"u": 1.0}}, "g": {"fmu": str(gain_fmu)}},
            "links": {"chain": {"from": "i.y", "to": "g.u"}}, "record": {"signals": ["g.y"]}}
    jacobi = run_dict(base, tmp_path)["g.y"].to_numpy()
    seidel = run_dict({**base, "algorithm": "gauss-seidel"}, tmp_path)["g.y"].to_numpy()
    n = np.arange(21)
    np.testing.assert_array_equal(jacobi, [2 * integral(m - 2) for m in n])
    np.testing.assert_array_equal(seidel, [2 * integral(m - 1) for m in n])
    reverse = run_dict({**base, "algorithm": "gauss-seidel", "order": ["g", "i"]}, tmp_path)["g.y"].to_numpy()
    np.testing.assert_array_equal(reverse, jacobi)
