"""Generic blocks of the library against python-control and hand calculation."""

from __future__ import annotations

from importlib.metadata import entry_points

import control
import numpy as np
import pytest

from cosim.fmus import Port, build_fmu
from cosim.fmus.library import (
    build_demo_controller,
    build_demo_plant,
    demo_controller_spec,
    gain_spec,
    lti_spec,
)


def run_per_sample(slave, period: float, inputs: np.ndarray, input_names, output_names):
    rows = []
    for n, u in enumerate(inputs):
        slave.set(**dict(zip(input_names, u)))
        slave.fmu.doStep(n * period, period)
        rows.append(slave.get(*output_names))
    return np.array(rows)


def test_demo_plant_equals_the_zoh_discretised_mass_spring_damper(fmu_dir, slave_factory):
    period = 1e-4
    slave = slave_factory(build_demo_plant(fmu_dir, initial_position_m=0.02))
    slave.initialize()
    force = np.sin(np.arange(500) * 0.05)[:, None]
    got = run_per_sample(slave, period, force, ["force"], ["position", "velocity"])
    m, k, c = 1.0, 20.0, 2.0
    plant = control.c2d(control.ss([[0, 1], [-k / m, -c / m]], [[0], [1 / m]], np.eye(2), 0), period)
    expected = control.forced_response(plant, T=np.arange(500) * period, U=force[:, 0],
                                       X0=[0.02, 0.0]).outputs.T
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_discrete_lti_with_feedthrough_equals_python_control(fmu_dir, slave_factory):
    rng = np.random.default_rng(5)
    a = 0.5 * rng.normal(size=(3, 3)) / np.sqrt(3)
    b, c, d = rng.normal(size=(3, 2)), rng.normal(size=(2, 3)), rng.normal(size=(2, 2))
    period = 0.01
    sys = control.ss(a, b, c, d, period)
    spec = lti_spec(sys, model_name="lti3", states=[Port("x0", start=1.0), Port("x1"), Port("x2")])
    slave = slave_factory(build_fmu(spec, fmu_dir))
    slave.initialize(u0=0.3, u1=-0.2)
    u = rng.normal(size=(100, 2))
    got = run_per_sample(slave, period, u, ["u0", "u1"], ["y0", "y1"])
    expected = control.forced_response(sys, T=np.arange(100) * period, U=u.T, X0=[1.0, 0, 0]).outputs.T
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-14)


def test_lti_needs_a_period_for_a_continuous_system():
    with pytest.raises(ValueError, match="needs sample_period_s"):
        lti_spec(control.ss(-1.0, 1.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="disagrees"):
        lti_spec(control.ss(0.5, 1.0, 1.0, 0.0, 0.1), 0.2)


def test_gain_is_a_parameter(fmu_dir, slave_factory):
    slave = slave_factory(build_fmu(gain_spec(2.0), fmu_dir))
    slave.initialize(k=-4.0, u=1.5)
    assert slave.get("y") == [-6.0]


def test_demo_controller_is_a_saturated_pid(fmu_dir, slave_factory):
    period = 1e-3
    slave = slave_factory(build_demo_controller(fmu_dir))
    slave.initialize(position=0.05, velocity=0.1)
    kp, ki, kd, setpoint = 200.0, 50.0, 30.0, 0.1
    error = setpoint - 0.05
    assert slave.get("force") == [kp * error - kd * 0.1]
    slave.fmu.doStep(0.0, period)
    slave.fmu.doStep(period, period)
    assert slave.get("force") == [kp * error + ki * (0.0 + period * error) - kd * 0.1]
    slave.set(position=-10.0)
    slave.fmu.doStep(2 * period, period)
    assert slave.get("force") == [100.0]


def test_entry_points_name_the_demo_builders():
    found = {ep.name: ep for ep in entry_points(group="cosim.fmus")}
    assert found["demo_plant"].load() is build_demo_plant
    assert found["demo_controller"].load() is build_demo_controller


def test_unknown_options_are_named(fmu_dir):
    with pytest.raises(TypeError, match=r"unknown options \['kp'\]"):
        build_demo_controller(fmu_dir, kp=3.0)
    assert demo_controller_spec(kp_n_per_m=3.0).parameters[0].start == 3.0
