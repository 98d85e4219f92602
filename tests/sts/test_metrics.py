"""The sit-to-stand metrics on a synthetic rise whose events are known by construction.

A minimum-jerk joint trajectory from the seated posture to upright standing, with the seat
released at a chosen time: kinematics, CoM and angular momentum come from the symbolic model,
the contact wrenches from Newton–Euler, so every recorded column is consistent with eq. (1).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from components.body.anthropometrics import BodyParameters, seated_posture
from components.body.symbolic import SymbolicBody
from components.sts.metrics import compute
from components.sts.signals import Rise

ONSET, DURATION, SEAT_OFF, END, LEAN = 0.5, 1.8, 1.0, 4.0, 0.6


def minimum_jerk(t, t0, duration):
    s = np.clip((t - t0) / duration, 0.0, 1.0)
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration
    acc = (60 * s - 180 * s**2 + 120 * s**3) / duration**2
    return pos, vel, acc


@pytest.fixture(scope="module")
def synthetic():
    params = BodyParameters.from_subject(92.0, 1.93)
    body = SymbolicBody(params)
    q0 = seated_posture(params, 0.45, trunk_angle_rad=0.0)
    t = np.arange(0.0, END + 1e-9, 1e-3)
    s, ds, dds = minimum_jerk(t, ONSET, DURATION)
    q = q0[None, :] * (1 - s[:, None])
    dq = -q0[None, :] * ds[:, None]
    ddq = -q0[None, :] * dds[:, None]
    # the trunk flexes forward by up to LEAN and comes back: a bump on the hip angle
    q[:, 2] -= LEAN * np.sin(np.pi * s)
    dq[:, 2] -= LEAN * np.pi * np.cos(np.pi * s) * ds
    ddq[:, 2] -= LEAN * (np.pi * np.cos(np.pi * s) * dds - np.pi**2 * np.sin(np.pi * s) * ds**2)
    rows = []
    m, g = body.total_mass_kg, params.gravity_m_s2
    for k in range(len(t)):
        seated = t[k] < SEAT_OFF
        com = body.position("com", q[k])
        jc = body.jacobian("com", q[k])
        v = jc @ dq[k]
        a = jc @ ddq[k] + body.drift("com", q[k], dq[k])
        # while seated, the chair carries 60 % of the weight and the feet the rest
        chair_f = np.array([0.0, 0.6 * m * g]) if seated else np.zeros(2)
        seat = body.position("seat", q[k])
        chair = np.array([chair_f[0], chair_f[1], seat[0] * chair_f[1] - seat[1] * chair_f[0]])
        ground = body.ground_wrench(q[k], dq[k], ddq[k], chair_f)
        tau = body.mass_matrix(q[k]) @ ddq[k] + body.bias(q[k], dq[k]) - body.gravity(q[k]) - body.jacobian("seat", q[k]).T @ chair_f
        cop = -ground[2] / ground[1]
        rows.append({
            "time": t[k], **{f"body.q_{j}": q[k, i] for i, j in enumerate(("ankle", "knee", "hip"))},
            **{f"body.dq_{j}": dq[k, i] for i, j in enumerate(("ankle", "knee", "hip"))},
            **{f"body.tau_{j}": tau[i] for i, j in enumerate(("ankle", "knee", "hip"))},
            "body.com_x": com[0], "body.com_y": com[1], "body.com_vx": v[0], "body.com_vy": v[1],
            "body.com_ax": a[0], "body.com_ay": a[1],
            "body.angular_momentum_com": body.centroidal_momentum(q[k], dq[k]),
            "body.head_x": 0.0, "body.head_y": 0.0, "body.chair_contact": float(seated),
            "body.chair_fx": chair[0], "body.chair_fy": chair[1], "body.chair_mz": chair[2],
            "body.ground_fx": ground[0], "body.ground_fy": ground[1], "body.ground_mz": ground[2],
            "body.cop_x": 0.0 if seated else cop, "body.cop_valid": float(not seated),
            "body.zmp_x": 0.0 if seated else cop,
        })
    frame = pd.DataFrame(rows)
    return Rise.from_frame(frame, params), params, q0


def test_events_are_found_where_they_were_put(synthetic):
    rise, params, q0 = synthetic
    summary = compute(rise)
    assert summary["seat_off_s"]["value"] == pytest.approx(SEAT_OFF, abs=1.5e-3)
    onset = summary["movement_onset_s"]["value"]
    assert ONSET < onset < ONSET + 0.2  # the speed threshold is crossed shortly after the start
    assert summary["stood_up"]["value"] is True
    stand = summary["time_to_stand_s"]["value"]
    assert ONSET < stand < ONSET + DURATION + 0.1
    rise_time = summary["rise_time_s"]["value"]
    assert rise_time == pytest.approx(stand - onset)
    assert summary["seat_off_fraction"]["value"] == pytest.approx((SEAT_OFF - onset) / rise_time)
    phases = [summary[k]["value"] for k in ("phase_flexion_momentum_s", "phase_momentum_transfer_s", "phase_extension_s")]
    assert sum(phases) == pytest.approx(rise_time, abs=2e-3)


def test_eq1_offline_check_passes_a_consistent_recording_and_fails_a_wrong_mass(synthetic):
    """Plate (ground + chair) against the wrench from the angles alone, both zero-phase
    filtered at the record's 1 kHz: small for the right body, the mass error itself for a 5 % heavier model."""
    from components.sts.balance import check

    rise, params, _ = synthetic
    right = check(rise)
    wrong = check(rise, model=BodyParameters.from_subject(1.05 * params.mass_kg, params.height_m))
    print(f"eq. (1) residual: {100 * right.force_residual_bw:.3f} % BW, {right.moment_residual_nm:.3f} N.m; "
          f"5 % mass error: {100 * wrong.force_residual_bw:.2f} % BW")
    assert right.force_residual_bw < 0.02
    assert wrong.force_residual_bw > 0.04


