"""Writing the full-body analysis beside the 3-R one: Fig. 4 and 5 with both models, summary, table.

``cosim analyze … --model full-body`` (or ``both``) calls :func:`write_full_body` after the
3-R files are written: it adds ``fullbody_trajectories.csv`` (or ``.parquet``) and
``fullbody_joints.png``, redraws ``fig4_wrench.png`` and ``fig5_angular_momentum.png`` with
the 36-DOF and the 3-R curves (and the plate where there is one), and adds ``full_body`` and
``model_comparison`` to ``summary.json``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from components.plotting import finish_axis, save

import matplotlib.pyplot as plt  # noqa: E402  (Agg chosen by components.plotting)

from components.body.analysis.figures import mark_rises, wrench_panels  # noqa: E402
from components.body.analysis.pipeline import Analysis  # noqa: E402

from .analysis import FullBodyAnalysis, full_body_summary, model_comparison  # noqa: E402

FLEXIONS = ("pelvis_tilt", "hip_flexion_r", "hip_flexion_l", "knee_angle_r", "knee_angle_l", "ankle_angle_r",
            "ankle_angle_l", "lumbar_extension")


def fig4_both(analysis: Analysis, full: FullBodyAnalysis, path: Path) -> Path:
    """Fig. 4: inertial − gravity wrench of the 36-DOF and 3-R reconstructions, and the plate."""
    curves = [(full.motion.wrench, dict(color="tab:blue", lw=1.4, label="36 DOF (full body)")),
              (analysis.motion.wrench, dict(color="tab:red", lw=1.1, ls="--", label="3 DOF (planar 3-R)"))]
    title = ("Fig. 4 — inertial − gravity wrench at O: 36-DOF and 3-R reconstructions"
             + (" and the plate" if analysis.plate is not None else ""))
    return wrench_panels(analysis, curves, title, path)


def fig5_both(analysis: Analysis, full: FullBodyAnalysis, path: Path) -> Path:
    """Fig. 5: angular momentum about the CoM, both models."""
    t = analysis.markers.time_s
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(t, full.motion.angular_momentum_com, color="tab:blue", label="H_G, 36 DOF (lateral component)")
    ax.plot(t, analysis.motion.angular_momentum_com, color="tab:red", ls="--", label="H_G, 3-R")
    mark_rises(ax, analysis)
    ax.set_xlabel("time (s)")
    finish_axis(ax, "H_G (kg·m²/s)")
    ax.set_title("Fig. 5 — angular momentum about the centre of mass")
    return save(fig, path, dpi=120)


def joints_figure(analysis: Analysis, full: FullBodyAnalysis, path: Path) -> Path:
    """Flexion angles of the full-body reconstruction and its per-frame marker residual."""
    t = analysis.markers.time_s
    names = full.model.params.joint_names
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    for name in FLEXIONS:
        axes[0].plot(t, np.degrees(full.motion.q[:, names.index(name)]), lw=1.0, label=name)
    axes[1].plot(t, 1e3 * full.reconstruction.residual_rms_m, color="0.3", label="RMS over markers")
    for ax, label in zip(axes, ("angle (deg)", "marker error (mm)")):
        mark_rises(ax, analysis)
        finish_axis(ax, label, legend=False)
        ax.legend(loc="best", fontsize=7, ncol=4)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Full-body reconstruction (36 DOF): flexion angles, filtered")
    return save(fig, path, dpi=120)


def trajectories_frame(full: FullBodyAnalysis) -> pd.DataFrame:
    """One row per frame: filtered coordinates, CoM, H_G, wrench at O, residual."""
    m = full.motion
    columns = {"time": m.time_s}
    for k, name in enumerate(full.model.params.joint_names):
        columns[f"q_{name}"] = m.q[:, k]
    columns.update(com_x=m.com_m[:, 0], com_y=m.com_m[:, 1], angular_momentum_com=m.angular_momentum_com,
                   force_x=m.wrench[:, 0], force_y=m.wrench[:, 1], moment_z_ankle=m.wrench[:, 2],
                   residual_rms_m=full.reconstruction.residual_rms_m)
    return pd.DataFrame(columns)


def write_full_body(analysis: Analysis, full: FullBodyAnalysis, folder: str | Path,
                    table_format: str = "csv") -> dict[str, Path]:
    """Add the full-body results to a folder the 3-R analysis was written to (see module doc)."""
    folder = Path(folder)
    written = {"fullbody_trajectories": folder / f"fullbody_trajectories.{table_format}"}
    table = trajectories_frame(full)
    if table_format == "csv":
        table.to_csv(written["fullbody_trajectories"], index=False, float_format="%.6g")
    else:
        table.to_parquet(written["fullbody_trajectories"], index=False)
    summary_path = folder / "summary.json"
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    summary["full_body"] = full_body_summary(full)
    summary["model_comparison"] = model_comparison(analysis, full)
    summary_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    written["summary"] = summary_path
    for figure in (fig4_both(analysis, full, folder / "fig4_wrench.png"),
                   fig5_both(analysis, full, folder / "fig5_angular_momentum.png"),
                   joints_figure(analysis, full, folder / "fullbody_joints.png")):
        written[figure.stem] = figure
    return written
