"""Latency compensation end to end: the nominal rise through the master (slow)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.run import run_scenario
from cosim.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
SUMMARY = {"postprocess": "components.sts.report:summarize", "record.period_s": 0.01}
PREDICTOR = {"components.controller.options.max_latency_compensation_s": 0.2}


@pytest.fixture
def summary(tmp_path):
    """``summary(name, **overrides)``: the post-processing summary of one run (written to tmp_path)."""
    count = iter(range(100))

    def run(name: str = "sts_nominal", **overrides) -> dict:
        scenario, base = load_scenario(SCENARIOS / f"{name}.yaml", {**SUMMARY, **overrides})
        return run_scenario(scenario, base, name, tmp_path / f"run{next(count)}").summary

    return run


def out_of_range(result: dict) -> list[str]:
    return [key for key, entry in result.items() if isinstance(entry, dict) and entry.get("in_range") is False]


@pytest.mark.slow
def test_compensation_stands_at_twice_the_plain_qps_largest_latency(summary):
    """At 1 ms the plain QP stands with 30 ms (scenarios/sweep_latency_compensation.yaml), not 60."""
    latency = {"links.feedback.latency_s": 0.06}
    plain = summary(**latency)
    compensated = summary(**latency, **PREDICTOR, **{"components.controller.parameters.latency_compensation_s": 0.06})
    assert plain["outcome"]["value"] != "stood"
    assert compensated["outcome"]["value"] == "stood"
    assert out_of_range(compensated) == []
    assert compensated["qp_failures"]["value"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("estimate_s", [0.02, 0.06])
def test_a_half_wrong_estimate_still_beats_the_plain_qp(summary, estimate_s):
    """40 ms of latency at 1 ms: the plain QP does not stand; told 20 or 60 ms, the QP does."""
    latency = {"links.feedback.latency_s": 0.04}
    assert summary(**latency)["outcome"]["value"] != "stood"
    wrong = summary(**latency, **PREDICTOR, **{"components.controller.parameters.latency_compensation_s": estimate_s})
    assert wrong["outcome"]["value"] == "stood"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["sts_sensing_human", "sts_sensing_robot"])
def test_the_sensing_scenarios_stand_with_compensation_and_not_all_without(summary, name):
    compensated = summary(name)
    assert compensated["outcome"]["value"] == "stood"
    assert compensated["min_cop_margin_after_seat_off_m"]["value"] > 0.0
    if name == "sts_sensing_human":  # 40 and 55 ms of delay: beyond the plain QP
        assert summary(name, **{"components.controller.parameters.latency_compensation_s": 0.0})["outcome"]["value"] != "stood"