def test_peaks_are_those_of_the_trajectory(synthetic):
    rise, params, q0 = synthetic
    summary = compute(rise)
    assert summary["peak_trunk_flexion_deg"]["value"] == pytest.approx(math.degrees(LEAN), abs=1e-3)
    assert summary["peak_knee_extensor_torque_nm_per_kg"]["value"] == pytest.approx(
        np.max(-rise.tau[:, 1]) / (2 * params.mass_kg))
    weight = params.mass_kg * params.gravity_m_s2
    assert summary["peak_plate_vertical_force_bw"]["value"] == pytest.approx(
        np.max(rise.ground[:, 1] + rise.chair[:, 1]) / weight)
    assert summary["peak_feet_vertical_force_bw"]["value"] == pytest.approx(np.max(rise.ground[:, 1]) / weight)
    margin = summary["min_cop_margin_after_seat_off_m"]["value"]
    after = rise.time >= SEAT_OFF
    cop = rise.cop_x[after]
    assert margin == pytest.approx(np.min(np.minimum(cop - params.heel_x_m, params.toe_x_m - cop)))


def test_a_body_that_never_stands_is_not_called_standing(synthetic):
    rise, params, _ = synthetic
    stuck = dataclasses.replace(rise, q=np.repeat(rise.q[:1], len(rise.time), axis=0))
    summary = compute(stuck)
    assert summary["stood_up"]["value"] is False
    print(summary["invalid_because"]["value"])
    assert summary["motion"]["value"] == "did_not_finish"  # off the seat, never upright
    assert summary["outcome"]["value"] != "stood"
    assert summary["rise_time_s"]["value"] is None and summary["rise_time_s"]["in_range"] is None
    # no verdict for a run that never rose, however its peaks compare with the ranges
    for key in ("peak_feet_vertical_force_bw", "peak_knee_extensor_torque_nm_per_kg"):
        assert summary[key]["in_range"] is None and summary[key]["not_rated"].startswith("outcome ")


@pytest.fixture(scope="module")
def valid(synthetic):
    """The synthetic rise with the feet's CoP put 5 cm ahead of the ankle: every check passes."""
    rise, params, _ = synthetic
    ground = rise.ground.copy()
    ground[:, 2] = 0.05 * ground[:, 1]
    return dataclasses.replace(rise, ground=ground)


def test_a_valid_rise_passes_every_check_and_is_stood(valid):
    summary = compute(valid)
    assert summary["outcome"]["value"] == "stood" and summary["physically_valid"]["value"] is True
    assert not any(v.get("violated") for k, v in summary.items() if k.startswith("check_"))


