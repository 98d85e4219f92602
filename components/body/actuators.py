"""Joint torque generators: the strength of a person's hip, knee and ankle, and how fast it comes.

Envelope
--------
Per joint and direction (extension, flexion) the largest voluntary torque is the surface of
Anderson, Madigan & Nussbaum (2007), fitted to isovelocity dynamometry of the lower limb
(coefficients in ``data/anderson2007_table3.csv`` with their source)::

    T_max(θ, ω) = 2 · strength · c1 m h g · max(0, cos(c2 (θ − c3))) · f(ω)

for both legs (the body lumps them; the table is one leg), m the body mass, h the height, θ
the anatomical angle (hip and knee flexion, ankle dorsiflexion; 0 = neutral) and ω the
velocity in the direction of the torque (> 0 concentric). Concentric, their eq.:
``f = (2 c4 c5 + ω (c5 − 3 c4)) / (2 c4 c5 + ω (2 c5 − 4 c4))`` (c4, c5: the velocities at 75 %
and 50 % of the isometric torque), floored at 0 beyond the velocity where it vanishes.
Eccentric (ω < 0), not from their table: ``f = 1 + (F_e − 1) tanh(k |ω| / (F_e − 1))`` with the
concentric slope k = (c5 − c4)/(2 c4 c5) at ω = 0 (continuous and C¹ there) and the
plateau F_e = :data:`ECCENTRIC_PLATEAU` of Hill-type muscle models. ``strength`` scales every
generator: 1 is a young adult (the table's men of 18–25), 0.5–0.6 frail old age.

Conventions: the body's angles are relative with upright = 0, knee flexion > 0, hip flexion
< 0, shank forward (dorsiflexion) ⇒ ``q_ankle < 0`` (``docs/conventions.md``), so
``θ = SIGNS · q`` with SIGNS = (−1, +1, −1) for (ankle, knee, hip). Extensors (plantarflexors
at the ankle) drive θ down: in θ the extension torque is ``−E`` and flexion ``+F``, and a
joint torque of the body's ports is ``τ = SIGNS · T``. So the bounds on the port torque are
``SIGNS · [−E, F]`` sorted.

Activation
----------
Each direction has an activation ``a ∈ [0, 1]`` with first-order dynamics
``da/dt = (u − a)/τ``, τ = ``activation_time_s`` while rising (u > a) and
``deactivation_time_s`` while falling; u is the excitation that the torque request asks for,
``|T_request| / T_max`` in the request's direction, clipped to [0, 1] (the other direction
relaxes to 0). The defaults, 15 ms and 50 ms, are those of Hill-type muscle models in
OpenSim (Thelen 2003) and within the 10–50 ms the literature gives. The request is held over
a communication step (zero-order hold), so the activation at its end and its mean over it are
exact: ``a₁ = u + (a₀ − u) e^{−h/τ}``, ``ā = u + (a₀ − u) (τ/h)(1 − e^{−h/τ})``. The torque the
body receives over the step is ``SIGNS · (ā_flex F − ā_ext E)`` with the envelope at the
state at the start of the step: constant over the step, so the actuator work over it is
exactly ``τ · Δq``.

The ``ideal`` actuator applies the request as it is; its outputs still report the request
against the envelope (``torque_margin_* < 0``: beyond the subject's strength).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

JOINTS = ("ankle", "knee", "hip")
DIRECTIONS = ("extension", "flexion")
#: θ = SIGNS · q: anatomical angle (dorsiflexion, knee and hip flexion) from the body's angle.
SIGNS = np.array([-1.0, 1.0, -1.0])
#: Eccentric torque plateau, in isometric torques (Hill-type models; not from Anderson 2007).
ECCENTRIC_PLATEAU = 1.4
ACTUATORS = ("ideal", "generators")
#: Floor of a limit in the demanded fraction, N·m (keeps it finite where the envelope is 0).
MIN_LIMIT_NM = 1e-6
#: Defaults of the activation time constants, s (OpenSim's Thelen 2003 muscle).
ACTIVATION_TIME_S = 0.015
DEACTIVATION_TIME_S = 0.050
TABLE_FILE = Path(__file__).with_name("data") / "anderson2007_table3.csv"
GROUPS = ("male,18-25", "female,18-25", "male,55-65", "female,55-65", "male,65+", "female,65+")


@lru_cache(maxsize=None)
def anderson_table() -> dict[tuple[str, str, str, str], tuple[float, ...]]:
    """The published coefficients: ``(joint, direction, sex, age) -> (c1, ..., c6, b1, k1, b2, k2)``."""
    rows = [line for line in TABLE_FILE.read_text().splitlines() if line and not line.startswith("#")]
    table = {}
    for row in csv.DictReader(rows):
        key = (row["joint"], row["direction"], row["sex"], row["age"])
        table[key] = tuple(float(row[name]) for name in ("c1", "c2", "c3", "c4", "c5", "c6", "b1", "k1", "b2", "k2"))
    return table


def coefficients(group: str = "male,18-25") -> np.ndarray:
    """(3 joints, 2 directions, 6) active coefficients c1..c6 of one group (``"sex,age"``)."""
    if group not in GROUPS:
        raise ValueError(f"unknown strength group {group!r} (groups: {'; '.join(GROUPS)})")
    sex, age = group.split(",")
    table = anderson_table()
    return np.array([[table[(j, d, sex, age)][:6] for d in DIRECTIONS] for j in JOINTS])


def velocity_factor(omega, c4: float, c5: float, fmax=np.maximum, tanh=np.tanh, if_else=np.where):
    """f(ω) of the envelope, ω > 0 concentric (see the module notes); any array backend."""
    slope = (c5 - c4) / (2.0 * c4 * c5)
    plateau = ECCENTRIC_PLATEAU - 1.0
    concentric = (2.0 * c4 * c5 + omega * (c5 - 3.0 * c4)) / (2.0 * c4 * c5 + fmax(omega, 0.0) * (2.0 * c5 - 4.0 * c4))
    eccentric = 1.0 + plateau * tanh(slope * fmax(-omega, 0.0) / plateau)
    return if_else(omega >= 0.0, fmax(concentric, 0.0), eccentric)


def angle_factor(theta, c2: float, c3: float, fmax=np.maximum, fmin=np.minimum, cos=np.cos):
    """max(0, cos(c2 (θ − c3))), zero beyond a quarter period from the peak; any backend."""
    phase = fmin(fmax(c2 * (theta - c3), -0.5 * math.pi), 0.5 * math.pi)
    return fmax(cos(phase), 0.0)


def check_table_validity(c: np.ndarray) -> None:
    """The concentric curve has no pole on ω ≥ 0 (needs c5 ≥ 2 c4) for every row used."""
    for j, joint in enumerate(JOINTS):
        for d, direction in enumerate(DIRECTIONS):
            c4, c5 = c[j, d, 3], c[j, d, 4]
            if not (0.0 < c4 < c5 and 2.0 * c5 - 4.0 * c4 >= 0.0):
                raise ValueError(f"{joint} {direction}: the concentric curve has a pole (c4={c4}, c5={c5})")


def envelope_expressions(q, dq, scale, c: np.ndarray):
    """CasADi expressions of the extension and flexion limits E, F (3,) each, N·m (≥ 0).

    ``scale`` is ``2 · strength · m h g`` (symbolic or number); ``q``, ``dq`` the body's angles.
    """
    extension, flexion = [], []
    for j in range(3):
        theta, omega = SIGNS[j] * q[j], SIGNS[j] * dq[j]
        limits = []
        for d, concentric_omega in ((0, -omega), (1, omega)):
            c1, c2, c3, c4, c5, _ = c[j, d]
            a = angle_factor(theta, c2, c3, ca.fmax, ca.fmin, ca.cos)
            f = velocity_factor(concentric_omega, c4, c5, ca.fmax, ca.tanh, ca.if_else)
            limits.append(scale * c1 * a * f)
        extension.append(limits[0])
        flexion.append(limits[1])
    return ca.vertcat(*extension), ca.vertcat(*flexion)


def torque_bounds(q, dq, scale, c: np.ndarray):
    """Lower and upper bounds (3,) of the body's port torques, N·m: ``SIGNS · [−E, F]`` sorted."""
    e, f = envelope_expressions(q, dq, scale, c)
    signs = ca.DM(SIGNS)
    low = ca.if_else(signs > 0, -e, -f)
    high = ca.if_else(signs > 0, f, e)
    return low, high


