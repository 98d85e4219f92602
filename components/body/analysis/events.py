"""Rises and sits found in a recording: onset, seat-off, standing, seat contact, phases.

A recording may hold several rises and sits in a row. They are found on the model's hip joint
centre height, filtered: a **rise** crosses half-way between the seated level (5th percentile)
and the standing level (95th percentile) upwards, a **sit** downwards. Around each crossing,
with ``v`` the hip's vertical velocity and ``THRESHOLD`` = 10 % of its peak in that movement:

- **seat-off**: when a chair force is recorded, the first frame after onset where the chair's
  vertical force is below ``CHAIR_RELEASE_FRACTION`` of body weight; otherwise, when the
  motion's ZMP is given (the CoP of its inertial − gravity wrench, which the feet alone must
  carry once the seat is unloaded), the first frame after onset from which the ZMP stays
  between heel and toe for ``ZMP_HOLD_S`` (dynamic: the hip may start rising while the seat
  still carries load); else, or when the ZMP never settles in the foot, the kinematic one:
  the last frame before the peak where ``v`` is below the threshold;
- **standing**: the first frame after the peak where ``v`` is back below the threshold;
- **movement onset**: going back from the fastest forward rotation of the HAT before
  seat-off, the first frame where its angular speed falls below ``max(5°/s, 10 %`` of that
  peak);
- **seat contact** of a sit: the first frame after the peak downward velocity where the
  speed falls below the threshold.

Phases (Schenkman et al., 1990, reduced to what the kinematics show): *flexion-momentum*
onset → seat-off, *extension* seat-off → standing; the rise lasts onset → standing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

THRESHOLD_FRACTION = 0.10
MIN_TRUNK_SPEED_RAD_S = math.radians(5.0)
MIN_RISE_M = 0.10
CHAIR_RELEASE_FRACTION = 0.02
#: The ZMP must stay in the foot this long to count as the seat's release, s.
ZMP_HOLD_S = 0.1


@dataclass(frozen=True)
class Rise:
    """One sit-to-stand, times in s from the start of the recording.

    ``complete`` is False when the rise runs into the start or the end of the recording (its
    onset or standing time is then the record's edge, not an event).
    """

    onset_s: float
    seat_off_s: float
    standing_s: float
    peak_hip_velocity_m_s: float
    seat_off_source: str = "kinematics"
    complete: bool = True

    @property
    def flexion_momentum_s(self) -> float:
        return self.seat_off_s - self.onset_s

    @property
    def extension_s(self) -> float:
        return self.standing_s - self.seat_off_s

    @property
    def duration_s(self) -> float:
        return self.standing_s - self.onset_s

    @property
    def seat_off_fraction(self) -> float:
        return self.flexion_momentum_s / self.duration_s if self.duration_s > 0 else float("nan")


@dataclass(frozen=True)
class Sit:
    """One stand-to-sit: leaving the standing posture and landing on the seat, s."""

    start_s: float
    seat_contact_s: float


def _crossings(signal: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    above = signal > level
    change = np.nonzero(above[1:] != above[:-1])[0] + 1
    return change[above[change]], change[~above[change]]


def _walk(values: np.ndarray, start: int, step: int, stop: int, below: float) -> int:
    """First index from ``start`` towards ``stop`` (excluded) where ``values`` < ``below``."""
    i = start
    while i != stop and values[i] >= below:
        i += step
    return min(max(i, 0), len(values) - 1)


def detect_movements(time_s: np.ndarray, hip_height_m: np.ndarray, hat_angle_rad: np.ndarray,
                     chair_force_y_n: np.ndarray | None = None, weight_n: float | None = None,
                     zmp_x_m: np.ndarray | None = None,
                     base_of_support_m: tuple[float, float] | None = None) -> tuple[list[Rise], list[Sit]]:
    """Rises and sits of a recording (definitions in the module docstring).

    Parameters
    ----------
    time_s : (n,) s
    hip_height_m : (n,) m
        Hip joint centre above the floor, filtered.
    hat_angle_rad : (n,) rad
        Absolute HAT angle, filtered.
    chair_force_y_n : (n,) N, optional
        Vertical force of the chair on the subject, when recorded.
    weight_n : float, optional
        Body weight, N; needed with ``chair_force_y_n``.
    zmp_x_m : (n,) m, optional
        ZMP of the motion's inertial − gravity wrench (NaN where undefined), for the dynamic
        seat-off; with ``base_of_support_m`` (heel x, toe x).

    Returns
    -------
    rises : list of Rise
    sits : list of Sit
    """
    time_s = np.asarray(time_s, float)
    velocity = np.gradient(hip_height_m, time_s)
    trunk_rate = np.gradient(hat_angle_rad, time_s)
    low, high = np.percentile(hip_height_m, [5, 95])
    if high - low < MIN_RISE_M:
        return [], []
    ups, downs = _crossings(hip_height_m, 0.5 * (low + high))
    bounds = np.sort(np.concatenate([[0], ups, downs, [len(time_s) - 1]]))

    def window(index: int) -> tuple[int, int]:
        k = np.searchsorted(bounds, index)
        return int(bounds[k - 1]), int(bounds[min(k + 1, len(bounds) - 1)])

    rises, sits = [], []
    previous_contact = 0
    events = sorted([(int(i), "up") for i in ups] + [(int(i), "down") for i in downs])
    for index, kind in events:
        start, stop = window(index)
        if kind == "down":
            peak = start + int(np.argmin(velocity[start:stop + 1]))
            threshold = THRESHOLD_FRACTION * abs(velocity[peak])
            begin = _walk(-velocity, peak, -1, start - 1, threshold)
            contact = _walk(-velocity, peak, 1, stop + 1, threshold)
            sits.append(Sit(float(time_s[begin]), float(time_s[contact])))
            previous_contact = contact
            continue
        start = max(start, previous_contact)
        peak = start + int(np.argmax(velocity[start:stop + 1]))
        threshold = THRESHOLD_FRACTION * velocity[peak]
        seat_off = _walk(velocity, peak, -1, start - 1, threshold)
        standing = _walk(velocity, peak, 1, stop + 1, threshold)
        flexing = start + int(np.argmin(trunk_rate[start:seat_off + 1]))
        trunk_threshold = max(MIN_TRUNK_SPEED_RAD_S, THRESHOLD_FRACTION * abs(trunk_rate[flexing]))
        onset = _walk(-trunk_rate, flexing, -1, start - 1, trunk_threshold)
        source = "kinematics"
        if zmp_x_m is not None and base_of_support_m is not None:
            heel, toe = base_of_support_m
            zmp = np.asarray(zmp_x_m, float)[onset:peak + 1]
            inside = (zmp >= heel) & (zmp <= toe)
            hold = max(1, int(round(ZMP_HOLD_S / float(np.median(np.diff(time_s))))))
            entered = [k for k in range(len(inside) - hold + 1) if inside[k:k + hold].all()]
            if entered:
                seat_off, source = onset + entered[0], "zmp"
        if chair_force_y_n is not None and weight_n is not None:
            released = np.nonzero(np.asarray(chair_force_y_n)[onset:standing + 1] < CHAIR_RELEASE_FRACTION * weight_n)[0]
            if released.size:
                seat_off, source = onset + int(released[0]), "chair force"
        complete = 0 < onset and standing < len(time_s) - 1
        rises.append(Rise(float(time_s[onset]), float(time_s[seat_off]), float(time_s[standing]),
                          float(velocity[peak]), source, complete))
    return rises, sits


def off_seat_mask(time_s: np.ndarray, rises: list[Rise], sits: list[Sit]) -> np.ndarray:
    """(n,) bool: frames from each seat-off to the next seat contact (or the end)."""
    time_s = np.asarray(time_s, float)
    mask = np.zeros(len(time_s), dtype=bool)
    contacts = sorted(s.seat_contact_s for s in sits)
    for rise in rises:
        later = [c for c in contacts if c > rise.seat_off_s]
        end = later[0] if later else math.inf
        mask |= (time_s >= rise.seat_off_s) & (time_s < end)
    return mask
