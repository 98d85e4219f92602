"""Linear stability prediction of the demo servo loop, for the sweep's ``prediction`` hook.

The loop as the co-simulation executes it, at the base step h (= ``step_s``):

* plant: the mass-spring-damper discretised at h with ``control.c2d`` (zero-order hold),
  ``x_{j+1} = A x_j + B F_j``, output = state;
* measurement: the controller sees the plant output ``d_m = latency / h`` steps old;
* controller, every ``N = T / h`` steps (T its period): ``F = -kp q - kd v + ki z``,
  ``z += T (-q)`` (the discrete PID of :func:`cosim.fmus.library.demo_controller_spec`,
  about the set point);
* actuation: the controller's output becomes visible one controller period after the step
  that computed it (Jacobi), plus the command link's latency.

One controller period is the product of N linear base steps (the controller acting in the
first); the loop is stable when the spectral radius of that period map is below one. The
actuator limit is not modelled, so a prediction of "unstable" means the linear loop diverges
(the simulated one then rings against the limit).
"""

from __future__ import annotations

import control
import numpy as np
import pandas as pd

# the demo FMUs' defaults: what a scenario leaves unset is what the FMU was built with
from ..fmus.library import DEMO_CONTROLLER_OPTIONS, DEMO_PLANT_OPTIONS
from ..plan import link_steps


def _loop_parameters(scenario: dict) -> dict:
    """Plant, gains and timing of the demo servo loop of a resolved scenario."""
    components = scenario["components"]
    plant, ctrl = components["plant"], components["controller"]
    plant_options = {**DEMO_PLANT_OPTIONS, **plant.get("options", {})}
    ctrl_options = {**DEMO_CONTROLLER_OPTIONS, **ctrl.get("options", {})}
    parameters = ctrl.get("parameters", {})
    step = scenario["step_s"]
    feedback = command = 0
    for link in link_steps(scenario):  # the delays in steps the run has
        if (link.source, link.target) == ("plant", "controller"):
            feedback = link.delay_steps
        elif (link.source, link.target) == ("controller", "plant"):
            command = link.delay_steps
    return {
        "mass_kg": plant_options["mass_kg"], "stiffness": plant_options["stiffness_n_per_m"],
        "damping": plant_options["damping_n_s_per_m"],
        "kp": parameters.get("kp", ctrl_options["kp_n_per_m"]), "ki": parameters.get("ki", ctrl_options["ki_n_per_m_s"]),
        "kd": parameters.get("kd", ctrl_options["kd_n_s_per_m"]),
        "step_s": step, "period_s": ctrl.get("period_s") or step,
        "feedback_steps": feedback, "command_steps": command,
    }


