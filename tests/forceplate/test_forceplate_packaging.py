"""The force plate FMU as the rest of the project sees it: entry point, cache, ports."""

import numpy as np
import pytest
from forceplate_harness import PlateFmu, held
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from components.forceplate.fmu import build_forceplate
from components.forceplate.offline import reference_sensor_chain
from components.forceplate.parameters import BuildOptions
from cosim.sources import builtin_fmu


def test_entry_point_builds_the_plate(fmu_dir, plate):
    assert builtin_fmu("forceplate", out_dir=fmu_dir) == plate.path


def test_each_option_set_is_its_own_cached_fmu(fmu_dir, plate, unfiltered_plate):
    assert plate.path != unfiltered_plate.path
    assert build_forceplate(fmu_dir) == plate.path
    assert build_forceplate(fmu_dir, filter_order=0, max_delay_samples=4) == unfiltered_plate.path
    with pytest.raises(TypeError, match="unknown build option.*cutoff"):
        build_forceplate(fmu_dir, cutof_hz=4.0)


def test_ports_are_the_ones_of_the_conventions(plate):
    description = read_model_description(str(plate.path))
    by_causality = {}
    for variable in description.modelVariables:
        by_causality.setdefault(variable.causality, []).append(variable.name)
    assert by_causality["input"] == ["ground_fx", "ground_fy", "ground_mz",
                                     "chair_fx", "chair_fy", "chair_mz"]
    assert by_causality["output"] == ["force_x", "force_y", "moment_z", "moment_z_ankle",
                                      "cop_x", "cop_valid"]


def test_the_plate_refuses_a_sample_period_it_was_not_designed_for(plate):
    with pytest.raises(FMICallException):
        plate.run(held(np.zeros((3, 6))), 3, {"sample_period_s": 0.005})


def test_no_output_is_nan_without_load_and_cop_is_invalid(plate):
    out = plate.run(held(np.zeros((50, 6))), 50)
    for name, values in out.items():
        assert np.all(np.isfinite(values)), name
    assert np.all(out["cop_valid"] == 0.0) and np.all(out["cop_x"] == 0.0)


def test_cop_becomes_valid_when_the_subject_steps_on(plate):
    n = 200
    inputs = np.zeros((n, 6))
    inputs[100:, 1] = 900.0
    inputs[100:, 2] = 0.04 * 900.0
    out = plate.run(held(inputs), n, {"noise_std_force_y": 0.0})
    assert np.all(out["cop_valid"][:100] == 0.0)
    assert np.all(out["cop_valid"][150:] == 1.0)
    np.testing.assert_allclose(out["cop_x"][180:], 0.04, atol=1e-3)


def test_other_build_options_give_the_reference_chain_at_their_rate(fmu_dir):
    options = BuildOptions(sample_rate_hz=200.0, cutoff_hz=12.0, filter_order=4,
                           max_delay_samples=2)
    plate = PlateFmu(build_forceplate(fmu_dir, **options.__dict__))
    try:
        assert plate.sample_period_s == 0.005
        rng = np.random.default_rng(12)
        n = 400
        inputs = np.column_stack([10 * rng.standard_normal((n, 2)) + [0.0, 800.0],
                                  np.zeros((n, 4))])
        parameters = {"noise_std_force_x": 0.0, "noise_std_force_y": 0.0, "noise_std_moment_z": 0.0,
                      "delay_samples": 2}
        out = plate.run(held(inputs, plate.sample_period_s), n, parameters)
        expected = reference_sensor_chain(inputs, parameters, options)
        for name, values in expected.items():
            np.testing.assert_allclose(out[name], values, rtol=1e-12, atol=1e-9, err_msg=name)
    finally:
        plate.close()
