"""The same scenario and seed give the same numbers; another seed gives others."""

from __future__ import annotations

import numpy as np

from cosim.run import run_scenario
from cosim.scenario import apply_overrides, validate


def noisy_loop(integrator_fmu, gain_fmu) -> dict:
    return {"step_s": 1e-3, "duration_s": 0.3, "seed": 4,
            "components": {"plant": {"fmu": str(integrator_fmu)}, "ctrl": {"fmu": str(gain_fmu), "parameters": {"k": -5.0}}},
            "links": {"feedback": {"from": "plant.y", "to": "ctrl.u", "latency_s": 0.004, "jitter_s": 0.003,
                                   "loss_probability": 0.1, "noise_std": 0.01},
                      "command": {"from": "ctrl.y", "to": "plant.u", "quantization": 1e-3}}}


def test_same_seed_same_numbers_other_seed_other_numbers(integrator_fmu, gain_fmu, tmp_path):
    data = noisy_loop(integrator_fmu, gain_fmu)
    first = run_scenario(validate(data, "s"), tmp_path, "s").frame
    again = run_scenario(validate(data, "s"), tmp_path, "s").frame
    other = run_scenario(validate(apply_overrides(data, {"seed": 5}, "s"), "s"), tmp_path, "s").frame
    np.testing.assert_array_equal(first.to_numpy(), again.to_numpy())
    assert not np.array_equal(first["plant.y"].to_numpy(), other["plant.y"].to_numpy())


def test_adding_a_link_elsewhere_does_not_change_a_links_noise(integrator_fmu, gain_fmu, tmp_path):
    """Each link draws from its own stream, so the feedback noise survives unrelated edits."""
    data = noisy_loop(integrator_fmu, gain_fmu)
    data["record"] = {"signals": ["ctrl.u"]}
    base = run_scenario(validate(data, "s"), tmp_path, "s").frame["ctrl.u"].to_numpy()
    data["components"]["probe"] = {"fmu": str(gain_fmu)}
    data["links"]["tap"] = {"from": "plant.y", "to": "probe.u", "noise_std": 1.0}
    edited = run_scenario(validate(data, "s"), tmp_path, "s").frame["ctrl.u"].to_numpy()
    np.testing.assert_array_equal(base, edited)
