"""The device's drives at knee and hip as a sampled CasADi step, and its FMU (``device_actuator``).

Series-elastic drive (``actuator = 0``), per joint, both legs lumped: a motor (inertia J and
viscous friction b, reflected to the joint) turns the motor side of a spring of stiffness k
whose other side turns with the wearer's joint. With δ the spring deflection (motor angle
minus joint angle) and ω the motor velocity::

    δ̇ = ω − q̇,    J ω̇ = u − k δ − b ω,    τ = k δ  (the torque on the wearer)

The drive's own torque loop (its electronics, continuous at the scale of the step) sets the
motor torque from the command τ_d and the spring's measured deflection::

    u = a τ_d − (a − 1) k δ − c k δ̇ + b ω,   a = J ω_n² / k,   c = 2 ζ ω_n J / k

so that with the joint still the deflection obeys ``J δ̈ + c k δ̇ + a k δ = a τ_d``: a torque
loop of natural frequency ω_n = 2π ``bandwidth_hz`` and damping ratio ``damping_ratio``,
unit gain at rest. A moving joint drags the spring (``δ̇ = ω − q̇``): what the loop does not
reject of that is the drive's output impedance. ``u`` is limited to ``peak_torque_*`` and to
``|u ω| ≤ peak_power_*`` (motor current and supply). Integrated by RK4 with
:data:`SUBSTEPS` steps per sample, the joint velocity held at its sampled value.

Ideal drive (``actuator = 1``): the torque follows the limited command with a first-order lag
of time constant 1/ω_n (exact over a sample), then is limited so that ``|τ q̇| ≤ peak_power_*``.

Why a plant FMU of its own: the spring's torque depends on the joint's motion at the body's
rate, through a mechanical coupling that has no latency, while the device controller samples
its sensors and commands over a bus with its own period and latency. The actuator FMU is
stepped every base step with ideal links from and to the body; the controller FMU is where
sampling and latency belong.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi as ca

from components.controller.parameters import parameter_checks
from components.device.parameters import (
    ACTUATOR_INDEX, ACTUATOR_INPUTS, ACTUATOR_OUTPUTS, ACTUATOR_PARAMETERS, ACTUATOR_STATES, JOINTS)
from cosim.fmus.spec import FmuSpec

#: RK4 steps per sample of the series-elastic drive.
SUBSTEPS = 4
#: Velocity floor of the power limit, rad/s (the limit is the torque limit below it).
POWER_VELOCITY_FLOOR = 1e-6


def _finite(x):
    return ca.logic_and(x == x, ca.fabs(x) < 1e300)


def _clip(x, bound):
    return ca.fmin(ca.fmax(x, -bound), bound)


def _drive_law(delta, omega, dq, command, k, inertia, b, wn, zeta, peak, power):
    """Motor torque u (limited) and whether a limit acted, for one joint's state."""
    a = inertia * wn**2 / k
    c = 2.0 * zeta * wn * inertia / k
    u = a * command - (a - 1.0) * k * delta - c * k * (omega - dq) + b * omega
    limit = ca.fmin(peak, power / ca.fmax(ca.fabs(omega), POWER_VELOCITY_FLOOR))
    return _clip(u, limit), ca.fabs(u) > limit


