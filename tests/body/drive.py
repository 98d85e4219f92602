"""Helpers that drive the body in the tests: a joint PD controller and a sit-to-stand reference."""

from __future__ import annotations

import numpy as np

from components.body.component import BodyComponent
from components.body.ports import INPUT_NAMES, OUTPUT_NAMES


def smoothstep(s):
    s = np.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def rise_reference(q_seated, duration_s=1.6, q_standing=(0.0, 0.1, -0.1)):
    """Joint angles (3,) rad at time t: lean the trunk forward, then extend to standing."""
    q_seated = np.asarray(q_seated, float)
    q_lean = q_seated + np.array([0.0, 0.0, -0.6])
    lean_s = 0.35 * duration_s

    def reference(t):
        if t < lean_s:
            return q_seated + smoothstep(t / lean_s) * (q_lean - q_seated)
        return q_lean + smoothstep((t - lean_s) / (duration_s - lean_s)) * (np.asarray(q_standing) - q_lean)

    return reference


class JointPD:
    """``tau = feedforward(q) + Kp (q_ref(t) - q) - Kd dq``; gains in N m/rad and N m s/rad."""

    def __init__(self, reference, feedforward, kp=(1500.0, 1500.0, 1000.0), kd=(150.0, 150.0, 100.0)):
        self.reference, self.feedforward = reference, feedforward
        self.kp, self.kd = np.asarray(kp), np.asarray(kd)

    def __call__(self, t, q, dq):
        return self.feedforward(q) + self.kp * (self.reference(t) - q) - self.kd * dq


def make_body(parameters=None, **options) -> BodyComponent:
    body = BodyComponent(**options)
    body.setup(0.0, parameters or {})
    return body


def run(body: BodyComponent, controller, duration_s, step_s=1e-3, record=None):
    """Step ``body`` under ``controller(t, q, dq) -> tau``; returns (times, outputs (k, n)) and
    calls ``record(body)`` after each step when given."""
    inputs = np.array([body.reference(n) for n in INPUT_NAMES])
    outputs = np.array([body.reference(n) for n in OUTPUT_NAMES])
    values = np.zeros(len(outputs))
    times, rows = [], []
    steps = int(round(duration_s / step_s))
    for k in range(steps):
        t = k * step_s
        body.get_real(outputs, values)
        q, dq = values[0:3], values[3:6]
        body.set_real(inputs, np.asarray(controller(t, q, dq), float))
        body.do_step(t, step_s)
        body.get_real(outputs, values)
        times.append(t + step_s)
        rows.append(values.copy())
        if record is not None:
            record(body)
    return np.array(times), np.array(rows)


def column(name):
    return OUTPUT_NAMES.index(name)