def generator_bounds(q, dq, strength, params, group: str = "male,18-25"):
    """Bounds (3,) of the port torques the generators of a subject can give at ``(q, dq)``.

    For the controllers' models: ``params`` a ``BodyParameters`` (mass, height, gravity),
    ``strength`` a number or symbol; any CasADi type for ``q``, ``dq``.
    """
    c = coefficients(group)
    check_table_validity(c)
    scale = 2.0 * strength * params.total_mass_kg * params.height_m * params.gravity_m_s2
    return torque_bounds(q, dq, scale, c)


def activation_inverse(plan, q, dq, activation, h, strength, params, activation_time_s, deactivation_time_s,
                       group: str = "male,18-25"):
    """The request that makes the generators deliver ``plan`` (3,) N·m over the next ``h`` s.

    For a controller that knows the generators' activation dynamics: from its estimate of the
    activations (6,) (extension, flexion per joint), the excitation whose mean activation over
    the step gives the planned torque in its direction while the other direction relaxes
    (module notes), clipped to [0, 1]: beyond that the plan cannot be reached in one step and
    the request is the fastest approach. Returns the request (3,) N·m and the activations
    (6,) at the end of the step. Any CasADi type; ``h`` > 0.
    """
    c = coefficients(group)
    check_table_validity(c)
    scale = 2.0 * strength * params.total_mass_kg * params.height_m * params.gravity_m_s2
    e, f = envelope_expressions(q, dq, scale, c)
    t_plan = ca.DM(SIGNS) * plan

    def mean_factor(tau):
        return (tau / h) * (1.0 - ca.exp(-h / tau))

    k_on, k_off = mean_factor(activation_time_s), mean_factor(deactivation_time_s)
    d_on, d_off = ca.exp(-h / activation_time_s), ca.exp(-h / deactivation_time_s)
    request, a_next = [], []
    for j in range(3):
        a_ext, a_flex = activation[2 * j], activation[2 * j + 1]
        flexing = t_plan[j] > 0
        # The active side must give |T| plus what the relaxing side still pulls against it.
        active_a = ca.if_else(flexing, a_flex, a_ext)
        active_limit = ca.fmax(ca.if_else(flexing, f[j], e[j]), MIN_LIMIT_NM)
        relaxing_mean = ca.if_else(flexing, a_ext, a_flex) * k_off
        relaxing_limit = ca.if_else(flexing, e[j], f[j])
        wanted = (ca.fabs(t_plan[j]) + relaxing_mean * relaxing_limit) / active_limit
        rising = wanted > active_a
        k = ca.if_else(rising, k_on, k_off)
        u = ca.fmin(ca.fmax((wanted - active_a * k) / (1.0 - k), 0.0), 1.0)
        u = ca.if_else(t_plan[j] == 0, 0.0, u)
        decay = ca.if_else(u > active_a, d_on, d_off)
        active_next = u + (active_a - u) * decay
        relaxing_next = ca.if_else(flexing, a_ext, a_flex) * d_off
        request.append(SIGNS[j] * ca.if_else(flexing, 1.0, -1.0) * u * active_limit)
        a_next += [ca.if_else(flexing, relaxing_next, active_next), ca.if_else(flexing, active_next, relaxing_next)]
    return ca.vertcat(*request), ca.vertcat(*a_next)


