"""The force plate FMU's sensor chain, loaded with fmpy: filter, noise, converter, timing."""

import numpy as np
import pytest
import scipy.signal
from forceplate_harness import IDEAL, SAMPLE_PERIOD_S, held

from components.forceplate.offline import reference_sensor_chain
from components.forceplate.parameters import PARAMETER_DEFAULTS, BuildOptions

MASS_KG = 92.0  # the paper's subject
GRAVITY = 9.81
SEAT_X_M, FEET_X_M = -0.45, 0.05


def seated_load(n: int, seat_share: float = 0.7) -> np.ndarray:
    """A subject sitting still: weight split between seat and feet, moments at O. (n, 6)."""
    weight = MASS_KG * GRAVITY
    ground_fy, chair_fy = (1 - seat_share) * weight, seat_share * weight
    row = [0.0, ground_fy, FEET_X_M * ground_fy, 0.0, chair_fy, SEAT_X_M * chair_fy]
    return np.tile(row, (n, 1))


def test_static_seated_subject_reads_body_weight_within_noise(plate):
    load = seated_load(500)
    out = plate.run(held(load), 500, seed=3)
    sigma = PARAMETER_DEFAULTS["noise_std_force_y"]
    half_quantum = PARAMETER_DEFAULTS["quantum_force_y"] / 2
    error = out["force_y"] - MASS_KG * GRAVITY
    assert np.max(np.abs(error)) < 5 * sigma + half_quantum
    assert abs(np.mean(error)) < 5 * sigma / np.sqrt(len(error)) + half_quantum


def test_static_load_without_noise_is_exact_from_the_first_sample(plate):
    load = seated_load(300)
    plate_origin = {"plate_origin_x": -0.2, "plate_origin_y": -0.04}
    out = plate.run(held(load), 300, {**IDEAL, **plate_origin})
    weight = MASS_KG * GRAVITY
    moment_o = load[0, 2] + load[0, 5]
    np.testing.assert_allclose(out["force_y"], weight, rtol=1e-13)
    np.testing.assert_allclose(out["force_x"], 0.0, atol=1e-12)
    np.testing.assert_allclose(out["moment_z_ankle"], moment_o, rtol=1e-12)
    # M^P = M^O - (px fy - py fx) with the plate origin P = (-0.2, -0.04) m.
    np.testing.assert_allclose(out["moment_z"], moment_o + 0.2 * weight, rtol=1e-12)
    np.testing.assert_allclose(out["cop_x"], moment_o / weight, rtol=1e-12)
    assert np.all(out["cop_valid"] == 1.0)


def test_discrete_filter_equals_sosfilt(plate):
    rng = np.random.default_rng(5)
    n = 1000
    force = 3.0 + np.cumsum(rng.standard_normal(n)) * 0.3 + np.sin(0.2 * np.arange(n))
    inputs = np.zeros((n, 6))
    inputs[:, 0] = force
    out = plate.run(held(inputs), n, IDEAL)
    sos = scipy.signal.butter(6, 5.0, fs=100.0, output="sos")
    expected, _ = scipy.signal.sosfilt(sos, force, zi=scipy.signal.sosfilt_zi(sos) * force[0])
    assert np.max(np.abs(out["force_x"] - expected)) < 1e-12


@pytest.mark.parametrize("frequency_hz", [1.0, 5.0, 20.0])
def test_magnitude_response_from_a_stepped_sine_matches_the_design(plate, frequency_hz):
    amplitude_n = 100.0
    settle, measure = 400, 200  # 4 s for the transient to decay to ~1e-14, then 2 s
    n = settle + measure
    t = np.arange(n) * SAMPLE_PERIOD_S
    inputs = np.zeros((n, 6))
    inputs[:, 0] = amplitude_n * np.sin(2 * np.pi * frequency_hz * t)
    out = plate.run(held(inputs), n, IDEAL)["force_x"][settle:]
    phase = 2 * np.pi * frequency_hz * t[settle:]
    # Whole periods: projections on sin and cos are the exact Fourier coefficients.
    in_phase = 2 * np.mean(out * np.sin(phase))
    quadrature = 2 * np.mean(out * np.cos(phase))
    measured_gain = np.hypot(in_phase, quadrature) / amplitude_n
    sos = scipy.signal.butter(6, 5.0, fs=100.0, output="sos")
    _, response = scipy.signal.sosfreqz(sos, worN=[frequency_hz], fs=100.0)
    assert measured_gain == pytest.approx(abs(response[0]), rel=1e-9)
    if frequency_hz == 5.0:
        assert measured_gain == pytest.approx(np.sqrt(0.5), rel=1e-9)  # -3 dB at cutoff


def test_noise_statistics_over_ten_thousand_samples(plate):
    n = 10_000
    sigma = 2.0
    load = seated_load(n)
    parameters = {**IDEAL, "noise_std_force_x": sigma, "noise_std_force_y": sigma}
    out = plate.run(held(load), n, parameters, seed=11)
    noise_x = out["force_x"]
    noise_y = out["force_y"] - MASS_KG * GRAVITY
    for noise in (noise_x, noise_y):
        assert abs(np.mean(noise)) < 4 * sigma / np.sqrt(n)
        # The sample std of n normal draws has relative standard error 1 / sqrt(2 n).
        assert abs(np.std(noise, ddof=1) / sigma - 1) < 4 / np.sqrt(2 * n)
        lag_one = np.corrcoef(noise[:-1], noise[1:])[0, 1]
        assert abs(lag_one) < 4 / np.sqrt(n)
    assert abs(np.corrcoef(noise_x, noise_y)[0, 1]) < 4 / np.sqrt(n)


