"""Body parameters from total mass and height: the single source for every model of the body.

The Exudyn plant, the CasADi model of the controller, the motion analysis and the tests all read
the same immutable :class:`BodyParameters`. Geometry follows ``docs/conventions.md``.

Tables used (one side of the body; fractions of total mass, of stature, of segment length)
-----------------------------------------------------------------------------------------
de Leva P. (1996), Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters,
J. Biomech. 29(9):1223-1230, Table 4, males (stature 1741 mm); CoM measured from the first
landmark; radius of gyration about the CoM, sagittal column::

    segment     landmarks     mass %   length mm   CoM %    r_sag %
    head+neck   VERT-CERV      6.94     242.9      59.76    36.2
    trunk       CERV-MIDH     43.46     603.3      44.86    37.2
    upper arm   SJC-EJC        2.71     281.7      57.72    28.5
    forearm     EJC-WJC        1.62     268.9      45.74    27.6
    hand        WJC-DAC3       0.61      86.2      79.00    62.8
    thigh       HJC-KJC       14.16     422.2      40.95    32.9
    shank       KJC-LMAL       4.33     434.0      44.59    25.5
    foot        HEEL-TTIP      1.37     258.1      44.15    25.7
    (trunk split: CERV-XYPH 242.1 mm, used for the crossed arms)

Winter D.A. (2009), Biomechanics and Motor Control of Human Movement, 4th ed., Table 4.1
(CoM from the proximal landmark, radius of gyration about the CoM) and Fig. 4.1 (lengths)::

    segment            landmarks                  mass    length/H        CoM     r_cm
    trunk+head+neck    gr. trochanter-glenohum.   0.578   0.818-0.530     0.66    0.503
    upper arm          glenohumeral-elbow         0.028   0.186           0.436   0.322
    forearm            elbow-ulnar styloid        0.016   0.146           0.430   0.303
    hand               wrist-knuckle II           0.006   0.108           0.506   0.297
    thigh              gr. trochanter-condyles    0.100   0.530-0.285     0.433   0.323
    shank (leg)        condyles-malleolus         0.0465  0.285-0.039     0.433   0.302
    foot               (heel-toe length)          0.0145  0.152           0.50    0.475
    ankle height 0.039 H; hip (trochanter) to vertex 1 - 0.530 H
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Segment:
    """A rigid segment of the lumped (both sides together) planar body.

    Attributes
    ----------
    name : str
    mass_kg : float
        Mass of the segment, both sides summed.
    length_m : float
        Proximal joint to distal joint (for the HAT: hip to head vertex).
    com_from_proximal_m : float
        Distance of the CoM from the proximal joint, along the segment axis. "Proximal" is
        meant along the kinematic chain of ``docs/conventions.md`` (the joint nearer the
        feet): the ankle for the shank, the knee for the thigh, the hip for the HAT. For the
        shank and the thigh this is the *anatomically distal* end, so the tables' values are
        converted here.
    inertia_com_kgm2 : float
        Moment of inertia about the z axis through the CoM, both sides summed.
    """

    name: str
    mass_kg: float
    length_m: float
    com_from_proximal_m: float
    inertia_com_kgm2: float


@dataclass(frozen=True)
class _Row:
    """One segment of a published table, in the table's own (anatomical) convention.

    ``length`` is a fraction of the standing height; ``com_from_anatomical_proximal`` and
    ``gyration`` are fractions of that length; ``mass`` is a fraction of the total mass, one
    side only.
    """

    mass: float
    length: float
    com_from_anatomical_proximal: float
    gyration: float


# de Leva (1996), "Adjustments to Zatsiorsky-Seluyanov's segment inertia parameters",
# J. Biomech. 29(9):1223-1230, Table 4, males (reference stature 1741 mm). Lengths are the
# table's mm divided by 1741; radii of gyration are the "sagittal" column.
_DE_LEVA_STATURE_MM = 1741.0
_DE_LEVA = {
    # segment: (mass %, length mm, CoM % from the origin landmark, r_sag %)
    "head": (6.94, 242.9, 59.76, 36.2),        # VERT -> CERV (head and neck)
    "trunk": (43.46, 603.3, 44.86, 37.2),      # CERV -> MIDH (hip joint centres)
    "upper_arm": (2.71, 281.7, 57.72, 28.5),   # SJC -> EJC
    "forearm": (1.62, 268.9, 45.74, 27.6),     # EJC -> WJC
    "hand": (0.61, 86.2, 79.00, 62.8),         # WJC -> DAC3
    "thigh": (14.16, 422.2, 40.95, 32.9),      # HJC -> KJC
    "shank": (4.33, 434.0, 44.59, 25.5),       # KJC -> LMAL
    "foot": (1.37, 258.1, 44.15, 25.7),        # HEEL -> TTIP
}
# de Leva's trunk is split at the xiphoid: CERV -> XYPH is 242.1 mm of the 603.3 mm trunk.
_DE_LEVA_XIPHOID_FROM_HIP = (603.3 - 242.1) / 603.3

# Winter (2009), "Biomechanics and Motor Control of Human Movement", 4th ed., Table 4.1
# (segment mass / total mass, CoM / segment length from the proximal landmark, radius of
# gyration about the CoM / segment length) and Fig. 4.1 (segment lengths / height H).
_WINTER = {
    # segment: (mass, length / H, CoM from the proximal landmark, gyration about the CoM)
    "trunk_head_neck": (0.578, 0.818 - 0.530, 0.66, 0.503),  # greater trochanter -> glenohumeral
    "upper_arm": (0.028, 0.186, 0.436, 0.322),
    "forearm": (0.016, 0.146, 0.430, 0.303),
    "hand": (0.006, 0.108, 0.506, 0.297),
    "thigh": (0.100, 0.530 - 0.285, 0.433, 0.323),  # greater trochanter -> femoral condyles
    "shank": (0.0465, 0.285 - 0.039, 0.433, 0.302),  # femoral condyles -> medial malleolus
    "foot": (0.0145, 0.152, 0.50, 0.475),  # taken over the heel-to-toe length (see below)
}
_WINTER_HAT_LENGTH = 1.0 - 0.530  # greater trochanter -> vertex, fraction of H

#: Ankle joint above the ground, fraction of H (Winter's Fig. 4.1; de Leva gives none).
ANKLE_HEIGHT_FRACTION = 0.039
#: Ankle projection O behind the toe tip, as a fraction of the foot length from the heel.
#: A modelling choice: the malleoli sit about a quarter of the foot length ahead of the heel.
ANKLE_FROM_HEEL_FRACTION = 0.25
#: Seat contact point (buttock under the ischial tuberosities): along the thigh from the hip
#: towards the knee, fraction of the thigh length, and below the thigh axis, fraction of H.
#: About 2 cm forward of and 10 cm below the hip joint centre for a 1.93 m subject, in line
#: with the hip joint centre sitting roughly a hand's width above a firm seat.
SEAT_CONTACT_FROM_HIP_FRACTION = 0.05
SEAT_CONTACT_OFFSET_FRACTION = 0.05
#: Crossed arms: their lumped CoM on the HAT axis at the xiphoid level, fraction of the
#: table's trunk length above the hip (de Leva's XYPH landmark; reused for Winter).
ARMS_ON_TRUNK_FRACTION = round(_DE_LEVA_XIPHOID_FROM_HIP, 3)

TABLES = ("de_leva", "winter")
#: The subject a body or a controller model has when none is given: the paper's (92 kg, 1.93 m),
#: scaled from de Leva's table. Body parameters and controller options default to it alike.
DEFAULT_MASS_KG = 92.0
DEFAULT_HEIGHT_M = 1.93
DEFAULT_TABLE = "de_leva"


def _de_leva_rows() -> dict[str, _Row]:
    return {name: _Row(m / 100.0, length / _DE_LEVA_STATURE_MM, c / 100.0, r / 100.0)
            for name, (m, length, c, r) in _DE_LEVA.items()}


def _winter_rows() -> dict[str, _Row]:
    return {name: _Row(*values) for name, values in _WINTER.items()}


def _lumped(mass_kg: float, row: _Row, length_m: float, com_from_chain_proximal_m: float,
            name: str, segment_length_m: float | None = None) -> Segment:
    """Both sides of a limb segment as one :class:`Segment` (mass and inertia doubled)."""
    mass = 2.0 * row.mass * mass_kg
    radius = row.gyration * length_m
    return Segment(name, mass, length_m if segment_length_m is None else segment_length_m,
                   com_from_chain_proximal_m, mass * radius**2)


def _hat(parts: list[tuple[float, float, float]], length_m: float) -> Segment:
    """Rigid union of ``(mass kg, CoM above the hip m, centroidal inertia kg m2)`` parts."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = sum(i + m * (c - com) ** 2 for m, c, i in parts)
    return Segment("hat", mass, length_m, com, inertia)


