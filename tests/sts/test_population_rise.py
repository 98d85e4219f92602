"""The default QP law on subjects and chairs it was not tuned on.

The defaults were chosen on the population draw with seed 3; these subjects are drawn from the
same ranges (``scenarios/sweep_population.yaml``) with seed 101, which played no part in
choosing them. Each run is judged by the sweep's own metric expressions (outcome ``stood``:
valid and standing at the end; ``human_like``: every issue-14 range at once). The previous law
(trunk flexing on after seat-off) had the trunk above 60° in 66 of the 74 rises of such a draw.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from components.sts.population import run_subject

SEED, SAMPLES = 101, 20
SWEEP = Path(__file__).resolve().parents[2] / "scenarios" / "sweep_population.yaml"


def _rows(indices):
    return [run_subject(SEED, SAMPLES, i, sweep=SWEEP) for i in indices]


def test_unseen_subjects_stand_with_every_metric_in_the_human_range():
    rows = _rows(range(4))
    stood = [r for r in rows if r["outcome"] == "stood"]
    human = [r for r in stood if r["human_like"]]
    detail = [(r["index"], r["outcome"], r.get("peak_trunk_flexion_deg"), r.get("seat_off_fraction")) for r in rows]
    assert len(stood) == 4, detail
    assert len(human) >= 3, detail
    # the trunk's flexion peaks near seat-off and stays in the human range
    assert all(25.0 <= r["peak_trunk_flexion_deg"] <= 60.0 for r in stood), detail


@pytest.mark.slow
def test_an_unseen_population_mostly_stands_and_rises_like_people():
    rows = _rows(range(SAMPLES))
    stood = [r for r in rows if r["outcome"] == "stood"]
    human = [r for r in stood if r["human_like"]]
    detail = [(r["index"], r["outcome"], r.get("human_like")) for r in rows]
    assert len(stood) >= 0.75 * SAMPLES, detail
    assert len(human) >= 0.65 * len(stood), detail
    assert all(r["trunk_in_range"] for r in stood), detail
