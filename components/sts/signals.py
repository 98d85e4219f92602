"""Derived signals of a recorded rise: segment angles, the inertial − gravity wrench, phases."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pandas as pd

from components.body.anthropometrics import BodyParameters


@dataclass(frozen=True)
class Rise:
    """The recorded signals of one run, as arrays, with the body that produced them.

    Attributes
    ----------
    time : (n,) s
    q, dq, tau : (n, 3) rad, rad/s, N.m
        Joints in the order ankle, knee, hip; ``tau`` is what the body received.
    ddq : (n, 3) rad/s2 or None
        The body's joint accelerations (from its equations of motion), when recorded.
    welded_feet : bool
        The feet are fixed to the ground (else they may tip and slide: ``contact``).
    foot_x : (n,) m or None
        How far the foot has slid from its start (0 with welded feet), when recorded.
    shank_angle : (n,) rad or None
        The shank's angle to the ground (``q_ankle`` plus the foot's pitch), when recorded.
    tau_actual : (n, 3) N.m or None
        The torque the body's actuators applied (its torque generators saturate and lag the
        request ``tau``), when recorded.
    torque_margin : (n, 3) or None
        ``1 − |request| / limit`` of the body's torque generators (≤ 0: saturated), when recorded.
    device_tau : (n, 3) N.m or None
        An assistive device's joint torques (the body's ``device_tau_*`` inputs), when recorded;
        they act besides ``tau_actual``, which stays the human's own.
    com, com_v, com_a : (n, 2) m, m/s, m/s2
    angular_momentum : (n,) kg.m2/s
        About the CoM.
    chair_contact : (n,) 1 while seated
    ground, chair : (n, 3) N, N, N.m
        Wrenches on the subject (fx, fy, mz at O).
    cop_x, zmp_x, cop_valid : (n,)
    params : BodyParameters
    """

    time: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau: np.ndarray
    com: np.ndarray
    com_v: np.ndarray
    com_a: np.ndarray
    angular_momentum: np.ndarray
    head: np.ndarray
    chair_contact: np.ndarray
    ground: np.ndarray
    chair: np.ndarray
    cop_x: np.ndarray
    zmp_x: np.ndarray
    cop_valid: np.ndarray
    params: BodyParameters
    ddq: np.ndarray | None = None
    welded_feet: bool = True
    foot_x: np.ndarray | None = None
    shank_angle: np.ndarray | None = None
    tau_actual: np.ndarray | None = None
    torque_margin: np.ndarray | None = None
    chair_normal: np.ndarray | None = None
    chair_tangential: np.ndarray | None = None
    device_tau: np.ndarray | None = None

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, params: BodyParameters, body: str = "body",
                   foot_model: str = "welded") -> Rise:
        col = lambda name: frame[f"{body}.{name}"].to_numpy()  # noqa: E731
        has = lambda *names: all(f"{body}.{n}" in frame for n in names)  # noqa: E731
        joints = ("ankle", "knee", "hip")
        ddq_names = [f"ddq_{j}" for j in joints]
        return cls(
            time=frame["time"].to_numpy(),
            q=np.column_stack([col(f"q_{j}") for j in joints]),
            dq=np.column_stack([col(f"dq_{j}") for j in joints]),
            tau=np.column_stack([col(f"tau_{j}") for j in joints]),
            com=np.column_stack([col("com_x"), col("com_y")]),
            com_v=np.column_stack([col("com_vx"), col("com_vy")]),
            com_a=np.column_stack([col("com_ax"), col("com_ay")]),
            angular_momentum=col("angular_momentum_com"),
            head=np.column_stack([col("head_x"), col("head_y")]),
            chair_contact=col("chair_contact"),
            ground=np.column_stack([col("ground_fx"), col("ground_fy"), col("ground_mz")]),
            chair=np.column_stack([col("chair_fx"), col("chair_fy"), col("chair_mz")]),
            cop_x=col("cop_x"),
            zmp_x=col("zmp_x"),
            cop_valid=col("cop_valid"),
            params=params,
            ddq=np.column_stack([col(n) for n in ddq_names]) if has(*ddq_names) else None,
            welded_feet=foot_model == "welded",
            foot_x=col("foot_x") if has("foot_x") else None,
            shank_angle=col("shank_angle") if has("shank_angle") else None,
            tau_actual=np.column_stack([col(f"tau_actual_{j}") for j in joints])
            if has(*[f"tau_actual_{j}" for j in joints]) else None,
            torque_margin=np.column_stack([col(f"torque_margin_{j}") for j in joints])
            if has(*[f"torque_margin_{j}" for j in joints]) else None,
            chair_normal=col("chair_normal_force") if has("chair_normal_force") else None,
            chair_tangential=col("chair_tangential_force") if has("chair_tangential_force") else None,
            device_tau=np.column_stack([col(f"device_tau_{j}") for j in joints])
            if has(*[f"device_tau_{j}" for j in joints]) else None,
        )

    @property
    def weight_n(self) -> float:
        return self.params.mass_kg * self.params.gravity_m_s2

    @property
    def hat_angle(self) -> np.ndarray:
        """Absolute HAT angle (rad, < 0 leaning forward)."""
        return self.q.sum(axis=1)

    @property
    def hat_rate(self) -> np.ndarray:
        return self.dq.sum(axis=1)

    @property
    def applied_torque(self) -> np.ndarray:
        """(n, 3) N.m the torque that acted on the joints: the actuators' output when recorded, else the request."""
        return self.tau if self.tau_actual is None else self.tau_actual

    @cached_property
    def angular_momentum_rate(self) -> np.ndarray:
        """dH_G/dt (n,) kg.m2/s2: exact, from the body's q, q̇, q̈ through its own kinematics.

        Without recorded accelerations, or with feet that move (``contact``: the chain's base
        is then not at rest), central differences of H_G (which smear any jump of the rate over
        two samples).
        """
        if self.ddq is None or not self.welded_feet:
            return np.gradient(self.angular_momentum, self.time)
        from components.body.kinematics import PlanarChain

        chain = PlanarChain(self.params, floating_foot=False)
        return np.array([chain.motion(q, dq, ddq).angular_momentum_com_rate
                         for q, dq, ddq in zip(self.q, self.dq, self.ddq)])

    def inertial_minus_gravity(self) -> np.ndarray:
        """(n, 3) the paper's W_i − W_gr on the subject: force (N) and moment at O (N.m).

        R = m (a_G − g); M^O = m OG × a_G + dH_G/dt − m OG × g, with dH_G/dt from
        :attr:`angular_momentum_rate`.
        """
        m, g = self.params.mass_kg, self.params.gravity_m_s2
        x, y = self.com[:, 0], self.com[:, 1]
        ax, ay = self.com_a[:, 0], self.com_a[:, 1]
        h_dot = self.angular_momentum_rate
        force_x = m * ax
        force_y = m * (ay + g)
        moment = m * (x * ay - y * ax) + h_dot + m * g * x
        return np.column_stack([force_x, force_y, moment])


def first_time(time: np.ndarray, condition: np.ndarray, hold_s: float = 0.0) -> float | None:
    """First time from which ``condition`` holds for at least ``hold_s`` seconds (None if never)."""
    if not condition.any():
        return None
    step = float(np.median(np.diff(time))) if len(time) > 1 else 0.0
    need = max(1, int(round(hold_s / step)) + 1) if step > 0 else 1
    run = 0
    for i, ok in enumerate(condition):
        run = run + 1 if ok else 0
        if run >= need:
            return float(time[i - need + 1])
    return None
