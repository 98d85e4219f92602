"""Design of the plate's causal low-pass filter, shared by the FMU and the NumPy reference."""

from __future__ import annotations

import numpy as np
import scipy.signal

from components.forceplate.parameters import BuildOptions


def lowpass_sos(options: BuildOptions) -> np.ndarray:
    """Butterworth low-pass as second-order sections, in ``scipy.signal`` layout.

    Returns
    -------
    sos : (n_sections, 6) float
        Rows ``[b0, b1, b2, 1, a1, a2]``; ``n_sections = 0`` when ``filter_order == 0``.
    """
    if options.filter_order == 0:
        return np.zeros((0, 6))
    return scipy.signal.butter(
        options.filter_order, options.cutoff_hz, btype="low", fs=options.sample_rate_hz,
        output="sos",
    )


def unit_steady_state(sos: np.ndarray) -> np.ndarray:
    """Filter state after an infinitely long unit input, in ``sosfilt``'s convention.

    Multiplying it by a constant ``x0`` gives the state in which the filter starts reading
    ``x0`` (times its DC gain) without a transient.

    Returns
    -------
    zi : (n_sections, 2) float
    """
    if len(sos) == 0:
        return np.zeros((0, 2))
    return scipy.signal.sosfilt_zi(sos)
