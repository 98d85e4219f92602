"""Latency compensation of the QP controller: a model-based state predictor (Smith predictor).

A measurement that arrives ``L`` seconds late is the state of ``L`` seconds ago. The
predictor integrates the controller's own internal model (:class:`SymbolicBody`, with the
contact assumptions of the QP law) forward from that state under the torques the controller
has itself sent since, and the law then plans on the predicted state. The torque computed at
a sample reaches the body one controller period later (the co-simulation's exchange: outputs
of a step become visible when it ends), so the prediction runs to that instant: over
``L̂ + T`` for a latency estimate ``L̂`` (parameter ``latency_compensation_s``) and the
controller period ``T``. ``L̂ = 0`` switches the predictor off (the measurement is used as
it is, bit for bit).

Timing (sample ``k`` at ``t_k``, period ``T``): the command sent at ``t_j`` acts on the body
over ``[t_j + T, t_j + 2T)``. The history holds the commands ``τ_{k−1}, τ_{k−2}, …`` (newest
first) with the seat mode each was planned in. With ``L̂ = nT + r`` (n whole, 0 ≤ r < T)
the measured state is that of ``t_k − nT − r``; the prediction applies ``τ_{k−n−2}`` over
``r``, then ``τ_{k−n−1}, …, τ_{k−1}`` over one period each, and ends at ``t_k + T``.

Model: the feet are welded to the ground (as the law plans them); while the law holds the
seat (its ``seated`` memory at the sample that sent the command) the seat point is held still
as well, ``J_s q̈ + J̇_s q̇ = 0``, with the seat force that this takes (a bilateral contact,
the law's own assumption); after the release the body is free on its feet. Each command is
integrated with classical Runge–Kutta (order 4) in sub-steps of at most ``max_step_s``.

The history is part of the controller's state (FMU state save and restore keep it).
"""

from __future__ import annotations

import math

import casadi as ca

from components.body.symbolic import SymbolicBody
from components.controller.parameters import Parameter
from cosim.fmus.spec import Port

#: Longest Runge–Kutta sub-step of the prediction (s).
MAX_STEP_S = 1e-3
#: Relative slack when the latency estimate is split into whole periods (0.03 / 0.001 is
#: 29.999999999999996 in doubles).
_WHOLE_PERIOD_SLACK = 1e-6
#: The seat Jacobian counts as singular (ankle, knee and seat point aligned) below this
#: relative determinant of J_s M⁻¹ J_sᵀ; the seat constraint is then left out.
_SINGULAR_SEAT = 1e-12
_JOINTS = ("ankle", "knee", "hip")
#: A predicted angle or velocity beyond this counts as overflowed (rad, rad/s).
FINITE_STATE = 1e6


def predictor_parameter(max_latency_s: float) -> Parameter:
    """The tunable latency estimate, valid in ``[0, max_latency_s]`` (the history's length)."""
    return Parameter(
        "latency_compensation_s", "s", 0.0,
        "latency of the measured joint state that the state predictor compensates (0: off); the "
        "prediction also covers the controller period its torque takes to reach the body",
        0.0, False, float(max_latency_s))


def history_length(sample_period_s: float, max_latency_s: float) -> int:
    """Commands kept: the whole periods of the longest estimate, its fraction and the last one."""
    return int(math.floor(max_latency_s / sample_period_s + _WHOLE_PERIOD_SLACK)) + 2


def history_states(length: int) -> tuple[Port, ...]:
    """FMU states of the command history, newest first: three torques and the seat mode each."""
    ports = []
    for i in range(length):
        ports += [Port(f"sent_{i}_tau_{joint}", "N.m", 0.0, f"torque sent {i + 1} samples ago") for joint in _JOINTS]
        ports.append(Port(f"sent_{i}_seated", "", 0.0, f"1 if the command sent {i + 1} samples ago held the seat"))
    return tuple(ports)


