"""Eq. (1) checked as the paper checked it: the plate against the motion, processed offline.

The plate side is the wrench the transducer sees (ground + chair, the plate component's
inputs when recorded, else the body's contact wrenches) at the plate's sample times, low-pass
filtered without lag (6th-order 5 Hz Butterworth, forwards and backwards). The motion side
uses nothing but the recorded joint angles at the same times: filtered the same way,
differentiated twice, then turned into the inertial − gravity wrench at O by an analysis model
(:func:`components.body.analysis.dynamics.motion_quantities`) of a given mass and segment
geometry. The two share no computation: an analysis model with the wrong mass or CoM, a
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
from components.forceplate.offline import zero_phase_lowpass

from .signals import Rise

CUTOFF_HZ = 5.0
ORDER = 6


@dataclass(frozen=True)
class WrenchCheck:
    """Both sides of eq. (1) at the plate's samples and their difference.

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
    def force_residual_bw(self) -> float:
        """Largest force difference (either axis) over the record, body weights."""
        return float(np.max(np.abs(self.plate[:, :2] - self.motion[:, :2]))) / self.weight_n

    @property
    def moment_residual_nm(self) -> float:
        """Largest moment difference at O over the record, N·m."""
        return float(np.max(np.abs(self.plate[:, 2] - self.motion[:, 2])))

    @property
    def moment_residual_bwh(self) -> float:
        """:attr:`moment_residual_nm` in body weight × height."""
        return self.moment_residual_nm / (self.weight_n * self.height_m)


def check(rise: Rise, plate_period_s: float, plate_wrench: np.ndarray | None = None,
          model: BodyParameters | None = None, cutoff_hz: float = CUTOFF_HZ, order: int = ORDER) -> WrenchCheck:
    """Eq. (1) at the plate's rate, both sides processed offline and without lag.

    Parameters
    ----------
    rise : Rise
    plate_period_s : float
        Sample period of the plate (the record is taken at its multiples; a record slower than
        the plate is used at its own rate).
    plate_wrench : (n, 3) N, N, N.m, optional
        What the plate's transducer saw at each record sample (ground + chair); default: the
        body's ground + chair wrench.
    model : BodyParameters, optional
        The analysis model of the subject; default: the simulated body's own parameters.
    """
    time = rise.time
    record = float(np.median(np.diff(time)))
    every = max(1, int(round(plate_period_s / record)))
    picked = np.arange(0, len(time), every)
    rate = 1.0 / (every * record)
    raw = rise.ground + rise.chair if plate_wrench is None else np.asarray(plate_wrench, float)
    plate = zero_phase_lowpass(raw[picked], rate, cutoff_hz, order)
    params = rise.params if model is None else model
    motion = motion_quantities(SymbolicBody(params), time[picked], rise.q[picked], rate, cutoff_hz, order).wrench
    return WrenchCheck(time[picked], plate, motion, rise.weight_n, rise.params.height_m)
