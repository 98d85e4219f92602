"""Figures of an analysed recording: joints, the paper's Fig. 4 and Fig. 5, ZMP (PNG, Agg)."""

from __future__ import annotations

from pathlib import Path

from components.plotting import finish_axis, save

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .pipeline import Analysis  # noqa: E402

JOINTS = ("ankle", "knee", "hip")


def mark_rises(ax, analysis: Analysis) -> None:
    """Shade each rise (onset to standing) and mark its seat-off on ``ax``."""
    for k, rise in enumerate(analysis.rises):
        ax.axvspan(rise.onset_s, rise.standing_s, color="0.92", zorder=0, label="rise" if k == 0 else None)
        ax.axvline(rise.seat_off_s, color="k", lw=0.8, ls="--", label="seat-off" if k == 0 else None)


def joints(analysis: Analysis, path: Path) -> Path:
    """Reconstructed joint angles (raw and filtered, deg) and the fit residual (mm)."""
    t = analysis.markers.time_s
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    for i, name in enumerate(JOINTS):
        line, = axes[0].plot(t, np.degrees(analysis.motion.q[:, i]), label=f"q_{name} (filtered)")
        axes[0].plot(t, np.degrees(analysis.reconstruction.q[:, i]), color=line.get_color(), lw=0.5, alpha=0.6)
    axes[0].plot(t, np.degrees(analysis.motion.hat_angle), color="tab:red", ls="-.", label="HAT (absolute)")
    axes[1].plot(t, 1e3 * analysis.reconstruction.residual_rms_m, color="0.3", label="RMS residual")
    axes[1].plot(t, 1e3 * analysis.reconstruction.residual_max_m, color="0.6", lw=0.7, label="max residual")
    for ax, label in zip(axes, ("angle (deg)", "landmark error (mm)")):
        mark_rises(ax, analysis)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8, ncol=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Joint angles reconstructed by least squares (docs/conventions.md signs)")
    return save(fig, path, dpi=120)


def wrench_panels(analysis: Analysis, curves, title: str, path: Path) -> Path:
    """Fig. 4's three panels (R_x, R_y, M^O against time) with ``curves``, the plate and the rises.

    ``curves`` is a sequence of ``(wrench (n, 3), plot keyword arguments)``, drawn first; the
    plate's filtered wrench (where one was recorded), the body weight and the rises follow.
    """
    t = analysis.markers.time_s
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    labels = ("R_x (N)", "R_y (N)", "M^O (N·m)")
    for i, ax in enumerate(axes):
        for wrench, style in curves:
            ax.plot(t, wrench[:, i], **style)
        if analysis.plate is not None:
            ax.plot(t, analysis.plate.wrench[:, i], color="k", lw=1.0, label="force plate (filtered)")
        if i == 1:
            ax.axhline(analysis.weight_n, color="0.5", lw=0.8, ls=":", label="body weight")
        mark_rises(ax, analysis)
        finish_axis(ax, labels[i], legend=False)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return save(fig, path, dpi=120)


def fig4_wrench(analysis: Analysis, path: Path) -> Path:
    """The paper's Fig. 4: inertial − gravity wrench from the motion, and the plate's."""
    curves = [(analysis.motion.wrench, dict(color="tab:red", lw=1.4, label="inertial − gravity (3-R model)"))]
    title = ("Fig. 4 — wrench on the subject: plate vs. computed from the reconstructed motion"
             if analysis.plate is not None else
             "Fig. 4 — wrench on the subject computed from the reconstructed motion (no plate recorded)")
    return wrench_panels(analysis, curves, title, path)


def fig5_momentum(analysis: Analysis, path: Path) -> Path:
    """The paper's Fig. 5: angular momentum about the CoM."""
    t = analysis.markers.time_s
    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(t, analysis.motion.angular_momentum_com, color="tab:purple", label="H_G")
    mark_rises(ax, analysis)
    ax.set_xlabel("time (s)")
    finish_axis(ax, "H_G (kg·m²/s)")
    ax.set_title("Fig. 5 — angular momentum about the centre of mass")
    return save(fig, path, dpi=120)


def zmp(analysis: Analysis, path: Path) -> Path:
    """ZMP after seat-off, CoM ground projection and the model's base of support."""
    t = analysis.markers.time_s
    fig, ax = plt.subplots(figsize=(9, 3.5))
    valid = analysis.zmp_valid > 0.5
    ax.plot(t, np.where(valid, analysis.zmp_x, np.nan), color="tab:green", label="ZMP (off the seat)")
    ax.plot(t, analysis.motion.com_m[:, 0], color="tab:blue", lw=0.8, label="CoM x")
    if analysis.plate is not None:
        cop = np.divide(analysis.plate.wrench[:, 2], analysis.plate.wrench[:, 1],
                        out=np.full(len(t), np.nan), where=analysis.plate.wrench[:, 1] > 0.2 * analysis.weight_n)
        ax.plot(t, np.where(valid, cop, np.nan), color="k", lw=0.8, label="plate CoP")
    ax.axhspan(analysis.params.heel_x_m, analysis.params.toe_x_m, color="tab:green", alpha=0.08, label="feet (model)")
    mark_rises(ax, analysis)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("x (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8, ncol=2)
    ax.set_title("ZMP from the inertial − gravity wrench, from each seat-off to the next seat contact "
                 "(x from the ankle on the floor, forward)")
    return save(fig, path, dpi=120)


def write_figures(analysis: Analysis, folder: Path) -> list[Path]:
    """All figures of ``analysis`` into ``folder``."""
    folder = Path(folder)
    return [joints(analysis, folder / "joints.png"), fig4_wrench(analysis, folder / "fig4_wrench.png"),
            fig5_momentum(analysis, folder / "fig5_angular_momentum.png"), zmp(analysis, folder / "zmp.png")]