def actuator_step(sample_period_s: float) -> ca.Function:
    """``(x, u, p, t) -> (x_next, y)`` of :data:`ACTUATOR_STATES`, inputs, parameters, outputs."""
    h = float(sample_period_s)
    n = len(JOINTS)
    x = ca.SX.sym("x", len(ACTUATOR_STATES))
    u_in = ca.SX.sym("u", len(ACTUATOR_INPUTS))
    p = ca.SX.sym("p", len(ACTUATOR_PARAMETERS))
    t = ca.SX.sym("t")
    par = {name: p[i] for name, i in ACTUATOR_INDEX.items()}
    k, inertia, b = par["spring_stiffness"], par["motor_inertia"], par["motor_damping"]
    wn = 2.0 * math.pi * par["bandwidth_hz"]
    zeta = par["damping_ratio"]
    ideal = par["actuator"] > 0.5

    next_state, outputs = [ca.SX(0)] * len(ACTUATOR_STATES), {}
    for j, joint in enumerate(JOINTS):
        peak, power = par[f"peak_torque_{joint}"], par[f"peak_power_{joint}"]
        raw_command, dq = u_in[j], u_in[n + j]
        # a command that is not a number is no command: the drive holds zero torque
        command = _clip(ca.if_else(_finite(raw_command), raw_command, 0.0), peak)
        delta, omega, lagged = x[j], x[n + j], x[2 * n + j]

        def rates(state):
            d, w = state[0], state[1]
            torque, _ = _drive_law(d, w, dq, command, k, inertia, b, wn, zeta, peak, power)
            return ca.vertcat(w - dq, (torque - k * d - b * w) / inertia)

        state = ca.vertcat(delta, omega)
        dt = h / SUBSTEPS
        for _ in range(SUBSTEPS):
            k1 = rates(state)
            k2 = rates(state + 0.5 * dt * k1)
            k3 = rates(state + 0.5 * dt * k2)
            k4 = rates(state + dt * k3)
            state = state + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        sea_delta, sea_omega = state[0], state[1]
        sea_u, sea_saturated = _drive_law(sea_delta, sea_omega, dq, command, k, inertia, b, wn, zeta, peak, power)
        sea_torque = k * sea_delta

        decay = ca.exp(-h * wn)
        unlimited = command + (lagged - command) * decay
        power_bound = power / ca.fmax(ca.fabs(dq), POWER_VELOCITY_FLOOR)
        ideal_torque = _clip(unlimited, ca.fmin(peak, power_bound))
        ideal_saturated = ca.logic_or(ca.fabs(unlimited) > power_bound, ca.fabs(raw_command) > peak)

        next_state[j] = ca.if_else(ideal, 0.0, sea_delta)
        next_state[n + j] = ca.if_else(ideal, 0.0, sea_omega)
        next_state[2 * n + j] = ca.if_else(ideal, ideal_torque, 0.0)
        torque = ca.if_else(ideal, ideal_torque, sea_torque)
        outputs[f"tau_{joint}"] = torque
        outputs[f"interaction_power_{joint}"] = torque * dq
        outputs[f"motor_power_{joint}"] = ca.if_else(ideal, ideal_torque * dq, sea_u * sea_omega)
        outputs[f"deflection_{joint}"] = ca.if_else(ideal, 0.0, sea_delta)
        outputs[f"saturated_{joint}"] = ca.if_else(
            ca.if_else(ideal, ideal_saturated, ca.logic_or(sea_saturated, ca.fabs(raw_command) > peak)), 1.0, 0.0)
    y = ca.vertcat(*[outputs[port.name] for port in ACTUATOR_OUTPUTS])
    return ca.Function("device_actuator_step", [x, u_in, p, t], [ca.vertcat(*next_state), y])


def actuator_spec(sample_period_s: float = 1e-3) -> FmuSpec:
    """The FMU description of the drives, discretised at ``sample_period_s`` (s)."""
    return FmuSpec(
        model_name="device_actuator",
        step=actuator_step(sample_period_s),
        inputs=ACTUATOR_INPUTS,
        outputs=ACTUATOR_OUTPUTS,
        parameters=tuple(rule.port() for rule in ACTUATOR_PARAMETERS),
        states=ACTUATOR_STATES,
        sample_period_s=float(sample_period_s),
        # RK4 substeps and the lag's exponential are fixed to the build's period
        sample_period_fixed=True,
        parameter_checks=parameter_checks(ACTUATOR_PARAMETERS),
        description=(f"Knee-hip exoskeleton drives (both legs lumped): series-elastic or ideal torque source "
                     f"with torque, power and bandwidth limits, sampled at {sample_period_s:g} s "
                     f"(build option sample_period_s)."),
    )


def build_device_actuator(out_dir: Path, sample_period_s: float = 1e-3) -> Path:
    """Build (or reuse from the cache) the drives' FMU; ``sample_period_s`` its fixed period, s."""
    from cosim.fmus import build_fmu  # the builder compiles C; import it only when building

    return build_fmu(actuator_spec(float(sample_period_s)), Path(out_dir))
