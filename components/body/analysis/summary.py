"""Summary metrics of an analysed recording, as plain JSON-ready values.

Entries follow the simulated runs' summaries (``{"value", "unit"}``) where a single number is
meant, so a recorded and a simulated rise can be laid side by side.
"""

from __future__ import annotations

import math

import numpy as np

from .pipeline import Analysis

#: A quiet window: CoM speed below this for at least ``QUIET_MIN_S``.
QUIET_COM_SPEED_M_S = 0.05
QUIET_MIN_S = 0.1


def _value(value, unit: str = "") -> dict:
    if value is not None:
        value = float(value)
        value = value if math.isfinite(value) else None
    return {"value": value, "unit": unit}


def quiet_windows(analysis: Analysis) -> list[tuple[int, int]]:
    """Frame ranges ``[start, stop)`` where the CoM stays still (subject at rest)."""
    speed = np.linalg.norm(analysis.motion.com_velocity_m_s, axis=1)
    still = np.concatenate([[False], speed < QUIET_COM_SPEED_M_S, [False]])
    starts = np.nonzero(still[1:-1] & ~still[:-2])[0]
    stops = np.nonzero(still[1:-1] & ~still[2:])[0] + 1
    need = int(round(QUIET_MIN_S * analysis.markers.rate_hz))
    return [(int(a), int(b)) for a, b in zip(starts, stops) if b - a >= need]


def rise_metrics(analysis: Analysis) -> list[dict]:
    """Per rise: event times, phase durations, peaks of force and angular momentum."""
    t = analysis.markers.time_s
    motion = analysis.motion
    out = []
    for rise in analysis.rises:
        window = (t >= rise.onset_s) & (t <= rise.standing_s)
        momentum = motion.angular_momentum_com[window]
        at_seat_off = int(np.argmin(np.abs(t - rise.seat_off_s)))
        # A rise cut by the record's edge has no onset or standing event: no durations.
        timed = (lambda v: v) if rise.complete else (lambda v: None)  # noqa: E731
        out.append({
            "movement_onset_s": _value(timed(rise.onset_s), "s"),
            "seat_off_s": _value(rise.seat_off_s, "s"),
            "seat_off_source": rise.seat_off_source,
            "complete": rise.complete,
            "standing_s": _value(rise.standing_s if rise.standing_s < t[-1] else None, "s"),
            "rise_time_s": _value(timed(rise.duration_s), "s"),
            "phase_flexion_momentum_s": _value(timed(rise.flexion_momentum_s), "s"),
            "phase_extension_s": _value(timed(rise.extension_s), "s"),
            "seat_off_fraction": _value(timed(rise.seat_off_fraction)),
            "peak_hip_vertical_velocity_m_s": _value(rise.peak_hip_velocity_m_s, "m/s"),
            "peak_vertical_force_bw": _value(motion.wrench[window, 1].max() / analysis.weight_n, "BW"),
            "angular_momentum_at_seat_off": _value(motion.angular_momentum_com[at_seat_off], "kg.m2/s"),
            "peak_angular_momentum_min": _value(momentum.min(), "kg.m2/s"),
            "peak_angular_momentum_max": _value(momentum.max(), "kg.m2/s"),
            "peak_trunk_flexion_deg": _value(math.degrees(-motion.hat_angle[window].min()), "deg"),
        })
    return out


def rise_statistics(rises: list[dict]) -> dict:
    """Mean, SD and count of each number over the complete rises only (cut ones are dropped)."""
    complete = [r for r in rises if r["complete"]]
    stats = {"rises_complete": len(complete), "rises_cut_by_the_record": len(rises) - len(complete)}
    names = [k for k, v in (complete[0].items() if complete else ()) if isinstance(v, dict) and "value" in v]
    for name in names:
        values = [r[name]["value"] for r in complete if r[name]["value"] is not None]
        if values:
            stats[name] = {"mean": float(np.mean(values)), "sd": float(np.std(values, ddof=1)) if len(values) > 1 else None,
                           "n": len(values), "unit": complete[0][name]["unit"]}
    return stats


#: Largest plate delay looked for, s.
MAX_PLATE_LAG_S = 0.5


