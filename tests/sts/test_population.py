"""The population and seat-height sweeps: what they plan, the subject each run carries, the slopes."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from components.body.anthropometrics import knee_height_m
from components.body.plant import resolve_body
from components.sts.adaptation import slopes
from cosim.sweep.design import plan_runs
from cosim.sweep.resolve import resolve_scenario
from cosim.sweep.spec import load_sweep

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_the_population_sweep_gives_each_run_one_subject_for_body_and_controllers():
    spec, base, base_file = load_sweep(SCENARIOS / "sweep_population.yaml")
    runs = plan_runs(spec)
    assert len(runs) >= 200 and spec.design == "lhs"
    for plan in runs[:: 37]:
        scenario = resolve_scenario(base, plan, str(base_file))
        point = plan.point
        body = scenario["components"]["body"]["parameters"]
        controller = scenario["components"]["controller"]["options"]
        mass = point["bmi"] * point["height_m"] ** 2
        assert body["mass_kg"] == pytest.approx(mass) and body["height_m"] == point["height_m"]
        assert controller["mass_kg"] == body["mass_kg"] and controller["height_m"] == body["height_m"]
        params, values = resolve_body(body)
        assert values["seat_height_m"] == pytest.approx(point["seat_knee_fraction"] * knee_height_m(params))
        if point["controller"] == "PD":  # its path is planned from the body's own start
            assert controller["ankle_behind_knee_m"] == body["ankle_behind_knee_m"] == point["ankle_behind_knee_m"]
            assert controller["seat_height_knee_fraction"] == body["seat_height_knee_fraction"]
    for axis, (low, high) in {"height_m": (1.50, 2.00), "bmi": (18.0, 35.0), "seat_knee_fraction": (0.80, 1.25),
                              "ankle_behind_knee_m": (0.0, 0.15)}.items():
        values = np.array([run.point[axis] for run in runs])
        assert low <= values.min() and values.max() <= high


def test_the_seat_height_sweep_loads():
    spec, base, base_file = load_sweep(SCENARIOS / "sweep_seat_height.yaml")
    assert len(plan_runs(spec)) == 7 * 3 * 2


def test_slopes_recover_a_known_linear_law_with_the_other_axes_held():
    rng = np.random.default_rng(3)
    n = 60
    table = pd.DataFrame({"seat_knee_fraction": rng.uniform(0.8, 1.25, n), "height_m": rng.uniform(1.5, 2.0, n),
                          "controller": "QP", "outcome": "stood"})
    table["peak_knee_extensor_torque_nm_per_kg"] = 2.0 - 0.8 * table.seat_knee_fraction + 0.3 * table.height_m
    table["peak_trunk_flexion_deg"] = 80 - 30 * table.seat_knee_fraction + rng.normal(0, 0.5, n)
    table["rise_time_s"] = 1.0 + 0.5 * table.seat_knee_fraction  # the wrong way for people
    table.loc[0, "outcome"] = "stayed_seated"
    table.loc[0, "rise_time_s"] = 100.0  # a run that did not stand does not count
    result = slopes(table, ["height_m"]).set_index("metric")
    assert result.loc["peak_knee_extensor_torque_nm_per_kg", "slope"] == pytest.approx(-0.8)
    assert result.loc["peak_trunk_flexion_deg", "slope"] == pytest.approx(-30, abs=1.0)
    assert result.loc["rise_time_s", "slope"] == pytest.approx(0.5)
    assert list(result["as_people"]) == [True, True, False]
    assert (result["runs"] == n - 1).all()


def test_peak_time_is_the_time_of_the_largest_magnitude():
    from cosim.sweep.expressions import evaluate

    frame = pd.DataFrame({"time": [0.0, 0.1, 0.2, 0.3], "body.tau_knee": [1.0, -5.0, 4.0, 0.0]})
    assert evaluate('peak_time("body.tau_knee") - seat_off_s', {"seat_off_s": 0.05}, frame) == pytest.approx(0.05)