def _arms(mass_kg: float, rows: dict[str, _Row], height_m: float, scale: float) -> tuple[float, float]:
    """Both arms: (mass kg, sum of their segments' centroidal inertias kg m2)."""
    mass = inertia = 0.0
    for name in ("upper_arm", "forearm", "hand"):
        row = rows[name]
        m = 2.0 * row.mass * mass_kg
        mass += m
        inertia += m * (row.gyration * row.length * height_m * scale) ** 2
    return mass, inertia


@dataclass(frozen=True)
class BodyParameters:
    """Immutable planar 3-R body: foot (fixed), shank, thigh, head-arms-trunk.

    Build it with :meth:`from_subject`; the fields are derived quantities.

    Attributes
    ----------
    mass_kg, height_m : float
        Total subject mass (feet included) and standing height.
    table : str
        Anthropometric source, ``"de_leva"`` (default) or ``"winter"``.
    foot_mass_kg : float
        Both feet; they never move in the ``welded`` foot model.
    foot_com_x_m, foot_com_y_m : float
        Foot CoM in the world frame (origin O at the ankle's ground projection).
    ankle_height_m : float
        Height of the ankle joint above the ground.
    heel_x_m, toe_x_m : float
        Heel (< 0) and toe (> 0) contact points on the ground, relative to O.
    shank, thigh, hat : Segment
    seat_contact_from_hip_m : float
        Position of the buttock–seat contact point along the thigh axis, from the hip
        towards the knee.
    seat_contact_offset_m : float
        Offset of that point from the thigh axis, perpendicular to it, on the seat side
        (below the thigh when the thigh is horizontal).
    gravity_m_s2 : float
        Magnitude of gravity (acts along −y).
    foot_inertia_com_kgm2 : float
        Both feet, about z through the foot CoM (used when the feet can tip).
    """

    mass_kg: float
    height_m: float
    table: str
    foot_mass_kg: float
    foot_com_x_m: float
    foot_com_y_m: float
    ankle_height_m: float
    heel_x_m: float
    toe_x_m: float
    shank: Segment
    thigh: Segment
    hat: Segment
    seat_contact_from_hip_m: float
    seat_contact_offset_m: float
    gravity_m_s2: float = 9.81
    foot_inertia_com_kgm2: float = 0.0

    @property
    def segments(self) -> tuple[Segment, Segment, Segment]:
        """The moving segments from the ankle up: shank, thigh, HAT."""
        return (self.shank, self.thigh, self.hat)

    @property
    def total_mass_kg(self) -> float:
        """Feet plus moving segments, kg (equals ``mass_kg`` up to rounding)."""
        return self.foot_mass_kg + sum(s.mass_kg for s in self.segments)

    @property
    def foot_length_m(self) -> float:
        """Heel to toe tip, m."""
        return self.toe_x_m - self.heel_x_m

    @classmethod
    def from_subject(cls, mass_kg: float, height_m: float, table: str = "de_leva") -> BodyParameters:
        """Scale a published anthropometric table to a subject of ``mass_kg`` and ``height_m``.

        Parameters
        ----------
        mass_kg : float
            Total body mass, kg, > 0.
        height_m : float
            Standing height, m, in [1.0, 2.5].
        table : {"de_leva", "winter"}
            ``"de_leva"``: de Leva (1996), J. Biomech. 29(9):1223-1230, Table 4, males
            (Zatsiorsky–Seluyanov adjusted to joint centres). ``"winter"``: Winter (2009),
            *Biomechanics and Motor Control of Human Movement*, 4th ed., Table 4.1 and Fig. 4.1.

        Returns
        -------
        BodyParameters

        Raises
        ------
        ValueError
            One line naming the offending parameter.

        Notes
        -----
        Both legs are lumped: masses and inertias of the left and right segments are summed.
        The head-arms-trunk (HAT) is one rigid body from the hip joint to the head vertex:

        - de Leva: trunk (CERV–MIDH) + head and neck (VERT–CERV); Winter: the
          "trunk head neck" row (greater trochanter–glenohumeral joint), with the HAT length
          hip-to-vertex ``(1 − 0.530) H``.
        - Arms crossed on the chest (the protocol): both arms become a mass on the HAT axis at
          the xiphoid level (``ARMS_ON_TRUNK_FRACTION`` of the trunk length above the hip),
          carrying the sum of their segments' own centroidal inertias; their anterior offset
          from the trunk axis (a few cm) is neglected so that every CoM lies on its segment
          axis.

        Lengths: the ankle is at ``0.039 H`` (Winter). For de Leva, whose segment lengths
        do not add up to the stature, the shank, thigh, trunk and head lengths are scaled by
        one common factor so that ankle height + shank + thigh + HAT = H upright (the arm
        lengths, used only for their inertia, get the same factor). Winter's lengths add up
        by construction.

        Feet: heel-to-toe length from the table (de Leva HEEL–TTIP; Winter ``0.152 H``), the
        ankle projection O at ``ANKLE_FROM_HEEL_FRACTION`` of it ahead of the heel, the foot
        CoM at the table's fraction along heel-to-toe and at half the ankle height. Winter's
        foot CoM and radius of gyration refer to ankle–second metatarsal; they are applied to
        heel-to-toe here, a small approximation on a body that barely moves.

        Seat contact: the buttock point under the ischial tuberosities, see
        ``SEAT_CONTACT_FROM_HIP_FRACTION`` and ``SEAT_CONTACT_OFFSET_FRACTION``.
        """
        if not (isinstance(mass_kg, (int, float)) and math.isfinite(mass_kg) and mass_kg > 0.0):
            raise ValueError(f"mass_kg must be a finite number > 0 kg (got {mass_kg!r})")
        if not (isinstance(height_m, (int, float)) and math.isfinite(height_m) and 1.0 <= height_m <= 2.5):
            raise ValueError(f"height_m must be within 1.0-2.5 m (got {height_m!r})")
        if table not in TABLES:
            raise ValueError(f"table must be one of {', '.join(TABLES)} (got {table!r})")

        mass, height = float(mass_kg), float(height_m)
        ankle_height = ANKLE_HEIGHT_FRACTION * height
        if table == "de_leva":
            rows = _de_leva_rows()
            chain = sum(rows[n].length for n in ("shank", "thigh", "trunk", "head"))
            scale = (1.0 - ANKLE_HEIGHT_FRACTION) / chain
            length = {n: rows[n].length * height * scale for n in ("shank", "thigh", "trunk", "head")}
            trunk_row, head_row = rows["trunk"], rows["head"]
            trunk_mass, head_mass = trunk_row.mass * mass, head_row.mass * mass
            arms_mass, arms_inertia = _arms(mass, rows, height, scale)
            # de Leva measures the trunk CoM from CERV and the head CoM from VERT (both
            # downwards); the HAT wants them above the hip.
            parts = [
                (trunk_mass, length["trunk"] * (1.0 - trunk_row.com_from_anatomical_proximal),
                 trunk_mass * (trunk_row.gyration * length["trunk"]) ** 2),
                (head_mass, length["trunk"] + length["head"] * (1.0 - head_row.com_from_anatomical_proximal),
                 head_mass * (head_row.gyration * length["head"]) ** 2),
                (arms_mass, ARMS_ON_TRUNK_FRACTION * length["trunk"], arms_inertia),
            ]
            hat_length = length["trunk"] + length["head"]
        else:
            rows = _winter_rows()
            length = {n: rows[n].length * height for n in ("shank", "thigh", "trunk_head_neck")}
            body = rows["trunk_head_neck"]
            body_mass = body.mass * mass
            arms_mass, arms_inertia = _arms(mass, rows, height, 1.0)
            parts = [
                (body_mass, body.com_from_anatomical_proximal * length["trunk_head_neck"],
                 body_mass * (body.gyration * length["trunk_head_neck"]) ** 2),
                (arms_mass, ARMS_ON_TRUNK_FRACTION * length["trunk_head_neck"], arms_inertia),
            ]
            hat_length = _WINTER_HAT_LENGTH * height

        # The tables measure shank and thigh CoMs from the knee and the hip (anatomically
        # proximal); the chain measures them from the ankle and the knee.
        shank_row, thigh_row = rows["shank"], rows["thigh"]
        shank = _lumped(mass, shank_row, length["shank"],
                        length["shank"] * (1.0 - shank_row.com_from_anatomical_proximal), "shank")
        thigh = _lumped(mass, thigh_row, length["thigh"],
                        length["thigh"] * (1.0 - thigh_row.com_from_anatomical_proximal), "thigh")
        hat = _hat(parts, hat_length)

        foot_row = rows["foot"]
        foot_length = foot_row.length * height
        heel_x = -ANKLE_FROM_HEEL_FRACTION * foot_length
        foot_mass = 2.0 * foot_row.mass * mass
        return cls(
            mass_kg=mass,
            height_m=height,
            table=table,
            foot_mass_kg=foot_mass,
            foot_com_x_m=heel_x + foot_row.com_from_anatomical_proximal * foot_length,
            foot_com_y_m=0.5 * ankle_height,
            ankle_height_m=ankle_height,
            heel_x_m=heel_x,
            toe_x_m=heel_x + foot_length,
            shank=shank,
            thigh=thigh,
            hat=hat,
            seat_contact_from_hip_m=SEAT_CONTACT_FROM_HIP_FRACTION * length["thigh"],
            seat_contact_offset_m=SEAT_CONTACT_OFFSET_FRACTION * height,
            foot_inertia_com_kgm2=foot_mass * (foot_row.gyration * foot_length) ** 2,
        )


