"""The OpenCap recording: our 3-R reconstruction against OpenSim's inverse kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from components.body.analysis import analyze_recording
from components.body.analysis.opensim import opensim_joint_angles, read_mot, rms_difference
from components.body.analysis.summary import quiet_windows, summarize

MASS_KG = 78.2  # from the OpenSim scaling set-up published with the data


@pytest.fixture(scope="module")
def analysis(opencap_dir):
    return analyze_recording(opencap_dir / "STS1.trc", MASS_KG)


@pytest.fixture(scope="module")
def opensim(opencap_dir):
    return opensim_joint_angles(read_mot(opencap_dir / "STS1.mot"))


@pytest.fixture(scope="module")
def rising(analysis):
    t = analysis.markers.time_s
    mask = np.zeros(len(t), dtype=bool)
    for rise in analysis.rises:
        mask |= (t >= rise.onset_s) & (t <= rise.standing_s)
    return mask


def test_five_rises_and_sits_with_seat_off_inside_each_rise(analysis):
    assert len(analysis.rises) == 5 and len(analysis.sits) == 5
    for k, rise in enumerate(analysis.rises, start=1):
        print(f"rise {k}: onset {rise.onset_s:.2f} s, seat-off {rise.seat_off_s:.2f} s, standing {rise.standing_s:.2f} s, "
              f"duration {rise.duration_s:.2f} s (flexion-momentum {rise.flexion_momentum_s:.2f} s, "
              f"extension {rise.extension_s:.2f} s)")
        assert rise.onset_s <= rise.seat_off_s < rise.standing_s
        assert 0.4 < rise.duration_s < 2.0
    for before, sit, after in zip(analysis.rises, analysis.sits, analysis.rises[1:] + [None]):
        assert before.standing_s <= sit.start_s < sit.seat_contact_s
        assert after is None or sit.seat_contact_s <= after.onset_s


def test_knee_and_ankle_agree_with_opensim_inverse_kinematics(analysis, opensim, rising):
    assert np.allclose(opensim["time"], analysis.markers.time_s)
    ankle = np.degrees(rms_difference(analysis.motion.q[:, 0], opensim["q_ankle"], rising))
    knee = np.degrees(rms_difference(analysis.motion.q[:, 1], opensim["q_knee"], rising))
    thigh = np.degrees(rms_difference(analysis.motion.q[:, :2].sum(axis=1), opensim["thigh"], rising))
    print(f"RMS vs OpenSim over the rises (deg): ankle {ankle:.2f}, knee {knee:.2f}, thigh (absolute) {thigh:.2f}")
    assert ankle < 5.0 and knee < 5.0 and thigh < 5.0


def test_hip_agrees_with_opensim_up_to_the_trunk_axis_offset(analysis, opensim, rising):
    """Our hip is thigh to the hip–shoulder line; OpenSim's torso axis is tilted from it."""
    ours = analysis.motion.q[:, 2]
    raw = np.degrees(rms_difference(ours, opensim["q_hip"], rising))
    offset = np.degrees(np.mean((ours - opensim["q_hip"])[rising]))
    centred = np.degrees(rms_difference(ours, opensim["q_hip"], rising, remove_offset=True))
    trunk = np.degrees(rms_difference(analysis.motion.hat_angle, opensim["hat"], rising, remove_offset=True))
    print(f"hip vs OpenSim (lumbar_extension − hip_flexion): {raw:.2f} deg RMS, constant offset {offset:.1f} deg, "
          f"{centred:.2f} deg RMS without it; trunk (pelvis_tilt + lumbar_extension) {trunk:.2f} deg RMS without offset")
    assert 5.0 < abs(offset) < 30.0
    assert centred < 3.0 and trunk < 3.0


def test_vertical_force_is_body_weight_at_rest_and_on_average(analysis):
    weight = analysis.weight_n
    force_y = analysis.motion.wrench[:, 1]
    windows = quiet_windows(analysis)
    means = [force_y[a:b].mean() / weight for a, b in windows]
    print("quiet windows (s, F_y/BW): " + ", ".join(
        f"{analysis.markers.time_s[a]:.2f}-{analysis.markers.time_s[b - 1]:.2f}: {m:.3f}" for (a, b), m in zip(windows, means)))
    assert windows, "the recording holds moments of rest after the rises"
    longest = max(range(len(windows)), key=lambda i: windows[i][1] - windows[i][0])
    assert abs(means[longest] - 1.0) < 0.05
    assert all(abs(m - 1.0) < 0.10 for m in means)
    # Over the whole record the CoM ends where it started, so the mean force is the weight.
    assert abs(force_y.mean() / weight - 1.0) < 0.01
    peak = max(force_y[(analysis.markers.time_s >= r.onset_s) & (analysis.markers.time_s <= r.standing_s)].max()
               for r in analysis.rises) / weight
    assert 1.0 < peak < 2.0


def test_reconstruction_residual_and_summary(analysis):
    rec = analysis.reconstruction
    print(f"landmark residual {1e3 * rec.residual_rms_m.mean():.1f} mm RMS, max {1e3 * rec.residual_max_m.max():.1f} mm; "
          + ", ".join(f"{k} {1e3 * v:.1f} mm" for k, v in rec.landmark_rms_m.items()))
    assert rec.residual_rms_m.mean() < 0.04
    summary = summarize(analysis)
    assert summary["marker_map"] == "opencap" and len(summary["rises"]) == 5
    assert 1.7 < summary["subject"]["model_height_m"] < 2.2
