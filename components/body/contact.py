"""The body's contact and joint-limit settings: the one home of their defaults.

:class:`ContactSettings` is what the Exudyn model (:mod:`components.body.exudyn_model`) is
built with; the body's parameters (:mod:`components.body.ports`) take their defaults from it
and the plant (:mod:`components.body.plant`) fills it from them by field name. Kept apart from
the Exudyn model so that the port list loads without Exudyn.
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class ContactSettings:
    """Physical settings of contacts and joint limits (the tunable parameters of the body).

    Attributes
    ----------
    seat_height_m : float
        Seat surface above the ground, m.
    seat_contact : bool
        False removes the chair (standing studies).
    friction_coefficient : float
        Coulomb coefficient of the buttock–seat contact.
    seat_stiffness_n_m : float
        Normal penalty stiffness of the seat contact (buttock soft tissue on a firm seat), N/m.
    seat_restitution : float
        Coefficient of restitution of the seat contact (Hunt–Crossley damping), in (0, 1].
    ground_friction_coefficient : float
        Coulomb coefficient of heel and toe on the ground (``contact`` feet only).
    ground_stiffness_n_m, ground_restitution : float
        Per heel or toe point (``contact`` feet only), N/m and 1.
    impact_velocity_m_s : float
        Reference (minimum) impact velocity of the Hunt–Crossley damping, m/s. The damping
        force is proportional to the penetration, so it vanishes as a contact opens; it would
        pull only if a contact separated faster than
        ``impact_velocity_m_s / (1.5 (1 - restitution))`` (0.48 m/s by default).
    friction_velocity_m_s : float
        Seat: slip velocity below which friction is proportional to velocity (regularisation),
        m/s. Below the friction cone the buttock creeps at most at this speed.
    ground_friction_velocity_m_s : float
        The same for heel and toe. Larger than the seat's: the foot is light, and a steeper
        friction law on it would need a much smaller explicit step.
    joint_limits : bool
        False removes the hyper-extension stops.
    knee_min_rad, hip_max_rad : float
        Hyper-extension limits: ``q_knee >= knee_min_rad``, ``q_hip <= hip_max_rad``.
    knee_max_rad, hip_min_rad, ankle_min_rad, ankle_max_rad : float
        The other ends of the ranges, far from any rise (knee flexion 149°, hip flexion 149°:
        the trunk on the thighs, ankle dorsiflexion 46° and plantarflexion 52°): a weak or
        falling body folds onto them instead of through itself.
    limit_stiffness_nm_rad, limit_damping_nms_rad : float
        One-sided spring and damper beyond a limit.
    seat_sphere_radius_m, foot_sphere_radius_m : float
        Radii of the contact spheres (buttock, heel and toe), m; in the initial posture a
        sphere touches its plane at the body's contact point. A contact is lost if the
        penetration ever reaches the radius (the sphere centre would cross the plane), so
        the radii are kept well above the static compressions.
    seat_stop_depth_m, foot_stop_depth_m : float
        Thickness of the compliant layer (buttock soft tissue, heel and toe pads), m: beyond
        this penetration a hard stop engages, a concentric sphere smaller by this depth with
        the stiffness below (bone on the seat or the floor). Zero force until then, so a run
        that never compresses the layer that far is unchanged by it.
    seat_stop_stiffness_n_m, foot_stop_stiffness_n_m : float
        Stiffness of the hard stops, N/m: a fall onto the chair or the feet is held within
        the sphere radius, so sitting back hard is an outcome and not a contact failure. The
        seat's is sized for the worst a controller can do with ideal actuators, not for a limp
        fall alone: a PD at 80 ms of latency and a 20 ms period (joint speeds of 26 rad/s,
        torques at their 4 N·m/kg bounds) throws the body back onto the chair through
        3e6 N/m; 1e7 holds it (158 kN on the stop). Not stiffer: at 3e7 N/m the explicit
        integrator fails in another such run (the PD at 80 ms and 20 ms of the latency sweep).
    stop_restitution : float
        Hunt–Crossley restitution of the stops, in (0, 1]: the compliant layer in front of
        them already dissipates; a stiff stop with much damping would need a far smaller
        explicit step (its damping rate grows with stiffness times penetration).
    """

    seat_height_m: float = 0.45
    seat_contact: bool = True
    friction_coefficient: float = 0.6
    seat_stiffness_n_m: float = 1.0e5
    seat_restitution: float = 0.3
    ground_friction_coefficient: float = 0.8
    ground_stiffness_n_m: float = 2.0e5
    ground_restitution: float = 0.3
    impact_velocity_m_s: float = 0.5
    friction_velocity_m_s: float = 0.01
    ground_friction_velocity_m_s: float = 0.05
    joint_limits: bool = True
    knee_min_rad: float = 0.0
    hip_max_rad: float = 0.35
    knee_max_rad: float = 2.6
    hip_min_rad: float = -2.6
    ankle_min_rad: float = -0.8
    ankle_max_rad: float = 0.9
    limit_stiffness_nm_rad: float = 5.0e3
    limit_damping_nms_rad: float = 100.0
    seat_sphere_radius_m: float = 0.05
    foot_sphere_radius_m: float = 0.03
    seat_stop_depth_m: float = 0.02
    seat_stop_stiffness_n_m: float = 1.0e7
    foot_stop_depth_m: float = 0.01
    foot_stop_stiffness_n_m: float = 5.0e6
    stop_restitution: float = 0.9


#: The defaults, as one instance.
DEFAULT_CONTACT = ContactSettings()


def contact_settings(values) -> ContactSettings:
    """The settings named in ``values`` (a mapping with at least every field that is a body parameter)."""
    return ContactSettings(**{f.name: values[f.name] for f in fields(ContactSettings) if f.name in values})