@lru_cache(maxsize=8)
def envelope_function(group: str = "male,18-25") -> ca.Function:
    """``(q (3), dq (3), scale) -> (E (3), F (3))``, the limits of :func:`envelope_expressions`."""
    c = coefficients(group)
    check_table_validity(c)
    q, dq, scale = ca.SX.sym("q", 3), ca.SX.sym("dq", 3), ca.SX.sym("scale")
    e, f = envelope_expressions(q, dq, scale, c)
    return ca.Function("torque_envelope", [q, dq, scale], [e, f], ["q", "dq", "scale"], ["extension", "flexion"])


def envelope_scale(strength: float, mass_kg: float, height_m: float, gravity_m_s2: float) -> float:
    """``2 · strength · m h g``: both legs, the table's normalisation (N·m per unit c1)."""
    return 2.0 * strength * mass_kg * height_m * gravity_m_s2


def demand_expressions(request, q, dq, scale, c: np.ndarray):
    """Fraction (3,) of the limit in its direction that a torque ``request`` (3,) asks for.

    > 1: beyond the subject's strength at ``(q, dq)``. The limit is floored at
    :data:`MIN_LIMIT_NM`, so the fraction stays finite where the envelope vanishes.
    """
    e, f = envelope_expressions(q, dq, scale, c)
    t = ca.DM(SIGNS) * request  # in θ: extension < 0, flexion > 0
    limit = ca.fmax(ca.if_else(t < 0, e, f), MIN_LIMIT_NM)
    return ca.fabs(t) / limit


