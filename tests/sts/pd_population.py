"""PD runs of the population sweep for other LHS seeds: what the population test and benchmark share.

Each run is the sweep's own PD run (``scenarios/sweep_population.yaml``, its Latin hypercube
with another ``seed`` and ``samples``): the subject reaches the body, the controller's internal
model and the seated start its path is planned from, exactly as in ``cosim sweep``.
"""

from __future__ import annotations

from pathlib import Path

from components.sts.report import summarize
from cosim.run import run_scenario
from cosim.scenario import validate
from cosim.sweep.design import plan_runs
from cosim.sweep.resolve import resolve_scenario
from cosim.sweep.spec import load_sweep

SWEEP = Path(__file__).resolve().parents[2] / "scenarios" / "sweep_population.yaml"


def pd_runs(samples: int, seed: int) -> list[tuple[dict, dict, Path]]:
    """``(point, resolved scenario, base file)`` of the PD runs of an LHS draw of ``samples`` points."""
    spec, base, base_file = load_sweep(SWEEP)
    spec = spec.model_copy(update=dict(seed=seed, samples=samples))
    return [(plan.point, resolve_scenario(base, plan, str(base_file)), base_file)
            for plan in plan_runs(spec) if plan.point["controller"] == "PD"]


def run_summary(scenario: dict, base_file: Path) -> dict:
    """The summary (``components.sts.report.summarize``) of one resolved run, in this process."""
    scenario = validate({**scenario, "postprocess": None}, str(base_file))
    return summarize(run_scenario(scenario, base_file.parent, str(base_file)), None)
