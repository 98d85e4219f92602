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


def fig4_wrench(rise: Rise, path: Path, check, plate: dict | None = None, seat_off=None) -> Path:
    """The paper's Fig. 4 as the paper made it: plate against the inertial − gravity wrench.

    ``check`` (:class:`components.sts.balance.WrenchCheck`, None for a record too short to
    filter): the plate at its samples and the wrench from the recorded joint angles, both
    zero-phase filtered (5 Hz). Thin lines: the
    body's exact inertial − gravity wrench (moment from the exact rate of angular momentum)
    and the plate component's own causal output, which lags.
    """
    exact = rise.inertial_minus_gravity()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    labels = ("R_x (N)", "R_y (N)", "M^O_z (N·m)")
    keys = ("force_x", "force_y", "moment_z_ankle")
    for i, ax in enumerate(axes):
        if check is not None:
            ax.plot(check.time, check.plate[:, i], color="k", lw=1.8, label="plate, zero-phase 5 Hz (offline)")
            ax.plot(check.time, check.motion[:, i], color="tab:red", lw=1.2, ls="--",
                    label="inertial − gravity from the joint angles, zero-phase 5 Hz")
        ax.plot(rise.time, exact[:, i], color="tab:blue", lw=0.6, label="inertial − gravity, exact (unfiltered)")
        if plate is not None:
            ax.plot(rise.time, plate[keys[i]], color="0.6", lw=0.6, label="plate component output (causal filter, lags)")
        _mark(ax, seat_off)
        finish_axis(ax, labels[i], legend=False)
    axes[0].legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 4 — plate vs. the wrench from the motion (eq. 1): " + (
        f"largest difference {100 * check.force_residual_bw:.2f} % BW, {check.moment_residual_nm:.2f} N·m"
        if check is not None else "record too short for the offline filter"))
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
    """CoP (feet) and ZMP against the base of support, from seat-off on.

    x is measured from O, the ankle joint's projection on the floor, +x forward.
    """
    fig, ax = plt.subplots(figsize=(8, 3.5))
    if seat_off is None:
        ax.text(0.5, 0.5, "no seat-off: the subject never left the seat", transform=ax.transAxes, ha="center")
    else:
        after = rise.time >= seat_off
        valid = after & (rise.cop_valid > 0.5)
        ax.plot(rise.time[valid], rise.cop_x[valid], ".", ms=2, color="tab:blue", label="CoP of the feet (ground wrench)")
        ax.plot(rise.time[valid], rise.zmp_x[valid], color="tab:red", lw=0.8, label="ZMP (inertial − gravity)")
        if plate is not None:
            plate_valid = after & (plate["cop_valid"] > 0.5)
            ax.plot(rise.time[plate_valid], plate["cop_x"][plate_valid], color="k", lw=0.8,
                    label="CoP (plate component, causal filter)")
        ax.set_xlim(seat_off, rise.time[-1])
    ax.axhspan(rise.params.heel_x_m, rise.params.toe_x_m, color="tab:green", alpha=0.12, label="base of support (heel–toe)")
    _mark(ax, seat_off)
    ax.set_xlabel("time (s)")
    finish_axis(ax, "x from the ankle (m)")
    ax.set_title("Centre of pressure from seat-off on (origin: ankle on the floor, +x forward)")
    return save(fig, path)
