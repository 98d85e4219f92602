"""Offline processing (paper II-A, II-C) and the documentation of the plate."""

import re
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from components.forceplate import offline
from components.forceplate.parameters import PARAMETERS, BuildOptions

README = Path(__file__).parents[2] / "components" / "forceplate" / "README.md"


def test_zero_phase_filter_has_no_lag_and_minus_six_db_at_cutoff():
    fs = 100.0
    t = np.arange(2000) / fs
    slow = np.sin(2 * np.pi * 0.5 * t)
    at_cutoff = np.sin(2 * np.pi * 5.0 * t)
    middle = slice(500, 1500)  # away from the edge padding
    np.testing.assert_allclose(offline.zero_phase_lowpass(slow, fs)[middle], slow[middle],
                               atol=1e-9)
    filtered = offline.zero_phase_lowpass(at_cutoff, fs)[middle]
    np.testing.assert_allclose(filtered, 0.5 * at_cutoff[middle], atol=1e-6)


def test_motion_derivatives_of_a_filtered_slow_motion():
    fs = 100.0
    t = np.arange(1000) / fs
    omega = 2 * np.pi * 0.4
    q = np.column_stack([0.3 * np.sin(omega * t), 1.6 - 0.8 * np.cos(omega * t)])
    rng = np.random.default_rng(2)
    noisy = q + 1e-4 * rng.standard_normal(q.shape)
    q_f, dq, ddq = offline.process_motion_recording(noisy, fs)
    middle = slice(100, 900)
    np.testing.assert_allclose(q_f[middle], q[middle], atol=1e-4)
    np.testing.assert_allclose(dq[middle, 0], (0.3 * omega * np.cos(omega * t))[middle],
                               atol=3e-3)
    np.testing.assert_allclose(ddq[middle, 1], (0.8 * omega**2 * np.cos(omega * t))[middle],
                               atol=3e-2)


def test_plate_recording_cop_is_moment_over_vertical_force_where_loaded():
    fs = 100.0
    n = 300
    force_y = np.concatenate([np.zeros(100), np.full(200, 900.0)])
    moment = 0.05 * force_y
    processed = offline.process_plate_recording(np.zeros(n), force_y, moment, fs)
    valid = processed["cop_valid"] == 1.0
    np.testing.assert_allclose(processed["cop_x"][valid], 0.05, rtol=1e-9)
    assert np.all(processed["cop_x"][~valid] == 0.0)
    assert not np.any(np.isnan(processed["cop_x"]))


def test_reference_chain_filter_is_sosfilt_in_steady_state():
    x = np.linspace(0.0, 50.0, 200) + 800.0
    inputs = np.zeros((200, 6))
    inputs[:, 1] = x
    out = offline.reference_sensor_chain(
        inputs, {"noise_std_force_y": 0.0, "quantum_force_y": 0.0})["force_y"]
    sos = scipy.signal.butter(6, 5.0, fs=100.0, output="sos")
    expected, _ = scipy.signal.sosfilt(sos, x, zi=scipy.signal.sosfilt_zi(sos) * x[0])
    np.testing.assert_array_equal(out, expected)


def test_readme_documents_every_parameter_with_unit_and_default():
    rows = {}
    for line in README.read_text().splitlines():
        match = re.match(r"\| `(\w+)` \| ([^|]*) \| ([^|]*) \|", line)
        if match:
            rows[match.group(1)] = (match.group(2).strip(), match.group(3).strip())
    for port in PARAMETERS:
        assert port.name in rows, f"README.md does not document parameter {port.name!r}"
        unit, default = rows[port.name]
        assert unit == port.unit, port.name
        assert float(default) == port.start, port.name
    for option, value in BuildOptions().__dict__.items():
        assert option in rows, f"README.md does not document build option {option!r}"
        assert float(rows[option][1]) == value, option


def test_build_options_are_checked_with_readable_errors():
    with pytest.raises(ValueError, match="Nyquist"):
        BuildOptions(cutoff_hz=60.0)
    with pytest.raises(ValueError, match="filter_order must be an integer"):
        BuildOptions(filter_order=2.5)
    assert BuildOptions(filter_order=6.0, sample_rate_hz=100) == BuildOptions()
