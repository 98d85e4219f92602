"""The linear-prediction hook and its comparison with the sweep.

A sweep file may name ``prediction: {function: module:function, options: {...}}``. The
function is called as ``function(grid, **options)`` with one row per design point (the axis
columns, and ``scenario``: the resolved scenario of that point) and returns either a
DataFrame with a boolean ``stable`` column on ``grid``'s index, or a pair ``(points,
boundary)`` where ``boundary`` has two axis columns (and the group column, if any) tracing
the predicted stability boundary. Where the prediction and the sweep's ``compare`` column
disagree is written to ``disagreements.json`` and ``.csv``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..errors import ScenarioError


@dataclass
class Prediction:
    """A hook's answer, aligned with the design points.

    Attributes
    ----------
    points : DataFrame
        One row per design point: axis columns, ``stable`` (predicted) and whatever else the
        hook returned.
    boundary : DataFrame or None
        The predicted boundary curve in axis units.
    """

    points: pd.DataFrame
    boundary: pd.DataFrame | None


def design_grid(plan: pd.DataFrame, axes: list[str]) -> pd.DataFrame:
    """One row per distinct design point (replicates merged): axis columns and ``scenario``."""
    rows = plan[plan["replicate"] == 0]
    grid = pd.DataFrame([{name: point.get(name) for name in axes} for point in rows["point"]])
    grid["scenario"] = list(rows["scenario"])
    return grid.reset_index(drop=True)


def load_hook(reference: str, source: str, options: dict | None = None):
    """The function named ``module:function`` (or a registered ``cosim.prediction`` name), checked
    to take ``(grid, **options)``; a ScenarioError if it does not load or cannot."""
    from ..trust import UntrustedReference, load_reference, signature_problem

    key = "prediction.function"
    try:
        function = load_reference("cosim.prediction", reference)
    except KeyError:
        raise ScenarioError(source, key, f"'{reference}' is not module:function (nor a registered name)") from None
    except UntrustedReference as exc:
        raise ScenarioError(source, key, str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - importing user code may raise anything: one line
        raise ScenarioError(source, key, f"cannot load '{reference}': {exc}") from None
    problem = signature_problem(function, 1, "(grid, **options)", options)
    if problem:
        raise ScenarioError(source, key, f"'{reference}' {problem}")
    return function


def predict(reference: str, options: dict, grid: pd.DataFrame, source: str) -> Prediction:
    """Call the hook on ``grid`` and check its answer."""
    answer = load_hook(reference, source, options)(grid, **options)
    points, boundary = answer if isinstance(answer, tuple) else (answer, None)
    if "stable" not in points:
        raise ScenarioError(source, "prediction.function", f"'{reference}' returned no 'stable' column")
    axes = [c for c in grid.columns if c != "scenario"]
    merged = grid[axes].join(points.drop(columns=[c for c in axes if c in points]))
    merged["stable"] = merged["stable"].astype(bool)
    return Prediction(points=merged, boundary=boundary)


def compare(table: pd.DataFrame, prediction: Prediction, axes: list[str], column: str) -> pd.DataFrame:
    """Design points where the simulated ``column`` (majority over replicates) differs.

    Returns the axis columns, ``simulated`` (fraction of replicates where ``column`` holds),
    ``predicted`` (bool) and the prediction's other columns, one row per disagreement.
    """
    finished = table[table["status"] != "pending"].copy()
    finished["_observed"] = finished[column].astype("float").fillna(0.0)
    observed = finished.groupby(axes, dropna=False, sort=False)["_observed"].mean().rename("simulated")
    joined = prediction.points.set_index(axes).join(observed, how="inner").reset_index()
    joined = joined.rename(columns={"stable": "predicted"})
    disagree = joined[(joined["simulated"] > 0.5) != joined["predicted"]]
    return disagree.reset_index(drop=True)


def write_comparison(folder: Path, prediction: Prediction, disagreements: pd.DataFrame, compared: str) -> dict:
    """Write ``prediction.csv``, ``boundary.csv``, ``disagreements.csv`` and ``.json``; return the JSON."""
    folder.mkdir(parents=True, exist_ok=True)
    prediction.points.to_csv(folder / "prediction.csv", index=False)
    if prediction.boundary is not None:
        prediction.boundary.to_csv(folder / "boundary.csv", index=False)
    disagreements.to_csv(folder / "disagreements.csv", index=False)
    report = {
        "compared": compared,
        "points": int(len(prediction.points)),
        "disagreements": int(len(disagreements)),
        "rows": json.loads(disagreements.to_json(orient="records")),
    }
    (folder / "disagreements.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
