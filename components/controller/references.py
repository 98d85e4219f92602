"""Reference profiles of the sit-to-stand tasks (symbolic, usable with floats as well).

All functions take CasADi expressions or floats and return the same kind.
"""

from __future__ import annotations

import casadi as ca

#: The logistic curve goes from 1/(1+e^3) ≈ 0.047 to ≈ 0.953 across ``duration``.
_SIGMOID_STEEPNESS = 6.0


def sigmoid(t, onset_s, duration_s):
    """Normalised sigmoid profile in [0, 1], centred at ``onset + duration / 2``.

    This is the shape of the recorded moment M_meas^O of the paper (Fig. 4), normalised to a
    unit step; the law scales it by an amplitude in body weight x height.
    """
    s = (t - onset_s - 0.5 * duration_s) / duration_s
    return 1.0 / (1.0 + ca.exp(-_SIGMOID_STEEPNESS * s))


def minimum_jerk(t, start, end, duration_s, start_velocity=0.0):
    """Minimum-jerk (quintic) transition from ``start`` to ``end`` over ``[0, duration_s]``.

    Starts with velocity ``start_velocity`` and zero acceleration, ends at rest.

    Returns
    -------
    (position, velocity, acceleration)
        In the units of ``start`` per s⁰, s⁻¹, s⁻²; at rest at ``end`` for ``t >= duration``.
    """
    s = ca.fmin(ca.fmax(t / duration_s, 0.0), 1.0)
    v = start_velocity * duration_s
    d = end - start - v
    # Quintic with p(0)=start, p'(0)=v, p''(0)=0, p(1)=end, p'(1)=p''(1)=0 in normalised time.
    c3, c4, c5 = 10 * d + 4 * v, -15 * d - 7 * v, 6 * d + 3 * v
    pos = start + v * s + c3 * s**3 + c4 * s**4 + c5 * s**5
    vel = (v + 3 * c3 * s**2 + 4 * c4 * s**3 + 5 * c5 * s**4) / duration_s
    acc = (6 * c3 * s + 12 * c4 * s**2 + 20 * c5 * s**3) / duration_s**2
    return pos, vel, acc
