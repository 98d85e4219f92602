"""A sweep killed with SIGKILL half-way resumes where it stopped and never redoes a finished run."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time

import pandas as pd
import psutil

from cosim.cli import main
from cosim.sweep import run_sweep

from conftest import demo_sweep_text, write

SWEEP = demo_sweep_text(periods="[0.002, 0.005, 0.01]", latencies="[0.0, 0.01, 0.02, 0.04]").replace(
    "  postprocess: cosim.demo.metrics:servo_summary\n",
    "  postprocess: cosim.demo.metrics:servo_summary\n  duration_s: 3.0\n")

COMPARED = ["run_index", "period_s", "latency_s", "seed", "final_error_m", "overshoot", "stable", "success",
            "status", "key"]


def _committed(database) -> dict[str, float]:
    if not database.exists():
        return {}
    with sqlite3.connect(database, timeout=10) as db:
        try:
            return dict(db.execute("SELECT key, started FROM runs"))
        except sqlite3.OperationalError:  # the table is not created yet
            return {}


def test_killed_sweep_resumes_without_redoing_finished_runs(tmp_path, subprocess_env, capsys):
    sweep = write(tmp_path / "sweep.yaml", SWEEP)
    out = tmp_path / "killed"
    driver = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(sweep), "--workers", "2",
                               "--out", str(out), "--quiet"], env=subprocess_env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 90
        while len(_committed(out / "sweep.sqlite")) < 4 and time.time() < deadline and driver.poll() is None:
            time.sleep(0.05)
        family = psutil.Process(driver.pid).children(recursive=True)
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait(10)
    finally:
        for process in psutil.Process(driver.pid).children(recursive=True) if driver.poll() is None else []:
            process.kill()
    for process in family:  # the killed driver's worker processes
        try:
            process.kill()
        except psutil.NoSuchProcess:
            pass
    before = _committed(out / "sweep.sqlite")
    assert 4 <= len(before) < 12, f"killed half-way, with {len(before)} of 12 runs committed"

    assert main(["sweep", str(sweep), "--out", str(out), "--quiet"]) == 2
    assert "pass --resume" in capsys.readouterr().err

    # the store, not the executor, decides what is left: resume in this process
    report = run_sweep(sweep, out, executor="serial", resume=True)
    assert report.reused == len(before) and report.complete == 12 - len(before) and report.failed == 0
    after = _committed(out / "sweep.sqlite")
    assert {key: after[key] for key in before} == before, "finished runs keep their start time: not rerun"
    assert not [p for p in (out / "runs").iterdir() if p.name.startswith(".")], "no half-written run left"

    reference = run_sweep(sweep, tmp_path / "uninterrupted", executor="serial")
    assert reference.complete == 12
    resumed = pd.read_parquet(out / "table.parquet")
    uninterrupted = pd.read_parquet(tmp_path / "uninterrupted" / "table.parquet")
    pd.testing.assert_frame_equal(resumed[COMPARED], uninterrupted[COMPARED], check_exact=True)