def _axis(angle: float) -> np.ndarray:
    """Unit vector of a segment at absolute ``angle`` (rad), chain-proximal to distal (2,)."""
    return np.array([-math.sin(angle), math.cos(angle)])


def seat_contact_point(params: BodyParameters, q: np.ndarray) -> np.ndarray:
    """World position of the buttock–seat contact point, m (2,), for joint angles ``q`` (3,) rad."""
    thigh_angle = q[0] + q[1]
    knee = np.array([0.0, params.ankle_height_m]) + params.shank.length_m * _axis(q[0])
    hip = knee + params.thigh.length_m * _axis(thigh_angle)
    below_thigh = np.array([-math.cos(thigh_angle), -math.sin(thigh_angle)])
    return hip - params.seat_contact_from_hip_m * _axis(thigh_angle) + params.seat_contact_offset_m * below_thigh


def knee_height_m(params: BodyParameters) -> float:
    """Height of the knee joint above the ground when standing, m (ankle height plus shank)."""
    return params.ankle_height_m + params.shank.length_m


#: Range of the seated thigh's slope from horizontal that a foot-placement start accepts, rad:
#: the hip at most this far above the knee (a high seat, sitting on its front edge) ...
MAX_THIGH_DOWN_SLOPE_RAD = 1.1
#: ... or below it (a low seat).
MAX_THIGH_UP_SLOPE_RAD = 0.7
#: Largest seated knee flexion a foot-placement start accepts, rad (about 143 degrees).
MAX_SEATED_KNEE_RAD = 2.5


