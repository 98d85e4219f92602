"""The FMU and the native component compute the same body, to 1e-12, over a torque profile."""

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Slave

from components.body.component import BodyComponent
from components.body.fmu import build_body_fmu
from components.body.ports import INPUT_NAMES, OUTPUT_NAMES

STEP_S = 1e-3


def torque_profile(static, t):
    """(3,) N m: the holding torques plus smooth pushes."""
    push = np.array([15.0 * np.sin(2 * np.pi * t), 60.0 * min(t / 0.5, 1.0), -40.0 * np.sin(np.pi * t)])
    return static + push


@pytest.fixture(scope="module")
def body_fmu(tmp_path_factory):
    return build_body_fmu(tmp_path_factory.mktemp("body_fmu"), foot_model="welded", integrator="rk4")


def run_native(parameters, duration_s, **options):
    body = BodyComponent(foot_model="welded", integrator="rk4", **options)
    body.setup(0.0, parameters)
    inputs = np.array([body.reference(n) for n in INPUT_NAMES])
    outputs = np.array([body.reference(n) for n in OUTPUT_NAMES])
    static, values, rows = body.static_torques, np.zeros(len(outputs)), []
    for k in range(int(round(duration_s / STEP_S))):
        t = k * STEP_S
        body.set_real(inputs, torque_profile(static, t))
        body.do_step(t, STEP_S)
        body.get_real(outputs, values)
        rows.append(values.copy())
    return static, np.array(rows)


def run_fmu(path, parameters, static, duration_s):
    description = fmpy.read_model_description(str(path))
    refs = {v.name: v.valueReference for v in description.modelVariables}
    unzipped = fmpy.extract(str(path))
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="body")
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in parameters.items():
            fmu.setReal([refs[name]], [float(value)])
        fmu.exitInitializationMode()
        inputs = [refs[n] for n in INPUT_NAMES]
        outputs = [refs[n] for n in OUTPUT_NAMES]
        # Before any input is set the FMU holds the posture, as the native component does.
        held = np.array(fmu.getReal(inputs))
        rows = []
        for k in range(int(round(duration_s / STEP_S))):
            t = k * STEP_S
            fmu.setReal(inputs, list(torque_profile(static, t)))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=STEP_S)
            rows.append(fmu.getReal(outputs))
        fmu.terminate()
    finally:
        fmu.freeInstance()
    return held, np.array(rows)


def test_fmu_and_native_component_give_identical_outputs(body_fmu):
    parameters = {"mass_kg": 80.0, "height_m": 1.80, "friction_coefficient": 0.5}
    static, native = run_native(parameters, 1.0)
    held, fmu = run_fmu(body_fmu, parameters, static, 1.0)
    assert np.array_equal(held, static)
    assert fmu.shape == native.shape
    scale = np.maximum(np.abs(native), 1.0)
    assert np.abs(fmu - native).max(axis=0).max() <= 1e-12 * scale.max()
    assert np.all(np.abs(fmu - native) <= 1e-12 * scale)
    # The profile is not trivial: the body moves and loads the seat differently.
    assert np.abs(native[:, 3:6]).max() > 0.1
    assert np.ptp(native[:, OUTPUT_NAMES.index("chair_normal_force")]) > 50.0


def test_fmu_build_is_cached_by_its_sources_and_options(body_fmu):
    mtime = body_fmu.stat().st_mtime_ns
    again = build_body_fmu(body_fmu.parent, foot_model="welded", integrator="rk4")
    assert again == body_fmu and again.stat().st_mtime_ns == mtime
    other = build_body_fmu(body_fmu.parent, foot_model="contact", integrator="rk4")
    assert other != body_fmu and other.exists() and body_fmu.exists()


def test_fmu_rejects_unknown_build_options(tmp_path):
    with pytest.raises(ValueError, match="unknown body FMU option"):
        build_body_fmu(tmp_path, feet="welded")


def test_fmu_with_torque_generators_equals_the_native_component(tmp_path):
    """The generators (envelope data file, activation) travel inside the FMU: same outputs."""
    path = build_body_fmu(tmp_path, foot_model="welded", integrator="rk4", actuator="generators")
    parameters = {"mass_kg": 80.0, "height_m": 1.80, "strength": 0.6}
    static, native = run_native(parameters, 0.5, actuator="generators")
    held, fmu = run_fmu(path, parameters, static, 0.5)
    scale = np.maximum(np.abs(native), 1.0)
    assert np.all(np.abs(fmu - native) <= 1e-12 * scale)
    applied = native[:, OUTPUT_NAMES.index("tau_actual_knee")]
    assert np.abs(applied - np.array([torque_profile(static, k * STEP_S)[1] for k in range(len(applied))])).max() > 1.0
