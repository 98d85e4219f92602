"""A failing component stops its run with a clear message and leaves no result marked complete."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence

import casadi
import numpy as np
import pytest

from cosim.component import Component, Variable
from cosim.errors import RunError
from cosim.fmus import FmuSpec, Port, build_fmu
from cosim.run import run_scenario
from cosim.scenario import validate


class NanSource(Component):
    """Outputs 1.0, then NaN from ``nan_after_s`` on: a native model whose solver blew up."""

    kind = "native Python"

    def __init__(self, nan_after_s: float = 0.005):
        self.nan_after_s = nan_after_s
        self._time = 0.0

    @property
    def variables(self) -> Sequence[Variable]:
        return [Variable("y", "output", start=1.0)]

    def setup(self, start_time: float, parameters: Mapping) -> None:
        self._time = start_time

    def set_real(self, references, values) -> None:
        raise AssertionError("has no inputs")

    def get_real(self, references, out) -> None:
        out[:] = np.nan if self._time >= self.nan_after_s else 1.0

    def do_step(self, time: float, step: float) -> None:
        self._time = time + step


@pytest.fixture(scope="session")
def failing_fmu(fmu_dir):
    """y = sqrt(0.005 - t): a NaN inside the FMU from t > 5 ms, which the FMU reports as an error."""
    x, u, p, t = casadi.SX.sym("x", 0), casadi.SX.sym("u"), casadi.SX.sym("p", 0), casadi.SX.sym("t")
    step = casadi.Function("fail", [x, u, p, t], [x, casadi.sqrt(0.005 - t) + u])
    spec = FmuSpec("fails_after_5ms", step, inputs=(Port("u"),), outputs=(Port("y"),), sample_period_s=1e-3)
    return build_fmu(spec, fmu_dir)


def scenario_with(component: dict) -> dict:
    return {"step_s": 1e-3, "duration_s": 0.02, "components": {"bad": component}}


def test_fmu_error_names_component_time_and_status(failing_fmu, tmp_path):
    scenario = validate(scenario_with({"fmu": str(failing_fmu)}), "s.yaml")
    out = tmp_path / "run"
    with pytest.raises(RunError) as caught:
        run_scenario(scenario, tmp_path, "s.yaml", out)
    message = str(caught.value)
    assert "component 'bad'" in message and "fmi2DoStep returned Error" in message and "t=0.006" in message
    assert "\n" not in message
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"] == message
    # the rows recorded before the failure are kept: steps 0 to 5 ms, complete
    import pandas as pd

    frame = pd.read_parquet(out / "results.parquet")
    assert info["rows_recorded"] == len(frame) == 6 and frame["time"].iloc[-1] == 0.005


def test_nan_output_stops_the_run(tmp_path):
    scenario = validate(scenario_with({"native": "test_failures:NanSource"}), "s.yaml")
    with pytest.raises(RunError, match=r"component 'bad': non-finite output y at t=0\.005 s"):
        run_scenario(scenario, tmp_path, "s.yaml", tmp_path / "run")
    assert json.loads((tmp_path / "run" / "run.json").read_text())["status"] == "failed"


def test_a_failed_rerun_replaces_a_complete_result_atomically(failing_fmu, tmp_path):
    good = validate(scenario_with({"native": "test_failures:NanSource", "options": {"nan_after_s": 1.0}}), "s.yaml")
    out = tmp_path / "run"
    run_scenario(good, tmp_path, "s.yaml", out)
    assert (out / "results.parquet").exists()
    bad = validate(scenario_with({"fmu": str(failing_fmu)}), "s.yaml")
    with pytest.raises(RunError):
        run_scenario(bad, tmp_path, "s.yaml", out)
    assert sorted(p.name for p in out.iterdir()) == [".cosim-result.json", "results.parquet", "run.json"]
    assert json.loads((out / "run.json").read_text())["status"] == "failed"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".run")], "no temporary folders left"


def test_cli_reports_a_failed_run_in_one_line_with_exit_1(failing_fmu, tmp_path, capsys):
    from cosim.cli import main

    path = tmp_path / "s.yaml"
    path.write_text(f"step_s: 0.001\nduration_s: 0.02\ncomponents:\n  bad: {{fmu: '{failing_fmu}'}}\n")
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "fmi2DoStep returned Error at t=0.006" in err


def test_each_instance_gets_its_own_messages_whatever_else_logs(failing_fmu, gain_fmu, tmp_path):
    """fmpy's formatting proxy holds one logger per process: messages must still reach the
    instance that logged them, also after other instances were created and freed."""
    import gc

    from fmpy import simulate_fmu

    from cosim.fmu import FmuComponent

    for _ in range(3):  # instances come and go; their callbacks are collected
        other = FmuComponent(gain_fmu, "other")
        other.setup(0.0, {})
        other.terminate()
        del other
        gc.collect()
    simulate_fmu(str(gain_fmu), stop_time=0.01)  # fmpy's own default callbacks in between
    bystander = FmuComponent(gain_fmu, "bystander")
    bystander.setup(0.0, {})
    failing = FmuComponent(failing_fmu, "failing")
    failing.setup(0.0, {})
    with pytest.raises(Exception, match="fmi2DoStep returned Error"):
        for k in range(10):
            failing.do_step(k * 1e-3, 1e-3)
    assert failing._log and "non-finite" in failing._log[-1]
    assert bystander._log == []
    failing.terminate()
    bystander.terminate()
