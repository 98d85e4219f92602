"""Sweep test set-up: small sweeps of the demo servo and of the faulty native component."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
DEMO_SERVO = HERE.parents[1] / "scenarios" / "demo_servo.yaml"


def write(path: Path, text: str) -> Path:
    path.write_text(text.lstrip())
    return path


def demo_sweep_text(periods="[0.002, 0.01]", latencies="[0.0, 0.02, 0.04]", extra="") -> str:
    """A controller period × feedback latency sweep of the demo servo (6 runs of 3 s by default)."""
    return f"""
name: demo_small
base: {DEMO_SERVO}
set:
  postprocess: cosim.demo.metrics:servo_summary
seed: 3
timeout_s: 60
axes:
  period_s:
    key: [components.controller.period_s, components.controller.options.sample_period_s]
    values: {periods}
    unit: s
  latency_s:
    key: links.feedback.latency_s
    values: {latencies}
    unit: s
metrics: [final_error_m, overshoot, stable]
success: stable and abs(final_error_m) < 0.005
map: {{x: latency_s, y: period_s}}
prediction:
  function: cosim.demo.prediction:servo_stability
  options: {{period_axis: period_s, latency_axis: latency_s}}
  compare: stable
{extra}"""


@pytest.fixture
def demo_sweep(tmp_path) -> Path:
    return write(tmp_path / "demo_small.yaml", demo_sweep_text())


@pytest.fixture
def subprocess_env() -> dict:
    """Environment for ``cosim`` subprocesses: the test components importable, same FMU cache."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


@pytest.fixture(scope="module")
def dask_scheduler():
    """The address of a LocalCluster of 2 single-threaded worker processes (this module only)."""
    import logging

    from distributed import LocalCluster

    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.CRITICAL)
    yield cluster.scheduler_address
    cluster.close()
