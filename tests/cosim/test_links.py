"""Link impairments: exact where they are deterministic, statistically right where random."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.links import Link, LinkTiming


def timing(delay: int = 0, jitter: int = 0) -> LinkTiming:
    return LinkTiming(delay, jitter, delay * 1e-3, jitter * 1e-3)


def drive(link: Link, steps: int, values=None) -> np.ndarray:
    """Send the step index (or ``values``) every step; return what arrives each step."""
    link.reset(np.array([-1.0] * link.size))
    out = []
    for n in range(steps):
        value = np.array([float(n)] * link.size) if values is None else np.broadcast_to(np.atleast_1d(values[n]), (link.size,)).astype(float)
        out.append(link.transfer(n, value).copy())
    return np.array(out)


def test_latency_delays_by_whole_steps_and_holds_the_initial_value():
    arrived = drive(Link("l", 1, timing(delay=4)), 20)[:, 0]
    np.testing.assert_array_equal(arrived[:4], -1.0)
    np.testing.assert_array_equal(arrived[4:], np.arange(16))


def test_latency_off_the_grid_is_rounded_with_a_warning():
    with pytest.warns(UserWarning, match="not a multiple of step_s"):
        t = LinkTiming.from_seconds(0.0024, 0.0, 1e-3, "feedback")
    assert t.delay_steps == 2


def test_jitter_delivers_newest_arrived_sample_within_bounds_uniformly():
    delay, jitter, steps = 3, 4, 20000
    arrived = drive(Link("j", 1, timing(delay, jitter), seed=7), steps)[:, 0]
    n = np.arange(steps)
    age = n - arrived
    valid = arrived >= 0
    assert age[valid].min() >= delay and age[valid].max() <= delay + jitter
    assert np.all(np.diff(arrived) >= 0), "the receiver never goes back to an older sample"
    # A fresh sample (age == delay) arrives iff its own jitter is 0: probability 1/(J+1).
    fresh = np.mean(age[valid] == delay)
    assert abs(fresh - 1 / (jitter + 1)) < 4 * np.sqrt(0.2 * 0.8 / steps)


def test_loss_holds_the_last_value_with_the_configured_probability():
    p, steps = 0.2, 20000
    arrived = drive(Link("loss", 1, timing(), loss_probability=p, seed=3), steps)[:, 0]
    lost = arrived != np.arange(steps)
    assert abs(lost.mean() - p) < 4 * np.sqrt(p * (1 - p) / steps)
    held = np.flatnonzero(lost[1:]) + 1
    np.testing.assert_array_equal(arrived[held], arrived[held - 1])


def test_noise_has_the_configured_mean_and_standard_deviation():
    sigma, steps = 0.05, 10000
    arrived = drive(Link("noise", 2, timing(), noise_std=sigma, seed=11), steps, values=np.zeros(steps))
    error = arrived.ravel()
    n = error.size
    assert abs(error.mean()) < 4 * sigma / np.sqrt(n)
    assert abs(error.std() - sigma) < 4 * sigma / np.sqrt(2 * n)
    assert abs(np.corrcoef(arrived[:, 0], arrived[:, 1])[0, 1]) < 4 / np.sqrt(steps)


def test_same_seed_same_samples_other_seed_other_samples():
    make = lambda seed: drive(Link("x", 1, timing(2, 3), noise_std=1.0, loss_probability=0.1, seed=seed), 500)  # noqa: E731
    np.testing.assert_array_equal(make(5), make(5))
    assert not np.array_equal(make(5), make(6))


def test_links_with_different_names_have_independent_streams():
    a = drive(Link("a", 1, timing(), noise_std=1.0, seed=1), 2000, values=np.zeros(2000))[:, 0]
    b = drive(Link("b", 1, timing(), noise_std=1.0, seed=1), 2000, values=np.zeros(2000))[:, 0]
    assert abs(np.corrcoef(a, b)[0, 1]) < 4 / np.sqrt(2000)


def test_quantisation_and_saturation_at_their_limits():
    values = np.array([-3.0, -2.0, -0.26, -0.25, 0.0, 0.24, 0.25, 0.26, 1.99, 2.0, 7.0])
    link = Link("q", 1, timing(), quantization=0.5, saturation=(-2.0, 2.0))
    arrived = drive(link, len(values), values=values)[:, 0]
    # clamp first, then round to the nearest multiple of 0.5 (ties to even)
    np.testing.assert_array_equal(arrived, [-2.0, -2.0, -0.5, -0.0, 0.0, 0.0, 0.0, 0.5, 2.0, 2.0, 2.0])