def seated_posture_from_feet(params: BodyParameters, seat_height_m: float, ankle_behind_knee_m: float,
                             trunk_angle_rad: float = 0.0, seat_depth_m: float | None = None,
                             seat_sphere_radius_m: float = 0.0) -> np.ndarray:
    """Joint angles of the seated start from what a lab measures: seat height and foot placement.

    Parameters
    ----------
    params : BodyParameters
    seat_height_m : float
        Seat surface above the ground, m.
    ankle_behind_knee_m : float
        Horizontal distance of the ankle joint behind the knee joint, m (0: shanks vertical;
        people rise with their feet drawn back, typically 0-15 cm).
    trunk_angle_rad : float
        Absolute HAT angle, rad (0 upright, < 0 leaning forward).
    seat_depth_m : float, optional
        How far the seat reaches ahead of the buttock contact, m. The thigh underside must not
        sink into the seat by more than ``THIGH_SOFT_TISSUE_M`` over that length. Default: the
        subject sits as far forward on the seat as the slope of the thighs needs.
    seat_sphere_radius_m : float
        The buttock as a sphere of this radius, m, whose centre lies that far inside the thigh
        from the contact point (the body's seat contact): its lowest point is put on the seat.
        With a sloping thigh it lies below the contact point; 0: the contact point itself.

    Returns
    -------
    q0 : (3,) rad
        ``(q_ankle, q_knee, q_hip)`` with the feet flat, the ankle ``ankle_behind_knee_m``
        behind the knee and the seat contact point at ``seat_height_m``.

    Raises
    ------
    ValueError
        One line naming the quantity to change and in which direction, when the body cannot
        sit so (the feet cannot reach the floor, the knees would fold beyond
        ``MAX_SEATED_KNEE_RAD``, the thighs would slope beyond their limits).

    Notes
    -----
    The ankle offset fixes the shank angle (``sin q_ankle = −d / l_shank``), which fixes the
    knee; the thigh's absolute angle θ then solves ``y_knee + (l_thigh − s) cos θ − o sin θ
    = seat height`` in closed form (``s``, ``o``: the buttock point's distance from the hip along
    the thigh and its offset below the axis).
    """
    for name, value in (("seat_height_m", seat_height_m), ("ankle_behind_knee_m", ankle_behind_knee_m),
                        ("trunk_angle_rad", trunk_angle_rad)):
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ValueError(f"{name} must be a finite number (got {value!r})")
    if seat_height_m <= 0.0:
        raise ValueError(f"seat_height_m must be > 0 m (got {seat_height_m!r})")
    shank = params.shank.length_m
    largest = 0.9 * shank
    if not -0.5 * shank <= ankle_behind_knee_m <= largest:
        direction = "decrease" if ankle_behind_knee_m > 0 else "increase"
        raise ValueError(f"ankle_behind_knee_m={ankle_behind_knee_m:.3f} m: the feet cannot be placed so far "
                         f"{'behind' if ankle_behind_knee_m > 0 else 'ahead of'} the knees of a "
                         f"{params.height_m:.2f} m subject (shank {shank:.3f} m); {direction} ankle_behind_knee_m "
                         f"(within {-0.5 * shank:.3f} to {largest:.3f} m)")
    q_ankle = -math.asin(ankle_behind_knee_m / shank)
    knee_y = params.ankle_height_m + shank * math.cos(q_ankle)
    along = params.thigh.length_m - params.seat_contact_from_hip_m
    offset = params.seat_contact_offset_m - seat_sphere_radius_m  # to the sphere's centre
    radius, phase = math.hypot(along, offset), math.atan2(offset, along)

    def contact_height(theta: float) -> float:
        return knee_y + along * math.cos(theta) - offset * math.sin(theta) - seat_sphere_radius_m

    theta_high = 0.5 * math.pi - MAX_THIGH_DOWN_SLOPE_RAD  # hip above the knee: highest seat
    theta_low = min(0.5 * math.pi + MAX_THIGH_UP_SLOPE_RAD, MAX_SEATED_KNEE_RAD + q_ankle)
    highest, lowest = contact_height(theta_high), contact_height(theta_low)
    where = (f"for a {params.height_m:.2f} m subject with the ankles {100 * ankle_behind_knee_m:.1f} cm behind "
             f"the knees")
    if seat_height_m > highest:
        raise ValueError(f"seat_height_m={seat_height_m:.3f} m is too high {where} (the feet cannot reach the floor "
                         f"from it): lower seat_height_m to at most {highest:.3f} m")
    if seat_height_m < lowest:
        fix = ("raise seat_height_m to at least "
               f"{lowest:.3f} m or decrease ankle_behind_knee_m (feet further forward)")
        raise ValueError(f"seat_height_m={seat_height_m:.3f} m is too low {where} (the knees would fold beyond "
                         f"{math.degrees(theta_low - q_ankle):.0f} deg): {fix}")
    theta = math.acos(max(-1.0, min(1.0, (seat_height_m + seat_sphere_radius_m - knee_y) / radius))) - phase
    q = np.array([q_ankle, theta - q_ankle, trunk_angle_rad - theta])
    if seat_depth_m is not None:
        if not (math.isfinite(seat_depth_m) and seat_depth_m > 0.0):
            raise ValueError(f"seat_depth_m must be > 0 m (got {seat_depth_m!r})")
        contact = seat_contact_point(params, q)
        try:
            _check_on_seat(params, q, seat_height_m, contact[0] + seat_depth_m)
        except ValueError:
            raise ValueError(f"seat_depth_m={seat_depth_m:.3f} m: the thighs, sloping down to the knees, would sink "
                             f"into the front of this seat; decrease seat_depth_m (sit nearer its edge) or lower "
                             f"seat_height_m") from None
    return q


