"""Outcome metrics of a sit-to-stand run, each reported against its human reference range.

Definitions (Schenkman et al., 1990, for the phases):

- **movement onset**: first time the HAT's angular speed exceeds ``max(5°/s, 5 % of its
  peak)``;
- **seat-off**: first time the chair contact is released and stays released for 50 ms
  (emerges from the controller, never scripted);
- **stood up**: HAT, hip and knee within 10° of upright standing and CoM speed below
  0.05 m/s, held for 0.5 s; **time to stand** is when that starts, measured from onset;
- phases: *flexion-momentum* onset → seat-off; *momentum transfer* seat-off → maximal ankle
  dorsiflexion; *extension* maximal dorsiflexion → stood up;
- torques are what acted on the joints (the body's actuator output when recorded, else the
  request), reported **per leg** (the model lumps both legs) and per kg of body mass; an
  assistive device's torques (the body's ``device_tau_*``) are not the human's and are
  reported apart (work, peak torque, interaction power);
  extensor senses: knee τ < 0, hip τ > 0, ankle plantar-flexor τ > 0 (docs/conventions.md).
"""

from __future__ import annotations

import math

import numpy as np

from . import validity
from .signals import Rise, first_time

UPRIGHT_TOLERANCE_RAD = math.radians(10.0)
STILL_COM_SPEED_M_S = 0.05
HOLD_S = 0.5
SEAT_OFF_HOLD_S = 0.05

#: Plan errors a QP controller reports (diagnostic outputs), with their units: the plan minus
#: the task's reference inside the controller, not what the body did.
TASK_ERRORS = {"momentum_rate_error": "N.m", "head_height_error": "m"}

#: Outcomes of a run (see :func:`outcome`).
OUTCOMES = ("stood", "did_not_finish", "stayed_seated", "sat_back", "fell", "invalid")
#: A body off the seat whose CoM has sunk below this fraction of its seated height has fallen.
FALLEN_COM_FRACTION = 0.8

#: Human reference ranges (healthy adults, self-selected speed) the metrics are held against;
#: a verdict is given only for a completed rise (outcome ``stood``).
REFERENCES = {
    "rise_time_s": (1.2, 3.0, "1.2–3.0 s (reported 1.6 ± 0.3; 1.7–2.3)"),
    "seat_off_fraction": (0.20, 0.50, "0.20–0.50 of the rise (seat-off at 20–50 %)"),
    "peak_feet_vertical_force_bw": (1.0, 1.6, "1.0–1.6 body weights (ground reaction under the feet)"),
    "peak_hip_extensor_torque_nm_per_kg": (0.7, 1.5, "≈ 1 N·m/kg per leg (≥ 0.7 reported)"),
    "peak_knee_extensor_torque_nm_per_kg": (0.9, 1.5, "≈ 1 N·m/kg per leg (≥ 0.9 reported)"),
}


def metric(value, unit: str = "", key: str | None = None, rated: str | None = None) -> dict:
    """A summary entry: value, unit and, when known, the reference range and a verdict.

    ``rated`` is None when the run may be judged (a completed rise); otherwise the reason it
    is not, kept as ``not_rated`` and the verdict ``in_range`` is None.
    """
    entry = {"value": _plain(value), "unit": unit}
    if key in REFERENCES:
        low, high, text = REFERENCES[key]
        entry["reference"] = text
        if rated is not None:
            entry["in_range"] = None
            entry["not_rated"] = rated
        else:
            entry["in_range"] = None if value is None else bool(low <= value <= high)
    return entry


def _plain(value):
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    value = float(value)
    return value if math.isfinite(value) else None


def seat_off_time(rise: Rise) -> float | None:
    seated_at_start = rise.chair_contact[0] > 0.5
    if not seated_at_start:
        return None
    return first_time(rise.time, rise.chair_contact < 0.5, SEAT_OFF_HOLD_S)


def onset_time(rise: Rise) -> float | None:
    speed = np.abs(rise.hat_rate)
    threshold = max(math.radians(5.0), 0.05 * float(speed.max(initial=0.0)))
    return first_time(rise.time, speed > threshold)


def standing_mask(rise: Rise) -> np.ndarray:
    """Samples where HAT, hip and knee are within 10° of upright and the CoM is still."""
    upright = (
        (np.abs(rise.hat_angle) < UPRIGHT_TOLERANCE_RAD)
        & (np.abs(rise.q[:, 2]) < UPRIGHT_TOLERANCE_RAD)
        & (np.abs(rise.q[:, 1]) < UPRIGHT_TOLERANCE_RAD)
    )
    return upright & (np.hypot(rise.com_v[:, 0], rise.com_v[:, 1]) < STILL_COM_SPEED_M_S)


def upright_still(rise: Rise, index: int = -1) -> bool:
    """Whether sample ``index`` is in the standing posture with the CoM still."""
    return bool(standing_mask(rise)[index])


