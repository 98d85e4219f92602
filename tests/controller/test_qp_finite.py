"""The QP law never produces a non-finite output for a finite state (random states, CasADi and FMU)."""

from __future__ import annotations

import numpy as np
import pytest

from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from components.controller.qp_controller import DIAGNOSTIC_OUTPUTS, MEMORY_OFFSET, STATES, build_qp_controller
from cosim.fmu import FmuComponent
from cosim.fmus import default_fmu_dir

N_STATES = 10_000


def random_states(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measured states ``u`` (n, 6), controller states ``x`` (n, 18) and times (n,).

    Angles anywhere in ±4π (the chain upside down, the CoM below the ground or at its height),
    velocities up to ±200 rad/s, a tenth of the samples with magnitudes up to 1e9, a share at
    exactly zero height of the CoM and seat (angles of the folded chain); the law's memory
    seated or standing, with random seat-off records.
    """
    rng = np.random.default_rng(seed)
    u = np.column_stack([rng.uniform(-4 * np.pi, 4 * np.pi, (n, 3)), rng.uniform(-200.0, 200.0, (n, 3))])
    huge = rng.random(n) < 0.1
    u[huge] *= 10.0 ** rng.uniform(0, 8, (huge.sum(), 1))
    zero = rng.random(n) < 0.05
    u[zero, 3:] = 0.0
    x = np.array([s.start for s in STATES])[None, :].repeat(n, axis=0)
    x[:, 4] = rng.random(n) < 0.8                                   # started
    x[:, 5] = rng.uniform(-1.0, 1.0, n)                             # start time
    x[:, MEMORY_OFFSET] = rng.random(n) < 0.5                        # seated
    x[:, MEMORY_OFFSET + 1] = rng.uniform(-1.0, 2.0, n)              # seat height at start
    x[:, MEMORY_OFFSET + 2] = rng.uniform(0.0, 3.0, n)               # seat-off time
    x[:, MEMORY_OFFSET + 3] = rng.uniform(-1.0, 2.0, n)              # head at seat-off
    x[:, MEMORY_OFFSET + 4:MEMORY_OFFSET + 7] = rng.uniform(-3, 3, (n, 3))
    x[:, MEMORY_OFFSET + 7:MEMORY_OFFSET + 11] = rng.uniform(-5, 5, (n, 4))
    x[:, 0:3] = rng.uniform(-300, 300, (n, 3))                       # last torques
    t = rng.uniform(0.0, 5.0, n)
    return u, x, t


def test_the_casadi_step_is_finite_on_random_finite_states(step, parameters):
    p = parameters()
    u, x, t = random_states(N_STATES)
    batch = step.map(N_STATES)
    x_next, y = (np.array(v) for v in batch(x.T, u.T, np.tile(p[:, None], N_STATES), t[None, :]))
    bad = ~np.isfinite(np.vstack([x_next, y])).all(axis=0)
    assert bad.sum() == 0, f"{bad.sum()} of {N_STATES} states gave non-finite outputs, e.g. u={u[bad][0]}"
    status = y[len(TORQUE_OUTPUTS) + 2]
    # Most of these states are hopeless (upside down, CoM underground): a failed solve holds.
    assert set(np.unique(status)) <= {0.0, 1.0}
    held = status == 1.0
    assert np.array_equal(y[:3, held], x[held, 0:3].T)


@pytest.fixture(scope="module")
def qp_fmu():
    return build_qp_controller(default_fmu_dir())


def test_the_fmu_is_finite_on_random_finite_states(qp_fmu):
    """The generated C stepped through states jumping at random (one instance, 10,000 samples)."""
    u, _, _ = random_states(N_STATES, seed=1)
    component = FmuComponent(qp_fmu, "finite")
    component.setup(0.0, {})
    in_refs = np.array([component.reference(port.name) for port in JOINT_STATE_INPUTS])
    outputs = [port.name for port in TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS]
    out_refs = np.array([component.reference(n) for n in outputs])
    y = np.empty(len(outputs))
    non_finite = 0
    for k in range(N_STATES):
        component.set_real(in_refs, u[k])
        component.do_step(k * 1e-3, 1e-3)
        component.get_real(out_refs, y)
        non_finite += not np.isfinite(y).all()
    component.terminate()
    assert non_finite == 0
