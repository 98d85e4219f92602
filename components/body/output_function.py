"""All body outputs as one CasADi function of the raw Exudyn state, evaluated in place.

Per communication step the body reads from Exudyn only what the dynamics alone know (the
state, the mass matrix and right-hand side at that state, and every contact's force,
:class:`components.body.exudyn_model.RawStateLayout`) and maps it to the ports of
``docs/conventions.md`` in a single call. The map is built once, at set-up, from the same
scalar formulas the NumPy kinematics evaluate (:meth:`PlanarChain.frames_of`,
:meth:`PlanarChain.motion_of`), traced with CasADi ``SX`` scalars:

- ``ddz`` solves ``M ddz = rhs`` (Gaussian elimination; M is symmetric positive definite,
  so no pivoting is needed), as :meth:`ExudynBody.state` does with LAPACK;
- CoM kinematics, centroidal angular momentum and its rate, the head vertex, the contact
  gaps and the contacts' points of application follow from ``(z, dz, ddz)``;
- the wrenches, CoP and ZMP follow as in :class:`components.body.plant.BodyPlant`.

The function is evaluated through a CasADi function buffer bound to preallocated NumPy
arrays, which costs well under a microsecond of call overhead and creates no Python objects,
where the per-quantity NumPy and Python path costs tens of microseconds per step.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from components.body import actuators
from components.body.exudyn_model import PENETRATION_LIMIT
from components.body.ports import OUTPUT_NAMES

#: Size of the actuator block after the raw Exudyn state: the torque request (3), the torque
#: applied over the last step (3) and the generators' activations (6, extension and flexion
#: per joint).
ACTUATOR_BLOCK = 12

#: Ground load (fraction of the weight) below which the feet count as unloaded for the CoP.
LOADED_FRACTION = 1e-3



def _solve(matrix: list[list], rhs: list) -> list:
    """``x`` with ``matrix @ x = rhs`` for a symmetric positive definite matrix of scalars.

    Gaussian elimination without pivoting, stable for such matrices; written on plain
    lists so that it traces into a small expression graph.
    """
    n = len(rhs)
    a = [list(row) for row in matrix]
    b = list(rhs)
    for k in range(n):
        for i in range(k + 1, n):
            factor = a[i][k] / a[k][k]
            for j in range(k + 1, n):
                a[i][j] = a[i][j] - factor * a[k][j]
            b[i] = b[i] - factor * b[k]
    x = [0.0] * n
    for i in reversed(range(n)):
        total = b[i]
        for j in range(i + 1, n):
            total = total - a[i][j] * x[j]
        x[i] = total / a[i][i]
    return x


class OutputFunction:
    """The map from the raw Exudyn state to every body output, with its work arrays.

    Parameters
    ----------
    body : ExudynBody
        Its chain, contacts and raw state layout define the function; its state is only
        read later, through :attr:`raw`.

    Attributes
    ----------
    function : casadi.Function
        ``raw (layout.size,) -> result (len(OUTPUT_NAMES) + 2,)``.
    raw : (layout.size,) float
        Input of every evaluation, to be filled by :meth:`ExudynBody.state_reader`.
    result : (len(OUTPUT_NAMES) + 2,) float
        Output of every evaluation: the outputs, then :attr:`CHECKSUM` and :attr:`MARGIN`.
    outputs : (len(OUTPUT_NAMES),) float
        View of the first entries of :attr:`result`, in the order of ``OUTPUT_NAMES``.
    """

    #: Index in :attr:`result` of the sum of all outputs: finite exactly when all of them are
    #: (short of an overflow of the sum, at values no body reaches).
    CHECKSUM = len(OUTPUT_NAMES)
    #: Index in :attr:`result` of the smallest ``gap + PENETRATION_LIMIT * radius`` over the
    #: contacts, m (1 without contacts); not positive once a sphere sank too deep.
    MARGIN = len(OUTPUT_NAMES) + 1

    def __init__(self, body, generators: actuators.TorqueGenerators | None = None):
        if generators is None:
            p = body.params
            generators = actuators.TorqueGenerators("ideal", 1.0, p.total_mass_kg, p.height_m, p.gravity_m_s2)
        self.function = self._build(body, generators)
        size = body.raw_state_layout.size
        self.raw = np.zeros(size + ACTUATOR_BLOCK)
        #: Views of :attr:`raw`: what the Exudyn state reader fills, and the actuator block.
        self.exudyn_raw = self.raw[:size]
        self.request, self.applied, self.activation = (self.raw[size:size + 3], self.raw[size + 3:size + 6],
                                                       self.raw[size + 6:])
        self.result = np.zeros(len(OUTPUT_NAMES) + 2)
        self.outputs = self.result[:len(OUTPUT_NAMES)]
        self._buffer, self._trigger = self.function.buffer()
        # The buffer keeps raw pointers: both arrays live as long as this object.
        self._buffer.set_arg(0, memoryview(self.raw))
        self._buffer.set_res(0, memoryview(self.result))

    def evaluate(self) -> None:
        """Recompute :attr:`result` from :attr:`raw`, in place."""
        self._trigger()

    @staticmethod
    def _build(body, generators) -> ca.Function:
        chain, params, layout = body.chain, body.params, body.raw_state_layout
        n = chain.n
        raw = ca.SX.sym("raw", layout.size + ACTUATOR_BLOCK)
        scalars = [raw[i] for i in range(layout.size + ACTUATOR_BLOCK)]

        def block(part: slice) -> list:
            return scalars[part]

        z, dz = block(layout.z), block(layout.dz)
        mass = block(layout.mass_matrix)
        ddz = _solve([mass[i * n:(i + 1) * n] for i in range(n)], block(layout.right_hand_side))

        frames = chain.frames_of(z, dz, ddz, ca.cos, ca.sin)
        gx, gy, vx, vy, ax, ay, momentum, momentum_rate = chain.motion_of(frames)
        head = chain.point_from(frames[body.head_point.body], body.head_point.local_m)

        margins = []
        contact_wrenches = {}
        for k, contact in enumerate(body.contacts):
            gap = body.contact_gap(contact, z, frames)
            margins.append(gap + PENETRATION_LIMIT * contact.radius_m)
            fx, fy, _ = block(layout.contact_force(k))
            px, py = body.contact_point_of(contact, frames)
            contact_wrenches[contact.name] = (fx, fy, px * fy - py * fx)
        # A hard stop's force is part of the contact it backs.
        stop_normals = {}
        for contact in body.contacts:
            if contact.stop_of is not None:
                stop = contact_wrenches.pop(contact.name)
                stop_normals[contact.stop_of] = stop[1]
                contact_wrenches[contact.stop_of] = tuple(a + b for a, b in zip(contact_wrenches[contact.stop_of], stop))

        # Inertial minus gravity wrench at O (paper eq. 1).
        m, g = params.total_mass_kg, params.gravity_m_s2
        total_fx, total_fy = m * ax, m * (ay + g)
        total = (total_fx, total_fy, gx * total_fy - gy * total_fx + momentum_rate)
        chair = contact_wrenches.get("seat", (0.0, 0.0, 0.0))
        if body.foot_model == "welded":
            ground = tuple(t - c for t, c in zip(total, chair))
        else:
            heel, toe = contact_wrenches["heel"], contact_wrenches["toe"]
            ground = tuple(h + t for h, t in zip(heel, toe))

        seated = chair[1] > 0.0
        loaded = LOADED_FRACTION * m * g
        valid = ca.logic_and(ca.logic_not(seated), ca.logic_and(ground[1] > loaded, total[1] > loaded))
        # Both branches of if_else are evaluated: keep the unused division finite.
        cop = ca.if_else(valid, ground[2] / ca.if_else(valid, ground[1], 1.0), 0.0)
        zmp = ca.if_else(valid, total[2] / ca.if_else(valid, total[1], 1.0), 0.0)

        # The controllers' models stand on a flat foot: the shank's angle to the ground is
        # what they need (a shank-mounted inclinometer), whatever the foot does.
        if body.foot_model == "welded":
            feet = dict(shank_angle=z[-3], shank_angular_velocity=dz[-3], foot_angle=0.0, foot_x=0.0,
                        heel_normal_force=0.0, toe_normal_force=0.0)
        else:
            feet = dict(shank_angle=z[2] + z[-3], shank_angular_velocity=dz[2] + dz[-3], foot_angle=z[2],
                        foot_x=z[0], heel_normal_force=heel[1], toe_normal_force=toe[1])
        # Actuators: the request against the envelope at the current state; the applied torque
        # and the activations pass through.
        block = scalars[layout.size:]
        request, applied, activation = ca.vertcat(*block[0:3]), block[3:6], block[6:12]
        q_joint, dq_joint = ca.vertcat(*z[-3:]), ca.vertcat(*dz[-3:])
        demand = actuators.demand_expressions(request, q_joint, dq_joint, generators.scale,
                                              actuators.coefficients(generators.group))
        actuated = {}
        for j, joint in enumerate(actuators.JOINTS):
            if generators.kind == "ideal":
                signed = ca.sign(request[j]) * demand[j]
            else:
                signed = actuators.SIGNS[j] * (activation[2 * j + 1] - activation[2 * j])
            actuated[f"tau_actual_{joint}"] = applied[j]
            actuated[f"activation_{joint}"] = signed
            actuated[f"torque_margin_{joint}"] = 1.0 - demand[j]
        stops = dict(seat_stop_force=stop_normals.get("seat", 0.0),
                     foot_stop_force=stop_normals.get("heel", 0.0) + stop_normals.get("toe", 0.0))
        values = {
            **feet, **stops, **actuated,
            "q_ankle": z[-3], "q_knee": z[-2], "q_hip": z[-1],
            "dq_ankle": dz[-3], "dq_knee": dz[-2], "dq_hip": dz[-1],
            "ddq_ankle": ddz[-3], "ddq_knee": ddz[-2], "ddq_hip": ddz[-1],
            "com_x": gx, "com_y": gy, "com_vx": vx, "com_vy": vy, "com_ax": ax, "com_ay": ay,
            "angular_momentum_com": momentum, "head_x": head[0], "head_y": head[1],
            "chair_normal_force": chair[1], "chair_tangential_force": chair[0], "chair_contact": seated,
            "chair_fx": chair[0], "chair_fy": chair[1], "chair_mz": chair[2],
            "ground_fx": ground[0], "ground_fy": ground[1], "ground_mz": ground[2],
            "cop_x": cop, "cop_valid": valid, "zmp_x": zmp,
        }
        outputs = [ca.SX(values[name]) for name in OUTPUT_NAMES]
        checksum = sum(outputs[1:], outputs[0])
        margin = ca.SX(1.0)
        if margins:
            margin = margins[0]
            for other in margins[1:]:
                margin = ca.fmin(margin, other)
        return ca.Function("body_outputs", [raw], [ca.vertcat(*outputs, checksum, margin)], ["raw"], ["result"])
