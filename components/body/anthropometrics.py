"""Body parameters from total mass and height: the single source for every model of the body.

The Exudyn plant, the CasADi model of the controller, the motion analysis and the tests all read
the same immutable :class:`BodyParameters`. Geometry follows ``docs/conventions.md``.
"""

from __future__ import annotations

from dataclasses import dataclass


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
        Distance of the CoM from the proximal joint, along the segment axis.
    inertia_com_kgm2 : float
        Moment of inertia about the z axis through the CoM, both sides summed.
    """

    name: str
    mass_kg: float
    length_m: float
    com_from_proximal_m: float
    inertia_com_kgm2: float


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

    @property
    def segments(self) -> tuple[Segment, Segment, Segment]:
        """The moving segments from the ankle up: shank, thigh, HAT."""
        return (self.shank, self.thigh, self.hat)

    @classmethod
    def from_subject(cls, mass_kg: float, height_m: float, table: str = "de_leva") -> BodyParameters:
        """Scale a published anthropometric table to a subject of ``mass_kg`` and ``height_m``."""
        raise NotImplementedError