def outcome(rise: Rise, seat_off: float | None, stood_at: float | None) -> str:
    """What the body did, from its state when the simulated time ends.

    ``stayed_seated``: never left the seat; ``sat_back``: left it and is on it again at the
    end; ``fell``: off the seat with the CoM below ``FALLEN_COM_FRACTION`` of its starting
    (seated) height, or the HAT beyond horizontal; ``stood``: stood up (standing held for
    ``HOLD_S``) and still standing at the end; ``did_not_finish``: off the seat, neither
    standing nor fallen (still rising, or swaying) when the time ends. ``invalid`` is given by
    :func:`compute` on top of these when a physical-validity check fails.
    """
    seated_at_end = rise.chair_contact[-1] > 0.5
    if seated_at_end:
        return "stayed_seated" if seat_off is None else "sat_back"
    if rise.com[-1, 1] < FALLEN_COM_FRACTION * rise.com[0, 1] or abs(rise.hat_angle[-1]) > math.pi / 2:
        return "fell"
    if stood_at is not None and upright_still(rise):
        return "stood"
    return "did_not_finish"


def joint_work(time: np.ndarray, torque: np.ndarray, dq: np.ndarray) -> tuple[float, float]:
    """Positive and negative work (J) of joint torques ``torque`` (n, 3) over velocities ``dq``.

    Per joint the power ``τ q̇`` is split into its positive and negative parts, each integrated
    by the trapezoidal rule and summed over the joints: what the actuators delivered and what
    they absorbed (work done by one joint is not cancelled by another's absorption).
    """
    power = torque * dq
    dt = np.diff(time)[:, None]

    def integral(p):
        return float(np.sum(0.5 * (p[1:] + p[:-1]) * dt))

    return integral(np.maximum(power, 0.0)), integral(np.minimum(power, 0.0))


def device_metrics(rise: Rise) -> dict:
    """What an assistive device did (when its torques were recorded), beside the human's effort.

    Interaction power is the device's power into the wearer's joints, ``Σ τ_device · q̇``.
    """
    if rise.device_tau is None:
        return {}
    tau = rise.device_tau
    positive, negative = joint_work(rise.time, tau, rise.dq)
    interaction = np.sum(tau * rise.dq, axis=1)
    return {
        "device_positive_work_j": metric(positive, "J"),
        "device_negative_work_j": metric(negative, "J"),
        "peak_interaction_power_w": metric(float(np.max(np.abs(interaction), initial=0.0)), "W"),
        "peak_device_knee_extensor_torque_nm": metric(float(np.max(-tau[:, 1], initial=0.0)) + 0.0, "N.m"),
        "peak_device_hip_extensor_torque_nm": metric(float(np.max(tau[:, 2], initial=0.0)), "N.m"),
    }


