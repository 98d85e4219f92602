"""A population of subjects and chairs under the QP controller, run in this process.

The subjects and chairs are the Latin hypercube of ``scenarios/sweep_population.yaml`` (with
another seed or size if asked); each run goes through the master and the summary exactly as a
sweep's run does and is judged by the sweep's own metric expressions. The controller is either
its FMU (as ``cosim sweep`` builds it, one per subject) or its CasADi step, the function the FMU
is generated from, as a native component (no build per subject). Used by
``tests/sts/test_population_rise.py`` and ``benchmarks/population_qp.py``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from functools import lru_cache
from pathlib import Path

import numpy as np

from cosim.component import Component, Variable

ROOT = Path(__file__).resolve().parents[2]
SWEEP = ROOT / "scenarios" / "sweep_population.yaml"
#: The per-metric human-range verdicts of the sweep file.
RANGES = ("rise_time_in_range", "seat_off_in_range", "feet_force_in_range", "hip_in_range", "knee_in_range",
          "trunk_in_range", "knee_timing_in_range")
# the native component is named by module:Class, so this module must be importable by name
if str(Path(__file__).resolve().parent) not in sys.path:
    sys.path.insert(0, str(Path(__file__).resolve().parent))


@lru_cache(maxsize=4)
def _step(mass_kg: float, height_m: float):
    from components.controller.qp_controller import controller_body, make_step, qp_controller_spec

    spec = qp_controller_spec(mass_kg=mass_kg, height_m=height_m)
    return make_step(controller_body(mass_kg, height_m)), spec


class NativeQpController(Component):
    """The QP controller's sampled step (``make_step``) as an in-process component.

    Same ports, parameters and sampling as the FMU (one sample per ``do_step`` at its start,
    outputs held), for a controller period equal to the master step.
    """

    kind = "native Python (CasADi step of the QP controller)"

    def __init__(self, mass_kg: float = 75.0, height_m: float = 1.75):
        from components.controller.qp_controller import STATES

        self.step, spec = _step(float(mass_kg), float(height_m))
        self._inputs = [p.name for p in spec.inputs]
        self._outputs = [p.name for p in spec.outputs]
        self._parameters = [p.name for p in spec.parameters]
        self._variables = tuple([Variable(n, "input", start=0.0) for n in self._inputs]
                                + [Variable(n, "output", start=0.0) for n in self._outputs]
                                + [Variable(p.name, "parameter", start=p.start, variability="fixed")
                                   for p in spec.parameters])
        self._values = np.array([float(v.start) for v in self._variables])
        self._x0 = np.array([s.start for s in STATES], float)
        self._n_in, self._n_out = len(self._inputs), len(self._outputs)

    @property
    def variables(self) -> Sequence[Variable]:
        return self._variables

    def setup(self, start_time: float, parameters: Mapping[str, float]) -> None:
        for name, value in parameters.items():
            self._values[self.reference(name)] = float(value)
        self._p = self._values[self._n_in + self._n_out:].copy()
        self._x = self._x0.copy()
        self._sample(start_time, advance=False)

    def _sample(self, t: float, advance: bool) -> None:
        x_next, y = self.step(self._x, self._values[:self._n_in], self._p, t)
        if advance:
            self._x = np.array(x_next).ravel()
        self._values[self._n_in:self._n_in + self._n_out] = np.array(y).ravel()

    def set_real(self, references, values) -> None:
        self._values[np.asarray(references)] = values

    def get_real(self, references, out) -> None:
        out[:] = self._values[np.asarray(references)]

    def do_step(self, time: float, step: float) -> None:
        self._sample(time, advance=True)


def plans(seed: int, samples: int, sweep: Path = SWEEP):
    """The sweep's spec, base and the QP runs of its design (``seed`` and ``samples`` for a random one)."""
    from cosim.sweep.design import plan_runs
    from cosim.sweep.spec import load_sweep

    spec, base, base_file = load_sweep(sweep)
    if spec.design != "grid":
        spec = spec.model_copy(update={"seed": seed, "samples": samples})
    return spec, base, base_file, [p for p in plan_runs(spec) if p.point.get("controller") == "QP"]


def run_subject(seed: int, samples: int, index: int, overrides: dict | None = None, fmu: bool = False,
                options: dict | None = None, sweep: Path = SWEEP) -> dict:
    """Subject ``index`` of the draw: its axes, outcome, the sweep's metrics and the wall time.

    ``overrides`` are scenario keys, ``options`` controller parameters for this run.
    """
    import time

    from cosim.run import run_scenario
    from cosim.scenario import apply_overrides, validate
    from cosim.sweep.expressions import evaluate
    from cosim.sweep.task import summary_names
    from components.sts.report import summarize

    spec, base, base_file, runs = plans(seed, samples, sweep)
    plan = runs[index]
    raw = apply_overrides(base, {**plan.overrides, **(overrides or {})}, str(base_file))
    controller = raw["components"]["controller"]
    if not fmu:
        raw["components"]["controller"] = {"native": "qp_population:NativeQpController",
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


