"""Seat-height adaptation of a sweep: slopes of rise metrics over the seat height.

People rising from a lower seat use a larger peak knee extensor moment, flex the trunk more
and take longer (Schenkman et al. 1996; van der Kruk & Geijtenbeek 2024). For each controller
of a sweep table this fits, over the runs that stood, each metric against the seat height
(a fraction of the knee height) by least squares, with the sweep's other axes as further
regressors so that subject and foot placement do not masquerade as a seat effect.

``python -m components.sts.adaptation SWEEP_FOLDER`` prints the table.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd

#: Metric, and the sign of its slope over the seat height reported for people.
EXPECTED = {
    "peak_knee_extensor_torque_nm_per_kg": -1,
    "peak_trunk_flexion_deg": -1,
    "rise_time_s": -1,
}
SEAT_AXIS = "seat_knee_fraction"


def slopes(table: pd.DataFrame, covariates: list[str], facet: str = "controller") -> pd.DataFrame:
    """One row per facet and metric: slope per unit of seat fraction, its standard error, runs, agreement.

    ``covariates`` are the other numeric axes (held fixed by the fit).
    """
    rows = []
    stood = table[table["outcome"] == "stood"] if "outcome" in table else table
    for value, group in (stood.groupby(facet) if facet in stood else [("all", stood)]):
        for metric, sign in EXPECTED.items():
            data = group[[SEAT_AXIS, *covariates, metric]].dropna().astype(float)
            n = len(data)
            x = np.column_stack([np.ones(n), data[SEAT_AXIS], *(data[c] for c in covariates)])
            if n <= x.shape[1]:
                rows.append(dict(controller=value, metric=metric, runs=n, slope=None, stderr=None, as_people=None))
                continue
            coef, *_ = np.linalg.lstsq(x, data[metric].to_numpy(), rcond=None)
            residual = data[metric].to_numpy() - x @ coef
            dof = n - x.shape[1]
            cov = np.linalg.inv(x.T @ x) * float(residual @ residual) / dof
            rows.append(dict(controller=value, metric=metric, runs=n, slope=float(coef[1]),
                             stderr=float(np.sqrt(cov[1, 1])), as_people=bool(np.sign(coef[1]) == sign)))
    return pd.DataFrame(rows)


def main(folder: str) -> None:
    table = pd.read_parquet(Path(folder) / "table.parquet")
    covariates = [c for c in ("height_m", "bmi", "ankle_behind_knee_m") if c in table and table[c].nunique() > 1]
    result = slopes(table, covariates)
    print(f"slopes per unit of seat height / knee height (other axes held: {', '.join(covariates) or 'none'})")
    print(result.to_string(index=False, float_format=lambda v: f"{v:.3g}"))


if __name__ == "__main__":
    main(sys.argv[1])
