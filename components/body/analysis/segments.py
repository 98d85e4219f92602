"""Body parameters fitted to a subject's measured segment lengths.

The inertial parameters still come from :meth:`BodyParameters.from_subject` (one source of
truth); this module only rescales the moving segments to the lengths measured on the markers,
keeping each segment's mass, its CoM at the same fraction of its length and its radius of
gyration proportional to its length.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from components.body.anthropometrics import BodyParameters, Segment

#: Shoulder (acromion) on the HAT axis, as a fraction of the hip-to-vertex length: Winter
#: (2009) Fig. 4.1 puts the glenohumeral joint at 0.818 H and the greater trochanter at
#: 0.530 H, the vertex at 1.0 H. Used to get the HAT length when no head marker is mapped.
SHOULDER_ON_HAT_FRACTION = (0.818 - 0.530) / (1.0 - 0.530)


@dataclass(frozen=True)
class SegmentLengths:
    """Lengths measured on a recording (or taken from the tables), m.

    Attributes
    ----------
    ankle_height_m : float
        Ankle landmark above the floor.
    shank_m, thigh_m : float
        Ankle to knee, knee to hip joint centre.
    hat_m : float
        Hip joint centre to head vertex (from the head landmark, else from the shoulder and
        :data:`SHOULDER_ON_HAT_FRACTION`).
    shoulder_from_hip_m : float or None
        Hip joint centre to the shoulder landmark along the HAT, when a shoulder is mapped.
    spread_m : dict of str to float
        Per segment, the standard deviation of the frame-by-frame distance (a rigid segment
        with well-placed markers gives a few mm).
    """

    ankle_height_m: float
    shank_m: float
    thigh_m: float
    hat_m: float
    shoulder_from_hip_m: float | None
    spread_m: dict[str, float]

    @property
    def standing_height_m(self) -> float:
        """Ankle height + shank + thigh + HAT: the stature of the upright model, m."""
        return self.ankle_height_m + self.shank_m + self.thigh_m + self.hat_m


def measure_segment_lengths(landmarks_2d: dict[str, np.ndarray]) -> SegmentLengths:
    """Median landmark-to-landmark distances over the recording.

    Parameters
    ----------
    landmarks_2d : dict of str to (n, 2) float, m
        Sagittal coordinates (x anterior, y up, origin on the floor) of ``ankle``, ``knee``,
        ``hip`` and ``shoulder`` and/or ``head``.

    Returns
    -------
    SegmentLengths
    """
    def distance(a: str, b: str) -> np.ndarray:
        return np.linalg.norm(landmarks_2d[b] - landmarks_2d[a], axis=1)

    shank, thigh = distance("ankle", "knee"), distance("knee", "hip")
    spread = {"shank": float(np.std(shank)), "thigh": float(np.std(thigh))}
    shoulder = None
    if "shoulder" in landmarks_2d:
        trunk = distance("hip", "shoulder")
        spread["hip_shoulder"] = float(np.std(trunk))
        shoulder = float(np.median(trunk))
    if "head" in landmarks_2d:
        head = distance("hip", "head")
        spread["hip_head"] = float(np.std(head))
        hat = float(np.median(head))
    else:
        hat = shoulder / SHOULDER_ON_HAT_FRACTION
    ankle_height = float(np.median(landmarks_2d["ankle"][:, 1]))
    return SegmentLengths(ankle_height, float(np.median(shank)), float(np.median(thigh)), hat, shoulder, spread)


def _rescaled(segment: Segment, length_m: float) -> Segment:
    ratio = length_m / segment.length_m
    return replace(segment, length_m=length_m, com_from_proximal_m=segment.com_from_proximal_m * ratio,
                   inertia_com_kgm2=segment.inertia_com_kgm2 * ratio**2)


def with_segment_lengths(params: BodyParameters, lengths: SegmentLengths) -> BodyParameters:
    """``params`` with shank, thigh, HAT and ankle height set to ``lengths``.

    Masses are unchanged; CoMs stay at the same fraction of each segment; centroidal inertias
    scale with the square of the length (radius of gyration proportional to length). The seat
    contact point moves with the thigh.
    """
    thigh = _rescaled(params.thigh, lengths.thigh_m)
    return replace(
        params,
        ankle_height_m=lengths.ankle_height_m,
        foot_com_y_m=0.5 * lengths.ankle_height_m,
        shank=_rescaled(params.shank, lengths.shank_m),
        thigh=thigh,
        hat=_rescaled(params.hat, lengths.hat_m),
        seat_contact_from_hip_m=params.seat_contact_from_hip_m * lengths.thigh_m / params.thigh.length_m,
    )


def parameters_from_lengths(mass_kg: float, lengths: SegmentLengths, height_m: float | None = None,
                            table: str = "de_leva") -> BodyParameters:
    """Inertial parameters from the tables for ``mass_kg``, segment lengths from ``lengths``.

    Parameters
    ----------
    mass_kg : float
    lengths : SegmentLengths
    height_m : float, optional
        Stature for the tables' foot dimensions; default the model's standing height
        ``lengths.standing_height_m`` (what :meth:`BodyParameters.from_subject` builds its
        chain from).
    table : {"de_leva", "winter"}
    """
    height = lengths.standing_height_m if height_m is None else height_m
    if height_m is None and not (math.isfinite(height) and 1.0 <= height <= 2.5):
        raise ValueError(f"standing height from the markers is {height:.2f} m, outside 1.0-2.5 m: check the units and "
                         "the marker map")
    return with_segment_lengths(BodyParameters.from_subject(mass_kg, height, table), lengths)


def table_lengths(params: BodyParameters, shoulder_fraction: float = SHOULDER_ON_HAT_FRACTION) -> SegmentLengths:
    """The lengths of a table-built body, in the same form as measured ones."""
    return SegmentLengths(params.ankle_height_m, params.shank.length_m, params.thigh.length_m, params.hat.length_m,
                          shoulder_fraction * params.hat.length_m, {})