def test_same_seed_same_noise_other_seed_other_noise(plate):
    load = seated_load(200)
    first = plate.run(held(load), 200, seed=21)["force_y"]
    again = plate.run(held(load), 200, seed=21)["force_y"]
    other = plate.run(held(load), 200, seed=22)["force_y"]
    np.testing.assert_array_equal(first, again)
    assert np.mean(first != other) > 0.5


def test_saturation_clips_at_the_plate_range(unfiltered_plate):
    n = 200
    ramp = np.linspace(-6000.0, 6000.0, n)
    inputs = np.zeros((n, 6))
    inputs[:, 1] = ramp
    parameters = {**IDEAL, "range_force_y": 4400.0}
    out = unfiltered_plate.run(held(inputs), n, parameters)["force_y"]
    assert out.max() == 4400.0 and out.min() == -4400.0
    inside = np.abs(ramp) <= 4400.0
    np.testing.assert_array_equal(out[inside], ramp[inside])
    assert np.all(out[ramp > 4400.0] == 4400.0)


def test_quantisation_rounds_to_the_nearest_step(unfiltered_plate):
    n = 400
    quantum = 0.1
    force = np.linspace(880.0, 900.0, n)
    inputs = np.zeros((n, 6))
    inputs[:, 1] = force
    out = unfiltered_plate.run(held(inputs), n, {**IDEAL, "quantum_force_y": quantum})
    levels = out["force_y"] / quantum
    np.testing.assert_allclose(levels, np.round(levels), atol=1e-9)
    assert np.max(np.abs(out["force_y"] - force)) <= quantum / 2 + 1e-9
    # Half-way values go up (binary fractions, so that half-way is exactly representable).
    half_way = np.zeros((3, 6))
    half_way[:, 1] = 900.0625
    out = unfiltered_plate.run(held(half_way), 3, {**IDEAL, "quantum_force_y": 0.125})
    np.testing.assert_array_equal(out["force_y"], 900.125)


def test_full_chain_with_every_effect_equals_the_numpy_reference(plate):
    rng = np.random.default_rng(8)
    n = 400
    inputs = seated_load(n) + np.column_stack(
        [30 * rng.standard_normal(n), 100 * rng.standard_normal(n), 20 * rng.standard_normal(n),
         np.zeros(n), 50 * rng.standard_normal(n), np.zeros(n)])
    parameters = {"noise_std_force_x": 0.0, "noise_std_force_y": 0.0, "noise_std_moment_z": 0.0,
                  "gain_error_force_y": -0.02, "offset_force_x": 1.5, "offset_moment_z": -3.0,
                  "range_force_y": 1000.0, "delay_samples": 4, "plate_origin_x": -0.25,
                  "plate_origin_y": -0.05}
    out = plate.run(held(inputs), n, parameters)
    expected = reference_sensor_chain(inputs, parameters)
    for name, values in expected.items():
        np.testing.assert_allclose(out[name], values, rtol=1e-12, atol=1e-9, err_msg=name)


def test_delay_shifts_by_whole_samples_and_clamps_at_the_build_maximum(plate):
    rng = np.random.default_rng(9)
    n = 200
    inputs = seated_load(n)
    inputs[:, 1] += 50 * rng.standard_normal(n)
    now = plate.run(held(inputs), n, IDEAL)["force_y"]
    late = plate.run(held(inputs), n, {**IDEAL, "delay_samples": 3})["force_y"]
    np.testing.assert_array_equal(late[3:], now[:-3])
    np.testing.assert_array_equal(late[:3], now[0])  # the register starts at the first reading
    max_delay = BuildOptions().max_delay_samples
    clamped = plate.run(held(inputs), n, {**IDEAL, "delay_samples": 99})["force_y"]
    np.testing.assert_array_equal(clamped[max_delay:], now[:-max_delay])


@pytest.mark.parametrize("step_s", [0.003, 0.0007, 0.0049])
def test_communication_steps_off_the_sample_grid_give_identical_samples(plate, step_s):
    rng = np.random.default_rng(4)
    n = 300
    inputs = seated_load(n)
    inputs[:, 0] += 20 * rng.standard_normal(n)
    inputs[:, 1] += 80 * rng.standard_normal(n)
    on_grid = plate.run(held(inputs), n, seed=5, step_s=SAMPLE_PERIOD_S)
    off_grid = plate.run(held(inputs), n, seed=5, step_s=step_s)
    for name in on_grid:
        np.testing.assert_array_equal(off_grid[name], on_grid[name], err_msg=name)


def test_several_samples_per_communication_step_are_all_processed(plate):
    n = 300
    load = seated_load(n)
    on_grid = plate.run(held(load), n, seed=6, step_s=SAMPLE_PERIOD_S)
    long_steps = plate.run(held(load), n, seed=6, step_s=0.03)
    # A 30 ms step ends after samples 3i, 3i + 1, 3i + 2: the last of them is what it shows.
    last_in_step = np.arange(2, n, 3)
    for name in on_grid:
        np.testing.assert_array_equal(long_steps[name][last_in_step], on_grid[name][last_in_step],
                                      err_msg=name)
