"""An exported scenario runs in libcosim and gives our master's trajectories."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.run import run_scenario
from cosim.scenario import load_scenario

pytest.importorskip("libcosimpy")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402

DEMO = Path(__file__).resolve().parents[2] / "scenarios" / "demo_servo.yaml"
NS = 1_000_000_000


def libcosim_run(osp_dir: Path, duration_s: float, step_s: float, signals: list[tuple[str, str]]) -> dict:
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_osp_config_file(str(osp_dir))
    observer = CosimObserver.create_time_series()
    execution.add_observer(observer)
    slaves = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {}
    for comp, var in signals:
        index = slaves[comp]
        ref = next(v.reference for v in execution.slave_variables(index) if v.name.decode() == var)
        refs[(comp, var)] = (index, ref)
        observer.start_time_series(index, ref, CosimVariableType.REAL)
    steps = int(round(duration_s / step_s))
    assert execution.simulate_until(int(round(duration_s * NS)))
    out = {}
    for key, (index, ref) in refs.items():
        _, _, values = observer.time_series_real_samples(index, ref, from_step=1, sample_count=steps)
        out[key] = np.array(values)
    return out


@pytest.mark.parametrize("controller_period", [0.001, 0.002])
def test_exported_demo_in_libcosim_equals_our_master(tmp_path, controller_period):
    overrides = {"links.feedback.latency_s": 0.0, "duration_s": 0.4,
                 "components.controller.period_s": controller_period, "record.period_s": 0.001}
    assert main(["export", str(DEMO), "--out", str(tmp_path / "osp"), "--quiet"]
                + [f"--set={k}={v}" for k, v in overrides.items()]) == 0
    scenario, base = load_scenario(DEMO, overrides)
    ours = run_scenario(scenario, base, str(DEMO)).frame
    signals = [("plant", "position"), ("plant", "velocity"), ("controller", "force")]
    theirs = libcosim_run(tmp_path / "osp", 0.4, 0.001, signals)
    for comp, var in signals:
        series = theirs[(comp, var)]
        # libcosim samples a component after each of its own steps: its k-th sample is the
        # value published by that component at t = (k+1)·period, ours at that time
        stride = int(round(scenario.period_of(comp) / 0.001))
        mine = ours[f"{comp}.{var}"].to_numpy()[stride::stride][: len(series)]
        assert len(series) >= 0.4 / scenario.period_of(comp) - 10
        np.testing.assert_allclose(series, mine, rtol=0, atol=1e-9)


def test_export_refuses_link_impairments(tmp_path, capsys):
    assert main(["export", str(DEMO), "--out", str(tmp_path / "osp"), "--quiet"]) == 2
    assert "links.feedback.latency_s: link impairments cannot be exported" in capsys.readouterr().err
