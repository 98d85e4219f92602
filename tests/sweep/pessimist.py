"""A prediction hook that calls every design point unstable (to see disagreements reported)."""

from __future__ import annotations

import pandas as pd


def nothing_is_stable(grid: pd.DataFrame) -> pd.DataFrame:
    """``stable`` False at every row of ``grid``; no boundary."""
    return pd.DataFrame({"stable": False, "reason": "pessimism"}, index=grid.index)
