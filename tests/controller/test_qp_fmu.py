"""The QP controller FMU: generated C equals the CasADi law; bad parameters fail at initialisation."""

from __future__ import annotations

import numpy as np
import pytest

from components.body.anthropometrics import seated_posture
from components.controller.ports import JOINT_STATE_INPUTS, TORQUE_OUTPUTS
from components.controller.qp_controller import DIAGNOSTIC_OUTPUTS, STATES, build_qp_controller, qp_controller_spec
from cosim.component import ComponentError
from cosim.fmu import FmuComponent
from cosim.fmus import default_fmu_dir

from components.controller.closed_loop import plant_step

SAMPLE_PERIOD_S = 1e-3
#: Feet behind the knees (rad), as in the scenarios: from there the default law releases the
#: seat within the 1.5 s of the comparison.
FEET_BACK_KNEE_RAD = 1.95


@pytest.fixture(scope="module")
def qp_fmu():
    return build_qp_controller(default_fmu_dir())


def start(path, parameters=None, name="ctrl"):
    component = FmuComponent(path, name)
    component.setup(0.0, parameters or {})
    return component


def test_fmu_ports_follow_the_contract(qp_fmu):
    component = FmuComponent(qp_fmu, "ports")
    names = {v.name: v for v in component.variables}
    for port in JOINT_STATE_INPUTS:
        assert names[port.name].causality == "input" and names[port.name].unit == port.unit
    for port in TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS:
        assert names[port.name].causality == "output"
    assert names["seat_friction"].causality == "parameter"


def test_generated_c_equals_the_casadi_step_in_closed_loop(qp_fmu, body, step, seated_q):
    """1.5 s of closed loop with the FMU in charge; CasADi shadows it on the same inputs."""
    seated_q = seated_posture(body.params, seat_height_m=body.position("seat", seated_q)[1],
                              knee_angle_rad=FEET_BACK_KNEE_RAD)
    spec = qp_controller_spec()
    p = np.array([port.start for port in spec.parameters])
    outputs = [port.name for port in TORQUE_OUTPUTS + DIAGNOSTIC_OUTPUTS]
    inputs = [port.name for port in JOINT_STATE_INPUTS]
    component = start(qp_fmu)
    in_refs = np.array([component.reference(n) for n in inputs])
    out_refs = np.array([component.reference(n) for n in outputs])
    plant = plant_step(body, SAMPLE_PERIOD_S / 5)
    seat = body.position("seat", seated_q)
    anchor = np.array([seat[0], seat[1] + 0.55 * body.total_mass_kg * 9.81 / 2e5, 0.0])
    s = np.concatenate([seated_q, np.zeros(3)])
    x = np.array([state.start for state in STATES])
    y_fmu = np.empty(len(outputs))
    worst = 0.0
    seat_released = False
    for k in range(1500):
        t = k * SAMPLE_PERIOD_S
        component.set_real(in_refs, s)
        component.do_step(t, SAMPLE_PERIOD_S)
        component.get_real(out_refs, y_fmu)
        x_next, y = step(x, s, p, t)
        x, y = np.array(x_next).ravel(), np.array(y).ravel()
        scale = np.maximum(1.0, np.abs(y))
        worst = max(worst, float(np.max(np.abs(y_fmu - y) / scale)))
        seat_released |= y[outputs.index("seat_active")] < 0.5
        for _ in range(5):
            s = np.array(plant(s, y_fmu[:3], anchor)[0]).ravel()
    component.terminate()
    assert worst == 0.0  # the same C code (hot-started daqp included) on both sides
    assert seat_released, "the comparison should cover the seat release"
    assert y_fmu[outputs.index("qp_failures")] == 0


@pytest.mark.parametrize("name, value", [("head_kp_per_s2", -1.0), ("posture_kd_per_s", -0.5),
                                         ("seat_friction", 0.0), ("foot_friction", -0.2)])
def test_bad_parameters_fail_initialisation_with_a_message(qp_fmu, name, value):
    with pytest.raises(ComponentError, match=f"invalid parameters: {name} must be"):
        start(qp_fmu, {name: value}, name=f"bad-{name}")


@pytest.mark.parametrize("period", [0.0, -1e-3])
def test_non_positive_sample_period_fails_initialisation(qp_fmu, period):
    with pytest.raises(ComponentError, match="sample_period_s"):
        start(qp_fmu, {"sample_period_s": period}, name="bad-period")


def test_bad_build_time_defaults_are_named():
    with pytest.raises(ValueError, match="seat_friction"):
        qp_controller_spec(parameters={"seat_friction": -1.0})