@lru_cache(maxsize=8)
def step_function(group: str = "male,18-25") -> ca.Function:
    """One zero-order-hold step of the generators (see the module notes).

    ``(request (3) N·m, q (3), dq (3), activation (6) = (ext, flex) per joint, h s, scale,
    activation_time_s, deactivation_time_s) -> (torque (3) N·m, activation (6))``.
    """
    c = coefficients(group)
    check_table_validity(c)
    request, q, dq = ca.SX.sym("request", 3), ca.SX.sym("q", 3), ca.SX.sym("dq", 3)
    a0, h, scale = ca.SX.sym("activation", 6), ca.SX.sym("h"), ca.SX.sym("scale")
    t_on, t_off = ca.SX.sym("activation_time_s"), ca.SX.sym("deactivation_time_s")
    e, f = envelope_expressions(q, dq, scale, c)
    t = ca.DM(SIGNS) * request
    demand = ca.fmin(demand_expressions(request, q, dq, scale, c), 1.0)
    torque, a1 = [], []
    for j in range(3):
        applied = []
        for d, u in ((0, ca.if_else(t[j] < 0, demand[j], 0.0)), (1, ca.if_else(t[j] > 0, demand[j], 0.0))):
            a = a0[2 * j + d]
            tau = ca.if_else(u > a, t_on, t_off)
            decay = ca.exp(-h / tau)
            a1.append(u + (a - u) * decay)
            applied.append(u + (a - u) * (tau / h) * (1.0 - decay))
        torque.append(SIGNS[j] * (applied[1] * f[j] - applied[0] * e[j]))
    return ca.Function("torque_generators_step", [request, q, dq, a0, h, scale, t_on, t_off],
                       [ca.vertcat(*torque), ca.vertcat(*a1)],
                       ["request", "q", "dq", "activation", "h", "scale", "activation_time_s", "deactivation_time_s"],
                       ["torque", "activation_next"])


class TorqueGenerators:
    """The generators of one body: their activation state and the torque they deliver.

    Parameters
    ----------
    kind : {"ideal", "generators"}
    strength : float
        Scale of every generator, > 0 (1: a young adult).
    mass_kg, height_m, gravity_m_s2 : float
        Subject (the envelope's normalisation).
    activation_time_s, deactivation_time_s : float
        First-order time constants, s.
    group : str
        Row group of the table (``"male,18-25"``).

    Attributes
    ----------
    activation : (6,) float
        Extension and flexion activation per joint (ankle, knee, hip).
    torque : (3,) float
        What the last step applied, N·m.
    """

    def __init__(self, kind: str, strength: float, mass_kg: float, height_m: float, gravity_m_s2: float,
                 activation_time_s: float = ACTIVATION_TIME_S, deactivation_time_s: float = DEACTIVATION_TIME_S,
                 group: str = "male,18-25"):
        if kind not in ACTUATORS:
            raise ValueError(f"actuator must be one of {', '.join(ACTUATORS)} (got {kind!r})")
        for name, value in (("strength", strength), ("activation_time_s", activation_time_s),
                            ("deactivation_time_s", deactivation_time_s)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"body parameter {name} must be a finite number > 0 (got {value!r})")
        self.kind = kind
        self.group = group
        self.scale = envelope_scale(strength, mass_kg, height_m, gravity_m_s2)
        self.time_constants = (float(activation_time_s), float(deactivation_time_s))
        self._step = step_function(group) if kind == "generators" else None
        self.activation = np.zeros(6)
        self.torque = np.zeros(3)
        if self._step is not None:
            # Evaluated every step through a buffer bound to preallocated arrays: a plain call
            # converts its arguments and costs tens of microseconds.
            self._args = [np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(6), np.zeros(1),
                          np.array([self.scale]), np.array([self.time_constants[0]]), np.array([self.time_constants[1]])]
            self._results = [np.zeros(3), np.zeros(6)]
            self._buffer, self._trigger = self._step.buffer()
            for i, arg in enumerate(self._args):
                self._buffer.set_arg(i, memoryview(arg))
            for i, res in enumerate(self._results):
                self._buffer.set_res(i, memoryview(res))

    def start(self, request: np.ndarray, q: np.ndarray, dq: np.ndarray) -> None:
        """At rest with the activations that deliver ``request`` (the holding torques) at once."""
        self.torque = np.asarray(request, float).copy()
        if self._step is not None:
            # With the excitation held at the activation, one step changes nothing: solve for it
            # as the limit of a long step.
            _, a = self._step(request, q, dq, np.zeros(6), 1e3, self.scale, *self.time_constants)
            self.activation = np.asarray(a).ravel()

    def step(self, request: np.ndarray, q: np.ndarray, dq: np.ndarray, h: float) -> np.ndarray:
        """The torque (3,) N·m to apply over the next ``h`` s for the held ``request`` at ``(q, dq)``."""
        if self._step is None:
            self.torque = request
            return request
        args = self._args
        args[0][:], args[1][:], args[2][:], args[3][:], args[4][0] = request, q, dq, self.activation, h
        self._trigger()
        self.torque, self.activation = self._results[0].copy(), self._results[1].copy()
        return self.torque
