"""Linear stability of the sit-to-stand loop about quiet standing, for the sweep's prediction hook.

The loop is linearised about quiet standing: upright (q = 0), at rest, seat released, the
controller at the end of its trajectory. Its pieces:

* **plant**: the body's equations of motion ``M(q) q̈ + N(q, q̇) = G(q) + τ``
  (:class:`components.body.symbolic.SymbolicBody`, built from the *body* component's subject),
  linearised with CasADi Jacobians: state ``x = (δq, δq̇)`` (6,), input ``δτ`` (3,),
  ``ẋ = A x + B δτ``. At rest N is quadratic in q̇ and the equilibrium torque cancels G, so
  ``A = [[0, I], [M₀⁻¹ ∂G/∂q, 0]]`` and ``B = [[0], [M₀⁻¹]]``; gravity makes A unstable
  (an inverted pendulum). The knee's hyper-extension stop sits at ``q_knee = 0``; the
  linearisation is on its open side (slightly flexed knee), where the stop exerts nothing.
* **controller**: its torque law about standing, ``δτ = K_c x`` with K_c (3, 6) the Jacobian
  of the controller FMU's own step function (the CasADi function its C code is generated
  from) with respect to the measured joint state, at standing and a time past the end of
  every reference. For the PD this is ``-∂G/∂q`` (gravity compensation) minus its LQR gain,
  by automatic differentiation. The QP step calls a conic solver, which CasADi differentiates
  for the active set at the solution; no inequality that varies with the state is active at
  standing (see :func:`controller_gain` for the knee barrier), so the QP solution is a smooth
  function of the state there and a forward difference of the step agrees (tested).
* **timing** (Jacobi master, base step h, controller period P = N h): the controller samples at
  t_m = m P and sees the body's state ``x(t_m − L)`` through the feedback link (L = latency,
  whole base steps); its torque becomes visible one period later (the co-simulation's
  exchange delay) and is held over ``[t_m + P, t_m + 2 P)``. The torque applied over period m
  is therefore ``K_c x(m P − P − L)``: a pure delay of ``1 + L/P`` controller periods.
  ``cosim info`` reports this loop as ``h + P + L`` (body step + controller period + link);
  the body's own step is the zero-order hold that the discretisation below already models.
  A latency of the torque link adds to L (exact when it is a multiple of P).

The plant is discretised at P with ``control.c2d`` (zero-order hold: the torque is constant
over each period). A delay ``1 + L/P = d + f`` periods (d whole, 0 ≤ f < 1) is ``z⁻ᵈ`` on the
sampled state, plus, for a fractional part, the state a fraction ``1 − f`` into a period,
``x(t₀ + (1 − f) P) = Φ((1 − f) P) x(t₀) + Γ((1 − f) P) τ(t₀)`` (also from ``control.c2d``),
which is exact for a latency that is no multiple of the period. The loop is stable when the
spectral radius of the augmented one-period map is below one.

What this predicts is the stability of *standing*: the rise itself (seated dynamics, the
seat-off transient, torque limits, QP constraints) is not in the model, nor the switching
between the two sides of the knee stop. The open side is the pessimistic one (the stop's
damper acts without delay and removes the knee from the delayed loop), so its boundary is a
lower bound of what a standing body on the stop tolerates.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import casadi as ca
import control
import numpy as np
import pandas as pd

from cosim.plan import link_steps

from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody

#: Time past the start of the controller (s) at which its law is linearised: beyond the end of
#: every reference segment (onset + flexion + rise of the PD, posture and head references of
#: the QP after seat-off), so that only the feedback about standing remains.
STANDING_TIME_S = 20.0
#: Seat-off time written into the QP's memory for the standing state (s since start).
QP_SEAT_OFF_S = 1.0
#: One-sided finite-difference step of the QP gain (rad, rad/s), towards a flexed knee.
QP_GAIN_STEP = 1e-6


@dataclass(frozen=True)
class StandingLoop:
    """The linearised standing loop of one scenario.

    Attributes
    ----------
    a : ndarray (6, 6)
        Continuous plant matrix, 1/s and 1/s².
    b : ndarray (6, 3)
        Continuous input matrix, 1/(kg·m²).
    gain : ndarray (3, 6)
        Controller torque law ``δτ = gain @ (δq, δq̇)``, N·m/rad and N·m·s/rad.
    step_s : float
        Base step h of the master (s).
    period_s : float
        Controller period P (s), a whole number of base steps.
    latency_steps : int
        Feedback plus torque link latency, base steps.
    history_gain : ndarray (3, 3 n) or None
        A controller with a memory of its own commands (the QP's state predictor): torque per
        command sent 1, 2, …, n samples before, ``δτ = gain @ x_measured + Σ_i H_i δτ_{−i}``.
    """

    a: np.ndarray
    b: np.ndarray
    gain: np.ndarray
    step_s: float
    period_s: float
    latency_steps: int
    history_gain: np.ndarray | None = None

    @property
    def period_steps(self) -> int:
        """Controller period in base steps, N = P / h."""
        return max(1, int(round(self.period_s / self.step_s)))

    def with_latency(self, latency_steps: int) -> StandingLoop:
        """The same loop with another link latency (base steps)."""
        return replace(self, latency_steps=int(latency_steps))


# ------------------------------------------------------------------------------- the plant

def plant_linearisation(body: SymbolicBody) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Continuous linearisation of the body about upright standing at rest.

    Parameters
    ----------
    body : SymbolicBody
        The plant's model.

    Returns
    -------
    a : ndarray (6, 6)
        ``∂ẋ/∂x`` for ``x = (q, q̇)`` at q = q̇ = 0 and the equilibrium torque.
    b : ndarray (6, 3)
        ``∂ẋ/∂τ`` there.
    tau0 : ndarray (3,)
        Equilibrium torque ``−G(0)``, N·m (zero for an upright body whose segment CoMs lie
        on their axes).
    """
    q, dq = body.q, body.dq
    tau = ca.SX.sym("tau", 3)
    ddq = ca.solve(body.M(q), body.G(q) + tau - body.N(q, dq))
    state = ca.vertcat(q, dq)
    xdot = ca.vertcat(dq, ddq)
    jac = ca.Function("standing_jacobians", [q, dq, tau], [ca.jacobian(xdot, state), ca.jacobian(xdot, tau)])
    tau0 = -body.gravity(np.zeros(3))
    a, b = jac(np.zeros(3), np.zeros(3), tau0)
    return np.array(a), np.array(b), tau0


@lru_cache(maxsize=8)
def _plant(mass_kg: float, height_m: float, table: str, gravity_m_s2: float) -> tuple[np.ndarray, np.ndarray]:
    params = BodyParameters.from_subject(mass_kg, height_m, table)
    if not math.isclose(params.gravity_m_s2, gravity_m_s2):
        params = replace(params, gravity_m_s2=gravity_m_s2)
    a, b, _ = plant_linearisation(SymbolicBody(params))
    return a, b


def body_plant(component: dict, knee_stop: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the scenario's ``body`` component (its subject; defaults as the body's).

    Parameters
    ----------
    component : dict
        The resolved ``body`` component of a scenario.
    knee_stop : bool
        Linearise on the closed side of the knee's hyper-extension stop instead: the stop's
        spring and damper (``limit_stiffness_nm_rad``, ``limit_damping_nms_rad``) act on the
        knee, as while a standing knee rests on it. Only when the stop is at the standing
        angle (``knee_min_rad`` = 0, ``joint_limits`` on); else the plant is unchanged.
    """
    from components.body.plant import resolve_body

    table = (component.get("options") or {}).get("table", "de_leva")
    _, parameters = resolve_body(component.get("parameters") or {}, table)
    a, b = _plant(float(parameters["mass_kg"]), float(parameters["height_m"]), table, float(parameters["gravity_m_s2"]))
    if knee_stop and parameters["joint_limits"] and float(parameters["knee_min_rad"]) == 0.0:
        a = a.copy()
        # the stop's torque −k q_knee − c q̇_knee enters like a joint torque: through column 1 of B
        a[3:, 1] -= b[3:, 1] * float(parameters["limit_stiffness_nm_rad"])
        a[3:, 4] -= b[3:, 1] * float(parameters["limit_damping_nms_rad"])
    return a, b


# -------------------------------------------------------------------------- the controller

def _standing_inputs(spec) -> tuple[np.ndarray, np.ndarray]:
    """The FMU state ``x`` and parameter vector ``p`` of a controller standing after its rise."""
    names = [port.name for port in spec.states]
    x = np.array([port.start for port in spec.states], dtype=float)
    x[names.index("started")] = 1.0
    x[names.index("start_time")] = 0.0
    if "seated" in names:  # the QP: seat released, its references started at seat-off
        x[names.index("seated")] = 0.0
        x[names.index("seat_off_time")] = QP_SEAT_OFF_S
        x[names.index("head_height_at_seat_off")] = _parameter(spec, "head_target_height_m")
    p = np.array([port.start for port in spec.parameters], dtype=float)
    return x, p


def _parameter(spec, name: str) -> float:
    return next(port.start for port in spec.parameters if port.name == name)


def controller_gain(spec, parameters: dict | None = None, difference: bool = False) -> np.ndarray:
    """Torque gain ``∂τ/∂(q, q̇)`` (3, 6) of a controller FMU's step function at standing.

    Parameters
    ----------
    spec : FmuSpec
        The controller's spec (``step: (x, u, p, t) -> (x_next, y)`` with ``u = (q, q̇)`` and
        the torques first in ``y``).
    parameters : dict, optional
        Scenario overrides of its tunable parameters, by name.
    difference : bool
        Difference the step forwards (``+QP_GAIN_STEP`` on each input) instead of
        differentiating it; also the fallback when CasADi cannot differentiate it.

    Returns
    -------
    ndarray (3, 6)
        N·m/rad (first three columns) and N·m·s/rad.

    Notes
    -----
    CasADi differentiates the step, the QP's conic solver included (the sensitivity of the
    solution for the active set found at standing). The QP's knee barrier holds with equality
    at q_knee = 0 at rest but with a zero multiplier, so it counts as inactive: the gain is
    that of the side of a flexed or flexing knee, which is also the side a forward difference
    sees; on the other side the barrier takes the knee over, like the body's own knee stop.
    """
    x, p = _standing_inputs(spec)
    names = [port.name for port in spec.parameters]
    for name, value in (parameters or {}).items():
        if name in names:
            p[names.index(name)] = float(value)
    if not difference:
        u = ca.MX.sym("u", 6)
        tau = spec.step(x, u, p, STANDING_TIME_S)[1][0:3]
        try:
            gain = np.array(ca.Function("gain", [u], [ca.jacobian(tau, u)])(np.zeros(6)))
            if np.all(np.isfinite(gain)):
                return gain
        except RuntimeError:
            pass  # a solver plugin without derivatives: difference the step instead

    def torque(state: np.ndarray) -> np.ndarray:
        return np.array(spec.step(x, state, p, STANDING_TIME_S)[1]).ravel()[0:3]

    base = torque(np.zeros(6))
    columns = [(torque(QP_GAIN_STEP * np.eye(6)[i]) - base) / QP_GAIN_STEP for i in range(6)]
    return np.column_stack(columns)


def _spec_functions() -> dict:
    from components.controller.pd_controller import pd_controller_spec
    from components.controller.qp_controller import qp_controller_spec

    return {"qp_controller": qp_controller_spec, "pd_controller": pd_controller_spec}


@lru_cache(maxsize=16)
def _gain_of(identity: str) -> np.ndarray:
    component = json.loads(identity)
    name = component["fmu"].removeprefix("builtin:")
    functions = _spec_functions()
    if name not in functions:
        raise ValueError(f"no standing linearisation for builtin:{name} (known: {', '.join(functions)})")
    # the gains do not depend on the sample period: one build of the law serves all periods
    options = {k: v for k, v in (component.get("options") or {}).items() if k != "sample_period_s"}
    return controller_gain(functions[name](**options), component.get("parameters") or {})


def controller_gain_of(component: dict) -> np.ndarray:
    """Standing gain (3, 6) of a scenario's ``controller`` component (a builtin controller FMU).

    The gains do not depend on the sample period (both laws are evaluated per sample), so one
    evaluation serves every period of a sweep. A QP with a state predictor gives the gain of
    its law alone (on the state it plans on); :func:`compensated_gains` adds the predictor.
    """
    fmu = str(component.get("fmu", ""))
    if not fmu.startswith("builtin:"):
        raise ValueError(f"the standing prediction needs a builtin controller FMU (got {fmu!r})")
    options = {k: v for k, v in (component.get("options") or {}).items() if k != PREDICTOR_OPTION}
    parameters = {k: v for k, v in (component.get("parameters") or {}).items() if k != PREDICTOR_PARAMETER}
    identity = json.dumps({"fmu": fmu, "options": options, "parameters": parameters}, sort_keys=True)
    return _gain_of(identity)


#: The QP controller's build option and parameter of its state predictor.
PREDICTOR_OPTION = "max_latency_compensation_s"
PREDICTOR_PARAMETER = "latency_compensation_s"


@lru_cache(maxsize=16)
def _predictor(mass_kg: float, height_m: float, table: str, period_s: float, max_latency_s: float):
    from components.controller.predictor import StatePredictor
    from components.controller.qp_controller import controller_body

    return StatePredictor(controller_body(mass_kg, height_m, table), period_s, max_latency_s)


def latency_estimate(component: dict) -> float:
    """The latency a controller component compensates (s): 0 without a state predictor."""
    if not float((component.get("options") or {}).get(PREDICTOR_OPTION) or 0.0):
        return 0.0
    return float((component.get("parameters") or {}).get(PREDICTOR_PARAMETER) or 0.0)


def compensated_gains(component: dict, estimate_s: float | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    """Standing gains ``(gain, history_gain)`` of a controller component, its predictor included.

    The law plans on the predicted state ``x̂ = Φ x + Σ Γ_i τ_{−i}`` (the predictor's Jacobians
    about standing, :meth:`StatePredictor.linearisation`), so by the chain rule its torque is
    ``K Φ x + Σ K Γ_i τ_{−i}`` with K the law's own gain. ``estimate_s`` overrides the
    component's ``latency_compensation_s``. Without a predictor (or an estimate of 0) the
    history gain is None.
    """
    gain = controller_gain_of(component)
    estimate = latency_estimate(component) if estimate_s is None else float(estimate_s)
    options = component.get("options") or {}
    if estimate <= 0 or not float(options.get(PREDICTOR_OPTION) or 0.0):
        return gain, None
    predictor = _predictor(float(options.get("mass_kg", 75.0)), float(options.get("height_m", 1.75)),
                           str(options.get("table", "de_leva")), float(options.get("sample_period_s", 1e-3)),
                           float(options[PREDICTOR_OPTION]))
    phi, gamma = predictor.linearisation(estimate)
    history_gain = gain @ gamma
    # commands older than the prediction's horizon have no effect: keep the loop's map small
    used = np.nonzero(np.any(history_gain.reshape(3, -1, 3) != 0, axis=(0, 2)))[0]
    return gain @ phi, history_gain[:, :3 * (int(used[-1]) + 1 if used.size else 1)]


# ------------------------------------------------------------------------------ the loop

def standing_loop(scenario: dict, knee_stop: bool = False, estimate_s: float | None = None) -> StandingLoop:
    """The linearised standing loop of a resolved sit-to-stand scenario.

    Uses components ``body`` and ``controller`` and the links from body to controller
    (feedback) and back (torques); ``knee_stop`` as in :func:`body_plant`; ``estimate_s``
    overrides the latency a predictive controller compensates.
    """
    components = scenario["components"]
    a, b = body_plant(components["body"], knee_stop)
    controller = components["controller"]
    step = float(scenario["step_s"])
    # the links' delays in whole steps, as the run has them (each link rounded on its own)
    latency_steps = sum(link.delay_steps for link in link_steps(scenario)
                        if {link.source, link.target} == {"body", "controller"})
    gain, history_gain = compensated_gains(controller, estimate_s)
    return StandingLoop(a=a, b=b, gain=gain, step_s=step, period_s=float(controller.get("period_s") or step),
                        latency_steps=latency_steps, history_gain=history_gain)


def _discrete(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    plant = control.ss(a, b, np.eye(a.shape[0]), np.zeros((a.shape[0], b.shape[1])))
    sampled = control.c2d(plant, dt, method="zoh")
    return np.asarray(sampled.A), np.asarray(sampled.B)


def _delay_layout(loop: StandingLoop):
    """What both period maps are built from: ``(A_d, B_d, Φ, Γ, k, fraction, remembered, kept)``.

    The delay is ``k`` whole periods back (one more for a fractional part, whose sample is
    taken ``n − fraction`` base steps into that period: Φ, Γ over that part, else identity and
    zero); ``remembered`` the commands a predictive controller keeps, ``kept = max(k, remembered)``.
    """
    n = loop.period_steps
    whole, fraction = divmod(n + loop.latency_steps, n)  # delay in periods: whole + fraction/n
    ad, bd = _discrete(loop.a, loop.b, loop.period_s)
    if fraction:
        phi, gamma = _discrete(loop.a, loop.b, (n - fraction) * loop.step_s)
        k = whole + 1
    else:
        phi, gamma = np.eye(6), np.zeros((6, 3))
        k = whole
    remembered = 0 if loop.history_gain is None else loop.history_gain.shape[1] // 3
    return ad, bd, phi, gamma, k, fraction, remembered, max(k, remembered)


def period_map(loop: StandingLoop) -> np.ndarray:
    """The closed loop's linear map over one controller period.

    State ``(x_m, x_{m−1}, …, x_{m−k}, τ_{m−1}, …, τ_{m−j})`` with x (6,) the sampled plant
    state and τ (3,) the torque applied over a period, k the delay in whole periods (plus one
    for a fractional part), j = max(k, n) with n the commands a predictive controller keeps
    (its torque computed one period before τ_m was sent with τ_{m−1}, …, τ_{m−n} in its
    history). Returns a square ndarray of size ``6 (k + 1) + 3 j``.
    """
    ad, bd, phi, gamma, k, fraction, remembered, kept = _delay_layout(loop)
    nx, nu = 6, 3
    size = nx * (k + 1) + nu * kept
    xs = lambda i: slice(nx * i, nx * (i + 1))  # noqa: E731 - x_{m-i}
    us = lambda i: slice(nx * (k + 1) + nu * (i - 1), nx * (k + 1) + nu * i)  # noqa: E731 - tau_{m-i}, i >= 1
    # τ_m = K_c (Φ x_{m−k} + Γ τ_{m−k}): the measured state, k periods old (Γ = 0 without fraction)
    torque = np.zeros((nu, size))
    torque[:, xs(k)] = loop.gain @ phi
    if fraction:
        torque[:, us(k)] += loop.gain @ gamma
    for i in range(remembered):  # the commands the controller remembers: τ_{m−1−i}
        torque[:, us(i + 1)] += loop.history_gain[:, nu * i:nu * (i + 1)]
    out = np.zeros((size, size))
    out[xs(0), xs(0)] = ad
    out[xs(0)] = out[xs(0)] + bd @ torque
    for i in range(1, k + 1):
        out[xs(i), xs(i - 1)] = np.eye(nx)
    if kept:
        out[us(1)] = torque
    for i in range(2, kept + 1):
        out[us(i), us(i - 1)] = np.eye(nu)
    return out


def reduced_period_map(loop: StandingLoop) -> np.ndarray:
    """The map of :func:`period_map` on ``(x_m, τ_{m−1}, …, τ_{m−j})`` alone.

    The stored states are functions of the present one and the torques since,
    ``x_{m−k} = A_d^{−k} (x_m − Σ_{i=1..k} A_d^{i−1} B_d τ_{m−i})`` (A_d = e^{AP} is invertible),
    so the 6 k delayed states can be left out: the full map's other eigenvalues are zero (the
    stored states' departures from that relation are shifted out), and both have the same
    spectral radius (tested). Size ``6 + 3 j`` instead of ``6 (k + 1) + 3 j``: what makes a
    predictive controller's long history cheap to analyse.
    """
    ad, bd, phi, gamma, k, fraction, remembered, kept = _delay_layout(loop)
    nx, nu = 6, 3
    size = nx + nu * kept
    us = lambda i: slice(nx + nu * (i - 1), nx + nu * i)  # noqa: E731 - tau_{m-i}, i >= 1
    back = np.linalg.matrix_power(np.linalg.inv(ad), k)
    seen = loop.gain @ phi @ back  # x_{m−k} through x_m and the torques since
    torque = np.zeros((nu, size))
    torque[:, :nx] = seen
    power = np.eye(nx)
    for i in range(1, k + 1):
        torque[:, us(i)] -= seen @ power @ bd
        power = power @ ad
    if fraction:
        torque[:, us(k)] += loop.gain @ gamma
    for i in range(remembered):
        torque[:, us(i + 1)] += loop.history_gain[:, nu * i:nu * (i + 1)]
    out = np.zeros((size, size))
    out[:nx, :nx] = ad
    out[:nx] += bd @ torque
    out[us(1)] = torque
    for i in range(2, kept + 1):
        out[us(i), us(i - 1)] = np.eye(nu)
    return out


def spectral_radius(loop: StandingLoop) -> float:
    """Largest closed-loop pole magnitude over one controller period (< 1: stable).

    A controller with a command history (a state predictor) uses :func:`reduced_period_map`.
    """
    matrix = period_map(loop) if loop.history_gain is None else reduced_period_map(loop)
    return float(np.max(np.abs(np.linalg.eigvals(matrix))))


def max_stable_latency_steps(loop: StandingLoop, limit_steps: int, coarse_steps: int | None = None,
                             loop_at=None) -> int | None:
    """Largest link latency (base steps, ≤ ``limit_steps``) below which the loop is stable.

    Scans upwards in coarse steps (a whole number of controller periods, about a tenth of
    ``limit_steps`` unless given), then bisects inside the first coarse step found unstable.
    None if even no latency is unstable. A stable window beyond the first unstable latency is
    not reported (:func:`stability_windows` checks every base step for such). ``loop_at``
    (latency steps -> StandingLoop) replaces ``loop.with_latency`` when the controller changes
    with the latency (a predictor whose estimate follows it).
    """
    def unstable(steps: int) -> bool:
        return spectral_radius(loop_at(steps) if loop_at else loop.with_latency(steps)) >= 1.0

    if unstable(0):
        return None
    n = loop.period_steps
    coarse = coarse_steps or n * max(1, math.ceil(limit_steps / 10 / n))
    low = 0
    while low < limit_steps:
        high = min(low + coarse, limit_steps)
        if unstable(high):
            while high - low > 1:  # stable at low, unstable at high
                mid = (low + high) // 2
                low, high = (mid, high) if not unstable(mid) else (low, mid)
            return low
        low = high
    return limit_steps


def stability_windows(loop: StandingLoop, limit_steps: int) -> list[tuple[int, int]]:
    """Stable latency intervals ``[(first, last), ...]`` in base steps, every step checked."""
    windows: list[tuple[int, int]] = []
    start = None
    for steps in range(limit_steps + 1):
        stable = spectral_radius(loop.with_latency(steps)) < 1.0
        if stable and start is None:
            start = steps
        if not stable and start is not None:
            windows.append((start, steps - 1))
            start = None
    if start is not None:
        windows.append((start, limit_steps))
    return windows


def standing_stability(grid: pd.DataFrame, period_axis: str, latency_axis: str, knee_stop: bool = False,
                       search_factor: float = 2.0) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Prediction hook: standing stability of each design point and the boundary per period.

    Parameters
    ----------
    grid : DataFrame
        One row per design point: the axis columns (the controller facet among them) and
        ``scenario`` (resolved scenario dict).
    period_axis, latency_axis : str
        Axis columns holding the controller period (s) and the feedback latency (s).
    knee_stop : bool
        Which side of the knee's hyper-extension stop gives ``stable`` and the drawn boundary:
        the open side (False, the free body) or the stop engaged (True). The other side is
        returned too, in the ``*_knee_on_stop`` / ``*_knee_free`` columns: a standing knee at
        q_knee = 0 sits on the edge between them.
    search_factor : float
        The boundary is searched up to this many times the grid's largest latency (or period).

    Returns
    -------
    points : DataFrame
        ``grid``'s index; ``stable`` (bool), ``spectral_radius`` (per period),
        ``loop_delay_s`` (s, from measurement to torque: P + L), and the same two for the
        other side of the knee stop.
    boundary : DataFrame
        The other axis columns (``period_axis`` and the facet among them), ``latency_axis``:
        the largest stable latency (s, base-step resolution; NaN if unstable without latency),
        and the other side's, ``latency_s_knee_on_stop`` or ``latency_s_knee_free``.
    """
    other = "knee_free" if knee_stop else "knee_on_stop"
    sides = {"": knee_stop, f"_{other}": not knee_stop}
    columns = {}
    for suffix, engaged in sides.items():
        radius = [spectral_radius(standing_loop(s, engaged)) for s in grid["scenario"]]
        columns[f"stable{suffix}"] = [r < 1.0 for r in radius]
        columns[f"spectral_radius{suffix}"] = radius
    loops = [standing_loop(s) for s in grid["scenario"]]
    columns["loop_delay_s"] = [loop.period_s + loop.latency_steps * loop.step_s for loop in loops]
    points = pd.DataFrame(columns, index=grid.index)

    largest = float(pd.to_numeric(grid[latency_axis]).max())
    others = [c for c in grid.columns if c not in ("scenario", latency_axis)]
    rows = []
    for values, group in grid.groupby(others, sort=True):
        row = dict(zip(others, values if isinstance(values, tuple) else (values,)))
        rule = estimate_rule(group, latency_axis)
        for suffix, engaged in sides.items():
            first = group["scenario"].iloc[0]
            loop = standing_loop(first, engaged).with_latency(0)
            limit = max(1, int(round(search_factor * max(largest, loop.period_s) / loop.step_s)))
            loop_at = None
            if rule is not None:
                def loop_at(steps, first=first, engaged=engaged, step=loop.step_s):
                    return standing_loop(first, engaged, rule(steps * step)).with_latency(steps)
            steps = max_stable_latency_steps(loop, limit, loop_at=loop_at)
            row[f"{latency_axis}{suffix}"] = np.nan if steps is None else steps * loop.step_s
        rows.append(row)
    return points, pd.DataFrame(rows)


def estimate_rule(group: pd.DataFrame, latency_axis: str):
    """How a predictive controller's latency estimate follows the latency across ``group``.

    None when it does not (no predictor, or one fixed estimate: the boundary search then
    varies the latency alone); else ``latency_s -> estimate_s``, the affine rule
    ``a·latency + b`` that every row of the group obeys (an exact estimate: a = 1, b = 0; a
    50 % overestimate: a = 1.5). A group whose estimates follow no such rule raises.
    """
    estimates = np.array([latency_estimate(s["components"]["controller"]) for s in group["scenario"]])
    latencies = pd.to_numeric(group[latency_axis]).to_numpy(float)
    if np.all(estimates == estimates[0]) or len(set(latencies)) < 2:
        return None
    slope, offset = np.polyfit(latencies, estimates, 1)
    if np.max(np.abs(slope * latencies + offset - estimates)) > 1e-9:
        raise ValueError(f"the latency estimates {estimates.tolist()} follow no affine rule of {latency_axis}")
    return lambda latency_s: max(0.0, float(slope * latency_s + offset))