def plate_lag_frames(computed: np.ndarray, measured: np.ndarray, max_lag: int) -> int:
    """Delay (frames, > 0 when the plate is late) minimising the RMS difference of two (n,) signals."""
    n = len(computed)
    lags = list(range(-min(max_lag, n // 2), min(max_lag, n // 2) + 1))
    cost = [np.sqrt(np.mean((measured[max(0, k):n + min(0, k)] - computed[max(0, -k):n - max(0, k)]) ** 2))
            for k in lags]
    return lags[int(np.argmin(cost))]


def plate_agreement(analysis: Analysis) -> dict | None:
    """Computed against plate wrench: RMS difference per channel, and the plate's delay.

    A plate whose amplifier filters causally (or a clock offset) lags the motion; the delay
    that best aligns the vertical forces is reported with the RMS differences after it is
    removed.
    """
    if analysis.plate is None:
        return None
    computed, measured = analysis.motion.wrench, analysis.plate.wrench
    weight = analysis.weight_n
    lag = plate_lag_frames(computed[:, 1], measured[:, 1], int(round(MAX_PLATE_LAG_S * analysis.markers.rate_hz)))
    n = len(computed)
    aligned = measured[max(0, lag):n + min(0, lag)] - computed[max(0, -lag):n - max(0, lag)]
    rms = np.sqrt(np.mean((computed - measured) ** 2, axis=0))
    rms_aligned = np.sqrt(np.mean(aligned**2, axis=0))
    return {
        "force_x_rms_n": _value(rms[0], "N"), "force_y_rms_n": _value(rms[1], "N"),
        "moment_z_ankle_rms_nm": _value(rms[2], "N.m"),
        "force_x_rms_bw_percent": _value(100 * rms[0] / weight, "%BW"),
        "force_y_rms_bw_percent": _value(100 * rms[1] / weight, "%BW"),
        "plate_lag_s": _value(lag / analysis.markers.rate_hz, "s"),
        "force_x_rms_bw_percent_lag_removed": _value(100 * rms_aligned[0] / weight, "%BW"),
        "force_y_rms_bw_percent_lag_removed": _value(100 * rms_aligned[1] / weight, "%BW"),
        "moment_z_ankle_rms_nm_lag_removed": _value(rms_aligned[2], "N.m"),
        "sign": analysis.plate.sign_note,
    }


def summarize(analysis: Analysis) -> dict:
    """All summary metrics of ``analysis`` (JSON-ready)."""
    a, p, rec = analysis, analysis.params, analysis.reconstruction
    weight = a.weight_n
    quiet = [{"start_s": float(a.markers.time_s[i]), "stop_s": float(a.markers.time_s[j - 1]),
              "force_y_bw": float(a.motion.wrench[i:j, 1].mean() / weight)} for i, j in quiet_windows(a)]
    zmp = a.zmp_x[a.zmp_valid > 0.5]
    inside = float(np.mean((zmp >= p.heel_x_m) & (zmp <= p.toe_x_m))) if zmp.size else None
    # The model's feet are welded at O; how far the measured ankle wandered from it.
    ankle_drift = a.landmarks["ankle"] - np.array([0.0, p.ankle_height_m])
    return {
        "markers": a.markers.source,
        "forces": None if a.plate is None else a.plate.source,
        "marker_map": a.marker_map.name,
        "frames": a.markers.n_frames,
        "rate_hz": a.markers.rate_hz,
        "subject": {"mass_kg": p.mass_kg, "model_height_m": p.height_m, "table": p.table,
                    "lengths": a.options.lengths},
        "segments_m": {"ankle_height": a.lengths.ankle_height_m, "shank": a.lengths.shank_m,
                       "thigh": a.lengths.thigh_m, "hat": a.lengths.hat_m,
                       "shoulder_from_hip": a.lengths.shoulder_from_hip_m,
                       "length_spread": a.lengths.spread_m},
        "sagittal_plane": {"anterior": a.frame.anterior.tolist(), "vertical": a.frame.vertical.tolist(),
                           "origin_m": a.frame.origin_m.tolist(), "out_of_plane_rms_m": a.frame.out_of_plane_rms_m},
        "reconstruction": {"landmarks": list(rec.landmarks),
                           "residual_rms_mean_m": _value(rec.residual_rms_m.mean(), "m"),
                           "residual_max_m": _value(rec.residual_max_m.max(), "m"),
                           "per_landmark_rms_m": rec.landmark_rms_m,
                           "ankle_drift_rms_m": _value(np.sqrt(np.mean(np.sum(ankle_drift**2, axis=1))), "m"),
                           "ankle_drift_max_m": _value(np.max(np.linalg.norm(ankle_drift, axis=1)), "m"),
                           "gap_filled_frames": a.filled_frames},
        "filter": {"type": "Butterworth, zero phase", "order": a.options.filter_order,
                   "cutoff_hz": a.options.cutoff_hz},
        "rises": rise_metrics(a),
        "rise_statistics": rise_statistics(rise_metrics(a)),
        "sits": [{"start_s": s.start_s, "seat_contact_s": s.seat_contact_s} for s in a.sits],
        "quiet_windows": quiet,
        "mean_vertical_force_bw": _value(a.motion.wrench[:, 1].mean() / weight, "BW"),
        "zmp_range_m": None if zmp.size == 0 else [float(zmp.min()), float(zmp.max())],
        "zmp_inside_base_of_support_fraction": _value(inside),
        "base_of_support_m": [p.heel_x_m, p.toe_x_m],
        "plate": plate_agreement(a),
    }
