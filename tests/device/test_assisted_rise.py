"""Assisted rises end to end (body, the human's controller, plate and the device FMUs through the master).

Each comparison is the same scenario with the device worn and commanding nothing
(``knee_fraction`` 0): the human's effort with and without assistance, nothing else changed.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SUMMARY = {"postprocess": "components.sts.report:summarize", "record.period_s": 0.005}
OFF = {"components.device_controller.parameters.knee_fraction": 0.0}


def summary(name: str, out: Path, **overrides) -> dict:
    scenario, base = load_scenario(SCENARIOS / f"{name}.yaml", {**SUMMARY, **overrides})
    result = run_scenario(scenario, base, name, out)
    return {key: entry["value"] for key, entry in result.summary.items()}


@pytest.mark.slow
@pytest.mark.parametrize("subject", [
    {},  # the nominal subject and chair of the scenario
    {"values.mass_kg": 70.0, "values.height_m": 1.70, "values.seat_height_m": 0.40},  # smaller, lower chair
    {"values.mass_kg": 105.0, "values.height_m": 1.85, "values.seat_height_m": 0.42},  # heavier
], ids=["nominal", "70kg-1.70m-40cm", "105kg-1.85m-42cm"])
def test_moderate_assistance_cuts_the_human_knee_extensor_peak(subject, tmp_path):
    alone = summary("sts_assisted", tmp_path / "alone", **subject, **OFF)
    assisted = summary("sts_assisted", tmp_path / "assisted", **subject)
    print(subject, {k: (alone[k], assisted[k]) for k in (
        "outcome", "peak_knee_extensor_torque_nm_per_kg", "peak_hip_extensor_torque_nm_per_kg",
        "human_positive_work_j", "device_positive_work_j", "min_cop_margin_after_seat_off_m", "rise_time_s")})
    assert alone["outcome"] == "stood" and assisted["outcome"] == "stood"
    reduction = 1.0 - assisted["peak_knee_extensor_torque_nm_per_kg"] / alone["peak_knee_extensor_torque_nm_per_kg"]
    # a third with the PD before its lever-law seated phase; with it the human's peak comes just
    # before seat-off, while the seat still carries load and the device's support is small
    # (components/device/README.md): about a fifth
    assert reduction >= 0.15
    assert assisted["human_positive_work_j"] < alone["human_positive_work_j"]
    # the rest of the rise stays human: rise time and feet force in their ranges, the effort not
    # moved to the hip (the seat-off comes earlier, at about a fifth of the movement: see
    # components/device/README.md)
    assert 1.2 <= assisted["rise_time_s"] <= 3.0
    assert 1.0 <= assisted["peak_feet_vertical_force_bw"] <= 1.6
    assert 0.15 <= assisted["seat_off_fraction"] <= 0.5
    assert assisted["peak_hip_extensor_torque_nm_per_kg"] <= 1.15 * alone["peak_hip_extensor_torque_nm_per_kg"]
    assert assisted["min_cop_margin_after_seat_off_m"] > 0.0


@pytest.mark.slow
def test_a_weak_subject_who_cannot_rise_alone_stands_with_the_device(tmp_path):
    alone = summary("sts_assisted_weak", tmp_path / "alone", **OFF)
    assisted = summary("sts_assisted_weak", tmp_path / "assisted")
    assert alone["outcome"] != "stood" and not alone["stood_up"]
    assert assisted["outcome"] == "stood"
