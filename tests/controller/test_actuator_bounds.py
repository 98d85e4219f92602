"""Controllers that know the body's torque generators: their torques stay inside the envelope."""

from __future__ import annotations

import numpy as np
import pytest

from components.body.actuators import generator_bounds
from components.controller.parameters import PARAMETER_INDEX
from components.controller.qp_controller import STATES

from test_qp_finite import random_states


def bounds(body, q, dq, strength):
    low, high = generator_bounds(np.asarray(q, float), np.asarray(dq, float), strength, body.params)
    return np.array(low, float).ravel(), np.array(high, float).ravel()


@pytest.mark.parametrize("strength", [1.0, 0.4])
def test_qp_torques_stay_within_the_generators_at_the_measured_state(body, step, parameters, strength):
    """Random states (the law's memory at random too): every accepted solve of the law with
    ``actuator_model`` 1 plans torques inside the envelope at that state; with 0 some do not."""
    u, x, t = random_states(2000, seed=3)
    u[:, :3] = np.clip(u[:, :3], [-1.0, 0.0, -2.3], [0.3, 2.2, 0.3])  # a human range of postures
    u[:, 3:] = np.clip(u[:, 3:], -3.0, 3.0)
    checked = outside_without = 0
    for model in (1.0, 0.0):
        p = parameters(actuator_model=model, strength=strength)
        x_next, y = (np.array(v) for v in step.map(len(t))(x.T, u.T, np.tile(p[:, None], len(t)), t[None, :]))
        accepted = y[5] == 0.0
        for k in np.flatnonzero(accepted):
            low, high = bounds(body, u[k, :3], u[k, 3:], strength)
            tau = y[:3, k]
            # The solver's feasibility tolerance: 1e-6 of the row, which is τ / tau_max (~300 N·m).
            inside = np.all(tau >= low - 1e-3) and np.all(tau <= high + 1e-3)
            if model == 1.0:
                assert inside, (u[k], tau, low, high)
                checked += 1
            else:
                outside_without += not inside
    assert checked > 50
    if strength < 1.0:
        assert outside_without > 0  # the bound binds: the test can tell the two apart


def test_pd_saturates_at_the_generators(body):
    from components.controller.pd_controller import PD_PARAMETERS, STATES as PD_STATES, lqr_gain, make_step

    names = [p.name for p in PD_PARAMETERS]
    p = np.array([par.default for par in PD_PARAMETERS])
    p[names.index("actuator_model")], p[names.index("strength")] = 1.0, 0.3
    p[names.index("gain_scale")] = 50.0  # a command far beyond any limit
    step = make_step(body, lqr_gain(body))
    x = np.zeros(len(PD_STATES))
    q, dq = np.array([-0.4, 1.6, -1.4]), np.array([0.2, -0.5, 0.4])
    _, y = step(x, np.concatenate([q, dq]), p, 0.0)
    tau = np.array(y).ravel()[:3]
    low, high = bounds(body, q, dq, 0.3)
    assert np.all(tau >= low - 1e-9) and np.all(tau <= high + 1e-9)
    assert np.any(np.isclose(tau, low) | np.isclose(tau, high))
    assert np.array(y).ravel()[3 + 4] == 1.0  # torque_saturated
