"""Recorded and simulated rises side by side, aligned at seat-off.

A rise is reduced to a :class:`RiseTrace`: joint angles, the vertical force in body weights
and the angular momentum about the CoM per kg, against time from seat-off. Traces come from
an :class:`Analysis` or from a table with the body's port names (a run's ``results.parquet``,
where columns carry a component prefix such as ``body.q_knee``, or another analysis's
``trajectories.csv``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from cosim.errors import ScenarioError  # noqa: E402

from .pipeline import Analysis  # noqa: E402

GRAVITY_M_S2 = 9.81
JOINTS = ("ankle", "knee", "hip")


@dataclass(frozen=True)
class RiseTrace:
    """One rise against time from its seat-off.

    Attributes
    ----------
    label : str
    time_s : (n,) s
        0 at seat-off.
    q : (n, 3) rad
    force_y_bw : (n,) or None
        Vertical force on the subject (plate, or ground + chair), body weights.
    angular_momentum_per_kg : (n,) m2/s or None
        About the CoM, divided by the body mass.
    """

    label: str
    time_s: np.ndarray
    q: np.ndarray
    force_y_bw: np.ndarray | None
    angular_momentum_per_kg: np.ndarray | None


def trace_from_analysis(analysis: Analysis, rise_index: int | None = None, label: str = "recorded") -> RiseTrace:
    """The ``rise_index``-th rise (default: the first one not cut by the record's edges)."""
    rises = analysis.rises
    if not rises:
        raise ScenarioError(analysis.markers.source, "rises", "no rise found in the recording")
    if rise_index is None:
        rise_index = next((i for i, r in enumerate(rises) if r.complete), 0)
    if not 0 <= rise_index < len(rises):
        raise ScenarioError(analysis.markers.source, "rise", f"rise {rise_index + 1} asked, {len(rises)} found")
    mass = analysis.params.mass_kg
    return RiseTrace(f"{label} (rise {rise_index + 1})", analysis.markers.time_s - rises[rise_index].seat_off_s,
                     analysis.motion.q, analysis.motion.wrench[:, 1] / (mass * GRAVITY_M_S2),
                     analysis.motion.angular_momentum_com / mass)


def _column(frame: pd.DataFrame, name: str) -> np.ndarray | None:
    matches = [c for c in frame.columns if c == name or c.endswith("." + name)]
    if not matches:
        return None
    # A run records the body's outputs and their copies at the controller's inputs; the body's come first.
    preferred = [c for c in matches if c.startswith("body.")] or [c for c in matches if c.startswith("plate.")] or matches
    return frame[preferred[0]].to_numpy(float)


def trace_from_table(path: str | Path, label: str | None = None) -> RiseTrace:
    """A rise from a table of port-named columns (CSV or Parquet), aligned at its seat-off.

    Needs ``time``, ``q_ankle``, ``q_knee``, ``q_hip`` and ``chair_contact`` (1 while seated);
    uses ``force_y`` (or ``ground_fy`` + ``chair_fy``) and ``angular_momentum_com`` when
    present. The body weight is the mean vertical force over the record (a record that starts
    and ends at rest).
    """
    source = str(path)
    try:
        frame = pd.read_parquet(path) if Path(path).suffix.lower() == ".parquet" else pd.read_csv(path)
    except (OSError, ValueError) as exc:
        raise ScenarioError(source, "", f"cannot read the table ({exc})") from None
    needed = {name: _column(frame, name) for name in ("time", "q_ankle", "q_knee", "q_hip", "chair_contact")}
    missing = [name for name, values in needed.items() if values is None]
    if missing:
        raise ScenarioError(source, "columns", f"missing {', '.join(missing)}")
    seated = needed["chair_contact"] > 0.5
    leaving = np.nonzero(seated[:-1] & ~seated[1:])[0]
    if leaving.size == 0:
        raise ScenarioError(source, "chair_contact", "the subject never leaves the seat")
    t = needed["time"]
    seat_off = t[leaving[0] + 1]
    force_y = _column(frame, "force_y")
    if force_y is None:
        ground, chair = _column(frame, "ground_fy"), _column(frame, "chair_fy")
        force_y = None if ground is None or chair is None else ground + chair
    momentum = _column(frame, "angular_momentum_com")
    weight = None if force_y is None else float(np.mean(force_y))
    q = np.column_stack([needed[f"q_{j}"] for j in JOINTS])
    return RiseTrace(label or Path(path).parent.name or Path(path).stem, t - seat_off, q,
                     None if weight is None else force_y / weight,
                     None if momentum is None or weight is None else momentum * GRAVITY_M_S2 / weight)


def compare_figure(traces: list[RiseTrace], path: str | Path, window_s: tuple[float, float] = (-1.5, 1.5)) -> Path:
    """Joint angles, vertical force (BW) and angular momentum (per kg) of several rises."""
    fig, axes = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
    styles = ("-", "--", ":", "-.")
    for k, trace in enumerate(traces):
        inside = (trace.time_s >= window_s[0]) & (trace.time_s <= window_s[1])
        t = trace.time_s[inside]
        for i, joint in enumerate(JOINTS):
            axes[i].plot(t, np.degrees(trace.q[inside, i]), ls=styles[k % 4], label=trace.label)
        if trace.force_y_bw is not None:
            axes[3].plot(t, trace.force_y_bw[inside], ls=styles[k % 4], label=trace.label)
        if trace.angular_momentum_per_kg is not None:
            axes[4].plot(t, trace.angular_momentum_per_kg[inside], ls=styles[k % 4], label=trace.label)
    labels = [f"q_{j} (deg)" for j in JOINTS] + ["R_y (BW)", "H_G / m (m²/s)"]
    for ax, label in zip(axes, labels):
        ax.axvline(0.0, color="k", lw=0.8, ls="--")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("time from seat-off (s)")
    fig.suptitle("Rises side by side, aligned at seat-off")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
