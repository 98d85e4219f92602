"""Designs: the list of runs a sweep file asks for, in a fixed order.

Grid designs take the Cartesian product of the axes; ``random`` and ``lhs`` draw ``samples``
points in the unit hypercube (uniform, or Latin hypercube with :mod:`scipy.stats.qmc`) and
map each coordinate to a range or to one of an axis's discrete values. The group axis is
crossed with every design point and each point is repeated ``replicates`` times.

Seeds: each run's scenario ``seed`` comes from a :class:`numpy.random.SeedSequence` of the
sweep seed and the run's realisation index (design point × replicate). The facets of one
realisation share it, so controllers side by side meet the same noise and losses.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.stats import qmc

from .spec import AxisSpec, SweepSpec

#: Spawn key that separates the design-sampling stream from the per-run seeds.
_DESIGN_STREAM = 0x5EED


@dataclass(frozen=True)
class RunPlan:
    """One planned run.

    Attributes
    ----------
    index : int
        Position in the sweep (0-based); the store's tables are ordered by it.
    point : dict
        Axis name → table value (the label of a labelled value).
    overrides : dict
        Dotted scenario key → value, as for :func:`cosim.scenario.apply_overrides`.
    replicate : int
        0 … replicates-1.
    seed : int
        The scenario seed of this run.
    """

    index: int
    point: dict[str, Any]
    overrides: dict[str, Any] = field(default_factory=dict)
    replicate: int = 0
    seed: int = 0


def derived_seed(sweep_seed: int, realisation: int) -> int:
    """Scenario seed (0 ≤ seed < 2**31) of realisation ``realisation`` of a sweep."""
    state = np.random.SeedSequence([sweep_seed, realisation]).generate_state(1, dtype=np.uint32)[0]
    return int(state >> 1)


def _from_unit(axis: AxisSpec, u: float) -> tuple[Any, Any]:
    """``(label, value)`` at unit coordinate ``u`` ∈ [0, 1) of ``axis``."""
    if axis.range is not None:
        low, high = axis.range
        value = float(low + u * (high - low))
        return value, value
    choices = axis.labelled_values()
    return choices[min(int(u * len(choices)), len(choices) - 1)]


def design_points(spec: SweepSpec) -> list[dict[str, tuple[Any, Any]]]:
    """The design points (without group and replicates): axis → ``(label, value)``."""
    names = list(spec.axes)
    if spec.design == "grid":
        choices = [spec.axes[n].labelled_values() for n in names]
        return [dict(zip(names, combo)) for combo in itertools.product(*choices)]
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, _DESIGN_STREAM]))
    if spec.design == "lhs":
        unit = qmc.LatinHypercube(d=len(names), seed=rng).random(spec.samples)
    else:
        unit = rng.random((spec.samples, len(names)))
    return [{n: _from_unit(spec.axes[n], u) for n, u in zip(names, row)} for row in unit]


def plan_runs(spec: SweepSpec) -> list[RunPlan]:
    """Every run of the sweep, in order: design point, then group value, then replicate."""
    group = [(None, None)] if not spec.group else [
        (spec.facet, choice) for choice in spec.group[spec.facet].labelled_values()
    ]
    all_axes = spec.all_axes()
    runs: list[RunPlan] = []
    for p, point in enumerate(design_points(spec)):
        for facet, choice in group:
            chosen = dict(point) if facet is None else {**point, facet: choice}
            for replicate in range(spec.replicates):
                seed = derived_seed(spec.seed, p * spec.replicates + replicate)
                pairs = [(key, value) for name, (_, value) in chosen.items() for key in all_axes[name].keys]
                # shallow keys first: an axis that swaps a whole component must not undo a
                # deeper key (its period, a parameter) set by another axis
                pairs.sort(key=lambda pair: pair[0].count("."))
                overrides = {"seed": seed, **dict(pairs)}
                runs.append(RunPlan(
                    index=len(runs),
                    point={name: label for name, (label, _) in chosen.items()},
                    overrides=overrides,
                    replicate=replicate,
                    seed=seed,
                ))
    return runs
