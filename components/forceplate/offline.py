"""Offline counterpart of the plate: the paper's zero-phase processing and a NumPy reference.

Two uses:

* analysis of recorded (or simulated) plate and motion data as in the paper (II-A, II-C):
  sixth-order 5 Hz Butterworth low-pass run forwards and backwards (no lag), joint angles
  differentiated after filtering;
* :func:`reference_sensor_chain`, the sensor chain of the FMU written with whole-record NumPy
  operations (and ``scipy.signal.sosfilt``), against which the tests check the FMU.

Arrays are sampled uniformly; time runs along axis 0.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.signal

from components.forceplate.filter_design import lowpass_sos, unit_steady_state
from components.forceplate.parameters import CHANNELS, PARAMETER_DEFAULTS, BuildOptions


def zero_phase_lowpass(
    signal: np.ndarray, sample_rate_hz: float, cutoff_hz: float = 5.0, order: int = 6
) -> np.ndarray:
    """Butterworth low-pass applied forwards and backwards (``sosfiltfilt``), axis 0.

    The two passes cancel the phase and square the magnitude: the response is -6 dB (not
    -3 dB) at ``cutoff_hz`` and falls off at twice the designed order.

    Parameters
    ----------
    signal : (n, ...) float
        At least ``3 * (2 * n_sections + 1)`` samples, for the edge padding.
    sample_rate_hz, cutoff_hz : float
    order : int
        Order of the designed filter (one pass).

    Returns
    -------
    (n, ...) float
    """
    sos = lowpass_sos(BuildOptions(sample_rate_hz=sample_rate_hz, cutoff_hz=cutoff_hz,
                                   filter_order=order))
    return scipy.signal.sosfiltfilt(sos, np.asarray(signal, dtype=float), axis=0)


def centre_of_pressure(
    force_y: np.ndarray, moment_z_o: np.ndarray, min_force_y: float
) -> tuple[np.ndarray, np.ndarray]:
    """CoP (equal to the ZMP after lift-off) on the ground line y = 0.

    ``OP = n x M^O / (R . n)`` with ``n = +y`` reduces to ``cop_x = M^O_z / F_y``.

    Parameters
    ----------
    force_y : (n,) N
        Vertical force on the subject.
    moment_z_o : (n,) N.m
        Moment about z at O.
    min_force_y : float, N
        Below this load the CoP is undefined.

    Returns
    -------
    cop_x : (n,) m
        0 where undefined.
    cop_valid : (n,) float
        1.0 where defined, else 0.0.
    """
    force_y = np.asarray(force_y, dtype=float)
    valid = force_y > min_force_y
    cop_x = np.divide(moment_z_o, force_y, out=np.zeros_like(force_y), where=valid)
    return cop_x, valid.astype(float)


def process_plate_recording(
    force_x: np.ndarray,
    force_y: np.ndarray,
    moment_z_o: np.ndarray,
    sample_rate_hz: float,
    cutoff_hz: float = 5.0,
    order: int = 6,
    min_force_y: float = PARAMETER_DEFAULTS["cop_min_force_y"],
) -> dict[str, np.ndarray]:
    """Zero-phase filtered plate channels and the CoP computed from them.

    Parameters
    ----------
    force_x, force_y : (n,) N
    moment_z_o : (n,) N.m
        Moment at O (``moment_z_ankle`` of the FMU).
    sample_rate_hz, cutoff_hz, order, min_force_y
        See :func:`zero_phase_lowpass` and :func:`centre_of_pressure`.

    Returns
    -------
    dict
        ``force_x``, ``force_y``, ``moment_z_ankle``, ``cop_x``, ``cop_valid``, each (n,).
    """
    filtered = zero_phase_lowpass(np.column_stack([force_x, force_y, moment_z_o]),
                                  sample_rate_hz, cutoff_hz, order)
    cop_x, cop_valid = centre_of_pressure(filtered[:, 1], filtered[:, 2], min_force_y)
    return {"force_x": filtered[:, 0], "force_y": filtered[:, 1],
            "moment_z_ankle": filtered[:, 2], "cop_x": cop_x, "cop_valid": cop_valid}


def process_motion_recording(
    q: np.ndarray, sample_rate_hz: float, cutoff_hz: float = 5.0, order: int = 6
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint angles filtered without lag, then differentiated twice (paper, II-C).

    Derivatives are second-order central differences (one-sided at the ends).

    Parameters
    ----------
    q : (n, n_joints) rad
    sample_rate_hz, cutoff_hz, order
        See :func:`zero_phase_lowpass`.

    Returns
    -------
    q_filtered : (n, n_joints) rad
    dq : (n, n_joints) rad/s
    ddq : (n, n_joints) rad/s2
    """
    period_s = 1.0 / sample_rate_hz
    q_filtered = zero_phase_lowpass(q, sample_rate_hz, cutoff_hz, order)
    dq = np.gradient(q_filtered, period_s, axis=0, edge_order=2)
    ddq = np.gradient(dq, period_s, axis=0, edge_order=2)
    return q_filtered, dq, ddq


