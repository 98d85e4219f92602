"""Sampled execution: t_k = t_start + k Ts, every sample with t <= t_k < t + h, ZOH between."""

from __future__ import annotations

import math
from fractions import Fraction

import casadi
import numpy as np
import pytest
from fmpy import simulate_fmu

from cosim.fmus import FmuSpec, Port, build_fmu
from cosim.fmus.library import gain_spec, sampled_integrator_spec

from fmu_harness import TS


def last_sample_before(end_in_periods: Fraction) -> int:
    """Index of the last sample strictly before t_start + end_in_periods * Ts."""
    return math.ceil(end_in_periods) - 1


@pytest.mark.parametrize("steps_per_period", [Fraction(1), Fraction(3), Fraction(2, 5)],
                         ids=["h=Ts", "h=Ts/3", "h=2.5Ts"])
def test_each_communication_step_processes_exactly_its_samples(probe_fmu, slave_factory,
                                                                steps_per_period):
    start_time = 0.3
    h_periods = 1 / steps_per_period
    slave = slave_factory(probe_fmu)
    slave.initialize(start_time=start_time, u=-1.0)
    h = float(h_periods) * TS
    for n in range(30):
        t = start_time + n * h
        slave.set(u=float(n))
        slave.fmu.doStep(t, h)
        k = last_sample_before((n + 1) * h_periods)
        # The input seen by sample k is the one set before the step that contains it.
        n_of_k = math.floor(k / h_periods)
        assert slave.get("sample_index", "sample_time", "sampled_input", "count") == [
            float(k), start_time + k * TS, float(n_of_k), float(k + 1)]


def test_samples_at_the_end_of_a_step_up_to_rounding_belong_to_the_next_step(probe_fmu,
                                                                              slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize()
    # Ten steps of 0.01 s accumulate to 0.09999999999999999 s, not 0.1 s.
    t = 0.0
    for _ in range(10):
        slave.fmu.doStep(t, 0.01)
        t += 0.01
    assert t != 0.1
    assert slave.get("sample_index", "count") == [0.0, 1.0]
    slave.fmu.doStep(t, 0.01)
    assert slave.get("sample_index", "sample_time") == [1.0, 0.1]


def test_irregular_communication_steps(probe_fmu, slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize()
    t = Fraction(0)
    for h in [Fraction(7, 100), Fraction(33, 100), Fraction(1, 1000), Fraction(0), Fraction(1, 10),
              Fraction(299, 1000), Fraction(2)]:
        slave.fmu.doStep(float(t), float(h))
        t += h
        k = last_sample_before(t / Fraction(1, 10))
        assert slave.get("sample_index", "sample_time") == [float(k), k * TS]


def test_outputs_are_valid_right_after_initialisation(probe_fmu, fmu_dir, slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize(start_time=2.0, u=4.5)
    assert slave.get("sample_index", "sample_time", "sampled_input", "count") == [0.0, 2.0, 4.5, 0.0]
    gain = slave_factory(build_fmu(gain_spec(3.0), fmu_dir))
    gain.initialize(u=2.0)
    assert gain.get("y") == [6.0]
    # The first step re-evaluates t_0 with the input the master has set since.
    slave.set(u=5.0)
    slave.fmu.doStep(2.0, TS)
    assert slave.get("sample_index", "sampled_input", "count") == [0.0, 5.0, 1.0]


def test_integrator_matches_the_hand_computed_sequence(fmu_dir, slave_factory):
    ts = 0.01
    path = build_fmu(sampled_integrator_spec(ts, initial_value=0.5), fmu_dir)
    for h_periods in (Fraction(1), Fraction(1, 3), Fraction(5, 2)):
        slave = slave_factory(path)
        slave.initialize()
        h = float(h_periods) * ts
        x, expected_y = 0.5, []
        inputs = [math.sin(n) for n in range(40)]
        k_done = 0
        outputs = []
        for n, u in enumerate(inputs):
            slave.set(u=u)
            slave.fmu.doStep(n * h, h)
            outputs.append(slave.get("y")[0])
            # samples of this step: k with n h <= k Ts < (n + 1) h
            while k_done < (n + 1) * h_periods:
                y = x
                x = x + ts * u
                k_done += 1
            expected_y.append(y if k_done > 0 else 0.5)
        assert outputs == expected_y, f"h = {h_periods} Ts"


def test_simulate_fmu_with_output_interval_equal_smaller_and_not_a_multiple(fmu_dir):
    ts = 0.01
    path = build_fmu(sampled_integrator_spec(ts), fmu_dir)
    for h_periods in (Fraction(1), Fraction(1, 3), Fraction(5, 2)):
        h = float(h_periods) * ts
        result = simulate_fmu(str(path), stop_time=40 * h, output_interval=h,
                              start_values={"u": 2.0}, output=["y"])
        # y at the end of step n is x_k of the last sample k < (n+1) h / Ts: x_k = k Ts u.
        expected = [0.0]
        for n in range(len(result) - 1):
            k = last_sample_before((n + 1) * h_periods)
            x = 0.0
            for _ in range(k):
                x = x + ts * 2.0
            expected.append(x)
        np.testing.assert_array_equal(result["y"], expected)


@pytest.fixture(scope="module")
def offset_fmu(fmu_dir):
    """``x_0 = offset + u_0`` from ``initial_state``; then ``x_{k+1} = x_k + u_k``, ``y_k = x_k``."""
    x, u, p, t = (casadi.SX.sym(n) for n in ("x", "u", "offset", "t"))
    step = casadi.Function("accumulate", [x, u, p, t], [x + u, x])
    initial_state = casadi.Function("start", [p, u], [p + u])
    spec = FmuSpec("offset", step, inputs=(Port("u"),), outputs=(Port("y"),),
                   parameters=(Port("offset", start=10.0),), states=(Port("x"),),
                   initial_state=initial_state, sample_period_s=TS)
    return build_fmu(spec, fmu_dir)


def test_initial_state_is_computed_from_parameters_and_inputs(offset_fmu, slave_factory):
    slave = slave_factory(offset_fmu)
    slave.initialize(offset=2.0, u=0.5)
    assert slave.get("x", "y") == [2.5, 2.5]
    slave.fmu.doStep(0.0, 2 * TS)
    assert slave.get("x", "y") == [3.5, 3.0]
    slave.fmu.reset()
    slave.initialize()
    assert slave.get("x", "y") == [10.0, 10.0]


def test_model_description_leaves_a_computed_initial_state_without_start(offset_fmu):
    from fmpy import read_model_description

    variables = {v.name: v for v in read_model_description(str(offset_fmu)).modelVariables}
    assert variables["x"].initial == "calculated" and variables["x"].start is None
    assert variables["offset"].start == "10.0"
