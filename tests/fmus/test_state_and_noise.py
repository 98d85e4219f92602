"""FMU state save/restore and the seeded noise generator."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

DT = 1e-3  # s, sample period of the noise FMU


def run(slave, first_step: int, n_steps: int) -> list[list[float]]:
    rows = []
    for n in range(first_step, first_step + n_steps):
        slave.fmu.doStep(n * DT, DT)
        rows.append(slave.get("w0", "w1", "sum0", "sum1"))
    return rows


def test_restoring_a_saved_state_reproduces_the_continuation_exactly(noise_fmu, slave_factory):
    slave = slave_factory(noise_fmu)
    slave.initialize()
    run(slave, 0, 25)
    state = slave.fmu.getFMUstate()
    continuation = run(slave, 25, 40)
    slave.fmu.setFMUstate(state)
    assert run(slave, 25, 40) == continuation
    slave.fmu.freeFMUstate(state)


def test_a_serialised_state_continues_in_another_instance(noise_fmu, slave_factory):
    first = slave_factory(noise_fmu, "first")
    first.initialize(seed=3)
    run(first, 0, 17)
    state = first.fmu.getFMUstate()
    serialised = first.fmu.serializeFMUstate(state)
    first.fmu.freeFMUstate(state)
    continuation = run(first, 17, 30)

    second = slave_factory(noise_fmu, "second")
    second.initialize(seed=99)
    run(second, 0, 5)
    restored = second.fmu.deSerializeFMUstate(serialised)
    second.fmu.setFMUstate(restored)
    second.fmu.freeFMUstate(restored)
    assert run(second, 17, 30) == continuation
    assert second.fmu.getInteger([second.vr["seed"]]) == [3]


def test_bytes_that_are_not_a_state_of_this_fmu_are_rejected(noise_fmu, probe_fmu,
                                                             slave_factory):
    noise = slave_factory(noise_fmu)
    noise.initialize()
    state = noise.fmu.getFMUstate()
    serialised = noise.fmu.serializeFMUstate(state)
    noise.fmu.freeFMUstate(state)
    with pytest.raises(FMICallException):
        noise.fmu.deSerializeFMUstate(serialised[:-1])
    assert "expected" in noise.messages[-1]
    # a state handed in for reuse survives a rejected call
    kept = noise.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        noise.fmu.deSerializeFMUstate(b"\0" * len(serialised), kept)
    assert noise.fmu.serializeFMUstate(kept) == serialised
    noise.fmu.freeFMUstate(kept)
    # Same size as a probe state, but the GUID inside says it belongs to another FMU.
    probe = slave_factory(probe_fmu)
    with pytest.raises(FMICallException):
        probe.fmu.deSerializeFMUstate(serialised[:-8])
    assert "not a state of this FMU" in probe.messages[-1]


def noise_samples(slave_factory, path, seed: int, n: int) -> np.ndarray:
    slave = slave_factory(path)
    slave.initialize(seed=seed)
    return np.array(run(slave, 0, n))[:, :2]


def test_same_seed_same_samples_different_seed_different(noise_fmu, slave_factory):
    a = noise_samples(slave_factory, noise_fmu, 11, 200)
    b = noise_samples(slave_factory, noise_fmu, 11, 200)
    c = noise_samples(slave_factory, noise_fmu, 12, 200)
    np.testing.assert_array_equal(a, b)
    assert not np.any(a == c)


def test_noise_is_standard_normal_and_independent(noise_fmu, slave_factory):
    n = 10_000
    w = noise_samples(slave_factory, noise_fmu, 2024, n)
    # Bounds at about four standard errors: a false alarm about once in 10^4 runs per check.
    assert np.all(np.abs(w.mean(axis=0)) < 4 / np.sqrt(n))
    assert np.all(np.abs(w.std(axis=0) - 1) < 4 / np.sqrt(2 * n))
    assert abs(np.corrcoef(w[:, 0], w[:, 1])[0, 1]) < 4 / np.sqrt(n)
    assert abs(np.corrcoef(w[:-1, 0], w[1:, 0])[0, 1]) < 4 / np.sqrt(n)
    # tails: P(|w| > 3) = 0.0027
    tail = np.mean(np.abs(w) > 3)
    assert 0.0027 - 4 * np.sqrt(0.0027 / (2 * n)) < tail < 0.0027 + 4 * np.sqrt(0.0027 / (2 * n))


def test_the_output_after_initialisation_uses_the_noise_of_the_first_sample(noise_fmu,
                                                                              slave_factory):
    slave = slave_factory(noise_fmu)
    slave.initialize()
    at_init = slave.get("w0", "w1")
    slave.fmu.doStep(0.0, DT)
    assert slave.get("w0", "w1", "sum0", "sum1") == at_init + [0.0, 0.0]
    slave.fmu.doStep(DT, DT)
    assert slave.get("sum0", "sum1") == at_init


def test_the_default_seed_comes_from_the_spec(noise_fmu, slave_factory):
    slave = slave_factory(noise_fmu)
    assert slave.fmu.getInteger([slave.vr["seed"]]) == [7]