@pytest.mark.parametrize("change, check", [
    ("pull", "feet_pull_floor"), ("slide", "feet_friction"), ("tip", "cop_outside_foot"), ("knee", "joint_range"),
])
def test_each_violation_makes_the_run_invalid_and_says_when(valid, change, check):
    ground, q = valid.ground.copy(), valid.q.copy()
    k = 2500
    if change == "pull":
        ground[k, 1] = -10.0
    elif change == "slide":
        ground[k, 0] = 0.81 * ground[k, 1]  # Coulomb coefficient 0.8
    elif change == "tip":
        ground[k, 2] = (valid.params.toe_x_m + 0.01) * ground[k, 1]
    else:
        q[k, 1] = math.radians(151.0)
    summary = compute(dataclasses.replace(valid, ground=ground, q=q))
    assert summary["outcome"]["value"] == "invalid"
    assert summary["motion"]["value"] == "stood"
    assert summary[f"check_{check}"]["violated"] is True
    assert summary[f"check_{check}"]["first_s"] == pytest.approx(valid.time[k])
    assert summary["invalid_because"]["value"].startswith(f"{check} from {valid.time[k]:.3f} s")
    assert summary["rise_time_s"]["in_range"] is None


def test_time_at_the_torque_limit_is_reported_without_invalidating(valid):
    from components.sts.validity import Setting

    limits = tuple(0.9 * np.abs(valid.tau).max(axis=0))
    summary = compute(valid, setting=Setting(torque_limits=limits))
    entry = summary["check_torque_at_limit_s"]
    assert entry["violated"] is True and entry["invalidates"] is False and entry["value"] > 0
    assert summary["outcome"]["value"] == "stood"


def test_sitting_back_and_falling_are_outcomes(valid):
    chair = valid.chair_contact.copy()
    chair[-600:] = 1.0
    assert compute(dataclasses.replace(valid, chair_contact=chair))["motion"]["value"] == "sat_back"
    com = valid.com.copy()
    com[-10:, 1] = 0.3
    assert compute(dataclasses.replace(valid, com=com))["motion"]["value"] == "fell"
    short = slice(0, int(np.searchsorted(valid.time, SEAT_OFF + 0.5)))
    cut = dataclasses.replace(valid, **{f.name: getattr(valid, f.name)[short] for f in dataclasses.fields(valid)
                                        if isinstance(getattr(valid, f.name), np.ndarray)})
    summary = compute(cut)
    assert summary["motion"]["value"] == "did_not_finish"
    assert summary["peak_knee_extensor_torque_nm_per_kg"]["not_rated"] == "outcome did_not_finish"


def test_work_of_a_constant_knee_extensor_is_torque_times_the_knee_extension(synthetic):
    """A device holding 50 N.m of knee extension over a monotonic extension does 50 N.m x Δq of work."""
    rise, params, q0 = synthetic
    c = 50.0
    zero = np.zeros_like(rise.time)
    assisted = dataclasses.replace(rise, device_tau=np.column_stack([zero, zero - c, zero]))
    summary = compute(assisted)
    assert summary["device_positive_work_j"]["value"] == pytest.approx(c * (q0[1] - rise.q[-1, 1]), rel=1e-6)
    assert summary["device_negative_work_j"]["value"] == pytest.approx(0.0, abs=1e-12)
    assert summary["peak_device_knee_extensor_torque_nm"]["value"] == c
    assert summary["peak_device_hip_extensor_torque_nm"]["value"] == 0.0
    assert summary["peak_interaction_power_w"]["value"] == pytest.approx(c * np.max(np.abs(rise.dq[:, 1])))
    # the human's effort is what its own torques did, whatever the device adds
    alone = compute(rise)
    assert "device_positive_work_j" not in alone
    assert summary["human_positive_work_j"]["value"] == alone["human_positive_work_j"]["value"]
    power = rise.tau * rise.dq
    expected = sum(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(rise.time)) for p in np.maximum(power, 0.0).T)
    assert alone["human_positive_work_j"]["value"] == pytest.approx(expected, rel=1e-12)
    assert alone["human_positive_work_j"]["value"] > 0.0
