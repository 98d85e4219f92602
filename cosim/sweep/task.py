"""One sweep run, as executed by a worker: run the scenario, compute metrics, return files.

The worker writes the run into a private temporary folder (a per-run root, see
:func:`cosim.supervise.run_root`) with :func:`cosim.run.run_scenario`
(so ``run.json``, ``results.parquet``, ``summary.json`` and any figure of the post-processing
hook are exactly what ``cosim run`` writes) and sends the files back as bytes: only the sweep
driver writes to the store, and workers on other machines need no shared file system.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import CosimError
from ..supervise import run_root
from .expressions import evaluate
from .resolve import RunTask


@dataclass
class RunOutcome:
    """What a finished run sends back to the driver.

    Attributes
    ----------
    key : str
        The run key.
    status : str
        ``"complete"`` or ``"failed"``.
    error : str
        One-line reason of a failure ("" when complete).
    metrics : dict
        Metric name → value (float, bool or str); empty when failed.
    success : bool or None
        Value of the sweep's success expression (None without one; False when failed).
    files : dict
        File name → content of the run folder.
    started : float
        Start time (Unix time, s).
    wall_s : float
        Wall time of the run (s).
    host : str
        Host name and process id of the worker that ran it.
    """

    key: str
    status: str
    error: str = ""
    metrics: dict[str, Any] = field(default_factory=dict)
    success: bool | None = None
    files: dict[str, bytes] = field(default_factory=dict)
    started: float = 0.0
    wall_s: float = 0.0
    host: str = ""


def failed(task: RunTask, reason: str, started: float | None = None, wall_s: float | None = None) -> RunOutcome:
    """An outcome for a run that did not finish (the worker died, a timeout, ...)."""
    now = time.time()
    started = now if started is None else started
    return RunOutcome(key=task.key, status="failed", error=reason, success=False if task.success else None,
                      started=started, wall_s=now - started if wall_s is None else wall_s)


def _plain(value: Any) -> Any:
    """JSON-compatible scalar (NumPy scalars unwrapped, NaN/inf kept as float)."""
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return str(value)


def summary_names(summary: dict) -> dict[str, Any]:
    """Summary entries as names: ``{"value": v, "unit": ...}`` entries become ``v``."""
    return {k: (v["value"] if isinstance(v, dict) and "value" in v else v) for k, v in summary.items()}


def compute_metrics(task: RunTask, summary: dict, frame) -> tuple[dict[str, Any], bool | None]:
    """Evaluate the task's metric and success expressions; KeyError names what is missing."""
    names = {**task.point, **summary_names(summary)}
    metrics = {}
    for name, expression in task.metrics.items():
        try:
            metrics[name] = _plain(evaluate(expression, names, frame))
        except KeyError as exc:
            raise KeyError(f"metric '{name}': {exc.args[0]}") from None
    success = None
    if task.success:
        try:
            success = bool(evaluate(task.success, {**names, **metrics}, frame))
        except KeyError as exc:
            raise KeyError(f"success: {exc.args[0]}") from None
    return metrics, success


def _check_fingerprints(task: RunTask, info: dict) -> None:
    for name, comp in info.get("components", {}).items():
        expected = task.fingerprints.get(name, "")
        if comp.get("fingerprint") and not expected.startswith("native:") and comp["fingerprint"] != expected:
            raise CosimError(f"component '{name}': the FMU on {socket.gethostname()} differs from the driver's "
                             f"(sha256 {comp['fingerprint'][:12]} vs {expected[:12]})")


def execute_task(task: RunTask) -> RunOutcome:
    """Run ``task`` in this process; every error becomes a failed outcome with its reason."""
    from ..run import run_scenario
    from ..scenario import validate

    started = time.time()
    outcome = RunOutcome(key=task.key, status="failed", started=started,
                         host=f"{socket.gethostname()}:{os.getpid()}")
    # every temporary folder of the run (its files, the FMUs it unpacks) below one root, which a
    # later run on this machine removes if this worker dies meanwhile
    with run_root() as root:
        folder = root / "run"
        try:
            scenario = validate(task.scenario, task.source)
            result = run_scenario(scenario, Path(task.base_dir), task.source, folder)
            _check_fingerprints(task, result.info)
            outcome.metrics, outcome.success = compute_metrics(task, result.summary, result.frame)
            outcome.status = "complete"
        except CosimError as exc:
            outcome.error = str(exc)
        except KeyError as exc:
            outcome.error = str(exc.args[0]) if exc.args else "KeyError"
        except Exception as exc:  # noqa: BLE001 - any failure of one run is that run's result
            outcome.error = f"{type(exc).__name__}: {exc}".splitlines()[0]
        if folder.is_dir():
            outcome.files = {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}
    if outcome.status == "failed":
        outcome.metrics = {}
        outcome.success = False if task.success else None
    outcome.wall_s = time.time() - started
    return outcome

