"""Full-body parameters, marker map and reconstruction on synthetic markers (no recording needed)."""

from __future__ import annotations

import numpy as np
import pytest

from components.body.analysis.markers import MarkerData
from components.fullbody.markermap import load_full_body_map
from components.fullbody.model import build_model
from components.fullbody.parameters import DE_LEVA_3D, FullBodyParameters
from components.fullbody.reconstruction import calibrate, reconstruct
from cosim.errors import RecordingError


def test_dof_count_mass_and_de_leva_inertias():
    p = FullBodyParameters.from_subject(92.0, 1.93)  # the paper's subject
    assert p.n_dof == 42 and len(set(p.joint_names)) == 42  # 36 actuated + 6 virtual
    assert p.total_mass_kg == pytest.approx(92.0, rel=1e-12)
    thigh = p.segment("femur_r")
    length = 422.2 / 1741 * 1.93
    _, _, _, r_sag, r_trans, r_long = DE_LEVA_3D["thigh"]
    np.testing.assert_allclose(thigh.inertia_kgm2, thigh.mass_kg * (np.array([r_trans, r_long, r_sag]) / 100 * length) ** 2)
    assert thigh.com_m[1] == pytest.approx(-0.4095 * length)
    # every massive segment has three positive principal moments obeying the triangle inequality
    for seg in p.segments:
        if seg.mass_kg > 0:
            i = np.sort(seg.inertia_kgm2)
            assert i[0] > 0 and i[0] + i[1] >= i[2] * (1 - 1e-9), seg.name


def test_scales_lengthen_segments_and_bad_subjects_are_refused():
    base = FullBodyParameters.from_subject(70.0, 1.75)
    longer = FullBodyParameters.from_subject(70.0, 1.75, {"shank_l": 1.1})
    assert longer.segment("foot_l").origin_m[1] == pytest.approx(1.1 * base.segment("foot_l").origin_m[1])
    assert longer.segment("foot_r").origin_m == base.segment("foot_r").origin_m
    for bad in ({"mass_kg": 5.0, "height_m": 1.7}, {"mass_kg": 70.0, "height_m": 3.5}):
        with pytest.raises(ValueError):
            FullBodyParameters.from_subject(**bad)
    with pytest.raises(ValueError, match="unknown scale group"):
        FullBodyParameters.from_subject(70.0, 1.75, {"tail": 1.0})
    with pytest.raises(ValueError, match="outside"):
        FullBodyParameters.from_subject(70.0, 1.75, {"thigh_r": 10.0})


def test_marker_map_mirrors_and_refuses_bad_files(tmp_path):
    mm = load_full_body_map()
    assert len(mm.markers) == 51
    spec = {m.name: m for m in mm.markers}
    assert spec["L_knee"].segment == "femur_l" and spec["L_knee"].position_m[2] == -spec["r_knee"].position_m[2]
    assert spec["L_HJC"].joint_centre and spec["L.ASIS"].segment == "pelvis"
    cases = {
        "markers: [1, 2]\n": "markers",
        "markers:\n  r_knee: {segment: tail, position: [0, 0, 0]}\n": "markers.r_knee.segment",
        "markers:\n  r_knee: {segment: femur, position: [0, 0]}\n": "markers.r_knee.position",
        "markers:\n  knee: {segment: femur, position: [0, 0, 0]}\n": "markers.knee",
        "mirror: {right: [r_], left: [L_]}\nmarkers:\n  r_knee: {segment: femur, position: [0, 0, 0]}\n"
        "scale_pairs: {thigh: [[r_knee, nose]]}\n": "scale_pairs.thigh",
        "markers: {a: [\n": "",
    }
    for k, (text, key) in enumerate(cases.items()):
        path = tmp_path / f"bad{k}.yaml"
        path.write_text(text)
        with pytest.raises(RecordingError) as err:
            load_full_body_map(path)
        assert err.value.source == str(path) and err.value.key == key, (text, err.value)


def _synthetic_markers(model, q, rate_hz=100.0, noise_m=0.0, seed=0):
    rng = np.random.default_rng(seed)
    positions = np.array([model.marker_positions(qi) for qi in q]) + rng.normal(0, noise_m, (len(q), len(model.marker_names), 3))
    return MarkerData("synthetic.trc", model.marker_names, positions, rate_hz, 1, np.arange(len(q)) / rate_hz)