def period_map(p: dict, feedback_steps: int | None = None) -> np.ndarray:
    """The linear map of the loop state over one controller period.

    State: plant (q, v), integral z, controller output F, ``d_m`` past plant outputs (2 each)
    and ``N + d_c`` past controller outputs. Returns a square array.
    """
    h = p["step_s"]
    n = max(1, int(round(p["period_s"] / h)))
    d_m = p["feedback_steps"] if feedback_steps is None else feedback_steps
    m = n + p["command_steps"]
    plant = control.ss([[0.0, 1.0], [-p["stiffness"] / p["mass_kg"], -p["damping"] / p["mass_kg"]]],
                       [[0.0], [1.0 / p["mass_kg"]]], np.eye(2), np.zeros((2, 1)))
    discrete = control.c2d(plant, h, method="zoh")
    a, b = np.asarray(discrete.A), np.asarray(discrete.B)[:, 0]
    x, z, f = slice(0, 2), 2, 3
    ybuf0, fbuf0 = 4, 4 + 2 * d_m
    size = fbuf0 + m

    def measured() -> np.ndarray:
        """Rows (2, size) selecting the output the controller sees now."""
        rows = np.zeros((2, size))
        if d_m == 0:
            rows[0, 0] = rows[1, 1] = 1.0
        else:
            oldest = ybuf0 + 2 * (d_m - 1)
            rows[0, oldest] = rows[1, oldest + 1] = 1.0
        return rows

    def base_step(control_acts: bool) -> np.ndarray:
        update = np.eye(size)
        if control_acts:
            q_v = measured()
            update[f] = -p["kp"] * q_v[0] - p["kd"] * q_v[1]
            update[f, z] += p["ki"]  # row f is replaced: F is recomputed, not accumulated
            # without integral action the integrator is disconnected: drop it rather than
            # leave a harmless but undecidable pole at exactly 1
            update[z] = np.eye(size)[z] - p["period_s"] * q_v[0] if p["ki"] else 0.0
        move = np.zeros((size, size))
        move[x, x] = a
        move[x, fbuf0 + m - 1] = b  # plant input: the controller output m steps old
        move[z, z] = move[f, f] = 1.0
        if d_m:
            move[ybuf0:ybuf0 + 2, x] = np.eye(2)
            for i in range(1, d_m):
                move[ybuf0 + 2 * i:ybuf0 + 2 * i + 2, ybuf0 + 2 * (i - 1):ybuf0 + 2 * i] = np.eye(2)
        move[fbuf0, f] = 1.0
        for i in range(1, m):
            move[fbuf0 + i, fbuf0 + i - 1] = 1.0
        return move @ update

    total = base_step(True)
    free = base_step(False)
    for _ in range(n - 1):
        total = free @ total
    return total


def spectral_radius(p: dict, feedback_steps: int | None = None) -> float:
    """Largest closed-loop pole magnitude over one controller period (< 1: stable)."""
    return float(np.max(np.abs(np.linalg.eigvals(period_map(p, feedback_steps)))))


def max_stable_feedback_steps(p: dict, limit_steps: int) -> int | None:
    """Largest feedback delay (base steps, ≤ ``limit_steps``) that keeps the loop stable.

    Stability is lost once and for all as the delay grows (bisection assumes this);
    None if even no delay is unstable.
    """
    if spectral_radius(p, 0) >= 1.0:
        return None
    if spectral_radius(p, limit_steps) < 1.0:
        return limit_steps
    low, high = 0, limit_steps  # stable at low, unstable at high
    while high - low > 1:
        mid = (low + high) // 2
        low, high = (mid, high) if spectral_radius(p, mid) < 1.0 else (low, mid)
    return low


def servo_stability(grid: pd.DataFrame, period_axis: str, latency_axis: str) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Prediction hook: stability of each design point and the boundary latency per period.

    Parameters
    ----------
    grid : DataFrame
        One row per design point: the axis columns and ``scenario`` (resolved scenario dict).
    period_axis, latency_axis : str
        Axis columns holding the controller period and the feedback latency.

    Returns
    -------
    points : DataFrame
        ``grid``'s index; ``stable`` (bool) and ``spectral_radius``.
    boundary : DataFrame
        The other axis columns (``period_axis`` among them) and ``latency_axis``: the largest
        stable feedback latency (s) for each of their combinations in the grid (at the base
        step's resolution, searched up to twice the largest latency).
    """
    radius = [spectral_radius(_loop_parameters(s)) for s in grid["scenario"]]
    points = pd.DataFrame({"stable": [r < 1.0 for r in radius], "spectral_radius": radius}, index=grid.index)
    rows = []
    largest = float(pd.to_numeric(grid[latency_axis]).max())
    # one boundary per combination of the other axes (the period, a facet, a gain ...)
    others = [c for c in grid.columns if c not in ("scenario", latency_axis)]
    for values, group in grid.groupby(others, sort=True):
        p = _loop_parameters(group["scenario"].iloc[0])
        limit = max(1, int(round(2 * max(largest, p["period_s"]) / p["step_s"])))
        steps = max_stable_feedback_steps(p, limit)
        rows.append({**dict(zip(others, values if isinstance(values, tuple) else (values,))),
                     latency_axis: np.nan if steps is None else steps * p["step_s"]})
    return points, pd.DataFrame(rows)
