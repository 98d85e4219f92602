"""The CasADi sensor chain against the NumPy reference, before any FMU is built."""

import numpy as np
import pytest
import scipy.signal

from components.forceplate.model import build_sensor_functions
from components.forceplate.offline import reference_sensor_chain
from components.forceplate.parameters import OUTPUTS, PARAMETERS, BuildOptions


def run_step_function(options, inputs, parameters, noise):
    """Iterate the CasADi step from its initial state; outputs as a dict of (n,) arrays."""
    functions = build_sensor_functions(options)
    p = np.array([parameters.get(port.name, port.start) for port in PARAMETERS])
    x = functions.initial_state(p, inputs[0])
    outputs = []
    for k, (u, w) in enumerate(zip(inputs, noise)):
        x, y = functions.step(x, u, p, 0.01 * k, w)
        outputs.append(np.array(y).ravel())
    outputs = np.array(outputs)
    return {port.name: outputs[:, i] for i, port in enumerate(OUTPUTS)}


@pytest.mark.parametrize("options", [BuildOptions(), BuildOptions(filter_order=3, cutoff_hz=8.0,
                                                                  max_delay_samples=4),
                                     BuildOptions(filter_order=0, max_delay_samples=0)])
def test_step_function_equals_reference_chain(options):
    rng = np.random.default_rng(1)
    n = 300
    inputs = np.column_stack([
        50 * rng.standard_normal(n), 700 + 200 * rng.standard_normal(n), 30 * rng.standard_normal(n),
        20 * rng.standard_normal(n), 200 + 50 * rng.standard_normal(n), -80 + 5 * rng.standard_normal(n),
    ])
    noise = rng.standard_normal((n, 3))
    parameters = {"delay_samples": 3, "plate_origin_x": -0.2, "plate_origin_y": -0.04,
                  "gain_error_force_y": 0.01, "offset_moment_z": 1.5, "range_force_y": 1100.0,
                  "noise_std_force_x": 2.0}
    got = run_step_function(options, inputs, parameters, noise)
    want = reference_sensor_chain(inputs, parameters, options, noise)
    for name in want:
        np.testing.assert_allclose(got[name], want[name], rtol=1e-12, atol=1e-9, err_msg=name)


def test_filter_state_convention_is_sosfilt():
    options = BuildOptions()
    parameters = {f"{effect}_{c}": 0.0 for effect in ("noise_std", "range", "quantum")
                  for c in ("force_x", "force_y", "moment_z")}
    x = np.sin(np.linspace(0, 20, 200)) + 3.0
    inputs = np.zeros((200, 6))
    inputs[:, 0] = x
    got = run_step_function(options, inputs, parameters, np.zeros((200, 3)))["force_x"]
    sos = scipy.signal.butter(6, 5.0, fs=100.0, output="sos")
    want, _ = scipy.signal.sosfilt(sos, x, zi=scipy.signal.sosfilt_zi(sos) * x[0])
    assert np.max(np.abs(got - want)) < 1e-12
