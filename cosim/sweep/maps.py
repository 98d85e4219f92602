"""Maps of a sweep: one PNG per metric, one panel per facet value, side by side.

Each panel spans the two map axes; runs that differ in other axes or replicates are
aggregated (success and boolean metrics as the rate over runs, numbers as the mean or
median of the complete runs). Cells with a failed run carry a cross. With a prediction hook
the predicted boundary is drawn over every panel and points where the sweep disagrees with
it are circled; the comparison goes to ``maps/disagreements.json``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .prediction import Prediction, compare, design_grid, predict, write_comparison
from .spec import SweepSpec
from .store import Store


def _ordered(values) -> list:
    unique = list(dict.fromkeys(values))
    try:
        return sorted(unique)
    except TypeError:  # labels of mixed types keep the sweep's order
        return unique


def _position(values: list, value) -> float:
    """Cell coordinate of ``value`` on a categorical axis of numeric ``values`` (interpolated)."""
    return float(np.interp(value, values, np.arange(len(values))))


def aggregate(table: pd.DataFrame, metric: str, by: list[str], how: str) -> pd.Series:
    """``metric`` per combination of ``by``: rates for booleans and success, else mean/median."""
    frame = table[table["status"] != "pending"]
    values = frame[metric]
    is_rate = metric == "success" or values.dropna().map(lambda v: isinstance(v, bool | np.bool_)).all()
    if is_rate:
        numbers = values.astype("float").fillna(0.0)
        return numbers.groupby([frame[c] for c in by], dropna=False).mean()
    numbers = pd.to_numeric(values, errors="coerce").where(frame["status"] == "complete")
    grouped = numbers.groupby([frame[c] for c in by], dropna=False)
    return grouped.median() if how == "median" else grouped.mean()


def _panel(ax, table, metric, x, y, how, prediction, disagreements, facet, value, vmin, vmax, rate):
    xs = _ordered(table[x])
    ys = _ordered(table[y]) if y else [None]
    sub = table if facet is None else table[table[facet] == value]
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = np.zeros_like(grid, dtype=bool)
    by = [x] + ([y] if y else [])
    series = aggregate(sub, metric, by, how)
    for idx, number in series.items():
        key = idx if isinstance(idx, tuple) else (idx,)
        grid[ys.index(key[1]) if y else 0, xs.index(key[0])] = number
    for _, row in sub[sub["status"] == "failed"].iterrows():
        failed[ys.index(row[y]) if y else 0, xs.index(row[x])] = True
    image = ax.imshow(grid, origin="lower", aspect="auto", vmin=vmin, vmax=vmax,
                      cmap="RdYlGn" if rate else "viridis", interpolation="nearest")
    for (i, j), number in np.ndenumerate(grid):
        if np.isfinite(number):
            light = rate or (vmax > vmin and (number - vmin) / (vmax - vmin) > 0.6)  # viridis turns yellow
            ax.text(j, i, f"{number:.2g}", ha="center", va="center", fontsize=7, color="black" if light else "white")
        if failed[i, j]:
            ax.plot(j, i, marker="x", color="red", markersize=12, markeredgewidth=2)
    numeric = all(isinstance(v, int | float) for v in xs + ys if v is not None)
    if prediction is not None and prediction.boundary is not None and numeric and y:
        boundary = prediction.boundary
        if facet is not None and facet in boundary:
            boundary = boundary[boundary[facet] == value]
        # other axes than the map's are aggregated: so is their boundary (mean per row)
        curve = boundary.dropna(subset=[x, y]).groupby(y, as_index=False)[x].mean().sort_values(y)
        if len(curve):
            px = np.clip([_position(xs, v) for v in curve[x]], -0.5, len(xs) - 0.5)
            py = [_position(ys, v) for v in curve[y]]
            ax.plot(px, py, color="black", linewidth=2, linestyle="--", label="linear boundary")
            ax.legend(loc="upper right", fontsize=7)
    if disagreements is not None and len(disagreements):
        mine = disagreements if facet is None else disagreements[disagreements[facet] == value]
        for _, row in mine.iterrows():
            if row[x] in xs and (not y or row[y] in ys):
                ax.plot(xs.index(row[x]), ys.index(row[y]) if y else 0, marker="o", markersize=16,
                        markerfacecolor="none", markeredgecolor="magenta", markeredgewidth=2)
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs], rotation=45)
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
    return image


def _scatter(ax, table, metric, x, y, facet, value, vmin, vmax, rate):
    sub = table[table["status"] != "pending"] if facet is None else table[(table[facet] == value) & (table["status"] != "pending")]
    values = pd.to_numeric(sub[metric].astype("float") if rate else sub[metric], errors="coerce")
    if rate:
        values = values.fillna(0.0)
    return ax.scatter(sub[x], sub[y] if y else np.zeros(len(sub)), c=values, cmap="RdYlGn" if rate else "viridis",
                      vmin=vmin, vmax=vmax, s=40, edgecolors="black", linewidths=0.5)


def _label(spec: SweepSpec, name: str | None) -> str:
    if name is None:
        return ""
    axis = spec.all_axes().get(name)
    if axis is None or not axis.unit or name.endswith(f"_{axis.unit}"):
        return name
    return f"{name} ({axis.unit})"


def run_prediction(store: Store, spec: SweepSpec, table: pd.DataFrame, out: Path) -> tuple[Prediction, pd.DataFrame, dict]:
    """Call the sweep's prediction hook on its design points and compare; write the files."""
    axes = list(spec.all_axes())
    grid = design_grid(store.plan(), axes)
    prediction = predict(spec.prediction.function, spec.prediction.options, grid, store.meta().get("sweep_file", ""))
    column = spec.prediction.compare
    disagreements = compare(table, prediction, axes, column)
    report = write_comparison(out, prediction, disagreements, column)
    return prediction, disagreements, report


