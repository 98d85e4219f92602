"""The device FMUs in libcosim: an exported assisted rise gives our master's trajectories."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from cosim.cli import main
from cosim.run import run_scenario
from cosim.scenario import load_scenario

pytest.importorskip("libcosimpy")
pytest.importorskip("exudyn")  # the body FMU embeds Python and imports it
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "cosim"))
from test_export_libcosim import libcosim_run  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
DURATION_S = 2.0


def assisted_body_fmu_scenario(folder: Path) -> Path:
    """sts_body_fmu.yaml (every component an FMU) with the exoskeleton of sts_assisted.yaml, no latency."""
    scenario = yaml.safe_load((SCENARIOS / "sts_body_fmu.yaml").read_text())
    assisted = yaml.safe_load((SCENARIOS / "sts_assisted.yaml").read_text())
    values = assisted["values"]
    scenario["name"] = "sts_body_fmu_assisted"
    for name in ("device", "device_controller"):
        component = assisted["components"][name]
        if "options" in component:
            component["options"] = {k: values[v[1:]] if isinstance(v, str) and v.startswith("$") else v
                                    for k, v in component["options"].items()}
        scenario["components"][name] = component
    for name in ("device_sensors", "device_commands", "device_motion", "device_torques"):
        link = dict(assisted["links"][name])
        link.pop("latency_s", None)  # libcosim has no link model
        scenario["links"][name] = link
    scenario["record"]["signals"] = ["body.*", "controller.*", "plate.*", "device.*", "device_controller.*"]
    scenario["duration_s"] = DURATION_S
    path = folder / "sts_body_fmu_assisted.yaml"
    path.write_text(yaml.safe_dump(scenario))
    return path


def test_exported_assisted_rise_in_libcosim_equals_our_master(tmp_path):
    from fmpy import read_model_description

    path = assisted_body_fmu_scenario(tmp_path)
    overrides = {"record.period_s": 0.001}
    assert main(["export", str(path), "--out", str(tmp_path / "osp"), "--quiet"]
                + [f"--set={k}={v}" for k, v in overrides.items()]) == 0
    scenario, base = load_scenario(path, overrides)
    ours = run_scenario(scenario, base, str(path)).frame
    ports = {}
    for comp in ("body", "device", "device_controller"):
        for v in read_model_description(str(tmp_path / "osp" / f"{comp}.fmu")).modelVariables:
            if v.type == "Real" and v.causality in ("input", "output"):
                ports[(comp, v.name)] = v.causality
    theirs = libcosim_run(tmp_path / "osp", DURATION_S, 0.001, list(ports))
    for (comp, var), causality in ports.items():
        series = theirs[(comp, var)]
        stride = int(round(scenario.period_of(comp) / 0.001))
        first = stride if causality == "output" else 0
        mine = ours[f"{comp}.{var}"].to_numpy()[first::stride][: len(series)]
        assert len(series) == round(DURATION_S / scenario.period_of(comp)), (comp, var)
        np.testing.assert_array_equal(series, mine, err_msg=f"{comp}.{var}")
    # the device did act in both: its knee torque reached tens of N.m
    assert np.min(theirs[("body", "device_tau_knee")]) < -30.0