def seated_posture(params: BodyParameters, seat_height_m: float = 0.45, trunk_angle_rad: float = 0.0,
                   knee_angle_rad: float | None = None, seat_front_x_m: float | None = None) -> np.ndarray:
    """Joint angles of the initial seated posture: feet flat, buttock on the seat.

    Parameters
    ----------
    params : BodyParameters
    seat_height_m : float
        Height of the seat surface above the ground, m.
    trunk_angle_rad : float
        Absolute HAT angle, rad (0 upright, < 0 leaning forward, per ``docs/conventions.md``).
    knee_angle_rad : float, optional
        ``q_knee``, rad. Default: the thighs lie flat (horizontal) on the seat; if the legs
        are too short for that, the shanks are vertical and the thighs slope down to the knees.
    seat_front_x_m : float, optional
        x of the seat's front edge, m. The thigh underside must not sink into the seat by
        more than ``THIGH_SOFT_TISSUE_M`` between the hip and this edge; by default the seat
        reaches ``SEAT_DEPTH_FRACTION`` of the way from the buttock contact to the knee.

    Returns
    -------
    q0 : (3,) rad
        ``(q_ankle, q_knee, q_hip)`` with the seat contact point at ``seat_height_m``.

    Raises
    ------
    ValueError
        When the feet cannot reach the ground from that seat with that knee angle, when the
        thigh would sink into the seat, or when the contact point is off the seat.
    """
    if not (math.isfinite(seat_height_m) and seat_height_m > 0.0):
        raise ValueError(f"seat_height_m must be > 0 m (got {seat_height_m!r})")
    shank, thigh = params.shank.length_m, params.thigh.length_m
    if knee_angle_rad is None:
        # Thigh horizontal (absolute angle +pi/2): the contact point is straight below the
        # thigh axis, so the knee is at seat height + offset.
        knee_y = seat_height_m + params.seat_contact_offset_m
        cos_ankle = (knee_y - params.ankle_height_m) / shank
        if cos_ankle < -1e-12:
            raise ValueError(f"seat_height_m={seat_height_m:.3f} m: the seat is below the knees of a subject "
                             f"sitting with the thighs flat")
        if cos_ankle <= 1.0:
            q_ankle = -math.acos(cos_ankle)  # knee ahead of the ankle
            q_knee = 0.5 * math.pi - q_ankle
        else:
            # The legs are too short for flat thighs: shanks vertical, thighs sloping down to
            # the knees, the buttock on the seat.
            q_ankle = 0.0
            q_knee = _root(lambda k: seat_contact_point(params, np.array([0.0, k, 0.0]))[1] - seat_height_m,
                           0.5 * math.pi - 1.2, 0.5 * math.pi, "seat_height_m", seat_height_m)
    else:
        try:
            return _seated_at_knee(params, seat_height_m, trunk_angle_rad, float(knee_angle_rad), seat_front_x_m)
        except ValueError as error:
            span = _valid_knee_angles(params, seat_height_m, seat_front_x_m)
            if span is None:
                hint = "no knee angle seats this subject on this seat: change seat_height_m"
            else:
                direction = "smaller" if knee_angle_rad > span[1] else "larger"
                hint = f"choose a {direction} knee_angle_rad (this seat takes {span[0]:.2f}-{span[1]:.2f} rad)"
            raise ValueError(f"{str(error).split('; choose')[0]}; {hint}") from None
    q = np.array([q_ankle, q_knee, trunk_angle_rad - q_ankle - q_knee])
    try:
        _check_on_seat(params, q, seat_height_m, seat_front_x_m)
    except ValueError as error:
        raise ValueError(f"seat_height_m={seat_height_m:.3f} m: too high for this subject's legs ({error})") from None
    return q