def draw_maps(folder: str | Path) -> list[Path]:
    """Draw the maps of the sweep stored in ``folder`` into ``folder/maps``; return the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    out = folder / "maps"
    out.mkdir(exist_ok=True)
    with Store(folder) as store:
        spec = SweepSpec.model_validate(store.meta()["sweep"])
        table = store.table()
        axes = list(spec.axes)
        x = spec.map.x or axes[0]
        y = spec.map.y or next((a for a in axes if a != x), None)
        facet = spec.facet
        facets = [label for label, _ in spec.group[facet].labelled_values()] if facet else [None]
        metrics = spec.map.metrics or ((["success"] if spec.success else []) + list(spec.metrics))
        prediction = disagreements = None
        if spec.prediction is not None:
            prediction, disagreements, _ = run_prediction(store, spec, table, out)
    files = []
    for metric in metrics:
        if metric not in table:
            continue
        rate = metric == "success" or table[metric].dropna().map(lambda v: isinstance(v, bool | np.bool_)).all()
        if rate:
            vmin, vmax = 0.0, 1.0
        else:
            numbers = pd.to_numeric(table.loc[table["status"] == "complete", metric], errors="coerce")
            vmin, vmax = (float(numbers.min()), float(numbers.max())) if numbers.notna().any() else (0.0, 1.0)
        fig, panels = plt.subplots(1, len(facets), figsize=(4.2 * len(facets) + 1.2, 3.8), squeeze=False, sharey=True)
        image = None
        for ax, value in zip(panels[0], facets):
            if spec.design == "grid":
                image = _panel(ax, table, metric, x, y, spec.map.aggregate, prediction, disagreements, facet, value,
                               vmin, vmax, rate)
            else:
                image = _scatter(ax, table, metric, x, y, facet, value, vmin, vmax, rate)
            ax.set_title(f"{facet} = {value}" if facet else (spec.name or "sweep"), fontsize=9)
            ax.set_xlabel(_label(spec, x))
        panels[0][0].set_ylabel(_label(spec, y))
        what = "success rate" if metric == "success" else (f"{metric} (rate)" if rate else f"{metric} ({spec.map.aggregate})")
        fig.colorbar(image, ax=list(panels[0]), label=what, shrink=0.9)
        fig.suptitle(what, fontsize=10)
        path = out / f"map_{metric}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        files.append(path)
    from .page import write_page

    files.append(write_page(folder, files, spec, table))
    return files
