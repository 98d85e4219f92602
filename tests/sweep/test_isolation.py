"""A run that segfaults, aborts, hangs or errs fails alone; the sweep finishes the others."""

from __future__ import annotations

import pandas as pd
import pytest

from cosim.sweep import run_sweep

from conftest import write

BASE = """
step_s: 0.001
duration_s: 0.05
components:
  src: {native: "faulty:Faulty", options: {mode: none}}
"""

SWEEP = """
base: base.yaml
timeout_s: 5
axes:
  behaviour:
    key: components.src.options
    values:
      good: {mode: none}
      segfault: {mode: segfault}
      hang: {mode: hang}
      abort: {mode: abort}
      error: {mode: error}
      also_good: {mode: none, at_s: 0.01}
metrics:
  y_final: final("src.y")
"""


def test_crashing_and_hanging_runs_are_marked_failed_with_their_reason(tmp_path):
    write(tmp_path / "base.yaml", BASE)
    report = run_sweep(write(tmp_path / "faulty.yaml", SWEEP), tmp_path / "out", executor="local", workers=2)
    assert (report.complete, report.failed) == (2, 4)
    table = pd.read_parquet(tmp_path / "out" / "table.parquet").set_index("behaviour")
    assert table.loc["segfault", "error"] == "worker died (signal 11)"
    assert table.loc["abort", "error"] == "worker died (signal 6)"
    assert table.loc["hang", "error"] == "timeout after 5 s" and table.loc["hang", "wall_s"] == 5.0
    assert table.loc["error", "error"] == "faulty: failed on request"
    assert (table.loc[["good", "also_good"], "status"] == "complete").all()
    assert (table.loc[["good", "also_good"], "y_final"] == 1.0).all()
    assert table.loc[["segfault", "hang", "abort", "error"], "y_final"].isna().all()


def test_serial_executor_times_out_a_hang_in_python(tmp_path):
    write(tmp_path / "base.yaml", BASE)
    text = SWEEP.replace("timeout_s: 5", "timeout_s: 1").replace("      segfault: {mode: segfault}\n", "") \
        .replace("      abort: {mode: abort}\n", "")
    report = run_sweep(write(tmp_path / "faulty.yaml", text), tmp_path / "out", executor="serial")
    table = pd.read_parquet(tmp_path / "out" / "table.parquet").set_index("behaviour")
    assert (report.complete, report.failed) == (2, 2)
    assert table.loc["hang", "error"] == "timeout after 1 s"


@pytest.mark.slow
def test_a_hang_that_holds_the_interpreter_lock_is_killed_too(tmp_path):
    """A worker stuck in C code with the GIL held cannot answer its nanny: it is terminated."""
    write(tmp_path / "base.yaml", BASE)
    text = SWEEP.replace("""      segfault: {mode: segfault}
      hang: {mode: hang}
      abort: {mode: abort}
      error: {mode: error}
""", "      spin: {mode: spin}\n")
    report = run_sweep(write(tmp_path / "faulty.yaml", text), tmp_path / "out", executor="local", workers=2)
    table = pd.read_parquet(tmp_path / "out" / "table.parquet").set_index("behaviour")
    assert (report.complete, report.failed) == (2, 1)
    assert table.loc["spin", "error"] == "timeout after 5 s"
