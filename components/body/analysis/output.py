"""Writing an analysis to a folder: trajectories (CSV), summary (JSON), figures (PNG).

Trajectory columns carry the body's port names (``q_ankle``, ``com_x``,
``angular_momentum_com``, ``zmp_x``...) and the plate's (``force_x``, ``force_y``,
``moment_z_ankle``), so that a recorded rise reads like a simulated one.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from .figures import write_figures
from .pipeline import Analysis
from .summary import summarize

JOINTS = ("ankle", "knee", "hip")


def trajectories_frame(analysis: Analysis) -> pd.DataFrame:
    """One row per marker frame: filtered motion, model quantities, measured landmarks."""
    m, rec = analysis.motion, analysis.reconstruction
    columns = {"time": analysis.markers.time_s}
    for i, joint in enumerate(JOINTS):
        columns[f"q_{joint}"] = m.q[:, i]
        columns[f"dq_{joint}"] = m.dq[:, i]
        columns[f"ddq_{joint}"] = m.ddq[:, i]
        columns[f"q_{joint}_unfiltered"] = rec.q[:, i]
    columns.update(
        com_x=m.com_m[:, 0], com_y=m.com_m[:, 1], com_vx=m.com_velocity_m_s[:, 0], com_vy=m.com_velocity_m_s[:, 1],
        com_ax=m.com_acceleration_m_s2[:, 0], com_ay=m.com_acceleration_m_s2[:, 1],
        angular_momentum_com=m.angular_momentum_com, head_x=m.head_m[:, 0], head_y=m.head_m[:, 1],
        force_x=m.wrench[:, 0], force_y=m.wrench[:, 1], moment_z_ankle=m.wrench[:, 2],
        zmp_x=analysis.zmp_x, zmp_valid=analysis.zmp_valid, chair_contact=(~analysis.off_seat).astype(float),
        residual_rms_m=rec.residual_rms_m, residual_max_m=rec.residual_max_m,
    )
    if analysis.plate is not None:
        for i, name in enumerate(("force_x", "force_y", "moment_z_ankle")):
            columns[f"plate_{name}"] = analysis.plate.wrench[:, i]
    for name, points in analysis.landmarks.items():
        columns[f"marker_{name}_x"] = points[:, 0]
        columns[f"marker_{name}_y"] = points[:, 1]
    return pd.DataFrame(columns)


def write_analysis(analysis: Analysis, folder: str | Path, table_format: str = "csv") -> dict[str, Path]:
    """Write ``trajectories.csv`` (or ``.parquet``), ``summary.json`` and the figures into ``folder``.

    Parameters
    ----------
    analysis : Analysis
    folder : str or Path
        Created if needed; existing files of the same names are replaced.
    table_format : {"csv", "parquet"}

    Returns
    -------
    dict
        ``trajectories``, ``summary`` and one entry per figure (file stem) to their paths.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    if table_format not in ("csv", "parquet"):
        raise ValueError(f"table_format must be 'csv' or 'parquet' (got {table_format!r})")
    written = {"trajectories": folder / f"trajectories.{table_format}", "summary": folder / "summary.json"}
    table = trajectories_frame(analysis)
    if table_format == "csv":
        table.to_csv(written["trajectories"], index=False, float_format="%.6g")
    else:
        table.to_parquet(written["trajectories"], index=False)
    written["summary"].write_text(json.dumps(summarize(analysis), indent=2) + "\n", encoding="utf-8")
    for figure in write_figures(analysis, folder):
        written[figure.stem] = figure
    return written
