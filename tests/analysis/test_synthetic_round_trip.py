"""Markers from a known rise come back as the same joint angles and the same wrench (II-C)."""

from __future__ import annotations

import numpy as np
import pytest
from synthetic_recording import MASS_KG, make_recording

from components.body.analysis import analyze_recording
from components.body.analysis.dynamics import inverse_dynamics
from components.body.analysis.reconstruction import LandmarkModel, closed_form_angles, reconstruct_joint_angles

EDGE_S = 0.15  # zero-phase filters pad the ends; the comparison leaves these out


@pytest.fixture(scope="module")
def analysis(synthetic):
    return analyze_recording(synthetic.trc, MASS_KG)


def _interior(time_s: np.ndarray) -> np.ndarray:
    return (time_s > time_s[0] + EDGE_S) & (time_s < time_s[-1] - EDGE_S)


def test_plane_of_motion_and_segment_lengths_are_found_from_the_markers(synthetic, analysis):
    heading = 0.6  # synthetic_markers' default
    assert analysis.frame.anterior == pytest.approx([np.cos(heading), 0.0, np.sin(heading)], abs=2e-3)
    assert analysis.frame.origin_m[[0, 2]] == pytest.approx([0.4, -0.7], abs=2e-3)
    p = synthetic.params
    assert analysis.lengths.shank_m == pytest.approx(p.shank.length_m, abs=2e-3)
    assert analysis.lengths.thigh_m == pytest.approx(p.thigh.length_m, abs=2e-3)
    assert analysis.lengths.hat_m == pytest.approx(p.hat.length_m, abs=5e-3)
    assert analysis.params.height_m == pytest.approx(p.height_m, abs=0.01)


def test_reconstructed_joint_angles_within_one_degree_rms(synthetic, analysis):
    error = np.degrees(analysis.motion.q - synthetic.rise.q)
    rms = np.sqrt(np.mean(error**2, axis=0))
    print(f"joint RMS error (deg) ankle {rms[0]:.3f} knee {rms[1]:.3f} hip {rms[2]:.3f}")
    assert np.all(rms <= 1.0)
    # The residual is the marker noise, averaged over the two sides.
    assert np.mean(analysis.reconstruction.residual_rms_m) < 0.005


def test_inverse_dynamics_wrench_matches_the_true_motion(synthetic, analysis):
    """W_i − W_gr from the reconstructed motion against the same from the true motion."""
    true = inverse_dynamics(synthetic.body, synthetic.rise.time_s, synthetic.rise.q, synthetic.rise.dq, synthetic.rise.ddq)
    weight = synthetic.params.mass_kg * synthetic.params.gravity_m_s2
    inside = _interior(synthetic.rise.time_s)
    error = (analysis.motion.wrench - true.wrench)[inside]
    force_rms_bw = 100 * np.sqrt(np.mean(error[:, :2] ** 2, axis=0)) / weight
    moment_rms = float(np.sqrt(np.mean(error[:, 2] ** 2)))
    print(f"wrench RMS error: R_x {force_rms_bw[0]:.2f} %BW, R_y {force_rms_bw[1]:.2f} %BW, M^O {moment_rms:.1f} N.m "
          f"({100 * moment_rms / np.ptp(true.wrench[:, 2]):.1f} % of its range)")
    assert np.all(force_rms_bw < 3.0)
    assert moment_rms < 0.06 * np.ptp(true.wrench[:, 2])
    momentum_error = analysis.motion.angular_momentum_com - true.angular_momentum_com
    assert np.sqrt(np.mean(momentum_error[inside] ** 2)) < 0.03 * np.ptp(true.angular_momentum_com)


def test_without_noise_the_wrench_error_is_the_filter_alone(tmp_path):
    clean = make_recording(tmp_path, noise_m=0.0)
    analysis = analyze_recording(clean.trc, MASS_KG)
    assert np.max(np.abs(analysis.reconstruction.residual_rms_m)) < 1e-6
    true = inverse_dynamics(clean.body, clean.rise.time_s, clean.rise.q, clean.rise.dq, clean.rise.ddq)
    weight = MASS_KG * clean.params.gravity_m_s2
    error = (analysis.motion.wrench - true.wrench)[_interior(clean.rise.time_s)]
    assert np.max(np.abs(error[:, :2])) < 0.02 * weight


def test_least_squares_equals_the_closed_form_on_exact_markers(synthetic):
    truth = {name: np.array([synthetic.body.position(name, q) for q in synthetic.rise.q[::20]])
             for name in ("knee", "hip", "head")}
    model = LandmarkModel(synthetic.body, ("knee", "hip", "head"))
    fitted = reconstruct_joint_angles(model, truth)
    assert fitted.q == pytest.approx(synthetic.rise.q[::20], abs=1e-8)
    assert closed_form_angles(synthetic.body, truth) == pytest.approx(synthetic.rise.q[::20], abs=1e-8)


def test_one_rise_found_with_seat_off_after_onset(synthetic, analysis):
    assert len(analysis.rises) == 1
    rise = analysis.rises[0]
    print(f"synthetic rise: onset {rise.onset_s:.2f} s, seat-off {rise.seat_off_s:.2f} s, standing {rise.standing_s:.2f} s")
    assert synthetic.rise.onset_s - 0.05 <= rise.onset_s < rise.seat_off_s < rise.standing_s <= synthetic.rise.end_s + 0.05
    # The ZMP is only defined off the seat. (This kinematic rise is not balanced, so its ZMP
    # is not checked against the feet.)
    valid = analysis.zmp_valid > 0.5
    assert valid.any() and not valid[analysis.markers.time_s < rise.seat_off_s].any()
    assert valid[analysis.markers.time_s > rise.standing_s].all()