def compute(rise: Rise, plate: dict[str, np.ndarray] | None = None, controller: dict[str, np.ndarray] | None = None,
            setting: validity.Setting = validity.Setting(), wrench_check=None) -> dict:
    """All outcome metrics of ``rise`` as ``{name: {"value", "unit", "reference"?, "in_range"?}}``.

    ``plate`` holds the force plate's recorded outputs (``force_x``, ``force_y``,
    ``moment_z_ankle``, ``cop_x``, ``cop_valid``) when a plate was simulated; ``controller``
    its outputs, when recorded (diagnostics and task references); ``setting`` what the
    validity checks need; ``wrench_check`` the offline eq. (1) check
    (:func:`components.sts.balance.check`) whose residuals are reported.
    """
    t = rise.time
    params = rise.params
    mass = params.mass_kg
    onset = onset_time(rise)
    seat_off = seat_off_time(rise)
    stand_at = first_time(t, standing_mask(rise), HOLD_S)
    stood = stand_at is not None and (seat_off is not None or rise.chair_contact[0] < 0.5)
    motion = outcome(rise, seat_off, stand_at if stood else None)
    found = validity.findings(rise, setting)
    why_invalid = validity.reasons(found)
    result = "invalid" if why_invalid else motion
    rated = None if result == "stood" else (f"outcome {result}" + (f" ({'; '.join(why_invalid)})" if why_invalid else ""))

    rise_time = (stand_at - onset) if (stood and onset is not None and stand_at > onset) else None
    fraction = ((seat_off - onset) / rise_time) if (rise_time and seat_off is not None) else None

    after = t >= seat_off if seat_off is not None else np.zeros_like(t, dtype=bool)
    max_dorsiflexion_at = None
    if seat_off is not None:
        window = after & ((t <= stand_at) if stand_at is not None else True)
        if window.any():
            max_dorsiflexion_at = float(t[window][np.argmin(rise.q[window, 0])])

    per_leg = 2.0 * mass
    torque = rise.applied_torque
    knee_ext = float(np.max(-torque[:, 1])) / per_leg
    hip_ext = float(np.max(torque[:, 2])) / per_leg
    ankle_pf = float(np.max(torque[:, 0])) / per_leg

    feet_force_bw = float(np.max(rise.ground[:, 1])) / rise.weight_n
    under_all = plate["force_y"] if plate is not None else rise.ground[:, 1] + rise.chair[:, 1]
    plate_force_bw = float(np.max(under_all)) / rise.weight_n

    heel, toe = params.heel_x_m, params.toe_x_m

    def cop_margin_after_seat_off(cop, valid):
        """Smallest distance of ``cop`` inside heel-toe after seat-off (negative: outside)."""
        mask = after & (valid > 0.5)
        return float(np.min(np.minimum(cop[mask] - heel, toe - cop[mask]))) if mask.any() else None

    # The feet's own CoP is what balance is about; the plate's is its causally filtered
    # measurement under chair and feet, which lags (~0.1 s at 5 Hz) and is reported apart.
    cop_margin = cop_margin_after_seat_off(rise.cop_x, rise.cop_valid)
    plate_cop_margin = None if plate is None else cop_margin_after_seat_off(plate["cop_x"], plate["cop_valid"])

    summary = {
        "outcome": metric(result),
        "motion": metric(motion),
        "physically_valid": metric(not why_invalid),
        "invalid_because": metric("; ".join(why_invalid) if why_invalid else None),
        "stood_up": metric(stood),
        "movement_onset_s": metric(onset, "s"),
        "seat_off_s": metric(seat_off, "s"),
        "time_to_stand_s": metric(stand_at, "s"),
        "rise_time_s": metric(rise_time, "s", "rise_time_s", rated),
        "seat_off_fraction": metric(fraction, "1", "seat_off_fraction", rated),
        "phase_flexion_momentum_s": metric(None if None in (onset, seat_off) else seat_off - onset, "s"),
        "phase_momentum_transfer_s": metric(None if None in (seat_off, max_dorsiflexion_at) else max_dorsiflexion_at - seat_off, "s"),
        "phase_extension_s": metric(None if None in (max_dorsiflexion_at, stand_at) else stand_at - max_dorsiflexion_at, "s"),
        "peak_feet_vertical_force_bw": metric(feet_force_bw, "BW", "peak_feet_vertical_force_bw", rated),
        "peak_plate_vertical_force_bw": metric(plate_force_bw, "BW"),
        "peak_hip_extensor_torque_nm_per_kg": metric(hip_ext, "N.m/kg", "peak_hip_extensor_torque_nm_per_kg", rated),
        "peak_knee_extensor_torque_nm_per_kg": metric(knee_ext, "N.m/kg", "peak_knee_extensor_torque_nm_per_kg", rated),
        "peak_ankle_plantarflexor_torque_nm_per_kg": metric(ankle_pf, "N.m/kg"),
        "peak_trunk_flexion_deg": metric(math.degrees(float(np.max(-rise.hat_angle))), "deg"),
        "com_horizontal_travel_m": metric(float(np.ptp(rise.com[:, 0])), "m"),
        "min_cop_margin_after_seat_off_m": metric(cop_margin, "m"),
        "min_plate_cop_margin_after_seat_off_m": metric(plate_cop_margin, "m"),
        # the human's own actuators (the device's torques are apart, below)
        "human_positive_work_j": metric(joint_work(t, torque, rise.dq)[0], "J"),
        **device_metrics(rise),
    }
    for finding in found:
        summary[f"check_{finding.name}"] = metric(finding.value, finding.unit)
        summary[f"check_{finding.name}"].update(violated=finding.violated, invalidates=finding.invalidates,
                                                 first_s=finding.first_s, description=finding.text)
    if wrench_check is not None:
        summary["eq1_force_residual_bw"] = metric(wrench_check.force_residual_bw, "BW")
        summary["eq1_moment_residual_nm"] = metric(wrench_check.moment_residual_nm, "N.m")
    if controller:
        if "qp_failures" in controller:
            summary["qp_failures"] = metric(int(np.max(controller["qp_failures"])))
        if "momentum_rate_reference" in controller:
            error = rise.angular_momentum_rate - controller["momentum_rate_reference"]
            summary["rms_momentum_rate_tracking_error"] = metric(float(np.sqrt(np.mean(error**2))), "N.m")
        if "head_height_reference" in controller:
            error = rise.head[:, 1] - controller["head_height_reference"]
            summary["rms_head_height_tracking_error"] = metric(float(np.sqrt(np.mean(error**2))), "m")
        for name in TASK_ERRORS:
            if name in controller:
                summary[f"rms_plan_{name}"] = metric(float(np.sqrt(np.mean(np.square(controller[name])))), TASK_ERRORS[name])
    return summary
