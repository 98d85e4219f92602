"""Metrics that can fail, on the runs where their earlier forms were wrong.

* the paper-faithful law (``variant: 1``) never leaves the chair: no verdicts, and what the
  body did is far from the plan the controller reports;
* a 110 kg body under the controller's 92 kg model is still crouched when the 4 s end: no
  verdicts, outcome ``did_not_finish``;
* eq. (1) as the paper checked it: the nominal passes, a 5 % mass error or a shifted trunk
  CoM in the analysis model fails;
* the start: the first torque of either controller holds the seated body, with no step of the
  ground wrench (the PD's seated ankle and knee rows once started at zero: an 82 N step).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from components.body.anthropometrics import BodyParameters
from components.body.plant import BodyPlant
from components.sts import balance
from components.sts.metrics import REFERENCES
from components.sts.report import body_parameters, summarize
from components.sts.signals import Rise
from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def run(name="sts_nominal", **overrides):
    scenario, base = load_scenario(SCENARIOS / f"{name}.yaml", overrides)
    result = run_scenario(scenario, base, name)
    result.summary.update(summarize(result, None))  # the hook, without a result folder
    return result


@pytest.fixture(scope="module")
def nominal():
    return run()


@pytest.fixture(scope="module")
def paper():
    # the paper variant with the drive it was characterised with (the default law's is stronger)
    return run(**{"components.controller.parameters": {"variant": 1.0, "momentum_amplitude": 0.015,
                                                       "momentum_duration_s": 0.4}})


@pytest.fixture(scope="module")
def heavy():
    return run(**{"components.body.parameters.mass_kg": 110.0})


def values(summary):
    return {k: v["value"] for k, v in summary.items()}


def test_nominal_stands_valid_and_rated(nominal):
    s = nominal.summary
    assert s["outcome"]["value"] == "stood" and s["physically_valid"]["value"] is True
    for key in REFERENCES:
        assert s[key]["in_range"] is not None, key
    # the feet's peak is what the literature's 1.0-1.6 BW is about; the plate adds the chair
    assert s["peak_feet_vertical_force_bw"]["in_range"] is True
    assert s["peak_plate_vertical_force_bw"]["value"] >= s["peak_feet_vertical_force_bw"]["value"] - 1e-9


def test_paper_variant_is_not_rated_and_its_tracking_error_is_the_bodys(paper):
    s = paper.summary
    v = values(s)
    print({k: v[k] for k in ("outcome", "motion", "invalid_because", "peak_feet_vertical_force_bw",
                             "peak_plate_vertical_force_bw", "rms_momentum_rate_tracking_error",
                             "rms_plan_momentum_rate_error", "rms_head_height_tracking_error")})
    assert v["motion"] == "stayed_seated" and v["seat_off_s"] is None
    # the CoP of its welded feet leaves the foot: physically invalid
    assert v["outcome"] == "invalid" and "cop_outside_foot" in v["invalid_because"]
    # the old plate peak (chair + feet) sits inside 1.0-1.6 BW and used to be given a tick;
    # the feet carry a third of the weight at most, and nothing is rated
    low, high, _ = REFERENCES["peak_feet_vertical_force_bw"]
    assert low <= v["peak_plate_vertical_force_bw"] <= high
    assert v["peak_feet_vertical_force_bw"] < low
    for key in REFERENCES:
        assert s[key]["in_range"] is None and s[key]["not_rated"].startswith("outcome invalid"), key
    # the plan meets its reference; the body does not
    assert v["rms_plan_momentum_rate_error"] < 1.0
    assert v["rms_momentum_rate_tracking_error"] > 10.0
    assert v["rms_head_height_tracking_error"] > 0.3


def test_heavy_body_under_a_lighter_model_did_not_finish_and_is_not_rated(heavy):
    s = heavy.summary
    v = values(s)
    print({k: v[k] for k in ("outcome", "seat_off_s", "peak_feet_vertical_force_bw", "peak_knee_extensor_torque_nm_per_kg")})
    assert v["seat_off_s"] is not None and v["stood_up"] is False
    assert v["outcome"] == "did_not_finish"
    low, high, _ = REFERENCES["peak_feet_vertical_force_bw"]
    assert low <= v["peak_feet_vertical_force_bw"] <= high  # would have had a tick
    for key in REFERENCES:
        assert s[key]["in_range"] is None, key


def test_eq1_offline_check_passes_the_nominal_and_fails_wrong_analysis_models(nominal):
    rise = Rise.from_frame(nominal.frame, body_parameters(nominal.info))
    frame = nominal.frame
    plate_input = np.column_stack([frame[f"plate.ground_{c}"] + frame[f"plate.chair_{c}"] for c in ("fx", "fy", "mz")])
    right = balance.check(rise, plate_input)
    params = rise.params
    heavier = balance.check(rise, plate_input, BodyParameters.from_subject(1.05 * params.mass_kg, params.height_m))
    hat = dataclasses.replace(params.hat, com_from_proximal_m=params.hat.com_from_proximal_m + 0.05)
    shifted = balance.check(rise, plate_input, dataclasses.replace(params, hat=hat))
    print(f"eq. (1) nominal: {100 * right.force_residual_bw:.3f} % BW, {right.moment_residual_nm:.2f} N.m; "
          f"5 % heavier model: {100 * heavier.force_residual_bw:.2f} % BW; HAT CoM 5 cm further: "
          f"{100 * shifted.force_residual_bw:.3f} % BW, {shifted.moment_residual_nm:.2f} N.m")
    assert nominal.summary["eq1_force_residual_bw"]["value"] == pytest.approx(right.force_residual_bw)
    assert right.force_residual_bw <= 0.02
    assert heavier.force_residual_bw > 0.04
    assert shifted.moment_residual_nm > 5 * right.moment_residual_nm


@pytest.fixture(scope="module")
def pd():
    return run("sts_pd")


@pytest.mark.parametrize("controller", ["nominal", "pd"])
def test_the_first_torque_holds_the_seated_body_without_a_jolt(controller, request):
    nominal = request.getfixturevalue(controller)
    frame = nominal.frame
    body = nominal.info["scenario"]["components"]["body"]["parameters"]
    static = BodyPlant(body).static_torques
    first = np.array([frame[f"controller.tau_{j}"].iloc[0] for j in ("ankle", "knee", "hip")])
    print(f"body's static torques {np.round(static, 2)}, controller's first {np.round(first, 2)} N.m")
    # equal up to the two models' seat point (the body's force acts below its contact sphere's centre)
    np.testing.assert_allclose(first, static, atol=2.0)
    weight = body_parameters(nominal.info).mass_kg * 9.81
    ground = frame[["body.ground_fx", "body.ground_fy", "body.ground_mz"]].to_numpy()
    step = np.abs(np.diff(ground[:20], axis=0)).max(axis=0)
    print(f"largest ground wrench change per 1 ms over the first 20 ms: {np.round(step, 2)}")
    assert step[0] < 0.01 * weight and step[1] < 0.01 * weight and step[2] < 5.0


def test_a_run_too_short_for_the_offline_filter_still_gets_its_report(tmp_path):
    scenario, base = load_scenario(SCENARIOS / "sts_nominal.yaml", {"duration_s": 0.015})  # 16 samples
    result = run_scenario(scenario, base, "sts_nominal", tmp_path / "out")
    assert result.summary["outcome"]["value"] == "stayed_seated"
    assert "eq1_force_residual_bw" not in result.summary
    assert (tmp_path / "out" / "report.html").is_file() and (tmp_path / "out" / "fig4_wrench.png").is_file()


def test_eq1_holds_on_feet_that_slide_when_the_check_sees_the_slide():
    """Contact feet slide and rock on their heel and toe pads: the motion side uses the shank's
    angle to the ground and the foot's slide (as markers would) and the check still passes."""
    scenario, base = load_scenario(SCENARIOS / "sts_contact.yaml", {})
    result = run_scenario(scenario, base, "sts_contact")
    summary = summarize(result, None)
    print(f"contact feet: eq. (1) {100 * summary['eq1_force_residual_bw']['value']:.2f} % BW, "
          f"{summary['eq1_moment_residual_nm']['value']:.2f} N.m; outcome {summary['outcome']['value']}")
    # 3.9 % with the default law's faster, population-set rise (2 % before issue 14)
    assert summary["eq1_force_residual_bw"]["value"] <= 0.045