def contact_dynamics(body: SymbolicBody) -> ca.Function:
    """``(q, dq, tau, seated) -> ddq`` of the law's model: feet welded, seat held if seated.

    Free: ``M q̈ = τ + G − N``. Seated: the same plus ``J_sᵀ λ`` with the seat force λ that
    keeps the seat point still (Gauss's principle: ``λ = −(J_s M⁻¹ J_sᵀ)⁻¹ (J_s q̈_free + J̇_s q̇)``).
    """
    q, dq = body.q, body.dq
    tau = ca.SX.sym("tau", 3)
    seated = ca.SX.sym("seated")
    m_inv = ca.inv(body.M(q))
    free = m_inv @ (tau + body.G(q) - body.N(q, dq))
    seat = body.points["seat"]
    js = seat.jacobian(q)
    mobility = js @ m_inv @ js.T
    det = mobility[0, 0] * mobility[1, 1] - mobility[0, 1] * mobility[1, 0]
    invertible = det > _SINGULAR_SEAT * ca.trace(mobility) ** 2
    inverse = ca.vertcat(ca.horzcat(mobility[1, 1], -mobility[0, 1]),
                         ca.horzcat(-mobility[1, 0], mobility[0, 0])) / ca.if_else(invertible, det, 1.0)
    force = -inverse @ (js @ free + seat.drift(q, dq))
    held = ca.logic_and(seated > 0.5, invertible)
    ddq = ca.if_else(held, free + m_inv @ js.T @ force, free)
    return ca.Function("predictor_dynamics", [q, dq, tau, seated], [ddq], ["q", "dq", "tau", "seated"], ["ddq"])


