"""Full-body parameters: a free-floating tree of 17 segments and 36 actuated DOF, from tables.

The tree, in its neutral pose (standing, arms hanging, palms forward), every segment frame
x anterior, y up (distal to proximal), z to the subject's right::

    pelvis (6 virtual DOF: tx, ty, tz, then tilt Z, list X, rotation Y; like OpenSim's)
    ├── femur_r/l   hip 3 (flexion Z, adduction X, rotation Y)
    │   └── tibia   knee 1 (flexion, about −z)
    │       └── foot   ankle 1 (dorsiflexion Z), subtalar 1 (X)       6 per leg
    ├── torso       lumbar 3 (extension Z, bending X, rotation Y)
    │   ├── head    neck 3
    │   └── clavicle_r/l   sterno-clavicular 2 (protraction Y, elevation X)
    │       └── humerus   shoulder 3 (flexion Z, adduction X, rotation Y)
    │           └── forearm   elbow 1 (flexion Z), pronation 1 (Y)
    │               └── hand   wrist 2 (flexion Z, deviation X)       9 per arm

12 + 3 + 3 + 18 = 36 actuated DOF, as the paper's HuMAnS model. Left-side X and Y axes are
reversed so that a positive angle means the same movement on both sides. The virtual DOF are
three translations and three rotations rather than a quaternion, so that the coordinates are
a plain vector with box limits and match OpenSim's ``pelvis_*`` coordinates.

Tables
------
de Leva P. (1996), J. Biomech. 29(9):1223-1230, Table 4, males, reference stature 1741 mm:
mass fraction, length, CoM from the origin landmark and the three radii of gyration about the
CoM (sagittal, transverse, longitudinal), all in % ::

    segment          landmarks    mass    length mm  CoM     r_sag  r_trans  r_long
    head+neck        VERT-CERV    6.94    242.9      59.76   36.2   37.6     31.2
    upper trunk      CERV-XYPH   15.96    242.1      50.66   50.5   32.0     46.5
    middle trunk     XYPH-OMPH   16.33    215.5      45.02   48.2   38.3     46.8
    lower trunk      OMPH-MIDH   11.17    145.7      61.15   61.5   55.1     58.7
    upper arm        SJC-EJC      2.71    281.7      57.72   28.5   26.9     15.8
    forearm          EJC-WJC      1.62    268.9      45.74   27.6   26.5     12.1
    hand             WJC-MET3     0.61     86.2      79.00   62.8   51.3     40.1
    thigh            HJC-KJC     14.16    422.2      40.95   32.9   32.9     14.9
    shank            KJC-LMAL     4.33    434.0      44.59   25.5   24.9     10.3
    foot             HEEL-TTIP    1.37    258.1      44.15   25.7   24.5     12.4

The radius of gyration named "sagittal" is taken about the medio-lateral axis (rotation in
the sagittal plane), as :mod:`components.body.anthropometrics` does for the 3-R model, the
transverse one about the antero-posterior axis and the longitudinal one about the segment's
long axis (for the foot: the heel-toe axis). The torso is the upper and middle trunk joined
rigidly (parallel axes), the pelvis the lower trunk; the clavicles carry no mass.

Widths that de Leva does not give (hip joint centres apart, shoulder joint centres apart,
joint offsets from the trunk's axis) are fractions of the stature of the same reference
subject, chosen from typical adult anatomy; measured marker distances rescale each segment
(:func:`FullBodyParameters.from_subject`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

#: de Leva's reference stature, m.
REFERENCE_STATURE_M = 1.741
_MM = 1.0 / 1741.0  # de Leva millimetres to a fraction of stature

# (mass %, length mm, CoM % from the first landmark, r_sag %, r_trans %, r_long %)
DE_LEVA_3D = {
    "head": (6.94, 242.9, 59.76, 36.2, 37.6, 31.2),
    "upper_trunk": (15.96, 242.1, 50.66, 50.5, 32.0, 46.5),
    "middle_trunk": (16.33, 215.5, 45.02, 48.2, 38.3, 46.8),
    "lower_trunk": (11.17, 145.7, 61.15, 61.5, 55.1, 58.7),
    "upper_arm": (2.71, 281.7, 57.72, 28.5, 26.9, 15.8),
    "forearm": (1.62, 268.9, 45.74, 27.6, 26.5, 12.1),
    "hand": (0.61, 86.2, 79.00, 62.8, 51.3, 40.1),
    "thigh": (14.16, 422.2, 40.95, 32.9, 32.9, 14.9),
    "shank": (4.33, 434.0, 44.59, 25.5, 24.9, 10.3),
    "foot": (1.37, 258.1, 44.15, 25.7, 24.5, 12.4),
}

# Geometry that de Leva does not give, fractions of stature (reference subject).
HIP_WIDTH_FRACTION = 0.154 / 1.741            # hip joint centre to hip joint centre
LUMBAR_BEHIND_HIP_FRACTION = 0.044 / 1.741    # lumbar joint behind the hip centres
NECK_BEHIND_LUMBAR_FRACTION = 0.03 / 1.741    # cervical joint behind the lumbar joint
STERNOCLAVICULAR_FRACTION = (0.03 / 1.741, 0.385 / 0.4576, 0.025 / 1.741)  # x/H, y/torso, z/H
SHOULDER_FROM_STERNOCLAVICULAR_FRACTION = (-0.027 / 1.741, -0.013 / 1.741, 0.145 / 1.741)
ANKLE_HEIGHT_FRACTION = 0.039                 # Winter's Fig. 4.1, as the 3-R model
ANKLE_FROM_HEEL_FRACTION = 0.25               # of the foot length, as the 3-R model

#: Segment scale groups: which measured proportion rescales which segment.
SCALE_GROUPS = ("pelvis", "torso", "thigh_r", "thigh_l", "shank_r", "shank_l", "foot_r", "foot_l",
                "upper_arm_r", "upper_arm_l", "forearm_r", "forearm_l")


@dataclass(frozen=True)
class Joint:
    """One DOF: its name, unit axis in the parent-side frame and limits (rad or m)."""

    name: str
    axis: tuple[float, float, float]
    lower: float
    upper: float
    prismatic: bool = False


@dataclass(frozen=True)
class SegmentSpec:
    """A rigid segment of the tree.

    Attributes
    ----------
    name, parent : str
        ``parent`` is ``""`` for the root (pelvis).
    origin_m : (3,) m
        Joint centre in the parent segment's frame (neutral pose: frames parallel).
    joints : tuple of Joint
        Applied in order (intrinsic), between the parent and this segment.
    mass_kg : float
    com_m : (3,) m
        CoM in the segment frame.
    inertia_kgm2 : (3,) kg.m2
        Principal moments about the CoM along the segment's x, y, z.
    scale_group : str
        Which entry of ``FullBodyParameters.scales`` sized it.
    """

    name: str
    parent: str
    origin_m: tuple[float, float, float]
    joints: tuple[Joint, ...]
    mass_kg: float
    com_m: tuple[float, float, float]
    inertia_kgm2: tuple[float, float, float]
    scale_group: str


def _deg(lo: float, hi: float) -> tuple[float, float]:
    return math.radians(lo), math.radians(hi)


def _rot(name: str, axis, limits_deg) -> Joint:
    return Joint(name, tuple(float(a) for a in axis), *_deg(*limits_deg))


def _table(segment: str, mass_kg: float, length_m: float) -> tuple[float, float, tuple[float, float, float]]:
    """Mass, CoM distance from the first landmark and (I_ap, I_long, I_ml) of a de Leva segment."""
    m_pct, _, com_pct, r_sag, r_trans, r_long = DE_LEVA_3D[segment]
    m = m_pct / 100.0 * mass_kg
    inertia = (m * (r_trans / 100 * length_m) ** 2, m * (r_long / 100 * length_m) ** 2,
               m * (r_sag / 100 * length_m) ** 2)
    return m, com_pct / 100.0 * length_m, inertia


def _join(parts: list[tuple[float, np.ndarray, np.ndarray]]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, CoM and principal-axis inertia of rigidly joined parts with parallel axes."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    inertia = np.zeros(3)
    for m, c, i in parts:
        d = c - com
        inertia += i + m * (d @ d - d**2)  # parallel axes: I + m (|d|² − d_k²) on the diagonal
    return mass, com, inertia


@dataclass(frozen=True)
class FullBodyParameters:
    """Immutable parameters of the full-body tree, the single source for its models.

    Attributes
    ----------
    mass_kg, height_m : float
        Subject mass and stature (the stature sizes what no measurement gives).
    scales : dict of str to float
        Per scale group (``SCALE_GROUPS``): measured length over the table's length.
    segments : tuple of SegmentSpec
        Root first, parents before children.
    gravity_m_s2 : float
    """

    mass_kg: float
    height_m: float
    scales: dict = field(compare=False)
    segments: tuple[SegmentSpec, ...]
    gravity_m_s2: float = 9.81

    @property
    def joints(self) -> tuple[Joint, ...]:
        """All DOF in tree order: the 6 virtual ones first."""
        return tuple(j for s in self.segments for j in s.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def n_dof(self) -> int:
        return len(self.joints)

    def segment(self, name: str) -> SegmentSpec:
        return next(s for s in self.segments if s.name == name)

    @property
    def total_mass_kg(self) -> float:
        return sum(s.mass_kg for s in self.segments)

    @classmethod
    def from_subject(cls, mass_kg: float, height_m: float, scales: dict[str, float] | None = None,
                     gravity_m_s2: float = 9.81) -> "FullBodyParameters":
        """Tables for ``mass_kg`` and ``height_m``, segments rescaled by measured ``scales``.

        Parameters
        ----------
        mass_kg, height_m : float
        scales : dict, optional
            Scale group to (measured / table) length ratio, e.g. from
            :func:`components.fullbody.calibration.measure_scales`; missing groups are 1.
        """
        if not (20.0 <= mass_kg <= 300.0):
            raise ValueError(f"mass {mass_kg} kg is outside 20-300 kg")
        if not (1.0 <= height_m <= 2.5):
            raise ValueError(f"height {height_m} m is outside 1.0-2.5 m")
        s = {g: 1.0 for g in SCALE_GROUPS}
        for key, value in (scales or {}).items():
            if key not in s:
                raise ValueError(f"unknown scale group {key!r} (expected one of {', '.join(SCALE_GROUPS)})")
            if not (0.5 <= value <= 2.0):
                raise ValueError(f"scale of {key} = {value:.3g} is outside 0.5-2 (marker map or units wrong?)")
            s[key] = float(value)
        return cls(mass_kg, height_m, s, _build_segments(mass_kg, height_m, s), gravity_m_s2)

    def with_gravity(self, gravity_m_s2: float) -> "FullBodyParameters":
        return replace(self, gravity_m_s2=gravity_m_s2)


def _build_segments(mass: float, height: float, s: dict[str, float]) -> tuple[SegmentSpec, ...]:
    H = height
    length = {name: row[1] * _MM * H for name, row in DE_LEVA_3D.items()}
    pelvis_h = length["lower_trunk"] * s["pelvis"]
    torso_len = (length["upper_trunk"] + length["middle_trunk"]) * s["torso"]
    hip_half = 0.5 * HIP_WIDTH_FRACTION * H * s["pelvis"]
    lumbar_x = -LUMBAR_BEHIND_HIP_FRACTION * H * s["pelvis"]
    out: list[SegmentSpec] = []

    # Pelvis (lower trunk): CoM on the line hip centres -> lumbar joint.
    m, c, inertia = _table("lower_trunk", mass, pelvis_h)
    frac = 1.0 - c / pelvis_h  # de Leva measures from OMPH (the lumbar joint here)
    virtual = (Joint("pelvis_tx", (1, 0, 0), -np.inf, np.inf, True), Joint("pelvis_ty", (0, 1, 0), -np.inf, np.inf, True),
               Joint("pelvis_tz", (0, 0, 1), -np.inf, np.inf, True), _rot("pelvis_tilt", (0, 0, 1), (-180, 180)),
               _rot("pelvis_list", (1, 0, 0), (-80, 80)), _rot("pelvis_rotation", (0, 1, 0), (-360, 360)))
    out.append(SegmentSpec("pelvis", "", (0.0, 0.0, 0.0), virtual, m, (frac * lumbar_x, frac * pelvis_h, 0.0), inertia,
                           "pelvis"))

    # Torso: upper and middle trunk joined, from the lumbar joint (OMPH) up to CERV.
    upt = _table("upper_trunk", mass, length["upper_trunk"] * s["torso"])
    mpt = _table("middle_trunk", mass, length["middle_trunk"] * s["torso"])
    neck_x = -NECK_BEHIND_LUMBAR_FRACTION * H * s["torso"]

    def on_axis(y):  # a point at height y on the line lumbar joint -> CERV
        return np.array([neck_x * y / torso_len, y, 0.0])
    m_t, c_t, i_t = _join([(upt[0], on_axis(torso_len - upt[1]), np.array(upt[2])),
                           (mpt[0], on_axis(torso_len - length["upper_trunk"] * s["torso"] - mpt[1]), np.array(mpt[2]))])
    lumbar = (_rot("lumbar_extension", (0, 0, 1), (-90, 45)), _rot("lumbar_bending", (1, 0, 0), (-45, 45)),
              _rot("lumbar_rotation", (0, 1, 0), (-60, 60)))
    out.append(SegmentSpec("torso", "pelvis", (lumbar_x, pelvis_h, 0.0), lumbar, m_t, tuple(c_t), tuple(i_t), "torso"))

    # Head and neck: from CERV up to the vertex; de Leva measures the CoM from the vertex.
    head_len = length["head"] * s["torso"]
    m, c, inertia = _table("head", mass, head_len)
    neck = (_rot("neck_extension", (0, 0, 1), (-60, 60)), _rot("neck_bending", (1, 0, 0), (-45, 45)),
            _rot("neck_rotation", (0, 1, 0), (-70, 70)))
    out.append(SegmentSpec("head", "torso", (neck_x, torso_len, 0.0), neck, m, (0.0, head_len - c, 0.0), inertia, "torso"))

    for side, sign in (("r", 1.0), ("l", -1.0)):
        # Left side: X and Y axes reversed, so that positive angles are the same movement.
        ax, ay = (sign, 0, 0), (0, sign, 0)
        thigh = length["thigh"] * s[f"thigh_{side}"]
        m, c, inertia = _table("thigh", mass, thigh)
        hip = (_rot(f"hip_flexion_{side}", (0, 0, 1), (-30, 140)), _rot(f"hip_adduction_{side}", ax, (-50, 30)),
               _rot(f"hip_rotation_{side}", ay, (-45, 45)))
        out.append(SegmentSpec(f"femur_{side}", "pelvis", (0.0, 0.0, sign * hip_half), hip, m, (0.0, -c, 0.0), inertia,
                               f"thigh_{side}"))
        shank = length["shank"] * s[f"shank_{side}"]
        m, c, inertia = _table("shank", mass, shank)
        knee = (_rot(f"knee_angle_{side}", (0, 0, -1), (-10, 150)),)
        out.append(SegmentSpec(f"tibia_{side}", f"femur_{side}", (0.0, -thigh, 0.0), knee, m, (0.0, -c, 0.0), inertia,
                               f"shank_{side}"))
        foot = length["foot"] * s[f"foot_{side}"]
        m, c, (i_ap, i_long, i_ml) = _table("foot", mass, foot)
        ankle_h = ANKLE_HEIGHT_FRACTION * H * s[f"shank_{side}"]
        heel_x = -ANKLE_FROM_HEEL_FRACTION * foot
        ankle = (_rot(f"ankle_angle_{side}", (0, 0, 1), (-50, 50)), _rot(f"subtalar_angle_{side}", ax, (-35, 35)))
        # The foot's long axis is x (heel to toe): its longitudinal radius is about x.
        out.append(SegmentSpec(f"foot_{side}", f"tibia_{side}", (0.0, -shank, 0.0), ankle, m,
                               (heel_x + c, -0.5 * ankle_h, 0.0), (i_long, i_ap, i_ml), f"foot_{side}"))

        sc = STERNOCLAVICULAR_FRACTION
        gh = SHOULDER_FROM_STERNOCLAVICULAR_FRACTION
        st = s["torso"]
        clav = (_rot(f"sc_protraction_{side}", ay, (-30, 30)), _rot(f"sc_elevation_{side}", (-sign, 0, 0), (-15, 45)))
        out.append(SegmentSpec(f"clavicle_{side}", "torso", (sc[0] * H * st, sc[1] * torso_len, sign * sc[2] * H * st),
                               clav, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "torso"))
        upper = length["upper_arm"] * s[f"upper_arm_{side}"]
        m, c, inertia = _table("upper_arm", mass, upper)
        shoulder = (_rot(f"arm_flex_{side}", (0, 0, 1), (-60, 180)), _rot(f"arm_add_{side}", ax, (-180, 45)),
                    _rot(f"arm_rot_{side}", ay, (-90, 90)))
        out.append(SegmentSpec(f"humerus_{side}", f"clavicle_{side}", (gh[0] * H * st, gh[1] * H * st, sign * gh[2] * H * st),
                               shoulder, m, (0.0, -c, 0.0), inertia, f"upper_arm_{side}"))
        fore = length["forearm"] * s[f"forearm_{side}"]
        m, c, inertia = _table("forearm", mass, fore)
        elbow = (_rot(f"elbow_flex_{side}", (0, 0, 1), (-5, 150)), _rot(f"pro_sup_{side}", ay, (-20, 180)))
        out.append(SegmentSpec(f"forearm_{side}", f"humerus_{side}", (0.0, -upper, 0.0), elbow, m, (0.0, -c, 0.0), inertia,
                               f"forearm_{side}"))
        hand = length["hand"] * s[f"forearm_{side}"]
        m, c, inertia = _table("hand", mass, hand)
        wrist = (_rot(f"wrist_flex_{side}", (0, 0, 1), (-80, 80)), _rot(f"wrist_dev_{side}", ax, (-30, 40)))
        out.append(SegmentSpec(f"hand_{side}", f"forearm_{side}", (0.0, -fore, 0.0), wrist, m, (0.0, -c, 0.0), inertia,
                               f"forearm_{side}"))
    return tuple(out)
