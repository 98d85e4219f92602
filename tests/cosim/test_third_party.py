"""FMUs whose wrapper is not ours (built with pythonfmu) run in the master as in fmpy."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cosim.run import run_scenario
from cosim.scenario import validate

SOURCE = Path(__file__).with_name("thirdparty") / "first_order_lag.py"


@pytest.fixture(scope="session")
def lag_fmu(tmp_path_factory) -> Path:
    pytest.importorskip("pythonfmu")
    out = tmp_path_factory.mktemp("pythonfmu")
    builder = shutil.which("pythonfmu", path=str(Path(sys.executable).parent)) or "pythonfmu"
    subprocess.run([builder, "build", "-f", str(SOURCE), "-d", str(out)], check=True, capture_output=True)
    return out / "FirstOrderLag.fmu"


def test_single_third_party_fmu_matches_fmpy_simulate_fmu(lag_fmu, tmp_path):
    from fmpy import simulate_fmu

    reference = simulate_fmu(str(lag_fmu), stop_time=0.5, step_size=0.01, output_interval=0.01,
                             start_values={"u": 1.0, "tau": 0.05}, output=["y"])
    scenario = validate({"step_s": 0.01, "duration_s": 0.5,
                         "components": {"lag": {"fmu": str(lag_fmu), "inputs": {"u": 1.0}, "parameters": {"tau": 0.05}}},
                         "record": {"signals": ["lag.y"]}}, "s.yaml")
    frame = run_scenario(scenario, tmp_path, "s.yaml").frame
    np.testing.assert_allclose(frame["time"], reference["time"], rtol=0, atol=1e-12)
    # fmpy derives each step size from its accumulated time, so sizes differ in the last bit
    np.testing.assert_allclose(frame["lag.y"].to_numpy(), reference["y"], rtol=1e-14, atol=0)


def test_third_party_fmu_coupled_to_a_built_fmu(lag_fmu, gain_fmu, tmp_path):
    """lag(y) → gain(k=2): the gain sees the lag's Euler sequence one step later."""
    scenario = validate({"step_s": 0.01, "duration_s": 0.2,
                         "components": {"lag": {"fmu": str(lag_fmu), "inputs": {"u": 1.0}, "parameters": {"tau": 0.1}},
                                        "g": {"fmu": str(gain_fmu), "period_s": 0.01, "parameters": {"k": 2.0}}},
                         "links": {"l": {"from": "lag.y", "to": "g.u"}},
                         "record": {"signals": ["lag.y", "g.y"]}}, "s.yaml")
    frame = run_scenario(scenario, tmp_path, "s.yaml").frame
    y = [0.0]
    for _ in range(20):
        y.append(y[-1] + 0.01 * (1.0 - y[-1]) / 0.1)
    np.testing.assert_allclose(frame["lag.y"].to_numpy(), y, rtol=1e-15, atol=0)
    # the gain FMU (sampled at 1 ms inside a 10 ms step) reads lag.y at t_n, visible at t_n+1
    np.testing.assert_allclose(frame["g.y"].to_numpy(), [0.0] + [2 * v for v in y[:-1]], rtol=1e-15, atol=0)
