"""Stick figures of a sit-to-stand trajectory: a strip of postures (PNG) and an animation (GIF).

Drawn with matplotlib's Agg canvas (no display needed, no pyplot state), in the sagittal plane
of ``docs/conventions.md`` (x anterior, y up), like the paper's Fig. 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from components.body.anthropometrics import BodyParameters, seat_contact_point


def skeleton(params: BodyParameters, q: np.ndarray) -> np.ndarray:
    """Polyline toe-heel-ankle-toe, ankle-knee-hip-head, (8, 2) m, for joint angles ``q`` (3,) rad."""
    shank, thigh, hat = params.segments
    angles = np.cumsum(q)
    axes = np.column_stack([-np.sin(angles), np.cos(angles)])
    ankle = np.array([0.0, params.ankle_height_m])
    knee = ankle + shank.length_m * axes[0]
    hip = knee + thigh.length_m * axes[1]
    head = hip + hat.length_m * axes[2]
    heel, toe = np.array([params.heel_x_m, 0.0]), np.array([params.toe_x_m, 0.0])
    return np.array([toe, heel, ankle, toe, ankle, knee, hip, head])


def _draw_chair(ax, params: BodyParameters, seat_height_m: float, q0: np.ndarray, offset_x: float = 0.0) -> None:
    """The seat surface (the modelled contact plane) under the buttock point of the initial posture.

    Only what the body models is drawn: the seat's surface, no backrest or chair legs.
    """
    contact_x = seat_contact_point(params, q0)[0]
    back, front = contact_x - 0.15, contact_x + 0.25
    ax.plot([back + offset_x, front + offset_x], [seat_height_m, seat_height_m], color="0.55", lw=4,
            solid_capstyle="butt")


def draw_strip(params: BodyParameters, times: np.ndarray, q: np.ndarray, path: Path, frames: int = 7,
               seat_height_m: float = 0.45, com: np.ndarray | None = None, spacing_m: float = 0.9) -> Path:
    """Save postures at ``frames`` evenly spaced instants, side by side, as a PNG.

    Parameters
    ----------
    params : BodyParameters
    times : (k,) s
    q : (k, 3) rad
        Joint angles along the trajectory.
    path : Path
        Output file (``.png``).
    frames : int
        Number of postures drawn.
    seat_height_m : float
        Height of the seat, m (drawn under every posture).
    com : (k, 2) m, optional
        Whole-body CoM, drawn as a dot.
    spacing_m : float
        Horizontal distance between successive postures, m.
    """
    times, q = np.asarray(times, float), np.asarray(q, float)
    picks = np.linspace(0, len(times) - 1, frames).round().astype(int)
    figure = Figure(figsize=(1.4 * frames, 2.8), dpi=120)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    for n, k in enumerate(picks):
        dx = n * spacing_m
        _draw_chair(ax, params, seat_height_m, q[0], dx)
        points = skeleton(params, q[k])
        ax.plot(points[:, 0] + dx, points[:, 1], "-o", color="k", lw=2, ms=3)
        if com is not None:
            ax.plot(com[k, 0] + dx, com[k, 1], "o", color="tab:red", ms=5)
        ax.text(dx, -0.12, f"{times[k]:.2f} s", ha="center", va="top", fontsize=8)
    ax.axhline(0.0, color="0.3", lw=1)
    ax.set_aspect("equal")
    ax.set_ylim(-0.2, params.height_m + 0.1)
    ax.axis("off")
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path)
    return path


def animate(params: BodyParameters, times: np.ndarray, q: np.ndarray, path: Path, fps: int = 25,
            seat_height_m: float = 0.45, com: np.ndarray | None = None) -> Path:
    """Save the trajectory as an animated GIF at ``fps`` frames per second of simulated time.

    Parameters are those of :func:`draw_strip`; ``path`` should end in ``.gif``.
    """
    times, q = np.asarray(times, float), np.asarray(q, float)
    instants = np.arange(times[0], times[-1] + 1e-12, 1.0 / fps)
    picks = np.searchsorted(times, instants).clip(0, len(times) - 1)
    figure = Figure(figsize=(3.2, 3.6), dpi=80)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    _draw_chair(ax, params, seat_height_m, q[0])
    ax.axhline(0.0, color="0.3", lw=1)
    (body,) = ax.plot([], [], "-o", color="k", lw=2, ms=3)
    (centre,) = ax.plot([], [], "o", color="tab:red", ms=5)
    label = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=8)
    ax.set_xlim(-0.9, 0.7)
    ax.set_ylim(-0.05, params.height_m + 0.1)
    ax.set_aspect("equal")
    ax.axis("off")

    def frame(n):
        k = picks[n]
        points = skeleton(params, q[k])
        body.set_data(points[:, 0], points[:, 1])
        if com is not None:
            centre.set_data([com[k, 0]], [com[k, 1]])
        label.set_text(f"t = {times[k]:.2f} s")
        return body, centre, label

    path = Path(path)
    FuncAnimation(figure, frame, frames=len(picks), blit=False).save(path, writer=PillowWriter(fps=fps))
    return path
