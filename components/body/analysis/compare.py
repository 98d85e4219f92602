"""Recorded and simulated rises side by side: aligned at seat-off, and normalised onset → standing.

A rise is reduced to a :class:`RiseTrace`: joint angles, the vertical force in body weights,
the angular momentum about the CoM per kg and the CoM height, against time from seat-off,
with its movement onset and standing found the same way for every trace (:func:`rise_events`).
Traces come from an :class:`Analysis` or from a table with the body's port names (a run's
``results.parquet``, where columns carry a component prefix such as ``body.q_knee``, or
another analysis's ``trajectories.csv``). :func:`compare_rises` gives, on the rises
normalised from onset (0) to standing (1), the correlation and RMS difference of each joint
angle, the seat-off timing and the peak trunk flexion and its timing relative to seat-off.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from components.plotting import save  # noqa: E402
from cosim.errors import RecordingError  # noqa: E402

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
    com_y : (n,) m or None
        CoM height (for the standing event).
    search : (2,) s
        The part of the trace that belongs to this rise (from the previous seat contact to
        the next sit, in trace time), where its onset and standing are looked for.
    """

    label: str
    time_s: np.ndarray
    q: np.ndarray
    force_y_bw: np.ndarray | None
    angular_momentum_per_kg: np.ndarray | None
    com_y: np.ndarray | None = None
    search: tuple[float, float] = (-np.inf, np.inf)

    @property
    def events(self) -> RiseEvents:
        return rise_events(self)


THRESHOLD_FRACTION = 0.10
MIN_TRUNK_SPEED_RAD_S = np.radians(5.0)
#: Samples of a normalised rise (0 = onset, 1 = standing).
NORMALISED_SAMPLES = 101


@dataclass(frozen=True)
class RiseEvents:
    """Onset and standing of a trace (s from its seat-off) and whether both are real events.

    ``complete`` is False when either runs into the edge of the trace's search window (a rise
    cut by the record, or one that has not stood up when the simulation ends).
    """

    onset_s: float
    standing_s: float
    complete: bool

    @property
    def duration_s(self) -> float:
        return self.standing_s - self.onset_s


def rise_events(trace: RiseTrace) -> RiseEvents:
    """Movement onset and standing of ``trace``, with one definition for every trace.

    Onset: going back from the fastest forward rotation of the HAT before seat-off, the first
    sample where its angular speed falls below ``max(5°/s, 10 %`` of that peak). Standing: the
    first sample after the peak upward CoM velocity (after seat-off) where it falls below 10 %
    of that peak; without a CoM height, the end of the trace (not complete).
    """
    t = trace.time_s
    inside = np.nonzero((t >= trace.search[0]) & (t <= trace.search[1]))[0]
    first, last = int(inside[0]), int(inside[-1])
    zero = int(np.clip(np.searchsorted(t, 0.0), first, last))
    rate = np.gradient(trace.q.sum(axis=1), t)
    flexing = first + int(np.argmin(rate[first:zero + 1]))
    threshold = max(MIN_TRUNK_SPEED_RAD_S, THRESHOLD_FRACTION * abs(rate[flexing]))
    onset = flexing
    while onset > first and -rate[onset] >= threshold:
        onset -= 1
    complete = onset > first
    if trace.com_y is None:
        return RiseEvents(float(t[onset]), float(t[last]), False)
    velocity = np.gradient(trace.com_y, t)
    peak = zero + int(np.argmax(velocity[zero:last + 1]))
    standing = peak
    while standing < last and velocity[standing] >= THRESHOLD_FRACTION * velocity[peak]:
        standing += 1
    return RiseEvents(float(t[onset]), float(t[standing]), complete and standing < last)


