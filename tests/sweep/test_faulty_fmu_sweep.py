"""A faulty C FMU in a sweep: every misbehaviour is one failed run with its reason, nothing leaks.

The FMU of ``tests/faulty_fmu.py`` returns an error, outputs NaN, segfaults, aborts, exits or
hangs; the sweep on two worker processes finishes the good runs, records each bad one with
its reason, and leaves no temporary folder of a run behind (also of the workers that died).
"""

from __future__ import annotations

import os
import tempfile

import pandas as pd

from cosim.sweep import run_sweep

from conftest import write

BASE = """
step_s: 0.001
duration_s: 0.02
components:
  f: {{fmu: "{fmu}", parameters: {{mode: 0}}}}
"""

SWEEP = """
base: base.yaml
timeout_s: 4
axes:
  mode:
    key: components.f.parameters.mode
    values: [0, 1, 2, 3, 4, 5, 6]
metrics:
  y_final: final("f.y")
"""


def test_each_faulty_fmu_run_fails_alone_with_its_reason(tmp_path, faulty_fmu, monkeypatch):
    private = tmp_path / "tmp"  # the workers inherit it: the machine's /tmp is shared
    private.mkdir()
    monkeypatch.setenv("TMPDIR", str(private))
    monkeypatch.setattr(tempfile, "tempdir", str(private))
    write(tmp_path / "base.yaml", BASE.format(fmu=faulty_fmu))
    report = run_sweep(write(tmp_path / "faulty.yaml", SWEEP), tmp_path / "out", executor="local", workers=2)
    table = pd.read_parquet(tmp_path / "out" / "table.parquet").set_index("mode")
    assert (report.complete, report.failed) == (1, 6)
    assert table.loc[0, "status"] == "complete" and table.loc[0, "y_final"] == 1.0
    assert table.loc[1, "error"] == "component 'f': fmi2DoStep returned Error at t=0.004 s: [Error] failed on request"
    assert table.loc[2, "error"] == "component 'f': non-finite output y at t=0.005 s"
    assert table.loc[3, "error"] == "worker died (signal 11)"
    assert table.loc[4, "error"] == "worker died (signal 6)"
    assert table.loc[5, "error"] == "worker died (exit status 3)"
    assert table.loc[6, "error"] == "timeout after 4 s"
    left = [name for name in os.listdir(private) if name.startswith("cosim-")]
    assert left == [], f"temporary folders left behind: {left}"