def _seated_at_knee(params: BodyParameters, seat_height_m: float, trunk_angle_rad: float, q_knee: float,
                    seat_front_x_m: float | None) -> np.ndarray:
    """:func:`seated_posture` at a given ``q_knee`` (rad): the ankle angle that puts the buttock on the seat."""
    from scipy.optimize import brentq

    def height_error(q_ankle: float) -> float:
        return seat_contact_point(params, np.array([q_ankle, q_knee, 0.0]))[1] - seat_height_m

    grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 721)
    errors = np.array([height_error(a) for a in grid])
    brackets = np.nonzero(np.sign(errors[:-1]) != np.sign(errors[1:]))[0]
    if brackets.size == 0:
        raise ValueError(f"knee_angle_rad={q_knee:.3f} rad: the feet cannot reach the ground from a "
                         f"{seat_height_m:.3f} m seat (contact height spans {errors.min() + seat_height_m:.3f}"
                         f"-{errors.max() + seat_height_m:.3f} m)")
    roots = [brentq(height_error, grid[i], grid[i + 1], xtol=1e-14) for i in brackets]
    # Of several roots, the one with the thigh closest to horizontal is the seated one.
    q_ankle = min(roots, key=lambda a: abs(a + q_knee - 0.5 * math.pi))
    q = np.array([q_ankle, q_knee, trunk_angle_rad - q_ankle - q_knee])
    _check_on_seat(params, q, seat_height_m, seat_front_x_m)
    return q


