"""A synthetic full-body rise with its plate: the whole chain against the independent dynamics.

Joint trajectories of a rise (feet flat and fixed, arms moving on their own) give the markers
through the model and the plate wrench through the reference implementation
(``reference_tree.py``, exact derivatives); the analysis then reconstructs, filters,
differentiates and compares, as it would a recording.
"""

from __future__ import annotations

import numpy as np
import pytest
from reference_tree import ReferenceTree

from components.body.analysis import ForceData, analyze_markers
from components.body.analysis.markers import MarkerData
from components.fullbody.analysis import analyze_full_body, model_comparison
from components.fullbody.markermap import load_full_body_map
from components.fullbody.model import build_model
from components.fullbody.parameters import FullBodyParameters

MASS, HEIGHT, RATE = 74.0, 1.78, 100.0


def _rise(params):
    """q, dq, ddq (n, 42) of 1 s seated, a 1.4 s rise, 1.6 s standing; feet fixed and flat."""
    names = params.joint_names
    t = np.arange(0.0, 4.0, 1.0 / RATE)
    s = np.clip((t - 1.0) / 1.4, 0.0, 1.0)
    blend = (1 - np.cos(np.pi * s)) / 2
    n = params.n_dof
    q = np.zeros((len(t), n))
    seated = {"pelvis_tilt": 0.15, "hip_flexion": 1.45, "knee_angle": 1.5, "lumbar_extension": -0.35,
              "arm_flex": 0.4, "elbow_flex": 1.6}
    standing = {"pelvis_tilt": -0.05, "hip_flexion": 0.05, "knee_angle": 0.05, "lumbar_extension": -0.05,
                "arm_flex": 0.1, "elbow_flex": 0.3}
    for k, name in enumerate(names):
        base = name.removesuffix("_r").removesuffix("_l")
        if base in seated:
            q[:, k] = seated[base] + (standing[base] - seated[base]) * blend
    # trunk leaning forward in the first half of the rise (flexion momentum), then back
    q[:, names.index("pelvis_tilt")] -= 0.45 * np.sin(np.pi * s) ** 2
    tilt, hip, knee = q[:, names.index("pelvis_tilt")], q[:, names.index("hip_flexion_r")], q[:, names.index("knee_angle_r")]
    for side in "rl":
        q[:, names.index(f"ankle_angle_{side}")] = -(tilt + hip - knee)  # foot flat
    # pelvis translation that keeps the ankles where they are
    model = build_model(params)
    ankle = np.array([model.joint_positions(np.concatenate([[0, 0, 0], qi[3:]]))["foot_r"] for qi in q])
    q[:, :3] = np.array([0.0, 0.0, 0.0]) - ankle + np.array([0.0, 0.07, 0.0])
    dq = np.gradient(q, 1.0 / RATE, axis=0, edge_order=2)
    ddq = np.gradient(dq, 1.0 / RATE, axis=0, edge_order=2)
    return t, q, dq, ddq


@pytest.fixture(scope="module")
def rise():
    params = FullBodyParameters.from_subject(MASS, HEIGHT)
    t, q, dq, ddq = _rise(params)
    model = build_model(params, load_full_body_map())
    rng = np.random.default_rng(11)
    positions = np.array([model.marker_positions(qi) for qi in q]) + rng.normal(0, 0.001, (len(t), 51, 3))
    markers = MarkerData("synthetic_rise.trc", model.marker_names, positions, RATE, 1, t)
    first = analyze_markers(markers, MASS, HEIGHT)
    reference = ReferenceTree(params)
    wrench = np.empty((len(t), 3))
    for i in range(len(t)):
        force, moment = reference.inertial_minus_gravity(q[i], dq[i], ddq[i], first.frame.origin_m)
        wrench[i] = [force @ first.frame.anterior, force @ first.frame.vertical, moment @ first.frame.lateral]
    plate = ForceData("synthetic_plate.csv", t, wrench, None, RATE)
    analysis = analyze_markers(markers, MASS, HEIGHT, forces=plate)
    return analysis, analyze_full_body(analysis, height_m=HEIGHT), q, markers


def test_full_body_reconstruction_matches_the_plate_of_the_independent_dynamics(rise):
    analysis, full, q, _ = rise
    assert len(analysis.rises) == 1
    comparison = model_comparison(analysis, full)
    fb = comparison["rises"][0]["plate_vs_full_body"]
    three = comparison["rises"][0]["plate_vs_3r"]
    print("plate − 36 DOF over the rise: "
          f"R_x {fb['force_x_rms']['value']:.4f} BW, R_y {fb['force_y_rms']['value']:.4f} BW, "
          f"M^O {fb['moment_z_ankle_rms']['value']:.2f} N.m RMS; plate − 3-R: R_x {three['force_x_rms']['value']:.4f} BW, "
          f"R_y {three['force_y_rms']['value']:.4f} BW, M^O {three['moment_z_ankle_rms']['value']:.2f} N.m RMS")
    assert fb["force_x_rms"]["value"] < 0.01 and fb["force_y_rms"]["value"] < 0.01
    assert fb["moment_z_ankle_rms"]["value"] < 5.0
    names = full.model.params.joint_names
    for name in ("hip_flexion_r", "knee_angle_l", "lumbar_extension", "pelvis_tilt", "ankle_angle_r"):
        err = np.degrees(np.sqrt(np.mean((full.reconstruction.q[:, names.index(name)] - q[:, names.index(name)]) ** 2)))
        assert err < 2.0, name


