"""Step-response metrics, and the demo servo's post-processing hook built on them.

:func:`step_response_metrics` knows nothing of the model; :func:`servo_summary` is the
``postprocess`` hook of the demo servo sweep (``cosim.demo.metrics:servo_summary``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def step_response_metrics(time_s: np.ndarray, response: np.ndarray, target: float,
                          tail_fraction: float = 0.25, tolerance: float = 0.05) -> dict:
    """Final error, overshoot and a stability flag of a step response.

    Parameters
    ----------
    time_s : (n,) s
        Sample times, increasing.
    response : (n,)
        The controlled quantity (any unit), starting away from ``target``.
    target : float
        Set point, same unit as ``response``; must differ from ``response[0]``.
    tail_fraction : float
        Fraction of the run at its end that is judged for stability.
    tolerance : float
        Peak-to-peak band in the tail, as a fraction of the step size, that counts as settled.

    Returns
    -------
    dict
        ``final_error`` (unit of ``response``): ``target - response[-1]``;
        ``overshoot`` (fraction of the step): largest excursion beyond the target;
        ``stable`` (bool): every sample finite, and the tail either settled within the band
        or oscillating less than in the window before it (a decaying oscillation). A growing
        oscillation or a limit cycle (e.g. held by an actuator limit) is not stable.
    """
    time_s = np.asarray(time_s, dtype=float)
    response = np.asarray(response, dtype=float)
    step = target - response[0]
    if not np.all(np.isfinite(response)):
        return {"final_error": float("nan"), "overshoot": float("nan"), "stable": False}
    beyond = (response - target) * np.sign(step)
    overshoot = max(0.0, float(beyond.max()) / abs(step)) if step else 0.0
    tail_start = time_s[-1] - tail_fraction * (time_s[-1] - time_s[0])
    tail = response[time_s >= tail_start]
    before = response[(time_s >= tail_start - tail_fraction * (time_s[-1] - time_s[0])) & (time_s < tail_start)]
    swing_tail = float(np.ptp(tail))
    swing_before = float(np.ptp(before)) if before.size else np.inf
    settled = swing_tail <= tolerance * abs(step)
    decaying = swing_tail < 0.8 * swing_before
    return {"final_error": float(target - response[-1]), "overshoot": overshoot, "stable": bool(settled or decaying)}


def servo_summary(result, folder: Path) -> dict:
    """Post-processing hook of the demo servo: metrics of ``plant.position`` against the set point.

    Returns ``final_error_m`` (m), ``overshoot`` (fraction), ``stable`` (bool) and
    ``peak_force_n`` (N, largest commanded force magnitude).
    """
    frame = result.frame
    controller = result.info["scenario"]["components"]["controller"]
    target = float(controller.get("parameters", {}).get("setpoint", controller.get("options", {}).get("setpoint_m", 0.1)))
    metrics = step_response_metrics(frame["time"].to_numpy(), frame["plant.position"].to_numpy(), target)
    return {
        "final_error_m": {"value": metrics["final_error"], "unit": "m"},
        "overshoot": {"value": metrics["overshoot"], "unit": ""},
        "stable": metrics["stable"],
        "peak_force_n": {"value": float(np.max(np.abs(frame["controller.force"].to_numpy()))), "unit": "N"},
    }