def _valid_knee_angles(params: BodyParameters, seat_height_m: float, seat_front_x_m: float | None) -> tuple[float, float] | None:
    """The range of ``knee_angle_rad`` (rad) that seats this subject on this seat, or None."""
    valid = []
    for knee in np.linspace(0.8, 2.8, 81):
        try:
            _seated_at_knee(params, seat_height_m, 0.0, float(knee), seat_front_x_m)
        except ValueError:
            continue
        valid.append(float(knee))
    return (min(valid), max(valid)) if valid else None


def _root(function, low: float, high: float, name: str, value: float) -> float:
    """Root of ``function`` bracketed in [low, high] (rad), or a ValueError naming ``name``."""
    from scipy.optimize import brentq

    if np.sign(function(low)) == np.sign(function(high)):
        raise ValueError(f"{name}={value:.3f}: the feet cannot reach the ground from this seat")
    return brentq(function, low, high, xtol=1e-14)


#: Soft tissue under the thigh that may be compressed by the seat, m.
THIGH_SOFT_TISSUE_M = 0.03
#: Default seat depth ahead of the buttock contact, as a fraction of the way to the knee.
SEAT_DEPTH_FRACTION = 0.5


def _check_on_seat(params: BodyParameters, q: np.ndarray, seat_height_m: float, seat_front_x_m: float | None) -> None:
    """Raise ValueError if the thigh underside dips into the seat or the contact is off it."""
    thigh_angle = q[0] + q[1]
    contact = seat_contact_point(params, q)
    toward_knee = -_axis(thigh_angle)
    if seat_front_x_m is not None and contact[0] > seat_front_x_m:
        raise ValueError(f"seat_front_x_m={seat_front_x_m:.3f} m: the seat contact point (x={contact[0]:.3f} m) "
                         f"is in front of the seat's edge")
    # The underside is a straight line from below the hip to below the knee; being linear it
    # is lowest at one of its ends over the seat.
    forward_end = SEAT_DEPTH_FRACTION * (params.thigh.length_m - params.seat_contact_from_hip_m)
    if seat_front_x_m is not None and toward_knee[0] > 1e-12:
        forward_end = max(0.0, (seat_front_x_m - contact[0]) / toward_knee[0])
        forward_end = min(forward_end, params.thigh.length_m - params.seat_contact_from_hip_m)
    for s in (-params.seat_contact_from_hip_m, forward_end):
        depth = seat_height_m - (contact[1] + s * toward_knee[1])
        if depth > THIGH_SOFT_TISSUE_M:
            raise ValueError(f"knee_angle_rad={q[1]:.3f} rad: the thigh sinks {1000 * depth:.0f} mm into the seat; "
                             f"choose another knee angle or give seat_front_x_m")
