"""Runs of a population sweep's subjects and chairs in this process, for tests and measurements.

The subjects and chairs are a sweep file's design (e.g. ``scenarios/sweep_population.yaml``,
its Latin hypercube, with another seed or size if asked); each run is resolved, run through the
master and summarised exactly as a sweep's run is, and judged by the sweep's own metric
expressions. The QP controller can run as its FMU or as its CasADi step in this process
(:class:`components.controller.native_qp.NativeQpController`, no build per subject).
"""

from __future__ import annotations

import time
from pathlib import Path

from components.sts.report import summarize
from cosim.run import run_scenario
from cosim.scenario import apply_overrides, validate
from cosim.sweep.expressions import evaluate
from cosim.sweep.design import plan_runs
from cosim.sweep.resolve import resolve_scenario
from cosim.sweep.spec import load_sweep
from cosim.sweep.task import summary_names

#: The per-metric human-range verdicts of the population sweep file.
RANGES = ("rise_time_in_range", "seat_off_in_range", "feet_force_in_range", "hip_in_range", "knee_in_range",
          "trunk_in_range", "knee_timing_in_range")


def pd_runs(samples: int, seed: int, sweep: Path) -> list[tuple[dict, dict, Path]]:
    """``(point, resolved scenario, base file)`` of the PD runs of an LHS draw of ``samples`` points."""
    spec, base, base_file = load_sweep(sweep)
    spec = spec.model_copy(update=dict(seed=seed, samples=samples))
    return [(plan.point, resolve_scenario(base, plan, str(base_file)), base_file)
            for plan in plan_runs(spec) if plan.point["controller"] == "PD"]


def run_summary(scenario: dict, base_file: Path) -> dict:
    """The summary (``components.sts.report.summarize``) of one resolved run, in this process."""
    scenario = validate({**scenario, "postprocess": None}, str(base_file))
    return summarize(run_scenario(scenario, base_file.parent, str(base_file)), None)


def plans(seed: int, samples: int, sweep: Path):
    """The sweep's spec, base and the QP runs of its design (``seed`` and ``samples`` for a random one)."""
    spec, base, base_file = load_sweep(sweep)
    if spec.design != "grid":
        spec = spec.model_copy(update={"seed": seed, "samples": samples})
    return spec, base, base_file, [p for p in plan_runs(spec) if p.point.get("controller") == "QP"]


def run_subject(seed: int, samples: int, index: int, overrides: dict | None = None, fmu: bool = False,
                options: dict | None = None, *, sweep: Path) -> dict:
    """Subject ``index`` of the draw: its axes, outcome, the sweep's metrics and the wall time.

    ``overrides`` are scenario keys, ``options`` controller parameters for this run.
    """
    spec, base, base_file, runs = plans(seed, samples, sweep)
    plan = runs[index]
    raw = apply_overrides(base, {**plan.overrides, **(overrides or {})}, str(base_file))
    controller = raw["components"]["controller"]
    if not fmu:
        raw["components"]["controller"] = {"native": "components.controller.native_qp:NativeQpController",
                                           "options": controller["options"], "period_s": controller["period_s"],
                                           "parameters": controller.get("parameters", {})}
    if options:
        raw["components"]["controller"]["parameters"] = {**raw["components"]["controller"].get("parameters", {}),
                                                         **options}
    raw["postprocess"] = None
    scenario = validate(raw, str(base_file))
    started = time.time()
    row = {"index": index, **plan.point}
    try:
        result = run_scenario(scenario, base_file.parent, str(base_file))
        summary = summarize(result, None)
        names = {**plan.point, **summary_names(summary)}
        row.update({name: evaluate(text, names, result.frame) for name, text in spec.metrics.items()})
        row["why"] = summary.get("invalid_because")
    except Exception as exc:  # noqa: BLE001 - a measurement: report and go on
        row.update(outcome="error", why=str(exc).splitlines()[0][:200])
    row["wall_s"] = time.time() - started
    return row


