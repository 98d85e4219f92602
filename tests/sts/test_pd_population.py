"""The PD baseline stands subjects it was not tuned on, physically valid.

Subjects and chairs are drawn by the population sweep's own Latin hypercube
(``scenarios/sweep_population.yaml``) with a seed that was never used to choose the PD's
gains, margins or plan constraints; each run is the sweep's PD run (its subject reaches the
body, the controller's internal model and the start its path is planned from). A run counts
when its outcome is ``stood``: the body stood and every physical-validity check is clean
(feet never pull the floor, the feet's CoP never leaves the foot, seated included, friction
cones held, joints inside the human ranges).
"""

from __future__ import annotations

import pytest

from components.controller.pd_controller import PLAN_BOUNDS
from components.sts.metrics import HOLD_S
from pd_population import pd_runs, run_summary

#: LHS seed of the test subjects (never used for choosing the PD's settings).
SEED = 31


def outcome(point, scenario, base_file) -> tuple[str, str | None]:
    summary = run_summary(scenario, base_file)
    return summary["outcome"]["value"], summary["invalid_because"]["value"]


@pytest.mark.parametrize("index", range(2))
def test_pd_stands_valid_on_unseen_subjects(index):
    point, scenario, base_file = pd_runs(2, SEED)[index]
    result, why = outcome(point, scenario, base_file)
    assert result == "stood", (point, result, why)


@pytest.mark.slow
def test_pd_stands_valid_on_at_least_80_percent_of_unseen_subjects():
    runs = pd_runs(20, SEED + 1)
    results = [outcome(*run) for run in runs]
    failed = [(run[0], r) for run, r in zip(runs, results) if r[0] != "stood"]
    assert len(failed) <= 0.2 * len(runs), failed


def test_the_population_runs_last_long_enough_for_the_slowest_planned_rise():
    """A PD path at its slowest (onset, longest flexion and rise) is over, with the standing
    hold and a settling allowance, before the population scenario ends: a slow rise is never
    cut off as ``did_not_finish``."""
    point, scenario, base_file = pd_runs(1, SEED)[0]
    options = scenario["components"]["controller"].get("parameters") or {}
    onset = options.get("onset_s", 0.2)
    slowest = onset + PLAN_BOUNDS["flexion_duration_s"][1] + PLAN_BOUNDS["rise_duration_s"][1]
    assert scenario["duration_s"] >= slowest + HOLD_S + 0.5
