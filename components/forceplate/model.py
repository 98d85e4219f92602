"""The plate's sampled sensor chain as CasADi functions.

Per sample and per channel (``force_x``, ``force_y``, ``moment_z`` at the plate origin)::

    true wrench -> gain error and residual offset (transducer)
                -> causal Butterworth low-pass (conditioning amplifier)
                -> + white Gaussian noise (converter input)
                -> saturation at +/- range -> quantisation (converter)
                -> transport delay of d samples (shift register)

The moment at O and the CoP are then computed from the delivered channels, as the plate's
software would: they carry every sensor effect of the channels they come from.

State ``x``: the filter's direct-form-II-transposed states, two per section and channel, in
``scipy.signal.sosfilt``'s convention, then the shift register (most recent sample first).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi
import numpy as np

from cosim.fmus.spec import Port
from components.forceplate.filter_design import lowpass_sos, unit_steady_state
from components.forceplate.parameters import (
    CHANNEL_UNITS,
    CHANNELS,
    INPUTS,
    OUTPUTS,
    PARAMETERS,
    BuildOptions,
)

_N_CHANNELS = len(CHANNELS)


@dataclass(frozen=True)
class SensorFunctions:
    """The CasADi functions and state description the FMU spec is made of.

    Attributes
    ----------
    step : casadi.Function
        ``(x, u, p, t, w) -> (x_next, y)``; ``u`` (6,), ``p`` as ``PARAMETERS``, ``t`` s,
        ``w`` (3,) standard-normal samples, ``y`` as ``OUTPUTS``.
    initial_state : casadi.Function
        ``(p, u0) -> x0``: filter in steady state for ``u0``, register filled with the
        noise-free reading of ``u0``, so a constant load reads right from the first sample.
    states : tuple of Port
    sos : (n_sections, 6) float
        The filter realised in ``step``.
    """

    step: casadi.Function
    initial_state: casadi.Function
    states: tuple[Port, ...]
    sos: np.ndarray


def _state_ports(n_sections: int, max_delay: int) -> tuple[Port, ...]:
    ports = []
    for channel, unit in zip(CHANNELS, CHANNEL_UNITS):
        for section in range(n_sections):
            for k in range(2):
                ports.append(Port(f"filter_{channel}_s{section}_z{k}", unit, 0.0,
                                  f"low-pass state {k} of section {section}"))
    for channel, unit in zip(CHANNELS, CHANNEL_UNITS):
        for lag in range(1, max_delay + 1):
            ports.append(Port(f"delay_{channel}_{lag}", unit, 0.0,
                              f"{channel} as converted {lag} samples ago"))
    return tuple(ports)


def plate_wrench(u, plate_origin_x, plate_origin_y):
    """Ground plus chair wrench on the subject, moment moved from O to the plate origin P.

    ``M^P = M^O + PO x F``, i.e. ``mz_P = mz_O - (px fy - py fx)``.

    Returns ``[force_x, force_y, moment_z]``, each like an element of ``u`` (6,).
    """
    force_x = u[0] + u[3]
    force_y = u[1] + u[4]
    moment_o = u[2] + u[5]
    moment_p = moment_o - (plate_origin_x * force_y - plate_origin_y * force_x)
    return [force_x, force_y, moment_p]


def _sos_sample(sos: np.ndarray, z: list, x_in):
    """One sample through the sections, with ``sosfilt``'s operations in ``sosfilt``'s order.

    ``z`` is a flat list of ``2 * n_sections`` states; returns ``(y, z_next)``.
    """
    z_next = []
    x_cur = x_in
    for s, (b0, b1, b2, _, a1, a2) in enumerate(np.asarray(sos).tolist()):
        x_new = b0 * x_cur + z[2 * s]
        z_next.append(b1 * x_cur - a1 * x_new + z[2 * s + 1])
        z_next.append(b2 * x_cur - a2 * x_new)
        x_cur = x_new
    return x_cur, z_next


def _converter(v, limit, quantum):
    """Saturation at ``+/- limit`` then round-half-up quantisation to ``quantum``.

    A limit or quantum ``<= 0`` switches the effect off; both branches stay finite so the
    unselected one never injects a NaN.
    """
    clipped = casadi.if_else(limit > 0, casadi.fmin(casadi.fmax(v, -limit), limit), v)
    safe_quantum = casadi.if_else(quantum > 0, quantum, 1.0)
    rounded = safe_quantum * casadi.floor(clipped / safe_quantum + 0.5)
    return casadi.if_else(quantum > 0, rounded, clipped)


def _delayed(current, register: list, delay_samples, max_delay: int):
    """``current`` if the rounded, clamped delay is 0, else ``register[d - 1]``."""
    d = casadi.fmin(casadi.fmax(casadi.floor(delay_samples + 0.5), 0), max_delay)
    out = current
    for lag in range(1, max_delay + 1):
        out = casadi.if_else(d == lag, register[lag - 1], out)
    return out


def _derived_outputs(force_x, force_y, moment_p, p: dict):
    """Moment at O and CoP on y = 0 from the delivered channels (CoP_x = M^O_z / F_y)."""
    moment_o = moment_p + (p["plate_origin_x"] * force_y - p["plate_origin_y"] * force_x)
    valid = force_y > p["cop_min_force_y"]
    safe_force_y = casadi.if_else(valid, force_y, 1.0)
    cop_x = casadi.if_else(valid, moment_o / safe_force_y, 0.0)
    return moment_o, cop_x, casadi.if_else(valid, 1.0, 0.0)


def _parameter_dict(p) -> dict:
    return {port.name: p[i] for i, port in enumerate(PARAMETERS)}


def _transduced(u, p: dict) -> list:
    """Channels as the transducer reports them: ``(1 + gain_error) true + offset``."""
    true = plate_wrench(u, p["plate_origin_x"], p["plate_origin_y"])
    return [
        (1.0 + p[f"gain_error_{c}"]) * true[i] + p[f"offset_{c}"] for i, c in enumerate(CHANNELS)
    ]


def _step_function(sos: np.ndarray, n_states: int, max_delay: int) -> casadi.Function:
    n_filter = 2 * len(sos)
    x = casadi.SX.sym("x", n_states)
    u = casadi.SX.sym("u", len(INPUTS))
    p_sym = casadi.SX.sym("p", len(PARAMETERS))
    t = casadi.SX.sym("t")  # the chain is time invariant; the spec's signature has t
    w = casadi.SX.sym("w", _N_CHANNELS)
    p = _parameter_dict(p_sym)

    x_next_filter, x_next_register, delivered = [], [], []
    for i, (c, value) in enumerate(zip(CHANNELS, _transduced(u, p))):
        filter_states = [x[i * n_filter + j] for j in range(n_filter)]
        register_start = _N_CHANNELS * n_filter + i * max_delay
        register = [x[register_start + j] for j in range(max_delay)]

        filtered, z_next = _sos_sample(sos, filter_states, value)
        noisy = filtered + p[f"noise_std_{c}"] * w[i]
        converted = _converter(noisy, p[f"range_{c}"], p[f"quantum_{c}"])
        delivered.append(_delayed(converted, register, p["delay_samples"], max_delay))
        x_next_filter += z_next
        if max_delay:
            x_next_register += [converted] + register[:-1]

    moment_o, cop_x, cop_valid = _derived_outputs(*delivered, p)
    y = casadi.vertcat(*delivered, moment_o, cop_x, cop_valid)
    assert y.numel() == len(OUTPUTS)
    x_next = casadi.vertcat(*x_next_filter, *x_next_register)
    return casadi.Function("forceplate_step", [x, u, p_sym, t, w], [x_next, y],
                           ["x", "u", "p", "t", "w"], ["x_next", "y"])


def _initial_state_function(sos: np.ndarray, max_delay: int) -> casadi.Function:
    zi_unit = unit_steady_state(sos).ravel().tolist()
    u0 = casadi.SX.sym("u0", len(INPUTS))
    p_sym = casadi.SX.sym("p", len(PARAMETERS))
    p = _parameter_dict(p_sym)
    x0_filter, x0_register = [], []
    for c, value in zip(CHANNELS, _transduced(u0, p)):
        z0 = [zi_j * value for zi_j in zi_unit]
        # One noise-free sample from the steady state is the reading the register must hold.
        filtered, _ = _sos_sample(sos, z0, value)
        x0_filter += z0
        x0_register += [_converter(filtered, p[f"range_{c}"], p[f"quantum_{c}"])] * max_delay
    return casadi.Function("forceplate_initial_state", [p_sym, u0],
                           [casadi.vertcat(*x0_filter, *x0_register)], ["p", "u"], ["x0"])


def build_sensor_functions(options: BuildOptions) -> SensorFunctions:
    """CasADi step and initial-state functions for one set of build options."""
    sos = lowpass_sos(options)
    states = _state_ports(len(sos), options.max_delay_samples)
    return SensorFunctions(
        step=_step_function(sos, len(states), options.max_delay_samples),
        initial_state=_initial_state_function(sos, options.max_delay_samples),
        states=states,
        sos=sos,
    )
