"""A known rise and the markers it would produce: ground truth for the analysis.

The joint angles go from a seated posture to upright standing along a minimum-jerk profile,
with the trunk leaning forward on the way (a bump that is zero, with its first two
derivatives, at both ends). Markers are the model's landmarks (SymbolicBody kinematics) on
both sides of the sagittal plane, in a lab frame turned about the vertical, with Gaussian
noise, named like OpenCap's so that the shipped marker map applies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from components.body.anthropometrics import BodyParameters, seated_posture
from components.body.symbolic import SymbolicBody

from .segments import SHOULDER_ON_HAT_FRACTION

#: Marker names per landmark, (right, left), as in the OpenCap marker set.
OPENCAP_NAMES = {"ankle": ("r_ankle", "L_ankle"), "knee": ("r_knee", "L_knee"), "hip": ("R_HJC", "L_HJC"),
                 "shoulder": ("R_Shoulder", "L_Shoulder")}


@dataclass(frozen=True)
class SyntheticRise:
    """Joint trajectories with exact derivatives.

    Attributes
    ----------
    time_s : (n,) s
    q, dq, ddq : (n, 3) rad, rad/s, rad/s2
    onset_s, end_s : float
        Start and end of the movement (rest before and after).
    """

    time_s: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    onset_s: float
    end_s: float


def minimum_jerk_rise(params: BodyParameters, rate_hz: float = 100.0, rest_before_s: float = 0.6,
                      duration_s: float = 1.6, rest_after_s: float = 0.8, seat_height_m: float = 0.40,
                      knee_angle_rad: float | None = None, trunk_lean_rad: float = 0.7) -> SyntheticRise:
    """Seated → standing along a minimum-jerk path, trunk leaning forward half-way.

    Parameters
    ----------
    params : BodyParameters
    rate_hz : float
    rest_before_s, duration_s, rest_after_s : float
        Seated rest, movement, standing rest, s.
    seat_height_m, knee_angle_rad : float
        Seat and knee flexion of the initial posture (trunk upright), m and rad;
        by default the thighs lie flat on the seat.
    trunk_lean_rad : float
        Extra hip flexion at mid-movement (the HAT leans forward by this much beyond the
        straight-line path).
    """
    q0 = seated_posture(params, seat_height_m, knee_angle_rad=knee_angle_rad)
    q1 = np.zeros(3)
    lean = np.array([0.0, 0.0, -trunk_lean_rad])
    n = int(round((rest_before_s + duration_s + rest_after_s) * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    s = np.clip((t - rest_before_s) / duration_s, 0.0, 1.0)
    moving = ((t > rest_before_s) & (t < rest_before_s + duration_s)).astype(float)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    shape_d = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s * moving
    shape_dd = (60 * s - 180 * s**2 + 120 * s**3) / duration_s**2 * moving
    # 64 s^3 (1 - s)^3 peaks at 1 for s = 1/2 and is flat to second order at both ends.
    bump = 64 * (s**3 - 3 * s**4 + 3 * s**5 - s**6)
    bump_d = 64 * (3 * s**2 - 12 * s**3 + 15 * s**4 - 6 * s**5) / duration_s * moving
    bump_dd = 64 * (6 * s - 36 * s**2 + 60 * s**3 - 30 * s**4) / duration_s**2 * moving
    span = q1 - q0
    q = q0 + np.outer(shape, span) + np.outer(bump, lean)
    dq = np.outer(shape_d, span) + np.outer(bump_d, lean)
    ddq = np.outer(shape_dd, span) + np.outer(bump_dd, lean)
    return SyntheticRise(t, q, dq, ddq, rest_before_s, rest_before_s + duration_s)


def synthetic_markers(body: SymbolicBody, q: np.ndarray, noise_m: float = 0.003, seed: int = 0,
                      half_width_m: float = 0.12, heading_rad: float = 0.6, vertical_axis: int = 1,
                      lab_offset_m=(0.4, 0.0, -0.7)) -> tuple[list[str], np.ndarray]:
    """Lab-frame markers of the model's landmarks for the angles ``q``.

    Parameters
    ----------
    body : SymbolicBody
    q : (n, 3) rad
    noise_m : float
        Standard deviation of the independent Gaussian noise on every coordinate, m.
    seed : int
    half_width_m : float
        Right and left markers sit this far on each side of the plane of motion.
    heading_rad : float
        The subject's forward direction, turned by this angle about the lab's vertical.
    vertical_axis : int
        Lab axis (0, 1, 2) pointing up.
    lab_offset_m : (3,) m
        Lab position of O, the ankle's ground projection (its vertical part is ignored: the
        floor is at 0).

    Returns
    -------
    names : list of str
    positions_m : (n, n_markers, 3) m
    """
    rng = np.random.default_rng(seed)
    up = np.zeros(3)
    up[vertical_axis] = 1.0
    horizontal = [i for i in range(3) if i != vertical_axis]
    forward = np.zeros(3)
    forward[horizontal[0]], forward[horizontal[1]] = np.cos(heading_rad), np.sin(heading_rad)
    lateral = np.cross(forward, up)  # z = x × y of the sagittal frame
    origin = np.asarray(lab_offset_m, float) * (1.0 - up)

    fraction = SHOULDER_ON_HAT_FRACTION
    n = len(q)
    sagittal = {name: np.empty((n, 2)) for name in OPENCAP_NAMES}
    for i in range(n):
        points = body.positions(q[i])
        sagittal["ankle"][i] = points["ankle"]
        sagittal["knee"][i] = points["knee"]
        sagittal["hip"][i] = points["hip"]
        sagittal["shoulder"][i] = points["hip"] + fraction * (points["head"] - points["hip"])
    names, tracks = [], []
    for landmark, (right, left) in OPENCAP_NAMES.items():
        xy = sagittal[landmark]
        for name, side in ((right, 1.0), (left, -1.0)):
            lab = origin + np.outer(xy[:, 0], forward) + np.outer(xy[:, 1], up) + side * half_width_m * lateral
            names.append(name)
            tracks.append(lab + rng.normal(0.0, noise_m, lab.shape))
    return names, np.stack(tracks, axis=1)
