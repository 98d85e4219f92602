"""The device's drives (FMU through fmpy) against the closed forms of their design."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.device.parameters import ACTUATOR_PARAMETERS

H = 1e-3
DEFAULTS = {rule.name: rule.default for rule in ACTUATOR_PARAMETERS}
WN = 2.0 * math.pi * DEFAULTS["bandwidth_hz"]
ZETA = DEFAULTS["damping_ratio"]


def drive(slave, steps, command=(0.0, 0.0), dq=lambda t: (0.0, 0.0), names=("tau_knee", "tau_hip")):
    """Outputs after each 1 ms step, the inputs set before it (the joint velocity sampled at its start)."""
    rows = []
    for k in range(steps):
        t = k * H
        vk, vh = dq(t)
        slave.set(tau_command_knee=command[0], tau_command_hip=command[1], dq_knee=vk, dq_hip=vh)
        slave.step(t, H)
        rows.append(slave.get(*names))
    return np.array(rows)


def second_order_step(t):
    wd = WN * math.sqrt(1.0 - ZETA**2)
    return 1.0 - np.exp(-ZETA * WN * t) * (np.cos(wd * t) + ZETA / math.sqrt(1.0 - ZETA**2) * np.sin(wd * t))


def test_series_elastic_torque_step_is_the_designed_second_order_loop(actuator_fmu, open_slave):
    """Joint still: the spring torque follows τ̈ + 2ζω τ̇ + ω² τ = ω² τ_d from rest (RK4 at 0.25 ms)."""
    slave = open_slave(actuator_fmu)
    slave.initialize()
    out = drive(slave, 400, command=(-50.0, 30.0))
    t = H * np.arange(1, 401)
    np.testing.assert_allclose(out[:, 0], -50.0 * second_order_step(t), rtol=0, atol=1e-6)
    np.testing.assert_allclose(out[:, 1], 30.0 * second_order_step(t), rtol=0, atol=1e-6)
    # overshoot of a damping ratio of 0.7: 4.6 %
    assert np.min(out[:, 0]) == pytest.approx(-50.0 * (1 + math.exp(-math.pi * ZETA / math.sqrt(1 - ZETA**2))), rel=1e-3)


def test_ideal_drive_is_a_first_order_lag(actuator_fmu, open_slave):
    slave = open_slave(actuator_fmu)
    slave.initialize(actuator=1.0)
    out = drive(slave, 200, command=(-80.0, 40.0))
    t = H * np.arange(1, 201)
    np.testing.assert_allclose(out[:, 0], -80.0 * (1.0 - np.exp(-WN * t)), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out[:, 1], 40.0 * (1.0 - np.exp(-WN * t)), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("actuator", [0.0, 1.0])
def test_torque_limit(actuator_fmu, open_slave, actuator):
    slave = open_slave(actuator_fmu)
    slave.initialize(actuator=actuator)
    out = drive(slave, 1000, command=(-500.0, 0.0), names=("tau_knee", "saturated_knee"))
    assert out[-1, 0] == pytest.approx(-DEFAULTS["peak_torque_knee"], abs=1e-6)
    assert np.all(out[:, 1] == 1.0)


def test_power_limit(actuator_fmu, open_slave):
    """The knee extending at 5 rad/s under a full extensor command: |u ω| never above the limit."""
    peak = DEFAULTS["peak_power_knee"]
    slave = open_slave(actuator_fmu)
    slave.initialize()
    out = drive(slave, 600, command=(-120.0, 0.0), dq=lambda t: (-5.0, 0.0),
                names=("tau_knee", "motor_power_knee", "interaction_power_knee", "saturated_knee"))
    assert np.max(np.abs(out[:, 1])) <= peak * (1 + 1e-9)
    assert out[-1, 3] == 1.0
    # held at the limit: the wearer gets the power over the speed less the motor's friction
    assert out[-1, 0] == pytest.approx(-(peak / 5.0 - DEFAULTS["motor_damping"] * 5.0), rel=1e-6)
    ideal = open_slave(actuator_fmu, "ideal")
    ideal.initialize(actuator=1.0)
    out = drive(ideal, 600, command=(-120.0, 0.0), dq=lambda t: (-5.0, 0.0), names=("tau_knee", "interaction_power_knee"))
    assert out[-1, 0] == pytest.approx(-peak / 5.0, rel=1e-12)
    assert np.max(np.abs(out[:, 1])) <= peak * (1 + 1e-12)


def test_zero_command_output_impedance_is_the_closed_loop_one(actuator_fmu, open_slave):
    """Zero command, the joint swinging at 2 Hz: the wearer feels τ/q = −J k s² / (J s² + c k s + a k)."""
    k, inertia = DEFAULTS["spring_stiffness"], DEFAULTS["motor_inertia"]
    a, c = inertia * WN**2 / k, 2 * ZETA * WN * inertia / k
    f, amplitude = 2.0, 0.5
    w = 2 * math.pi * f
    slave = open_slave(actuator_fmu)
    slave.initialize()
    out = drive(slave, 3000, dq=lambda t: (amplitude * w * math.cos(w * (t + 0.5 * H)), 0.0))
    s = 1j * w
    expected = abs(-inertia * k * s**2 / (inertia * s**2 + c * k * s + a * k)) * amplitude
    measured = 0.5 * np.ptp(out[2000:, 0])
    print(f"apparent inertia {inertia / a:.3f} kg.m2; torque amplitude {measured:.3f} N.m (closed form {expected:.3f})")
    assert measured == pytest.approx(expected, rel=0.01)
    assert inertia / a < inertia  # the loop makes the drive feel lighter than its motor


def test_a_command_that_is_not_a_number_is_no_torque(actuator_fmu, open_slave):
    slave = open_slave(actuator_fmu)
    slave.initialize()
    out = drive(slave, 100, command=(float("nan"), float("inf")))
    assert np.all(np.isfinite(out))
    assert np.max(np.abs(out)) < 1e-12


def test_invalid_parameters_are_refused_by_name(actuator_fmu, open_slave):
    slave = open_slave(actuator_fmu)
    with pytest.raises(Exception):
        slave.initialize(spring_stiffness=-1.0)
    assert any("spring_stiffness must be > 0" in m for m in slave.messages)
