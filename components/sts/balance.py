"""Eq. (1) checked as the paper checked it: the plate against the motion, processed offline.

The plate side is the wrench the transducer sees (ground + chair, the plate component's
inputs when recorded, else the body's contact wrenches) at the record's samples, as a plate
sampled that fast would read it, low-pass filtered without lag (6th-order 5 Hz Butterworth,
forwards and backwards). Sampling at the plate component's own rate (100 Hz in the scenarios)
without its anti-alias filter would fold fast contact vibrations into the band: feet that
slide on their heel and toe contacts read 17 % BW off at 100 Hz and 0.9 % at 1 kHz. The motion side
uses nothing but the recorded joint angles at the same times: filtered the same way,
differentiated twice, then turned into the inertial − gravity wrench at O by an analysis model
(:func:`components.body.analysis.dynamics.motion_quantities`) of a given mass and segment
geometry (with feet that can slide and tip, the shank's angle to the ground and the foot's
slide are used, as markers on shank and ankle would measure them). The two share no
computation: an analysis model with the wrong mass or CoM, a
plate that reads wrongly, or joint accelerations inconsistent with the angles all show up in
the residual (with welded feet the body's ground wrench is its momentum balance at its own
accelerations; the check then tests those against the angles; with contact feet it is the
sum of heel and toe contact forces).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.body.analysis.dynamics import motion_quantities
from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody
from components.forceplate.offline import process_motion_recording, zero_phase_lowpass

from .signals import Rise

CUTOFF_HZ = 5.0
ORDER = 6
#: Left out of the residuals at either end of the record, s (see :attr:`WrenchCheck.judged`).
EDGE_S = 0.25
#: Fewest plate samples the forwards-backwards filter can pad (scipy's sosfiltfilt needs more
#: than 3 × (2 × sections + 1)).
MIN_SAMPLES = 3 * (2 * (ORDER // 2) + 1) + 1


@dataclass(frozen=True)
class WrenchCheck:
    """Both sides of eq. (1) at the record's samples and their difference.

    Attributes
    ----------
    time : (k,) s
    plate : (k, 3) N, N, N.m
        Zero-phase filtered plate wrench (force x, y, moment at O).
    motion : (k, 3) N, N, N.m
        Inertial − gravity wrench from the filtered, differentiated joint angles.
    weight_n, height_m : float
        Of the subject (the residuals' scales).
    """

    time: np.ndarray
    plate: np.ndarray
    motion: np.ndarray
    weight_n: float
    height_m: float

    @property
    def judged(self) -> np.ndarray:
        """(k,) bool: the samples the residuals are taken over, all but ``EDGE_S`` at either end.

        There the forwards-backwards filter runs out of data on one side, and a record that
        ends while the body still moves (a run cut by its duration) differs by the filters'
        edge transients, not by physics. A record shorter than three edges is judged whole.
        """
        t = self.time
        inner = (t >= t[0] + EDGE_S) & (t <= t[-1] - EDGE_S)
        return inner if t[-1] - t[0] > 3 * EDGE_S else np.ones_like(inner)

    @property
    def force_residual_bw(self) -> float:
        """Largest force difference (either axis) over :attr:`judged`, body weights."""
        return float(np.max(np.abs(self.plate[self.judged, :2] - self.motion[self.judged, :2]))) / self.weight_n

    @property
    def moment_residual_nm(self) -> float:
        """Largest moment difference at O over :attr:`judged`, N·m."""
        return float(np.max(np.abs(self.plate[self.judged, 2] - self.motion[self.judged, 2])))

    @property
    def moment_residual_bwh(self) -> float:
        """:attr:`moment_residual_nm` in body weight × height."""
        return self.moment_residual_nm / (self.weight_n * self.height_m)


def check(rise: Rise, plate_wrench: np.ndarray | None = None,
          model: BodyParameters | None = None, cutoff_hz: float = CUTOFF_HZ,
          order: int = ORDER) -> WrenchCheck | None:
    """Eq. (1) at the record's rate, both sides processed offline and without lag.

    Parameters
    ----------
    rise : Rise
    plate_wrench : (n, 3) N, N, N.m, optional
        What the plate's transducer saw at each record sample (ground + chair); default: the
        body's ground + chair wrench.
    model : BodyParameters, optional
        The analysis model of the subject; default: the simulated body's own parameters.

    Returns
    -------
    WrenchCheck, or None when the record is too short for the zero-phase filter's edge
    padding (``MIN_SAMPLES`` samples).
    """
    time = rise.time
    if len(time) < MIN_SAMPLES:
        return None
    picked = np.arange(len(time))
    rate = 1.0 / float(np.median(np.diff(time)))
    raw = rise.ground + rise.chair if plate_wrench is None else np.asarray(plate_wrench, float)
    plate = zero_phase_lowpass(raw[picked], rate, cutoff_hz, order)
    params = rise.params if model is None else model
    q = rise.q[picked].copy()
    moving_feet = not rise.welded_feet and rise.shank_angle is not None and rise.foot_x is not None
    if moving_feet:
        q[:, 0] = rise.shank_angle[picked]  # what markers on the shank measure: its angle to the ground
    quantities = motion_quantities(SymbolicBody(params), time[picked], q, rate, cutoff_hz, order)
    motion = quantities.wrench.copy()
    if moving_feet:
        # The whole body above the ankle slides with the foot by x_f (measured, as a marker on
        # the ankle would): R_x gains m ẍ_f and the moment at O m (x_f (a_y + g) − y_G ẍ_f).
        x_f, _, a_f = process_motion_recording(rise.foot_x[picked, None], rate, cutoff_hz, order)
        m, g = params.mass_kg, params.gravity_m_s2
        motion[:, 0] += m * a_f[:, 0]
        motion[:, 2] += m * (x_f[:, 0] * (quantities.com_acceleration_m_s2[:, 1] + g)
                             - quantities.com_m[:, 1] * a_f[:, 0])
    return WrenchCheck(time[picked], plate, motion, rise.weight_n, rise.params.height_m)