def test_reconstruction_recovers_a_known_motion():
    """Markers of a known 36-DOF motion (2 mm noise) come back through calibration and IK."""
    truth_params = FullBodyParameters.from_subject(70.0, 1.75)
    truth = build_model(truth_params, load_full_body_map())
    names = truth_params.joint_names
    t = np.arange(0, 1.0, 0.01)
    q = np.zeros((len(t), truth.nq))
    q[:, :3] = [0.1, 0.55, -0.2]
    # seated (start) to standing (end), as a rise; the arms move on their own
    move = {"pelvis_tilt": (0.15, -0.1), "hip_flexion_r": (1.3, 0.1), "hip_flexion_l": (1.2, 0.05),
            "knee_angle_r": (1.4, 0.05), "knee_angle_l": (1.5, 0.1), "ankle_angle_r": (0.1, -0.05),
            "ankle_angle_l": (0.15, 0.0), "lumbar_extension": (-0.4, 0.0), "arm_flex_r": (0.8, 0.3),
            "elbow_flex_l": (1.2, 0.8), "hip_adduction_r": (-0.1, 0.0)}
    for name, (start, end) in move.items():
        q[:, names.index(name)] = start + (end - start) * (1 - np.cos(np.pi * t)) / 2
    markers = _synthetic_markers(truth, q, noise_m=0.002)
    model, measured = calibrate(markers, load_full_body_map(), 70.0, 1.75)
    rec = reconstruct(model, measured)
    errors = {n: np.degrees(np.sqrt(np.mean((rec.q[:, names.index(n)] - q[:, names.index(n)]) ** 2))) for n in move}
    print("RMS error (deg): " + ", ".join(f"{n} {e:.2f}" for n, e in errors.items())
          + f"; marker residual {1e3 * rec.overall_rms_m:.1f} mm")
    assert max(errors.values()) < 2.0
    assert rec.overall_rms_m < 0.004
    assert np.all(rec.q >= model.lower - 1e-12) and np.all(rec.q <= model.upper + 1e-12)


def test_marker_jacobians_are_the_derivatives_of_the_positions():
    model = build_model(FullBodyParameters.from_subject(70.0, 1.75), load_full_body_map())
    q = np.random.default_rng(7).uniform(-0.6, 0.6, model.nq)
    _, jac = model.marker_jacobians(q)
    eps = 1e-6
    step = np.eye(model.nq) * eps
    fd = np.stack([(model.marker_positions(q + step[i]) - model.marker_positions(q - step[i])) / (2 * eps)
                   for i in range(model.nq)], axis=-1)
    np.testing.assert_allclose(jac, fd, atol=1e-8)
    # a marker does not move with the DOF of another limb
    foot = model.marker_names.index("r_toe")
    assert not np.any(jac[foot][:, [model.params.joint_names.index(n) for n in ("knee_angle_l", "arm_flex_r")]])


def test_hostile_marker_files():
    """Missing anatomical markers: one clear error; pelvis unseen at first: the fit starts later."""
    truth = build_model(FullBodyParameters.from_subject(70.0, 1.75), load_full_body_map())
    q = np.zeros((40, truth.nq))
    q[:, 1] = 0.9
    q[:, truth.params.joint_names.index("knee_angle_r")] = np.linspace(0.2, 0.6, 40)
    markers = _synthetic_markers(truth, q, noise_m=0.001)
    keep = [k for k, n in enumerate(markers.names) if n not in ("r_knee", "C7")]
    lacking = MarkerData("lacking.trc", tuple(markers.names[k] for k in keep), markers.positions_m[:, keep],
                         markers.rate_hz, 1, markers.time_s)
    with pytest.raises(RecordingError) as err:
        calibrate(lacking, load_full_body_map(), 70.0)
    assert err.value.source == "lacking.trc" and "r_knee" in err.value.message and "C7" in err.value.message
    hidden = markers.positions_m.copy()
    pelvis = [k for k, n in enumerate(markers.names) if n in ("R_HJC", "L_HJC", "r.ASIS", "L.ASIS", "r.PSIS", "L.PSIS")]
    hidden[:10, pelvis] = np.nan
    late = MarkerData("late.trc", markers.names, hidden, markers.rate_hz, 1, markers.time_s)
    model, measured = calibrate(late, load_full_body_map(), 70.0, 1.75)
    rec = reconstruct(model, measured)
    knee = rec.q[:, model.params.joint_names.index("knee_angle_r")]
    assert np.all(np.isfinite(rec.q)) and np.max(np.abs(knee[10:] - q[10:, truth.params.joint_names.index("knee_angle_r")])) < 0.03
    hidden[:, pelvis] = np.nan
    with pytest.raises(RecordingError, match="pelvis markers"):
        calibrate(MarkerData("blind.trc", markers.names, hidden, markers.rate_hz, 1, markers.time_s),
                  load_full_body_map(), 70.0, 1.75)
