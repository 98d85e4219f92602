"""Small generic sampled blocks and the two demo FMUs named by the ``cosim.fmus`` entry points.

Nothing here knows about sit-to-stand: these are the textbook blocks used to test the
builder and to wire a first scenario (a mass-spring-damper under position control).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import casadi
import control
import numpy as np

from .builder import build_fmu
from .spec import FmuSpec, Port


def _ports(ports: Sequence[Port] | None, prefix: str, n: int, what: str) -> tuple[Port, ...]:
    if ports is None:
        return tuple(Port(f"{prefix}{i}") for i in range(n))
    ports = tuple(ports)
    if len(ports) != n:
        raise ValueError(f"{what}: expected {n} ports, got {len(ports)}")
    return ports


def gain_spec(
    k: float,
    *,
    model_name: str = "gain",
    sample_period_s: float = 1e-3,
    input_port: Port = Port("u"),
    output_port: Port = Port("y"),
) -> FmuSpec:
    """Sampled static gain ``y_k = k * u_k``; ``k`` is the FMU parameter ``k`` (start ``k``).

    Units of ``k`` are those of output over input, left dimensionless here.
    """
    u = casadi.SX.sym("u")
    p = casadi.SX.sym("k")
    x = casadi.SX.sym("x", 0)
    t = casadi.SX.sym("t")
    step = casadi.Function("gain", [x, u, p, t], [x, p * u])
    return FmuSpec(
        model_name=model_name,
        step=step,
        inputs=(input_port,),
        outputs=(output_port,),
        parameters=(Port("k", "", float(k), "gain"),),
        sample_period_s=sample_period_s,
        description=f"sampled gain y = k u (k = {k})",
    )


def sampled_integrator_spec(
    sample_period_s: float = 1e-3,
    *,
    model_name: str = "integrator",
    initial_value: float = 0.0,
    input_port: Port = Port("u"),
    output_port: Port = Port("y"),
    state_port: Port | None = None,
) -> FmuSpec:
    """Forward-Euler integrator ``x_{k+1} = x_k + Ts u_k``, ``y_k = x_k``.

    ``Ts`` is ``sample_period_s`` (s), fixed at build time; ``x_0 = initial_value``.
    """
    ts = float(sample_period_s)
    x = casadi.SX.sym("x")
    u = casadi.SX.sym("u")
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    step = casadi.Function("integrator", [x, u, p, t], [x + ts * u, x])
    state = state_port or Port("x", output_port.unit, float(initial_value), "integrator state")
    if state_port is not None and state_port.start != initial_value:
        state = Port(state_port.name, state_port.unit, float(initial_value), state_port.description)
    return FmuSpec(
        model_name=model_name,
        step=step,
        inputs=(input_port,),
        outputs=(output_port,),
        states=(state,),
        sample_period_s=ts,
        sample_period_fixed=True,
        description=f"forward-Euler integrator, Ts = {ts} s",
    )


def discretize(sys: control.StateSpace, sample_period_s: float | None, method: str = "zoh"):
    """Discrete state-space matrices ``(A, B, C, D, Ts)`` of ``sys``.

    A continuous ``sys`` is discretised with ``control.c2d`` at ``sample_period_s`` (s); a
    discrete one keeps its own ``dt``, which must agree with ``sample_period_s`` if given.
    """
    if sys.isctime(strict=True):
        if sample_period_s is None:
            raise ValueError("a continuous system needs sample_period_s to be discretised")
        sys_d = control.c2d(sys, float(sample_period_s), method=method)
        ts = float(sample_period_s)
    else:
        dt = sys.dt
        if dt is True or dt is None:
            if sample_period_s is None:
                raise ValueError("discrete system with unspecified dt: give sample_period_s")
            ts = float(sample_period_s)
        else:
            ts = float(dt)
            if sample_period_s is not None and not np.isclose(ts, sample_period_s, rtol=1e-12, atol=0):
                raise ValueError(f"system dt = {ts} s disagrees with sample_period_s = {sample_period_s} s")
        sys_d = sys
    matrices = [np.atleast_2d(np.asarray(m, dtype=float)) for m in (sys_d.A, sys_d.B, sys_d.C, sys_d.D)]
    return (*matrices, ts)


def lti_spec(
    sys: control.StateSpace,
    sample_period_s: float | None = None,
    *,
    model_name: str = "lti",
    method: str = "zoh",
    inputs: Sequence[Port] | None = None,
    outputs: Sequence[Port] | None = None,
    states: Sequence[Port] | None = None,
) -> FmuSpec:
    """Discrete state-space block ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k``.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous (discretised with ``control.c2d(sys, sample_period_s, method)``) or
        discrete.
    sample_period_s : float, optional
        Period Ts (s); required for continuous systems.
    inputs, outputs, states : sequence of Port, optional
        Port names/units/starts (``states[i].start`` is ``x_0``); default ``u0.., y0.., x0..``.
    """
    a, b, c, d, ts = discretize(sys, sample_period_s, method)
    nx, nu, ny = a.shape[0], b.shape[1], c.shape[0]
    x = casadi.SX.sym("x", nx)
    u = casadi.SX.sym("u", nu)
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    x_next = casadi.mtimes(casadi.DM(a), x) + casadi.mtimes(casadi.DM(b), u)
    y = casadi.mtimes(casadi.DM(c), x) + casadi.mtimes(casadi.DM(d), u)
    step = casadi.Function("lti", [x, u, p, t], [x_next, y])
    return FmuSpec(
        model_name=model_name,
        step=step,
        inputs=_ports(inputs, "u", nu, "inputs"),
        outputs=_ports(outputs, "y", ny, "outputs"),
        states=_ports(states, "x", nx, "states"),
        sample_period_s=ts,
        sample_period_fixed=True,
        description=f"discrete LTI system, {nx} states, Ts = {ts} s ({method})",
    )


def _reject_unknown(options: dict, known: dict, what: str) -> dict:
    unknown = sorted(set(options) - set(known))
    if unknown:
        raise TypeError(f"{what}: unknown options {unknown}; known: {sorted(known)}")
    return {**known, **options}


def _check_numbers(options: dict, what: str, positive: tuple[str, ...] = (), non_negative: tuple[str, ...] = ()) -> dict:
    """Every option a finite number (``positive`` ones > 0, ``non_negative`` ones ≥ 0); ValueError."""
    for name, value in options.items():
        if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
            raise ValueError(f"{what}: option {name} must be a finite number (got {value!r})")
        if name in positive and not value > 0:
            raise ValueError(f"{what}: option {name} must be > 0 (got {value!r})")
        if name in non_negative and not value >= 0:
            raise ValueError(f"{what}: option {name} must be >= 0 (got {value!r})")
    return options


DEMO_PLANT_OPTIONS = {
    "mass_kg": 1.0,
    "stiffness_n_per_m": 20.0,
    "damping_n_s_per_m": 2.0,
    "sample_period_s": 1e-4,
    "initial_position_m": 0.0,
    "initial_velocity_m_per_s": 0.0,
}


def demo_plant_spec(**options) -> FmuSpec:
    """Mass-spring-damper ``m a = F - k q - c v``, ZOH-discretised at ``sample_period_s``.

    Input ``force`` (N); outputs ``position`` (m), ``velocity`` (m/s). Options (build-time
    constants): see ``DEMO_PLANT_OPTIONS``.
    """
    o = _check_numbers(_reject_unknown(options, DEMO_PLANT_OPTIONS, "demo_plant"), "demo_plant",
                       positive=("mass_kg", "sample_period_s"), non_negative=("stiffness_n_per_m", "damping_n_s_per_m"))
    m, k, c = o["mass_kg"], o["stiffness_n_per_m"], o["damping_n_s_per_m"]
    sys = control.ss([[0.0, 1.0], [-k / m, -c / m]], [[0.0], [1.0 / m]], np.eye(2), np.zeros((2, 1)))
    return lti_spec(
        sys,
        o["sample_period_s"],
        model_name="demo_plant",
        inputs=(Port("force", "N", 0.0, "force applied to the mass"),),
        outputs=(Port("position", "m", o["initial_position_m"], "position of the mass"),
                 Port("velocity", "m/s", o["initial_velocity_m_per_s"], "velocity of the mass")),
        states=(Port("q", "m", o["initial_position_m"], "position state"),
                Port("v", "m/s", o["initial_velocity_m_per_s"], "velocity state")),
    )


def build_demo_plant(out_dir: Path, **options) -> Path:
    """Entry point ``demo_plant``: build :func:`demo_plant_spec` into ``out_dir``."""
    return build_fmu(demo_plant_spec(**options), out_dir)


DEMO_CONTROLLER_OPTIONS = {
    "kp_n_per_m": 200.0,
    "ki_n_per_m_s": 50.0,
    "kd_n_s_per_m": 30.0,
    "setpoint_m": 0.1,
    "force_limit_n": 100.0,
    "sample_period_s": 1e-3,
}


def demo_controller_spec(**options) -> FmuSpec:
    """Discrete PID position controller with a saturated output.

    ``e_k = setpoint - position_k``, ``F_k = sat(kp e_k + ki z_k - kd velocity_k)`` with the
    integral ``z_{k+1} = z_k + Ts e_k`` (m s). Gains, setpoint and limit are FMU parameters
    whose start values are the options.
    """
    o = _check_numbers(_reject_unknown(options, DEMO_CONTROLLER_OPTIONS, "demo_controller"), "demo_controller",
                       positive=("sample_period_s",), non_negative=("force_limit_n",))
    ts = float(o["sample_period_s"])
    z = casadi.SX.sym("z")
    u = casadi.SX.sym("u", 2)
    p = casadi.SX.sym("p", 5)
    t = casadi.SX.sym("t")
    kp, ki, kd, setpoint, limit = (p[i] for i in range(5))
    error = setpoint - u[0]
    force = kp * error + ki * z - kd * u[1]
    force = casadi.fmin(casadi.fmax(force, -limit), limit)
    step = casadi.Function("pid", [z, u, p, t], [z + ts * error, force])
    return FmuSpec(
        model_name="demo_controller",
        step=step,
        inputs=(Port("position", "m", 0.0, "measured position"),
                Port("velocity", "m/s", 0.0, "measured velocity")),
        outputs=(Port("force", "N", 0.0, "commanded force"),),
        parameters=(Port("kp", "N/m", o["kp_n_per_m"], "proportional gain"),
                    Port("ki", "", o["ki_n_per_m_s"], "integral gain (N/(m.s))"),
                    Port("kd", "N.s/m", o["kd_n_s_per_m"], "derivative gain"),
                    Port("setpoint", "m", o["setpoint_m"], "position setpoint"),
                    Port("force_limit", "N", o["force_limit_n"], "output saturation")),
        states=(Port("error_integral", "", 0.0, "integral of the position error (m.s)"),),
        sample_period_s=ts,
        sample_period_fixed=True,
        description="discrete PID position controller",
    )


def build_demo_controller(out_dir: Path, **options) -> Path:
    """Entry point ``demo_controller``: build :func:`demo_controller_spec` into ``out_dir``."""
    return build_fmu(demo_controller_spec(**options), out_dir)
