"""Readers and their errors: TRC/C3D markers, force files, marker maps, gaps, the CLI verb."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from synthetic_recording import MASS_KG, RATE_HZ

from components.body.analysis import AnalysisOptions, analyze_recording, read_markers, write_trc
from components.body.analysis.dynamics import inverse_dynamics
from components.body.analysis.synthetic import synthetic_markers
from components.forceplate.offline import zero_phase_lowpass
from cosim.cli import main
from cosim.errors import RecordingError


def _analyze_cli(capsys, *args) -> tuple[int, str, str]:
    code = main(["analyze", *map(str, args)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _one_line_error(capsys, path: Path, *args) -> str:
    code, _, err = _analyze_cli(capsys, path, "--mass", MASS_KG, *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{path}: "), err
    return lines[0]


def test_trc_in_metres_reads_like_millimetres(synthetic, tmp_path):
    metres = write_trc(tmp_path / "m.trc", synthetic.names, synthetic.positions_m, RATE_HZ, units="m")
    a, b = read_markers(synthetic.trc), read_markers(metres)
    assert a.names == b.names and a.rate_hz == b.rate_hz == RATE_HZ and a.vertical_axis == 1
    assert np.allclose(a.positions_m, b.positions_m, atol=1e-5)


def test_cli_writes_trajectories_figures_and_summary(synthetic, tmp_path, capsys):
    out = tmp_path / "out"
    code, stdout, _ = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--out", out, "--quiet")
    assert code == 0
    for name in ("trajectories.csv", "summary.json", "fig4_wrench.png", "fig5_angular_momentum.png", "joints.png", "zmp.png"):
        assert (out / name).stat().st_size > 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["marker_map"] == "opencap" and len(summary["rises"]) == 1
    frame = pd.read_csv(out / "trajectories.csv")
    assert {"time", "q_knee", "angular_momentum_com", "force_y", "moment_z_ankle", "zmp_x"} <= set(frame.columns)
    assert len(frame) == synthetic.positions_m.shape[0]


def test_unknown_unit_is_a_one_line_error(synthetic, tmp_path, capsys):
    bad = tmp_path / "furlongs.trc"
    lines = synthetic.trc.read_text().splitlines()
    lines[2] = lines[2].replace("\tmm\t", "\tfurlong\t")
    bad.write_text("\n".join(lines))
    message = _one_line_error(capsys, bad)
    assert "Units" in message and "furlong" in message


def test_missing_marker_is_named(synthetic, tmp_path, capsys):
    keep = [i for i, n in enumerate(synthetic.names) if n != "L_HJC"]
    bad = write_trc(tmp_path / "no_hjc.trc", [synthetic.names[i] for i in keep], synthetic.positions_m[:, keep], RATE_HZ)
    message = _one_line_error(capsys, bad)
    assert "L_HJC" in message and "--marker-map" in message


def test_map_naming_markers_absent_from_the_file(synthetic, tmp_path, capsys):
    marker_map = tmp_path / "map.yaml"
    marker_map.write_text("name: mine\nlandmarks:\n  ankle: [r_ankle]\n  knee: [r_knee]\n  hip: [R_HJC]\n"
                          "  head: [HEAD_TOP]\n")
    message = _one_line_error(capsys, synthetic.trc, "--marker-map", marker_map)
    assert "HEAD_TOP" in message and "mine" in message


def test_map_with_an_unknown_landmark_is_refused(synthetic, tmp_path):
    marker_map = tmp_path / "map.yaml"
    marker_map.write_text("landmarks:\n  ankle: [r_ankle]\n  knee: [r_knee]\n  hip: [R_HJC]\n  elbow: [R_elbow]\n")
    with pytest.raises(RecordingError, match="landmarks.elbow: unknown landmark"):
        analyze_recording(synthetic.trc, MASS_KG, marker_map=marker_map)


def test_one_sided_map_works(synthetic, tmp_path):
    marker_map = tmp_path / "right.yaml"
    marker_map.write_text("landmarks:\n  ankle: r_ankle\n  knee: r_knee\n  hip: R_HJC\n  shoulder: R_Shoulder\n")
    analysis = analyze_recording(synthetic.trc, MASS_KG, marker_map=marker_map)
    assert np.sqrt(np.mean(np.degrees(analysis.motion.q - synthetic.rise.q) ** 2)) < 1.0


def _with_gap(synthetic, folder: Path, marker: str, start: int, length: int) -> Path:
    positions = synthetic.positions_m.copy()
    positions[start:start + length, synthetic.names.index(marker)] = np.nan
    return write_trc(folder / f"gap{length}.trc", synthetic.names, positions, RATE_HZ)


def test_short_gaps_are_interpolated_and_reported(synthetic, tmp_path):
    path = _with_gap(synthetic, tmp_path, "R_HJC", 120, 8)  # mid-rise, 80 ms
    analysis = analyze_recording(path, MASS_KG)
    assert analysis.filled_frames == {"R_HJC": 8}
    assert np.sqrt(np.mean(np.degrees(analysis.motion.q - synthetic.rise.q) ** 2, axis=0)).max() < 1.0


def test_long_gaps_are_refused(synthetic, tmp_path, capsys):
    path = _with_gap(synthetic, tmp_path, "R_HJC", 120, 30)
    message = _one_line_error(capsys, path)
    assert "R_HJC" in message and "gap of 30 frames" in message and "frames 121-150" in message
    # A longer limit lets it through.
    assert analyze_recording(path, MASS_KG, options=AnalysisOptions(max_gap_frames=30)).filled_frames == {"R_HJC": 30}


def test_height_out_of_range_and_table_lengths(synthetic, capsys):
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--height", "3.1")
    assert code == 2 and "height_m" in err and len(err.strip().splitlines()) == 1
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--lengths", "table")
    assert code == 2 and "height" in err
    table = analyze_recording(synthetic.trc, MASS_KG, height_m=1.80, options=AnalysisOptions(lengths="table"))
    assert np.sqrt(np.mean(np.degrees(table.motion.q - synthetic.rise.q) ** 2, axis=0)).max() < 1.0


def _plate_from_truth(synthetic):
    """The inertial − gravity wrench of the true motion, as a plate under subject and chair reads it."""
    return inverse_dynamics(synthetic.body, synthetic.rise.time_s, synthetic.rise.q, synthetic.rise.dq, synthetic.rise.ddq).wrench


def test_force_csv_is_compared_and_chair_force_gives_seat_off(synthetic, tmp_path):
    truth = _plate_from_truth(synthetic)
    t = synthetic.rise.time_s
    weight = MASS_KG * synthetic.params.gravity_m_s2
    release = 0.95
    chair = np.where(t < release, 0.5 * weight, 0.0)
    csv = tmp_path / "plate.csv"
    pd.DataFrame({"time": t, "plate.force_x": truth[:, 0], "plate.force_y": truth[:, 1],
                  "plate.moment_z_ankle": truth[:, 2], "chair_force_y": chair}).to_csv(csv, index=False)
    analysis = analyze_recording(synthetic.trc, MASS_KG, forces=csv)
    rise = analysis.rises[0]
    assert rise.seat_off_source == "chair force" and rise.seat_off_s == pytest.approx(release, abs=0.011)
    inside = (t > 0.15) & (t < t[-1] - 0.15)
    error = np.sqrt(np.mean((analysis.motion.wrench - analysis.plate.wrench)[inside, :2] ** 2, axis=0)) / weight
    assert np.all(error < 0.03)


def test_force_csv_errors(synthetic, tmp_path, capsys):
    csv = tmp_path / "short.csv"
    pd.DataFrame({"time": [0.0, 0.01], "force_x": [0, 0], "force_y": [1, 1]}).to_csv(csv, index=False)
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--forces", csv)
    assert code == 2 and err.startswith(f"{csv}: columns: missing moment_z_ankle")
    pd.DataFrame({"time": [0.0, 0.01], "force_x": [0, 0], "force_y": [1, 1], "moment_z_ankle": [0, 0]}).to_csv(csv, index=False)
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--forces", csv)
    assert code == 2 and "forces cover 0.000-0.010 s" in err


def test_c3d_markers_and_force_platform(synthetic, tmp_path):
    """A Z-up C3D with the subject facing +x over one plate: markers, plate and the model agree."""
    from c3d_writer import write_c3d

    names, positions = synthetic_markers(synthetic.body, synthetic.rise.q, noise_m=0.002, seed=3, heading_rad=0.0,
                                         vertical_axis=2, lab_offset_m=(0.4, 0.0, 0.0))
    truth = _plate_from_truth(synthetic)
    n = len(truth)
    # Sagittal (x forward, y up) is lab (x, z); the plate feels the opposite of the force on the subject.
    on_plate = -np.column_stack([truth[:, 0], np.zeros(n), truth[:, 1]])
    cop = np.column_stack([0.4 + truth[:, 2] / truth[:, 1], np.zeros(n), np.zeros(n)])
    path = write_c3d(tmp_path / "rise.c3d", names, positions, RATE_HZ, plate_force_n=on_plate, plate_cop_m=cop)

    markers = read_markers(path)
    assert markers.vertical_axis == 2 and markers.rate_hz == RATE_HZ
    assert np.allclose(markers.positions_m, positions, atol=1e-4)
    analysis = analyze_recording(path, MASS_KG, forces=path)
    assert analysis.frame.anterior == pytest.approx([1.0, 0.0, 0.0], abs=2e-3)
    assert "reversed" in analysis.plate.sign_note
    weight = MASS_KG * synthetic.params.gravity_m_s2
    t = synthetic.rise.time_s
    inside = (t > 0.15) & (t < t[-1] - 0.15)
    # The plate channels come back as the truth, filtered like the motion.
    assert analysis.plate.wrench == pytest.approx(zero_phase_lowpass(truth, RATE_HZ), abs=0.1)
    model_error = np.sqrt(np.mean((analysis.motion.wrench - analysis.plate.wrench)[inside] ** 2, axis=0))
    assert np.all(model_error[:2] < 0.03 * weight)


def test_plug_in_gait_names_pick_the_plug_in_gait_map(synthetic, tmp_path):
    renamed = {"r_ankle": "RANK", "L_ankle": "LANK", "r_knee": "RKNE", "L_knee": "LKNE", "R_HJC": "RHJC",
               "L_HJC": "LHJC", "R_Shoulder": "RSHO", "L_Shoulder": "LSHO"}
    path = write_trc(tmp_path / "pig.trc", [renamed[n] for n in synthetic.names], synthetic.positions_m, RATE_HZ)
    analysis = analyze_recording(path, MASS_KG)
    assert analysis.marker_map.name == "plug_in_gait"
    assert np.sqrt(np.mean(np.degrees(analysis.motion.q - synthetic.rise.q) ** 2, axis=0)).max() < 1.0


def test_not_a_trc_file(tmp_path, capsys):
    bad = tmp_path / "empty.trc"
    bad.write_text("hello\n")
    assert "not a TRC file" in _one_line_error(capsys, bad)
    missing = tmp_path / "absent.c3d"
    assert "no such file" in _one_line_error(capsys, missing)


def test_c3d_gaps_follow_the_same_policy(synthetic, tmp_path):
    from c3d_writer import write_c3d

    positions = synthetic.positions_m.copy()
    positions[100:105, synthetic.names.index("r_knee")] = np.nan
    path = write_c3d(tmp_path / "gap.c3d", synthetic.names, positions, RATE_HZ, up="+Y")
    analysis = analyze_recording(path, MASS_KG)
    assert analysis.markers.vertical_axis == 1 and analysis.filled_frames == {"r_knee": 5}


def test_given_anterior_direction_and_parquet_output(synthetic, tmp_path, capsys):
    heading = 0.6
    direction = f"{np.cos(heading)},0,{np.sin(heading)}"
    out = tmp_path / "given"
    code, _, _ = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--anterior", direction, "--format", "parquet",
                              "--out", out, "--quiet")
    assert code == 0
    frame = pd.read_parquet(out / "trajectories.parquet")
    assert np.sqrt(np.mean(np.degrees(frame["q_knee"].to_numpy() - synthetic.rise.q[:, 1]) ** 2)) < 1.0
    # Facing the other way, the mirrored motion fits as well with the knees bending backwards:
    # refused rather than silently wrong.
    message = _one_line_error(capsys, synthetic.trc, f"--anterior={-np.cos(heading)},0,{-np.sin(heading)}")
    assert "knees bend backwards" in message
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--anterior", "1,0")
    assert code == 2 and err.strip() == "--anterior: 1,0: expected three numbers X,Y,Z (e.g. 1,0,0)"


def test_a_late_plate_is_found_late(synthetic, tmp_path):
    from components.body.analysis.summary import plate_agreement

    truth = _plate_from_truth(synthetic)
    late = np.vstack([np.repeat(truth[:1], 7, axis=0), truth[:-7]])  # 70 ms transport delay
    csv = tmp_path / "late.csv"
    pd.DataFrame({"time": synthetic.rise.time_s, "force_x": late[:, 0], "force_y": late[:, 1],
                  "moment_z_ankle": late[:, 2]}).to_csv(csv, index=False)
    agreement = plate_agreement(analyze_recording(synthetic.trc, MASS_KG, forces=csv))
    assert agreement["plate_lag_s"]["value"] == pytest.approx(0.07, abs=0.011)
    assert agreement["force_y_rms_bw_percent_lag_removed"]["value"] < agreement["force_y_rms_bw_percent"]["value"]


def test_recorded_and_other_rises_side_by_side(synthetic, tmp_path, capsys):
    first = tmp_path / "first"
    assert _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--out", first, "--quiet")[0] == 0
    second = tmp_path / "second"
    code, _, _ = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--out", second, "--quiet",
                              "--compare", first / "trajectories.csv")
    assert code == 0 and (second / "compare.png").stat().st_size > 0
    from components.body.analysis.compare import trace_from_table

    trace = trace_from_table(first / "trajectories.csv")
    analysis_seat_off = json.loads((first / "summary.json").read_text())["rises"][0]["seat_off_s"]["value"]
    assert trace.time_s[0] == pytest.approx(-analysis_seat_off, abs=0.011)
    assert np.mean(trace.force_y_bw) == pytest.approx(1.0)
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"time": [0.0], "q_knee": [0.0]}).to_csv(bad, index=False)
    code, _, err = _analyze_cli(capsys, synthetic.trc, "--mass", MASS_KG, "--out", tmp_path / "third", "--compare", bad)
    assert code == 2 and err.startswith(f"{bad}: columns: missing q_ankle, q_hip, chair_contact")
