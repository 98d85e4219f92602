"""A faulty FMU under plain ``cosim run``: a clear line, the documented exit code, a run.json.

The FMU (``tests/faulty_fmu.py``, C compiled by gcc) returns an error, outputs NaN,
segfaults, aborts, exits or hangs at t = 4 ms. Each ends the run with one line naming the
component and the time, a failed ``run.json`` and the rows recorded before, in the compiled
kernel and in the Python loop, and leaves no temporary folder behind.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd
import pytest

from cosim.cli import main
from cosim.component import Component, Variable

SCENARIO = """
step_s: 0.001
duration_s: 0.02
components:
  f: {{fmu: "{fmu}", parameters: {{mode: {mode}}}}}
  i: {{fmu: "{integrator}"}}
links:
  out: {{from: f.y, to: i.u{impairment}}}
"""

# mode, exit code, the error (t = 4 ms: the step from 4 to 5 ms reaches at_s), rows kept at least
CASES = [
    (1, 1, "component 'f': fmi2DoStep returned Error at t=0.004 s: [Error] failed on request", 4),
    (2, 1, "component 'f': non-finite output y at t=0.005 s", 4),
    (3, 3, "component 'f': the FMU crashed (signal 11) at t=0.004 s", 4),
    (4, 3, "component 'f': the FMU crashed (signal 6) at t=0.004 s", 4),
    (5, 3, "component 'f': the FMU exited (status 3) at t=0.004 s", 4),
    (6, 4, "timeout after 1.5 s at t=0.004 s (in component 'f')", 4),
]
LOOPS = {"kernel": "", "python loop": ", noise_std: 1.0e-12"}


@pytest.fixture()
def private_tmp(tmp_path, monkeypatch):
    """A temporary folder of this test alone (the machine's is shared), checked empty at the end."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setenv("TMPDIR", str(folder))
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    yield folder
    assert os.listdir(folder) == [], "temporary folders left behind"


def write(tmp_path: Path, faulty_fmu, integrator_fmu, mode: int, loop: str) -> Path:
    path = tmp_path / "faulty.yaml"
    path.write_text(SCENARIO.format(fmu=faulty_fmu, integrator=integrator_fmu, mode=mode, impairment=LOOPS[loop]))
    return path


@pytest.mark.parametrize("loop", LOOPS)
@pytest.mark.parametrize("mode, code, error, rows", CASES, ids=[c[2].split(": ")[-1][:30] for c in CASES])
def test_a_faulty_fmu_ends_the_run_with_one_line_and_a_failed_result(mode, code, error, rows, loop, tmp_path,
                                                                      private_tmp, faulty_fmu, integrator_fmu, capsys):
    scenario = write(tmp_path, faulty_fmu, integrator_fmu, mode, loop)
    out = tmp_path / "out"
    assert main(["run", str(scenario), "--out", str(out), "--quiet", "--timeout", "1.5"]) == code
    err = capsys.readouterr().err.strip()
    assert err == error
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"] == error
    frame = pd.read_parquet(out / "results.parquet")
    assert len(frame) >= rows and info["rows_recorded"] == len(frame)
    assert (frame["time"].diff().dropna() > 0).all() and frame["time"].iloc[-1] <= 0.005
    assert (frame["f.y"] == 1.0).all() and ((frame["i.u"] - 1.0).abs() < 1e-9).all()


def test_the_behaving_fmu_runs_to_the_end(tmp_path, private_tmp, faulty_fmu, integrator_fmu, capsys):
    scenario = write(tmp_path, faulty_fmu, integrator_fmu, 0, "kernel")
    assert main(["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == 21


def test_a_crash_during_set_up_names_the_component(tmp_path, private_tmp, faulty_fmu, integrator_fmu, capsys):
    """at_s = 0: the FMU segfaults in its first step, before any row is complete."""
    path = write(tmp_path, faulty_fmu, integrator_fmu, 3, "kernel")
    path.write_text(path.read_text().replace("{mode: 3}", "{mode: 3, at_s: 0.0}"))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 3
    assert capsys.readouterr().err.strip() == "component 'f': the FMU crashed (signal 11) at t=0 s"
    assert json.loads((tmp_path / "out" / "run.json").read_text())["rows_recorded"] == 0


def test_the_scenario_timeout_applies_without_the_flag(tmp_path, private_tmp, faulty_fmu, integrator_fmu, capsys):
    path = write(tmp_path, faulty_fmu, integrator_fmu, 6, "kernel")
    path.write_text(path.read_text() + "timeout_s: 1.0\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 4
    assert capsys.readouterr().err.strip() == "timeout after 1 s at t=0.004 s (in component 'f')"


def test_ctrl_c_stops_a_hanging_run_and_keeps_what_it_has(tmp_path, faulty_fmu, integrator_fmu):
    """A real process: SIGINT while the FMU hangs ends the run at once, marked interrupted."""
    scenario = write(tmp_path, faulty_fmu, integrator_fmu, 6, "kernel")
    out = tmp_path / "out"
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    process = subprocess.Popen([sys.executable, "-m", "cosim.cli", "run", str(scenario), "--out", str(out), "--quiet"],
                               stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("cosim-run-*/layout.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # stepping, now stuck in the FMU
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=20)
    assert process.returncode == 130
    assert err.strip() == "interrupted at t=0.004 s (in component 'f')"
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted" and len(pd.read_parquet(out / "results.parquet")) >= 4
    assert not list(tmp_path.glob("cosim-run-*")), "the run's temporary root is removed"


def test_a_segfault_in_a_real_process_is_one_line_with_exit_code_3(tmp_path, faulty_fmu, integrator_fmu):
    scenario = write(tmp_path, faulty_fmu, integrator_fmu, 3, "kernel")
    result = subprocess.run([sys.executable, "-m", "cosim.cli", "run", str(scenario), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 3
    assert result.stderr.strip() == "component 'f': the FMU crashed (signal 11) at t=0.004 s"


def test_a_stale_root_of_a_dead_process_is_swept_away(tmp_path, private_tmp, faulty_fmu, integrator_fmu, capsys):
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = private_tmp / f"cosim-run-{int(dead.stdout)}-abc"
    (stale / "tmp" / "cosim-fmu-x").mkdir(parents=True)
    (stale / ".owner.lock").touch()  # nobody holds it
    young = private_tmp / f"cosim-run-{int(dead.stdout)}-young"  # no lock yet: may be starting
    young.mkdir()
    alive = private_tmp / f"cosim-run-{os.getpid()}-abc"  # locked by a live process: left alone
    alive.mkdir()
    lock = os.open(alive / ".owner.lock", os.O_RDWR | os.O_CREAT)
    import fcntl

    fcntl.flock(lock, fcntl.LOCK_EX)
    scenario = write(tmp_path, faulty_fmu, integrator_fmu, 0, "kernel")
    assert main(["run", str(scenario), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert not stale.exists() and alive.exists() and young.exists()
    os.close(lock)
    shutil.rmtree(alive)
    young.rmdir()


class CtrlC(Component):
    """Outputs 1.0; its step at ``at_s`` is where the user presses Ctrl-C."""

    kind = "native Python"

    def __init__(self, at_s: float = 0.005):
        self.at_s = at_s

    @property
    def variables(self):
        return [Variable("y", "output", start=1.0)]

    def setup(self, start_time, parameters) -> None:
        pass

    def set_real(self, references, values) -> None:
        raise AssertionError("has no inputs")

    def get_real(self, references, out) -> None:
        out[:] = 1.0

    def do_step(self, time_s: float, step: float) -> None:
        if time_s >= self.at_s - 1e-12:
            raise KeyboardInterrupt


@pytest.mark.parametrize("kernel", [True, False])
def test_ctrl_c_in_process_keeps_the_results_so_far(tmp_path, kernel):
    from cosim.errors import RunInterrupted
    from cosim.run import run_scenario
    from cosim.scenario import validate

    scenario = validate({"step_s": 0.001, "duration_s": 0.02, "components": {"c": {"native": "test_faulty_fmus:CtrlC"}}}, "s")
    with pytest.raises(RunInterrupted, match=r"^interrupted at t=0\.004 s$"):
        run_scenario(scenario, tmp_path, "s", tmp_path / "out", kernel=kernel)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "interrupted" and info["rows_recorded"] == 5
