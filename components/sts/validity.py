"""Physical validity of a recorded rise: what a real body on a real chair could not have done.

Each check is a small function of the recorded signals returning a :class:`Finding`; the
checks are listed in :data:`CHECKS`. A finding that ``invalidates`` makes the run's outcome
``invalid`` (never a success in a sweep); the others are reported beside it. To add a check
(e.g. on the activation of the body's torque generators), read the signal into
:class:`~components.sts.signals.Rise` (optional field, None when not recorded), write a
function ``(rise, setting) -> Finding | None`` (None when the signals it needs were not
recorded) and append it to :data:`CHECKS`.

The checks, on every sample (seated too):

- ``feet_pull_floor``: the ground's vertical force on welded feet is negative (the floor
  would have to pull);
- ``cop_outside_foot``: the feet's centre of pressure ``M_O / F_y`` lies behind the heel or
  ahead of the toe (the foot would tip);
- ``feet_friction``, ``seat_friction``: the contact force leaves its Coulomb cone (the foot or
  the buttock would slide);
- ``joint_range``: a joint beyond the human range of :data:`JOINT_RANGES_RAD`;
- ``torque_at_limit_s``: time during which some joint torque request saturates the body's
  torque generator (its ``torque_margin_*`` outputs ≤ 0), or, without them, sits at the
  controller's limit (reported, not invalidating: a saturated actuator is legitimate behaviour).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from .signals import Rise

#: Slack of the checks, relative to the quantity checked: rounding, not physics.
FORCE_TOLERANCE_BW = 1e-6
COP_TOLERANCE_M = 1e-6
CONE_TOLERANCE = 1e-6
#: Torque counts as at its limit within this fraction of it.
SATURATION_FRACTION = 0.999
#: Below this vertical load (fraction of body weight) a contact's CoP and cone are not checked.
MIN_LOAD_BW = 0.02

#: Human joint ranges (rad) in this model's angles (docs/conventions.md): ankle dorsiflexion
#: (q_ankle < 0) up to 40° weight-bearing and plantarflexion 50°; knee from 5° of
#: hyperextension to 150° of flexion; hip (HAT against the thigh, trunk flexion included) from
#: 135° of flexion to 30° of extension (normal ranges of motion, Soucie et al. 2011;
#: weight-bearing dorsiflexion, Bennell et al. 1998).
JOINT_RANGES_RAD = {
    "ankle": (math.radians(-40.0), math.radians(50.0)),
    "knee": (math.radians(-5.0), math.radians(150.0)),
    "hip": (math.radians(-135.0), math.radians(30.0)),
}


@dataclass(frozen=True)
class Finding:
    """One check of one run.

    Attributes
    ----------
    name : str
    value : float
        The checked quantity at its worst (unit ``unit``).
    unit : str
    violated : bool
    invalidates : bool
        A violation makes the run physically invalid.
    first_s : float or None
        First time of the violation.
    text : str
        What was checked, and what happened, in one phrase.
    """

    name: str
    value: float
    unit: str
    violated: bool
    invalidates: bool
    first_s: float | None
    text: str


@dataclass(frozen=True)
class Setting:
    """What the checks need beyond the signals: the body's resolved contact and joint settings.

    ``torque_limits`` (3,) N·m of the controller, or None when unknown.
    """

    foot_model: str = "welded"
    ground_friction: float = 0.8
    seat_friction: float = 0.6
    torque_limits: tuple[float, float, float] | None = None

    @classmethod
    def from_parameters(cls, body_parameters: Mapping[str, float], foot_model: str = "welded",
                        torque_limits=None) -> Setting:
        return cls(foot_model, float(body_parameters["ground_friction_coefficient"]),
                   float(body_parameters["friction_coefficient"]),
                   None if torque_limits is None else tuple(float(v) for v in torque_limits))


def _first(time: np.ndarray, mask: np.ndarray) -> float | None:
    return float(time[np.argmax(mask)]) if mask.any() else None


def feet_pull_floor(rise: Rise, setting: Setting) -> Finding | None:
    fy = rise.ground[:, 1] / rise.weight_n
    bad = fy < -FORCE_TOLERANCE_BW
    return Finding("feet_pull_floor", float(fy.min()), "BW", bool(bad.any()), True, _first(rise.time, bad),
                   "lowest vertical ground force on the feet (negative: the floor pulls)")


def cop_outside_foot(rise: Rise, setting: Setting) -> Finding | None:
    fy = rise.ground[:, 1]
    loaded = fy > MIN_LOAD_BW * rise.weight_n
    cop = np.divide(rise.ground[:, 2], fy, out=np.zeros_like(fy), where=loaded)
    slid = 0.0 if rise.foot_x is None else rise.foot_x
    outside = np.where(loaded, np.maximum(rise.params.heel_x_m + slid - cop, cop - rise.params.toe_x_m - slid), -np.inf)
    worst = float(outside.max()) if loaded.any() else float("nan")
    bad = outside > COP_TOLERANCE_M
    return Finding("cop_outside_foot", worst, "m", bool(bad.any()), True, _first(rise.time, bad),
                   "largest distance of the feet's CoP outside heel–toe (negative: inside), seated included")


def _cone(name: str, time, tangential, normal, mu, weight, what) -> Finding:
    loaded = normal > MIN_LOAD_BW * weight
    ratio = np.divide(np.abs(tangential), normal, out=np.zeros_like(normal), where=loaded)
    bad = ratio > mu * (1.0 + CONE_TOLERANCE)
    return Finding(name, float(ratio.max(initial=0.0)), "1", bool(bad.any()), True, _first(time, bad),
                   f"largest tangential/normal force ratio {what} (Coulomb coefficient {mu:g})")


def feet_friction(rise: Rise, setting: Setting) -> Finding | None:
    return _cone("feet_friction", rise.time, rise.ground[:, 0], rise.ground[:, 1], setting.ground_friction,
                 rise.weight_n, "at the feet")


def seat_friction(rise: Rise, setting: Setting) -> Finding | None:
    if rise.chair_normal is None:
        return None
    return _cone("seat_friction", rise.time, rise.chair_tangential, rise.chair_normal, setting.seat_friction,
                 rise.weight_n, "at the seat")


def joint_range(rise: Rise, setting: Setting) -> Finding | None:
    worst, first, names = 0.0, None, []
    for i, (joint, (low, high)) in enumerate(JOINT_RANGES_RAD.items()):
        beyond = np.maximum(low - rise.q[:, i], rise.q[:, i] - high)
        if beyond.max() > 0.0:
            names.append(joint)
            t = _first(rise.time, beyond > 0.0)
            first = t if first is None else min(first, t)
        worst = max(worst, float(beyond.max()))
    text = "largest excursion beyond the human joint ranges (deg)" + (f": {', '.join(names)}" if names else "")
    return Finding("joint_range", math.degrees(worst) if names else 0.0, "deg", bool(names), True, first, text)


def torque_at_limit(rise: Rise, setting: Setting) -> Finding | None:
    if rise.torque_margin is not None:  # the body's own torque generators
        at_limit = np.any(rise.torque_margin <= 0.0, axis=1)
        what = "time with a joint torque request at or beyond the body's torque generator (margin <= 0)"
    elif setting.torque_limits is not None:
        at_limit = np.any(np.abs(rise.tau) >= SATURATION_FRACTION * np.asarray(setting.torque_limits), axis=1)
        what = "time with a joint torque at the controller's limit"
    else:
        return None
    step = float(np.median(np.diff(rise.time))) if len(rise.time) > 1 else 0.0
    return Finding("torque_at_limit_s", float(at_limit.sum() * step), "s", bool(at_limit.any()), False,
                   _first(rise.time, at_limit), what)


#: The checks run on every summary, in order.
CHECKS: list[Callable[[Rise, Setting], Finding | None]] = [
    feet_pull_floor, cop_outside_foot, feet_friction, seat_friction, joint_range, torque_at_limit,
]


def findings(rise: Rise, setting: Setting = Setting()) -> list[Finding]:
    """Every check of :data:`CHECKS` that the recorded signals allow."""
    found = []
    for check in CHECKS:
        finding = check(rise, setting)
        if finding is not None:
            found.append(finding)
    return found


def reasons(found: list[Finding]) -> list[str]:
    """One phrase per invalidating violation, e.g. ``"cop_outside_foot from 0.001 s (0.81 m)"``."""
    return [f"{f.name} from {f.first_s:.3f} s (worst {f.value:.3g} {f.unit})" for f in found
            if f.violated and f.invalidates]
