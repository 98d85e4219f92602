"""Figures of a sit-to-stand run: joints, the paper's Fig. 4 and Fig. 5, CoP, stick figures."""

from __future__ import annotations

from pathlib import Path

from components.plotting import finish_axis, save

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .signals import Rise  # noqa: E402

JOINTS = ("ankle", "knee", "hip")
COLOURS = ("tab:blue", "tab:orange", "tab:green")


def _mark(ax, seat_off: float | None, stand_at: float | None = None) -> None:
    if seat_off is not None:
        ax.axvline(seat_off, color="k", lw=0.8, ls="--", label="seat-off")
    if stand_at is not None:
        ax.axvline(stand_at, color="0.5", lw=0.8, ls=":", label="stood up")


def joints(rise: Rise, path: Path, seat_off=None, stand_at=None) -> Path:
    """Joint angles (deg), velocities (deg/s) and per-leg torques (N·m/kg) against time."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    per_leg = 2.0 * rise.params.mass_kg
    for i, (name, colour) in enumerate(zip(JOINTS, COLOURS)):
        axes[0].plot(rise.time, np.degrees(rise.q[:, i]), color=colour, label=f"q_{name}")
        axes[1].plot(rise.time, np.degrees(rise.dq[:, i]), color=colour, label=f"dq_{name}")
        axes[2].plot(rise.time, rise.tau[:, i] / per_leg, color=colour, label=f"tau_{name}")
    axes[0].plot(rise.time, np.degrees(rise.hat_angle), color="tab:red", ls="-.", label="HAT (absolute)")
    for ax, label in zip(axes, ("angle (deg)", "velocity (deg/s)", "torque per leg (N·m/kg)")):
        _mark(ax, seat_off, stand_at)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8, ncol=2)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Joint trajectories and torques (sign convention: docs/conventions.md)")
    return save(fig, path)


def fig4_wrench(rise: Rise, path: Path, plate: dict | None, seat_off=None) -> Path:
    """The paper's Fig. 4: measured plate wrench against the inertial − gravity wrench."""
    computed = rise.inertial_minus_gravity()
    contact = rise.ground + rise.chair
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    labels = ("R_x (N)", "R_y (N)", "M^O (N·m)")
    keys = ("force_x", "force_y", "moment_z_ankle")
    for i, ax in enumerate(axes):
        ax.plot(rise.time, computed[:, i], color="tab:red", lw=1.5, label="inertial − gravity (from the motion)")
        ax.plot(rise.time, contact[:, i], color="tab:blue", lw=0.8, ls="--", label="ground + chair (unfiltered)")
        if plate is not None:
            ax.plot(rise.time, plate[keys[i]], color="k", lw=1.0, label="force plate (sampled, filtered)")
        _mark(ax, seat_off)
        finish_axis(ax, labels[i], legend=False)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 4 — measured wrench vs. the wrench computed from the motion (eq. 1)")
    return save(fig, path)


def fig5_momentum(rise: Rise, path: Path, seat_off=None) -> Path:
    """The paper's Fig. 5: angular momentum about the CoM, seat-off marked."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(rise.time, rise.angular_momentum, color="tab:purple", label="H_G")
    _mark(ax, seat_off)
    ax.set_xlabel("time (s)")
    finish_axis(ax, "H_G (kg·m²/s)")
    ax.set_title("Fig. 5 — angular momentum about the centre of mass")
    return save(fig, path)


def cop(rise: Rise, path: Path, plate: dict | None, seat_off=None) -> Path:
    """CoP (contact) and ZMP (inertial wrench) against the base of support after seat-off."""
    fig, ax = plt.subplots(figsize=(8, 3.5))
    valid = rise.cop_valid > 0.5
    ax.plot(rise.time[valid], rise.cop_x[valid], ".", ms=2, color="tab:blue", label="CoP (ground wrench)")
    ax.plot(rise.time[valid], rise.zmp_x[valid], color="tab:red", lw=0.8, label="ZMP (inertial − gravity)")
    if plate is not None:
        plate_valid = plate["cop_valid"] > 0.5
        ax.plot(rise.time[plate_valid], plate["cop_x"][plate_valid], color="k", lw=0.8, label="CoP (force plate)")
    ax.axhspan(rise.params.heel_x_m, rise.params.toe_x_m, color="tab:green", alpha=0.12, label="base of support")
    _mark(ax, seat_off)
    ax.set_xlabel("time (s)")
    finish_axis(ax, "x (m)")
    ax.set_title("Centre of pressure after seat-off")
    return save(fig, path)


