"""The OpenCap recording with the full-body tree: against OpenSim's IK, and against the 3-R model.

OpenSim's LaiUhlrich2022 coordinates share our names and conventions (pelvis Z-X-Y in the lab,
flexion about +z, knee flexion > 0, dorsiflexion > 0), so they compare one to one, each side.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from components.body.analysis import analyze_recording
from components.body.analysis.opensim import read_mot
from components.fullbody.analysis import analyze_full_body, model_comparison
from components.fullbody.output import write_full_body

MASS_KG = 78.2
COMPARED = ("pelvis_tilt", "hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l", "ankle_angle_r",
            "ankle_angle_l", "lumbar_extension")


@pytest.fixture(scope="module")
def analyses(opencap_dir):
    three = analyze_recording(opencap_dir / "STS1.trc", MASS_KG)
    return three, analyze_full_body(three)


def test_joint_angles_agree_with_opensim_within_5_degrees(analyses, opencap_dir):
    three, full = analyses
    mot = read_mot(opencap_dir / "STS1.mot")
    assert len(mot) == len(full.reconstruction.q)
    t = three.markers.time_s
    rising = np.zeros(len(t), dtype=bool)
    for rise in three.rises:
        rising |= (t >= rise.onset_s) & (t <= rise.standing_s)
    names = full.model.params.joint_names
    rms, rms_rising = {}, {}
    for name in COMPARED + ("pelvis_list", "pelvis_rotation", "hip_adduction_r", "hip_adduction_l", "lumbar_bending"):
        error = full.reconstruction.q[:, names.index(name)] - mot[name].to_numpy()
        rms[name] = float(np.degrees(np.sqrt(np.mean(error**2))))
        rms_rising[name] = float(np.degrees(np.sqrt(np.mean(error[rising] ** 2))))
    print("RMS vs OpenSim IK, whole record (deg): " + ", ".join(f"{k} {v:.2f}" for k, v in rms.items()))
    print("RMS vs OpenSim IK, over the rises (deg): " + ", ".join(f"{k} {v:.2f}" for k, v in rms_rising.items()))
    for name in COMPARED:
        assert rms[name] <= 5.0 and rms_rising[name] <= 5.0, name


def test_marker_residual_within_2_cm_and_every_marker_fitted(analyses):
    _, full = analyses
    rec = full.reconstruction
    # the file lacks two cluster markers of the map (L_thigh5, L_sh4): never seen, no residual
    per_marker = {k: v for k, v in rec.marker_rms_m.items() if v is not None}
    assert sorted(set(rec.marker_rms_m) - set(per_marker)) == ["L_sh4", "L_thigh5"]
    worst = max(per_marker, key=lambda k: per_marker[k])
    print(f"marker residual {1e3 * rec.overall_rms_m:.1f} mm RMS over {len(per_marker)} markers, worst frame "
          f"{1e3 * np.nanmax(rec.residual_rms_m):.1f} mm, worst marker {worst} {1e3 * per_marker[worst]:.1f} mm")
    assert rec.overall_rms_m <= 0.02
    assert len(per_marker) == 49 and all(v < 0.04 for v in per_marker.values())


def test_full_body_wrench_balances_the_weight_and_differs_from_3r_by_rise(analyses):
    three, full = analyses
    weight = three.weight_n
    # over a record starting and ending at rest, the mean vertical force is the weight
    assert full.motion.wrench[:, 1].mean() / weight == pytest.approx(1.0, abs=0.02)
    comparison = model_comparison(three, full)
    assert len(comparison["rises"]) == len(three.rises) == 5
    for rise in comparison["rises"]:
        print(f"rise {rise['rise']}: 3-R − 36 DOF: R_x {rise['force_x_rms']['value']:.3f} BW RMS "
              f"(max {rise['force_x_max']['value']:.3f}), R_y {rise['force_y_rms']['value']:.3f} BW RMS "
              f"(max {rise['force_y_max']['value']:.3f}), M^O {rise['moment_z_ankle_rms']['value']:.1f} N.m RMS "
              f"(max {rise['moment_z_ankle_max']['value']:.1f}), H_G {rise['angular_momentum_com_rms']['value']:.2f} "
              "kg.m2/s RMS")
        values = [v["value"] for v in rise.values() if isinstance(v, dict)]
        assert all(np.isfinite(values)) and rise["force_y_rms"]["value"] > 0
        # two reconstructions of one motion: same order of magnitude, not the same curve
        assert rise["force_y_rms"]["value"] < 0.5 and rise["force_x_rms"]["value"] < 0.2


def test_written_summary_and_figures(analyses, tmp_path):
    three, full = analyses
    from components.body.analysis.output import write_analysis

    write_analysis(three, tmp_path)
    written = write_full_body(three, full, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["full_body"]["dof"] == {"virtual": 6, "actuated": 36}
    assert len(summary["model_comparison"]["rises"]) == 5 and "rises" in summary  # the 3-R summary is kept
    for name in ("fig4_wrench", "fig5_angular_momentum", "fullbody_joints", "fullbody_trajectories"):
        assert written[name].stat().st_size > 0


def test_cli_refuses_a_bad_full_body_map_before_writing(opencap_dir, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("markers:\n  r_knee: {segment: tail, position: [0, 0, 0]}\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "cosim.cli", "analyze", str(opencap_dir / "STS1.trc"), "--mass", "78.2",
                             "--model", "both", "--full-body-map", str(bad), "--out", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "markers.r_knee.segment" in result.stderr
    assert not out.exists()