def reference_sensor_chain(
    inputs: np.ndarray,
    parameters: Mapping[str, float] | None = None,
    options: BuildOptions = BuildOptions(),
    noise: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """What the FMU outputs at its samples, computed on whole records.

    Parameters
    ----------
    inputs : (n, 6) N, N, N.m
        ``ground_fx, ground_fy, ground_mz, chair_fx, chair_fy, chair_mz`` held at each sample.
    parameters : mapping, optional
        FMU parameters overriding :data:`PARAMETER_DEFAULTS`.
    options : BuildOptions
    noise : (n, 3) float, optional
        Standard-normal samples per channel; zero when omitted.

    Returns
    -------
    dict
        One (n,) array per FMU output (``force_x`` ... ``cop_valid``).
    """
    p = {**PARAMETER_DEFAULTS, **(parameters or {})}
    inputs = np.atleast_2d(np.asarray(inputs, dtype=float))
    n = len(inputs)
    noise = np.zeros((n, len(CHANNELS))) if noise is None else np.asarray(noise, dtype=float)

    force_x = inputs[:, 0] + inputs[:, 3]
    force_y = inputs[:, 1] + inputs[:, 4]
    moment_o = inputs[:, 2] + inputs[:, 5]
    moment_p = moment_o - (p["plate_origin_x"] * force_y - p["plate_origin_y"] * force_x)
    true = np.column_stack([force_x, force_y, moment_p])

    gain = 1.0 + np.array([p[f"gain_error_{c}"] for c in CHANNELS])
    offset = np.array([p[f"offset_{c}"] for c in CHANNELS])
    noise_std = np.array([p[f"noise_std_{c}"] for c in CHANNELS])
    limit = np.array([p[f"range_{c}"] for c in CHANNELS])
    quantum = np.array([p[f"quantum_{c}"] for c in CHANNELS])

    def converter(v: np.ndarray) -> np.ndarray:
        v = np.where(limit > 0, np.clip(v, -limit, limit), v)
        safe = np.where(quantum > 0, quantum, 1.0)
        return np.where(quantum > 0, safe * np.floor(v / safe + 0.5), v)

    transduced = gain * true + offset
    sos = lowpass_sos(options)
    if len(sos):
        zi = unit_steady_state(sos)[:, :, None] * transduced[0]
        filtered, _ = scipy.signal.sosfilt(sos, transduced, axis=0, zi=zi)
    else:
        filtered = transduced
    converted = converter(filtered + noise_std * noise)

    # Before the first sample the register holds the noise-free steady reading of inputs[0];
    # for a filter in steady state that is the first filtered sample.
    delay = int(np.clip(np.floor(p["delay_samples"] + 0.5), 0, options.max_delay_samples))
    history = np.vstack([np.repeat(converter(filtered[:1]), delay, axis=0), converted])
    delivered = history[:n]

    moment_o_meas = delivered[:, 2] + (
        p["plate_origin_x"] * delivered[:, 1] - p["plate_origin_y"] * delivered[:, 0]
    )
    cop_x, cop_valid = centre_of_pressure(delivered[:, 1], moment_o_meas, p["cop_min_force_y"])
    return {"force_x": delivered[:, 0], "force_y": delivered[:, 1], "moment_z": delivered[:, 2],
            "moment_z_ankle": moment_o_meas, "cop_x": cop_x, "cop_valid": cop_valid}