def test_same_recording_same_bits(rise):
    analysis, full, _, _ = rise
    again = analyze_full_body(analysis, height_m=HEIGHT)
    assert np.array_equal(again.reconstruction.q, full.reconstruction.q)
    assert np.array_equal(again.motion.wrench, full.motion.wrench)


def test_a_z_up_lab_gives_the_same_analysis(rise):
    """The same markers in a +Z-up lab (as C3D files have them): same angles, same wrench."""
    analysis, full, _, markers = rise
    to_z_up = np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])
    turned = MarkerData("z_up.c3d", markers.names, markers.positions_m @ to_z_up.T, RATE, 2, markers.time_s)
    other = analyze_full_body(analyze_markers(turned, MASS, HEIGHT), height_m=HEIGHT)
    names = full.model.params.joint_names
    joints = [k for k, n in enumerate(names) if not n.startswith("pelvis")]
    assert np.max(np.abs(other.reconstruction.q[:, joints] - full.reconstruction.q[:, joints])) < 1e-3
    weight = MASS * 9.81
    assert np.max(np.abs(other.motion.wrench[:, :2] - full.motion.wrench[:, :2])) < 0.002 * weight
    assert np.max(np.abs(other.motion.wrench[:, 2] - full.motion.wrench[:, 2])) < 1.0


def test_plug_in_gait_markers_choose_their_map_and_see_head_and_wrists():
    """Plug-in Gait names pick the shipped Plug-in Gait map; its head and finger markers make
    the neck and wrists observed (no pull to neutral), so their motion comes back."""
    from components.fullbody.markermap import choose_full_body_map, load_full_body_map as load
    from components.fullbody.markermap import MAPS_DIR
    from components.fullbody.reconstruction import calibrate, reconstruct

    params = FullBodyParameters.from_subject(MASS, HEIGHT)
    t, q, _, _ = _rise(params)
    names = params.joint_names
    for name, amplitude in (("neck_extension", 0.3), ("neck_rotation", 0.4), ("wrist_flex_r", 0.5)):
        q[:, names.index(name)] = amplitude * np.sin(np.pi * t / 2)
    pig = load(MAPS_DIR / "plug_in_gait.yaml")
    truth = build_model(params, pig)
    present = [k for k, n in enumerate(truth.marker_names) if n != "LBAK"]  # the set has no LBAK
    positions = np.array([truth.marker_positions(qi) for qi in q])[:, present]
    markers = MarkerData("pig.c3d", tuple(truth.marker_names[k] for k in present), positions, RATE, 1, t)
    chosen = choose_full_body_map(markers.names, markers.source)
    assert chosen.name == "plug_in_gait"
    model, measured = calibrate(markers, chosen, MASS, HEIGHT)
    rec = reconstruct(model, measured)
    for name in ("neck_extension", "neck_rotation", "wrist_flex_r", "knee_angle_r", "lumbar_extension"):
        err = np.degrees(np.sqrt(np.mean((rec.q[:, names.index(name)] - q[:, names.index(name)]) ** 2)))
        assert err < 2.0, (name, err)
    assert rec.overall_rms_m < 0.002


def test_cli_both_models_with_a_plate(rise, tmp_path):
    """``cosim analyze --model both --forces`` end to end: files, Fig. 4 with the plate, summary."""
    import json
    import subprocess
    import sys

    import pandas as pd

    from components.body.analysis.markers import write_trc

    analysis, _, _, markers = rise
    trc = write_trc(tmp_path / "rise.trc", list(markers.names), markers.positions_m, RATE)
    plate = analysis.plate
    pd.DataFrame({"time": plate.time_s, "plate.force_x": plate.wrench[:, 0], "plate.force_y": plate.wrench[:, 1],
                  "plate.moment_z_ankle": plate.wrench[:, 2]}).to_csv(tmp_path / "plate.csv", index=False)
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "cosim.cli", "analyze", str(trc), "--mass", str(MASS), "--height",
                             str(HEIGHT), "--forces", str(tmp_path / "plate.csv"), "--model", "both", "--out", str(out)],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "full body (36 + 6 DOF)" in result.stdout
    summary = json.loads((out / "summary.json").read_text())
    rise_entry = summary["model_comparison"]["rises"][0]
    assert rise_entry["plate_vs_full_body"]["force_y_rms"]["value"] < 0.01
    assert summary["plate"] is not None and summary["full_body"]["reconstruction"]["residual_rms_m"]["value"] < 0.003
    table = pd.read_csv(out / "fullbody_trajectories.csv")
    assert len(table) == markers.n_frames and "q_knee_angle_r" in table and "moment_z_ankle" in table
    for name in ("fig4_wrench.png", "fig5_angular_momentum.png", "fullbody_joints.png", "joints.png"):
        assert (out / name).stat().st_size > 0