def normalised(trace: RiseTrace, samples: int = NORMALISED_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (samples, 3) rad on a uniform grid from onset (0) to standing (1)."""
    events = trace.events
    grid = np.linspace(0.0, 1.0, samples)
    t = events.onset_s + grid * events.duration_s
    return grid, np.column_stack([np.interp(t, trace.time_s, trace.q[:, i]) for i in range(3)])


def timing(trace: RiseTrace) -> dict:
    """Seat-off and peak trunk flexion of a rise, as fractions of its onset → standing time."""
    events = trace.events
    window = (trace.time_s >= events.onset_s) & (trace.time_s <= events.standing_s)
    flexion = -trace.q[window].sum(axis=1)
    peak = int(np.argmax(flexion))
    return {"rise_time_s": events.duration_s, "complete": events.complete,
            "seat_off_fraction": -events.onset_s / events.duration_s,
            "peak_trunk_flexion_deg": float(np.degrees(flexion[peak])),
            "peak_trunk_flexion_from_seat_off": float(trace.time_s[window][peak] / events.duration_s)}


def compare_rises(reference: RiseTrace, other: RiseTrace) -> dict:
    """How ``other`` follows ``reference``, both normalised from onset to standing.

    Returns per joint the Pearson correlation ``r`` and the RMS difference (deg) of the angle
    curves, and both rises' :func:`timing` with the differences (``other`` − ``reference``).
    """
    _, a = normalised(reference)
    _, b = normalised(other)
    joints = {}
    for i, joint in enumerate(JOINTS):
        joints[joint] = {"r": float(np.corrcoef(a[:, i], b[:, i])[0, 1]),
                         "rms_deg": float(np.degrees(np.sqrt(np.mean((a[:, i] - b[:, i]) ** 2))))}
    ta, tb = timing(reference), timing(other)
    return {"reference": reference.label, "other": other.label, "joints": joints, "reference_timing": ta,
            "other_timing": tb,
            "seat_off_fraction_difference": tb["seat_off_fraction"] - ta["seat_off_fraction"],
            "peak_trunk_flexion_difference_deg": tb["peak_trunk_flexion_deg"] - ta["peak_trunk_flexion_deg"],
            "peak_trunk_flexion_timing_difference": tb["peak_trunk_flexion_from_seat_off"]
            - ta["peak_trunk_flexion_from_seat_off"]}


def trace_from_analysis(analysis: Analysis, rise_index: int | None = None, label: str = "recorded") -> RiseTrace:
    """The ``rise_index``-th rise (default: the first one not cut by the record's edges)."""
    rises = analysis.rises
    if not rises:
        raise RecordingError(analysis.markers.source, "rises", "no rise found in the recording")
    if rise_index is None:
        rise_index = next((i for i, r in enumerate(rises) if r.complete), 0)
    if not 0 <= rise_index < len(rises):
        raise RecordingError(analysis.markers.source, "rise", f"rise {rise_index + 1} asked, {len(rises)} found")
    mass = analysis.params.mass_kg
    rise = rises[rise_index]
    contacts = [s.seat_contact_s for s in analysis.sits if s.seat_contact_s <= rise.onset_s]
    sits = [s.start_s for s in analysis.sits if s.start_s >= rise.standing_s]
    t = analysis.markers.time_s
    search = ((max(contacts) if contacts else t[0]) - rise.seat_off_s, (min(sits) if sits else t[-1]) - rise.seat_off_s)
    return RiseTrace(f"{label} (rise {rise_index + 1})", t - rise.seat_off_s,
                     analysis.motion.q, analysis.motion.wrench[:, 1] / (mass * GRAVITY_M_S2),
                     analysis.motion.angular_momentum_com / mass, analysis.motion.com_m[:, 1], search)


def complete_rises(analysis: Analysis, label: str = "recorded") -> list[RiseTrace]:
    """A trace of every rise of ``analysis`` that the record does not cut."""
    return [trace_from_analysis(analysis, i, label) for i, r in enumerate(analysis.rises) if r.complete]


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
        raise RecordingError(source, "", f"cannot read the table ({exc})") from None
    needed = {name: _column(frame, name) for name in ("time", "q_ankle", "q_knee", "q_hip", "chair_contact")}
    missing = [name for name, values in needed.items() if values is None]
    if missing:
        raise RecordingError(source, "columns", f"missing {', '.join(missing)}")
    seated = needed["chair_contact"] > 0.5
    leaving = np.nonzero(seated[:-1] & ~seated[1:])[0]
    if leaving.size == 0:
        raise RecordingError(source, "chair_contact", "the subject never leaves the seat")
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
                     None if momentum is None or weight is None else momentum * GRAVITY_M_S2 / weight,
                     _column(frame, "com_y"))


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
    return save(fig, Path(path), dpi=120)


def normalised_figure(reference: list[RiseTrace], others: list[RiseTrace], path: str | Path) -> Path:
    """Joint and HAT angles against the fraction of the rise (onset 0 → standing 1).

    ``reference``: the recorded rises (thin grey, the first bold); ``others``: each with the
    correlation and RMS difference of its joint curves against the first reference.
    """
    fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
    for k, trace in enumerate(reference):
        grid, q = normalised(trace)
        style = dict(color="k", lw=1.8, label=trace.label) if k == 0 else dict(color="0.6", lw=0.7,
                                                                                label="other recorded rises" if k == 1 else None)
        for i in range(3):
            axes[i].plot(100 * grid, np.degrees(q[:, i]), **style)
        axes[3].plot(100 * grid, np.degrees(q.sum(axis=1)), **style)
        axes[3].axvline(100 * timing(trace)["seat_off_fraction"], color=style["color"], lw=0.6, ls="--")
    for k, trace in enumerate(others):
        grid, q = normalised(trace)
        found = compare_rises(reference[0], trace)
        colour = f"C{k}"
        for i, joint in enumerate(JOINTS):
            j = found["joints"][joint]
            axes[i].plot(100 * grid, np.degrees(q[:, i]), color=colour,
                         label=f"{trace.label}: r = {j['r']:.2f}, RMS {j['rms_deg']:.1f}°")
        axes[3].plot(100 * grid, np.degrees(q.sum(axis=1)), color=colour, label=trace.label)
        axes[3].axvline(100 * found["other_timing"]["seat_off_fraction"], color=colour, lw=0.6, ls="--")
    for ax, label in zip(axes, [f"q_{j} (deg)" for j in JOINTS] + ["HAT angle (deg, < 0 forward)"]):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    axes[-1].set_xlabel("rise (% from movement onset to standing); dashed: seat-off")
    fig.suptitle("Recorded and simulated rises, normalised from onset to standing")
    return save(fig, Path(path), dpi=120)


def write_comparison(analysis: Analysis, tables: list[str | Path], folder: str | Path,
                     rise_index: int | None = None) -> tuple[dict[str, Path], list[str]]:
    """``compare.png``, ``compare_normalised.png`` and ``compare.json`` of the recording against ``tables``.

    Each table's rise is compared with the chosen recorded rise (``rise_index``, default the
    first complete one) and with every complete recorded rise (the mean over them is given;
    rises cut by the record are left out). Returns the files and one summary line per table.
    """
    import json

    folder = Path(folder)
    chosen = trace_from_analysis(analysis, rise_index)
    others = [trace_from_table(table) for table in tables]
    complete = complete_rises(analysis)
    written = {"compare": compare_figure([chosen, *others], folder / "compare.png"),
               "compare_normalised": normalised_figure([chosen, *[c for c in complete if c.label != chosen.label]],
                                                       others, folder / "compare_normalised.png")}
    report, lines = [], []
    for other in others:
        found = compare_rises(chosen, other)
        each = [compare_rises(c, other) for c in complete]
        found["over_complete_recorded_rises"] = {
            "rises": [c.label for c in complete],
            **{f"{joint}_r_mean": float(np.mean([e["joints"][joint]["r"] for e in each])) for joint in JOINTS},
            **{f"{joint}_rms_deg_mean": float(np.mean([e["joints"][joint]["rms_deg"] for e in each])) for joint in JOINTS},
            "peak_trunk_flexion_timing_difference_mean": float(np.mean([e["peak_trunk_flexion_timing_difference"]
                                                                         for e in each])),
        } if each else None
        report.append(found)
        j, ta, tb = found["joints"], found["reference_timing"], found["other_timing"]
        lines.append(
            f"{other.label} vs {chosen.label}: r knee {j['knee']['r']:.2f}, hip {j['hip']['r']:.2f}, ankle {j['ankle']['r']:.2f}; "
            f"RMS knee {j['knee']['rms_deg']:.1f}°, hip {j['hip']['rms_deg']:.1f}°, ankle {j['ankle']['rms_deg']:.1f}°; "
            f"rise {tb['rise_time_s']:.2f} s vs {ta['rise_time_s']:.2f} s, seat-off at {100 * tb['seat_off_fraction']:.0f} % "
            f"vs {100 * ta['seat_off_fraction']:.0f} %; peak trunk flexion {tb['peak_trunk_flexion_deg']:.0f}° at "
            f"{tb['peak_trunk_flexion_from_seat_off']:+.2f} vs {ta['peak_trunk_flexion_deg']:.0f}° at "
            f"{ta['peak_trunk_flexion_from_seat_off']:+.2f} of the rise from seat-off"
            + ("" if tb["complete"] else " (the simulated rise is incomplete)"))
    path = folder / "compare.json"
    path.write_text(json.dumps(report, indent=2))
    written["compare_json"] = path
    return written, lines