class StatePredictor:
    """The predictor of one internal model, controller period and longest latency estimate.

    Parameters
    ----------
    body : SymbolicBody
        The controller's internal model (the QP law's).
    sample_period_s : float
        Controller period T (s); the step is built for it.
    max_latency_s : float
        Longest latency estimate the history covers (s).
    max_step_s : float
        Longest Runge–Kutta sub-step (s).

    Attributes
    ----------
    length : int
        Commands in the history.
    states : tuple of Port
        The history's FMU states (4 per command).
    parameter : Parameter
        ``latency_compensation_s``.
    predict : casadi.Function
        ``(q, dq, history, latency_s) -> (q_hat, dq_hat)``, the state at ``t_k + T``.
    """

    def __init__(self, body: SymbolicBody, sample_period_s: float, max_latency_s: float,
                 max_step_s: float = MAX_STEP_S):
        if not sample_period_s > 0:
            raise ValueError(f"the predictor needs a positive sample period (got {sample_period_s!r})")
        if not max_latency_s > 0:
            raise ValueError(f"max_latency_compensation_s must be > 0 for a predictor (got {max_latency_s!r})")
        self.body = body
        self.sample_period_s = float(sample_period_s)
        self.max_latency_s = float(max_latency_s)
        self.length = history_length(self.sample_period_s, self.max_latency_s)
        self.substeps = max(1, math.ceil(self.sample_period_s / max_step_s - _WHOLE_PERIOD_SLACK))
        self.states = history_states(self.length)
        self.parameter = predictor_parameter(self.max_latency_s)
        self.dynamics = contact_dynamics(body)
        self.hold = self._hold_function()
        self.predict = self._predict_function()
        self._jacobians = None

    def _hold_function(self) -> ca.Function:
        """``(q, dq, tau, seated, dt) -> (q, dq)`` after ``dt`` under a held command (RK4)."""
        q, dq = ca.SX.sym("q", 3), ca.SX.sym("dq", 3)
        tau, seated, dt = ca.SX.sym("tau", 3), ca.SX.sym("seated"), ca.SX.sym("dt")
        f = self.dynamics
        h = dt / self.substeps
        x_q, x_v = q, dq
        for _ in range(self.substeps):
            a1 = f(x_q, x_v, tau, seated)
            v2 = x_v + h / 2 * a1
            a2 = f(x_q + h / 2 * x_v, v2, tau, seated)
            v3 = x_v + h / 2 * a2
            a3 = f(x_q + h / 2 * v2, v3, tau, seated)
            v4 = x_v + h * a3
            a4 = f(x_q + h * v3, v4, tau, seated)
            x_q = x_q + h / 6 * (x_v + 2 * v2 + 2 * v3 + v4)
            x_v = x_v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        return ca.Function("predictor_hold", [q, dq, tau, seated, dt], [x_q, x_v],
                           ["q", "dq", "tau", "seated", "dt"], ["q_next", "dq_next"])

    def durations(self, latency_s):
        """How long each command of the history acts in the prediction (s), newest first."""
        period = self.sample_period_s
        whole = ca.floor(latency_s / period + _WHOLE_PERIOD_SLACK)
        rest = ca.fmax(latency_s - whole * period, 0.0)
        rest = ca.if_else(rest < _WHOLE_PERIOD_SLACK * period, 0.0, rest)
        return [ca.if_else(i <= whole, period, ca.if_else(i == whole + 1, rest, 0.0)) for i in range(self.length)]

    def _predict_function(self) -> ca.Function:
        q, dq = ca.MX.sym("q", 3), ca.MX.sym("dq", 3)
        history = ca.MX.sym("history", 4 * self.length)
        latency = ca.MX.sym("latency_s")
        durations = self.durations(latency)
        x_q, x_v = q, dq
        for i in reversed(range(self.length)):  # oldest first
            entry = history[4 * i:4 * i + 4]
            x_q, x_v = self.hold(x_q, x_v, entry[0:3], entry[3], durations[i])
        return ca.Function("state_predictor", [q, dq, history, latency], [x_q, x_v],
                           ["q", "dq", "history", "latency_s"], ["q_hat", "dq_hat"])

    def state(self, q, dq, history, latency_s):
        """The state the law plans on: predicted when ``latency_s > 0``, else ``(q, dq)`` as measured.

        The switch is evaluated lazily (only the branch taken runs), so with the predictor off
        the law sees the measurement itself and computes what it computes without a predictor.
        """
        q_s, dq_s = ca.MX.sym("q", 3), ca.MX.sym("dq", 3)
        h_s, l_s = ca.MX.sym("history", 4 * self.length), ca.MX.sym("latency_s")
        measured = ca.Function("measured_state", [q_s, dq_s, h_s, l_s], [ca.vertcat(q_s, dq_s)])
        # A state the model cannot carry over the horizon (a random or fallen one, whose
        # prediction overflows) is not predicted: the law then sees the measurement.
        forward = ca.vertcat(*self.predict(q_s, dq_s, h_s, l_s))
        finite = ca.mmin(ca.if_else(ca.fabs(forward) < FINITE_STATE, 1, 0)) > 0.5
        predicted = ca.Function("predicted_state", [q_s, dq_s, h_s, l_s],
                                [ca.if_else(finite, forward, ca.vertcat(q_s, dq_s))])
        switch = ca.Function.if_else("latency_compensation", predicted, measured)
        out = switch(latency_s > 0, q, dq, history, latency_s)
        return out[0:3], out[3:6]

    def history_at_start(self, tau, seated=1.0):
        """The history before the first sample: ``tau`` (the holding torques) in every entry."""
        return ca.repmat(ca.vertcat(tau, seated), self.length, 1)

    def history_next(self, history, tau, seated):
        """The history after this sample sent ``tau`` planned with the seat mode ``seated``."""
        return ca.vertcat(tau, seated, history[0:4 * (self.length - 1)])

    def linearisation(self, latency_s: float) -> tuple:
        """Jacobians of the prediction about upright standing at rest with zero commands.

        Returns ``(phi, gamma)``: ``phi`` (6, 6) of the predicted ``(q, q̇)`` with respect to the
        measured one and ``gamma`` (6, 3 length) with respect to the history's torques, newest
        first (seat released). Upright, the body's torque at rest is zero, so this is the
        predictor's part of the linearised standing loop.
        """
        import numpy as np

        if self._jacobians is None:
            state, latency = ca.MX.sym("state", 6), ca.MX.sym("latency_s")
            torques = ca.MX.sym("torques", 3 * self.length)
            history = ca.vertcat(*[ca.vertcat(torques[3 * i:3 * i + 3], 0.0) for i in range(self.length)])
            predicted = ca.vertcat(*self.predict(state[0:3], state[3:6], history, latency))
            self._jacobians = ca.Function("predictor_jacobians", [state, torques, latency],
                                          [ca.jacobian(predicted, state), ca.jacobian(predicted, torques)])
        phi, gamma = self._jacobians(np.zeros(6), np.zeros(3 * self.length), float(latency_s))
        return np.array(phi), np.array(gamma)
