"""Both controllers stand the subject on unilateral feet (heel and toe contacts that can tip and slide)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module", params=["sts_contact", "sts_pd_contact"])
def rise(request, tmp_path_factory):
    scenario, base = load_scenario(SCENARIOS / f"{request.param}.yaml", {})
    return run_scenario(scenario, base, request.param, tmp_path_factory.mktemp(request.param) / "out")


def test_the_subject_stands_on_contact_feet(rise):
    summary = rise.summary
    assert summary["stood_up"]["value"] is True
    assert 1.2 <= summary["rise_time_s"]["value"] <= 3.0
    assert 1.0 <= summary["peak_feet_vertical_force_bw"]["value"] <= 1.6
    assert summary.get("qp_failures", {"value": 0})["value"] == 0
    frame = rise.frame
    assert np.isfinite(frame.filter(like="controller.tau_").to_numpy()).all()


def test_the_feet_stay_flat_and_in_place_after_seat_off(rise):
    """Heel and toe both carry load once the chair is left (no tip: the feet's CoP stays strictly
    inside the foot, here at least 1 cm from heel and toe), the foot barely turns and slides by
    less than 2 cm."""
    frame = rise.frame
    standing = frame["time"] > rise.summary["seat_off_s"]["value"]
    heel, toe = frame["body.heel_normal_force"][standing], frame["body.toe_normal_force"][standing]
    assert heel.min() > 0.0 and toe.min() > 0.0
    assert np.abs(frame["body.foot_angle"]).max() < 0.03
    assert np.abs(frame["body.foot_x"]).max() < 0.02
    # heel and toe both loaded: the feet's own CoP is strictly inside the foot (the plate's
    # filtered CoP lags behind the heel for ~0.1 s after a dynamic seat release: reported only)
    assert rise.summary["min_cop_margin_after_seat_off_m"]["value"] is not None
    cop = frame["body.cop_x"][standing & (frame["body.cop_valid"] > 0.5)]
    heel_x, toe_x = cop.min(), cop.max()
    from components.body.anthropometrics import BodyParameters

    params = BodyParameters.from_subject(92.0, 1.93)
    assert heel_x > params.heel_x_m + 0.01 and toe_x < params.toe_x_m - 0.01


@pytest.mark.parametrize("name", ["sts_pd_contact", "sts_pd_human"])
def test_the_pd_rise_on_contact_feet_is_physically_valid(name):
    """On heel/toe feet, with ideal actuators and with torque generators, the PD's rise is a
    success: stood, and every validity check clean over the whole run, seated included (the
    feet's CoP in the foot, no sliding, joints inside the human ranges)."""
    from components.sts.report import summarize

    scenario, base = load_scenario(SCENARIOS / f"{name}.yaml", {"postprocess": None})
    summary = summarize(run_scenario(scenario, base, name), None)
    assert summary["outcome"]["value"] == "stood", summary["invalid_because"]["value"]
    assert summary["check_cop_outside_foot"]["value"] < -0.005  # at least 5 mm inside, seated too
