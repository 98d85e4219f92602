"""The device torque inputs: added to the human's applied torque, kept out of the human's outputs."""

import fmpy
import numpy as np
import pytest
from drive import make_body
from fmpy.fmi2 import FMU2Slave

from components.body.fmu import build_body_fmu
from components.body.ports import DEVICE_INPUT_NAMES, INPUT_NAMES, OUTPUT_NAMES

STEP_S = 1e-3
STEPS = 300


def references(body, names):
    return np.array([body.reference(n) for n in names], dtype=np.int64)


def device_profile(k):
    """(3,) N m: a smooth knee-hip assistance that starts at zero."""
    s = min(k * STEP_S / 0.2, 1.0)
    return np.array([0.0, -60.0 * s, 40.0 * s])


def drive(body, human, device=None):
    """Outputs (STEPS, n) under the human torques ``human(k)`` and, if given, the device's."""
    torque_refs, device_refs = references(body, INPUT_NAMES), references(body, DEVICE_INPUT_NAMES)
    output_refs, values, rows = references(body, OUTPUT_NAMES), np.zeros(len(OUTPUT_NAMES)), []
    for k in range(STEPS):
        body.set_real(torque_refs, human(k))
        if device is not None:
            body.set_real(device_refs, device(k))
        body.do_step(k * STEP_S, STEP_S)
        body.get_real(output_refs, values)
        rows.append(values.copy())
    return np.array(rows)


def test_the_device_inputs_start_at_zero():
    body = make_body()
    values = np.ones(3)
    body.get_real(references(body, DEVICE_INPUT_NAMES), values)
    assert np.array_equal(values, np.zeros(3))


def test_device_torque_moves_the_body_as_the_same_human_torque_would_but_is_not_the_humans():
    """Ideal actuator: human s + device d moves the body exactly as human s + d; tau_actual is s."""
    static = make_body().static_torques
    assisted = drive(make_body(), lambda k: static, device_profile)
    by_human = drive(make_body(), lambda k: static + device_profile(k))
    state = [OUTPUT_NAMES.index(n) for n in ("q_ankle", "q_knee", "q_hip", "dq_knee", "com_y", "chair_normal_force")]
    assert np.array_equal(assisted[:, state], by_human[:, state])
    actual = [OUTPUT_NAMES.index(f"tau_actual_{j}") for j in ("ankle", "knee", "hip")]
    assert np.array_equal(assisted[:, actual], np.tile(static, (STEPS, 1)))
    assert not np.allclose(by_human[-1, actual], static)
    # the push does something: the body lifts off its rest
    assert abs(assisted[-1, OUTPUT_NAMES.index("q_knee")] - assisted[0, OUTPUT_NAMES.index("q_knee")]) > 1e-3


def test_device_torque_bypasses_the_torque_generators():
    """With generators the human's applied torque lags its request; the device's is added as given."""
    options = dict(actuator="generators")
    static = make_body(**options).static_torques
    quiet = drive(make_body(**options), lambda k: static)
    assisted = drive(make_body(**options), lambda k: static, device_profile)
    knee = OUTPUT_NAMES.index("q_knee")
    assert not np.allclose(quiet[:, knee], assisted[:, knee])
    # the generators of the assisted body saw the same requests: activations follow the state only
    actual_knee = OUTPUT_NAMES.index("tau_actual_knee")
    assert np.max(np.abs(assisted[:, actual_knee] - quiet[:, actual_knee])) < 0.25 * 60.0


@pytest.fixture(scope="module")
def body_fmu(tmp_path_factory):
    return build_body_fmu(tmp_path_factory.mktemp("body_fmu"), foot_model="welded", integrator="rk4")


def test_fmu_device_inputs_equal_the_native_components(body_fmu):
    static = make_body().static_torques
    native = drive(make_body(foot_model="welded", integrator="rk4"), lambda k: static, device_profile)
    description = fmpy.read_model_description(str(body_fmu))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=fmpy.extract(str(body_fmu)),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="body")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        assert fmu.getReal([refs[n] for n in DEVICE_INPUT_NAMES]) == [0.0, 0.0, 0.0]
        rows = []
        for k in range(STEPS):
            fmu.setReal([refs[n] for n in INPUT_NAMES], list(static))
            fmu.setReal([refs[n] for n in DEVICE_INPUT_NAMES], list(device_profile(k)))
            fmu.doStep(currentCommunicationPoint=k * STEP_S, communicationStepSize=STEP_S)
            rows.append(fmu.getReal([refs[n] for n in OUTPUT_NAMES]))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    assert np.allclose(np.array(rows), native, rtol=0, atol=1e-12)
