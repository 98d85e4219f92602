"""Paper eq. (1): ground + chair wrench = inertial - gravity wrench, along simulated motions."""

import numpy as np
import pytest
from drive import JointPD, column, make_body, rise_reference, run
from reference_lagrangian import reference

WEIGHT_N = 92.0 * 9.81
GROUND = slice(column("ground_fx"), column("ground_mz") + 1)
CHAIR = slice(column("chair_fx"), column("chair_mz") + 1)


def record_residuals(ref, residuals, equations=None):
    def record(body):
        z, dz, ddz = body.plant.body.state()
        out = body.plant.outputs
        measured = out[GROUND] + out[CHAIR]
        residuals.append(np.abs(measured - ref.inertial_minus_gravity_wrench(z, dz, ddz)).max())
        if equations is not None:
            # M ddq + N - G - tau must be the generalised force of the chair wrench.
            tau = body._values[:3]
            chair = out[CHAIR]
            lhs = ref.mass_matrix(z) @ ddz + ref.bias(z, dz) - ref.gravity(z) - tau
            rhs = ref.thigh_wrench_generalized_force(z, chair[:2], chair[2])
            equations.append(np.abs(lhs - rhs).max())
    return record


@pytest.mark.parametrize("integrator", ["rk4", "generalized_alpha"])
def test_force_plate_equals_inertial_minus_gravity_wrench_through_seat_off(integrator):
    ref = reference()
    body = make_body(integrator=integrator)
    q0 = body.plant.outputs[0:3].copy()
    controller = JointPD(rise_reference(q0), lambda q: -ref.gravity(q))
    residuals, equations = [], []
    _, rows = run(body, controller, 1.6, record=record_residuals(ref, residuals, equations))
    contact = rows[:, column("chair_contact")]
    assert contact[0] == 1.0 and contact[-1] == 0.0, "the motion must include seat-off"
    assert max(residuals) <= 1e-6 * WEIGHT_N
    # The chair force and the reported accelerations satisfy the equations of motion.
    assert max(equations) <= 1e-6 * WEIGHT_N


def test_contact_feet_ground_forces_equal_inertial_minus_gravity_wrench():
    ref = reference(floating=True)
    body = make_body({"start_seated": False, "seat_contact": False, "q_ankle_start": -0.05}, foot_model="contact")

    def sway(t):
        return np.array([-0.05 + 0.03 * np.sin(2 * np.pi * 0.8 * t), 0.05 * (1 - np.cos(2 * np.pi * t)),
                         -0.05 * (1 - np.cos(2 * np.pi * t))])

    controller = JointPD(sway, lambda q: -ref.gravity(np.r_[0.0, 0.0, 0.0, q])[3:], kp=(300.0, 800.0, 600.0),
                         kd=(10.0, 40.0, 30.0))
    residuals = []
    _, rows = run(body, controller, 1.0, record=record_residuals(ref, residuals))
    # Heel and toe contact forces are independent of the momentum balance here.
    assert max(residuals) <= 1e-6 * WEIGHT_N
    assert rows[:, column("cop_valid")].min() == 1.0
    cop = rows[:, column("cop_x")]
    assert np.all((cop > body.plant.params.heel_x_m) & (cop < body.plant.params.toe_x_m))
    # After seat-off (here: always) the CoP and the ZMP are the same point.
    assert np.abs(cop - rows[:, column("zmp_x")]).max() <= 1e-6
