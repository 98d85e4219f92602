"""Sit-to-stand end to end: the real body, controller FMUs and force plate FMU through the master."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import signal

from components.forceplate.filter_design import lowpass_sos
from components.forceplate.parameters import BuildOptions
from components.sts.report import body_parameters
from components.sts.signals import Rise
from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
NOISE_FREE_PLATE = {f"components.plate.parameters.{name}_{channel}": 0.0
                    for name in ("noise_std", "quantum") for channel in ("force_x", "force_y", "moment_z")}


def run(name: str, out: Path | None = None, **overrides):
    scenario, base = load_scenario(SCENARIOS / f"{name}.yaml", overrides)
    return run_scenario(scenario, base, name, out)


@pytest.fixture(scope="module")
def pd_rise(tmp_path_factory):
    return run("sts_pd", tmp_path_factory.mktemp("sts_pd") / "out", **NOISE_FREE_PLATE)


def test_pd_baseline_stands_the_subject_up_with_an_unscripted_seat_off(pd_rise):
    summary = pd_rise.summary
    assert summary["stood_up"]["value"] is True
    assert summary["seat_off_s"]["value"] is not None
    assert 1.2 <= summary["rise_time_s"]["value"] <= 3.0
    for figure in ("joints.png", "fig4_wrench.png", "fig5_angular_momentum.png", "cop.png", "stick_strip.png",
                   "motion.gif", "report.html"):
        assert (pd_rise.folder / figure).stat().st_size > 0


def test_pd_baseline_keeps_the_cop_inside_the_foot(pd_rise):
    assert pd_rise.summary["min_cop_margin_after_seat_off_m"]["value"] >= 0.0
    # seated too: every validity check clean, so the rise counts as stood
    assert pd_rise.summary["physically_valid"]["value"] is True, pd_rise.summary["invalid_because"]["value"]
    assert pd_rise.summary["outcome"]["value"] == "stood"


def test_fig4_plate_equals_the_inertial_minus_gravity_wrench(pd_rise):
    """Paper eq. (1) through the sensor: the noise-free plate reads the filtered inertial − gravity
    force (1 % of body weight), and the unfiltered contact wrench equals it to rounding."""
    frame = pd_rise.frame
    rise = Rise.from_frame(frame, body_parameters(pd_rise.info))
    computed = rise.inertial_minus_gravity()[:, :2]
    contact = (rise.ground + rise.chair)[:, :2]
    weight = rise.weight_n
    assert np.max(np.abs(contact - computed)) < 1e-6 * weight

    options = BuildOptions()
    every = int(round(1.0 / options.sample_rate_hz / 1e-3))
    sampled = computed[::every]  # what the plate samples at t_k = k / 100 Hz
    sos = lowpass_sos(options)
    filtered = np.column_stack([
        signal.sosfilt(sos, sampled[:, i], zi=signal.sosfilt_zi(sos) * sampled[0, i])[0] for i in range(2)])
    # the plate's sample k is visible from t_(k+1): compare with the recorded rows there
    measured = frame[["plate.force_x", "plate.force_y"]].to_numpy()[every::every]
    n = min(len(measured), len(filtered))
    error = np.max(np.abs(measured[:n] - filtered[:n]))
    assert error < 0.01 * weight
    lag_error = np.max(np.abs(measured[:n] - sampled[1: n + 1]))
    assert lag_error > error, "the unfiltered comparison shows the filter lag"


def test_body_fmu_gives_the_native_body_trajectory(tmp_path):
    pytest.importorskip("pythonfmu")
    native = run("sts_nominal", duration_s=1.5).frame
    fmu = run("sts_body_fmu", duration_s=1.5).frame
    columns = [c for c in native.columns if c.startswith("body.")]
    np.testing.assert_allclose(fmu[columns].to_numpy(), native[columns].to_numpy(), rtol=0, atol=1e-9)


def test_qp_controller_stands_the_subject_up_with_the_cop_in_the_foot(tmp_path):
    """The nominal scenario under the default QP law: an emergent seat-off and a valid rise.

    Seat-off is the chair contact released by the plant (never scripted); the body's CoP stays
    in the foot from then on; the torques respect the controller's
    limits; the timing and the peak force are those of healthy adults.
    """
    from components.controller.parameters import TORQUE_LIMIT_PER_KG
    from components.controller.qp_controller import controller_body
    from components.sts.metrics import REFERENCES

    result = run("sts_nominal", tmp_path / "out")
    summary = result.summary
    frame = result.frame
    assert summary["stood_up"]["value"] is True
    assert summary["seat_off_s"]["value"] is not None
    contact = frame["body.chair_contact"].to_numpy()
    assert contact[0] > 0.5 and contact[-1] < 0.5
    # The body's own CoP (its feet's ground wrench) stays in the foot after seat-off. The plate,
    # under chair and feet and read through its 5 Hz filter, lags the chair's load behind the
    # heel for ~0.1 s after a dynamic seat release (seat_release_capture_fraction = 1): its
    # margin is reported, not required (components/controller/README.md, item 3).
    from components.body.anthropometrics import BodyParameters

    params = BodyParameters.from_subject(92.0, 1.93)
    valid = frame["body.cop_valid"].to_numpy() > 0.5
    cop = frame["body.cop_x"].to_numpy()[valid]
    assert valid.any() and params.heel_x_m < cop.min() and cop.max() < params.toe_x_m
    # the summary's margin is the feet's own CoP; the plate's lagging one is reported apart
    assert summary["min_cop_margin_after_seat_off_m"]["value"] > 0.0
    assert summary["min_plate_cop_margin_after_seat_off_m"]["value"] is not None
    assert summary["qp_failures"]["value"] == 0
    mass = controller_body(92.0, 1.93).total_mass_kg
    for joint in ("ankle", "knee", "hip"):
        limit = TORQUE_LIMIT_PER_KG[f"tau_max_{joint}"] * mass
        assert np.abs(frame[f"controller.tau_{joint}"].to_numpy()).max() <= limit * (1 + 1e-9)
    for key in ("rise_time_s", "seat_off_fraction", "peak_feet_vertical_force_bw"):
        low, high, _ = REFERENCES[key]
        assert low <= summary[key]["value"] <= high, key
