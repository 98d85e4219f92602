"""Misuse and numerical failure give fmi2Error and a message for people, never a crash."""

from __future__ import annotations

import casadi
import pytest
from fmpy.fmi1 import FMICallException
from fmu_harness import TS

from cosim.fmus import FmuSpec, Port, build_fmu

FMI2_ERROR = 3


def test_non_positive_sample_period_is_an_error_at_initialisation(probe_fmu, slave_factory):
    for period in (0.0, -TS, float("nan")):
        slave = slave_factory(probe_fmu)
        slave.fmu.setupExperiment(startTime=0.0)
        slave.fmu.enterInitializationMode()
        slave.set(sample_period_s=period)
        with pytest.raises(FMICallException) as error:
            slave.fmu.exitInitializationMode()
        assert error.value.status == FMI2_ERROR
        assert any("sample_period_s must be positive" in m for m in slave.messages)
        with pytest.raises(FMICallException):
            slave.fmu.doStep(0.0, TS)


def test_a_shorter_sample_period_set_at_initialisation_is_used(probe_fmu, slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize(sample_period_s=TS / 4)
    slave.fmu.doStep(0.0, TS)
    assert slave.get("sample_index", "sample_time") == [3.0, 3 * TS / 4]


def test_setting_an_output_or_a_state_is_an_error(probe_fmu, slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize()
    for name in ("sample_index", "count"):
        with pytest.raises(FMICallException) as error:
            slave.set(**{name: 1.0})
        assert error.value.status == FMI2_ERROR
    assert "'sample_index' is an output and cannot be set" in slave.messages[0]
    assert "'count' is a state and cannot be set" in slave.messages[1]
    # a rejected call changes nothing and the instance keeps working
    assert slave.get("sample_index") == [0.0]
    slave.fmu.doStep(0.0, TS)


def test_unknown_references_and_parameters_after_initialisation_are_errors(probe_fmu,
                                                                            slave_factory):
    slave = slave_factory(probe_fmu)
    slave.initialize()
    with pytest.raises(FMICallException):
        slave.fmu.getReal([999])
    with pytest.raises(FMICallException):
        slave.fmu.setReal([999], [1.0])
    with pytest.raises(FMICallException):
        slave.fmu.getInteger([0])
    with pytest.raises(FMICallException):
        slave.set(sample_period_s=1.0)
    assert "unknown Real value reference 999" in slave.messages[0]
    assert "fixed after initialisation" in slave.messages[-1]


def test_calls_in_the_wrong_state_are_errors(probe_fmu, slave_factory):
    slave = slave_factory(probe_fmu)
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0, TS)
    assert "fmi2DoStep is not allowed in instantiated" in slave.messages[-1]
    slave.initialize()
    with pytest.raises(FMICallException):
        slave.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0, -TS)
    slave.fmu.terminate()
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0, TS)
    # fmi2Reset brings the instance back to a fresh start
    slave.fmu.reset()
    slave.initialize(u=2.0)
    assert slave.get("sampled_input", "count") == [2.0, 0.0]


@pytest.fixture(scope="module")
def square_root_fmu(fmu_dir):
    x = casadi.SX.sym("x", 0)
    u = casadi.SX.sym("u")
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    step = casadi.Function("root", [x, u, p, t], [x, casadi.sqrt(u)])
    spec = FmuSpec("square_root", step, inputs=(Port("u", start=1.0),), outputs=(Port("y"),),
                   sample_period_s=TS)
    return build_fmu(spec, fmu_dir)


def test_nan_from_the_function_is_an_error_not_a_value(square_root_fmu, slave_factory):
    slave = slave_factory(square_root_fmu)
    slave.initialize()
    slave.fmu.doStep(0.0, TS)
    assert slave.get("y") == [1.0]
    slave.set(u=-1.0)
    with pytest.raises(FMICallException) as error:
        slave.fmu.doStep(TS, TS)
    assert error.value.status == FMI2_ERROR
    # glibc prints the sign of the NaN from sqrt(-1), which depends on the CPU
    assert ("non-finite state or output at t = 0.10000000000000001 s (y = nan; first "
            "non-finite input or parameter: none)") in slave.messages[-1].replace("-nan", "nan")
    assert slave.get("y") == [1.0]  # the failed sample was not committed
    with pytest.raises(FMICallException):
        slave.fmu.doStep(2 * TS, TS)


def test_a_nan_input_is_named_in_the_message(square_root_fmu, slave_factory):
    slave = slave_factory(square_root_fmu)
    slave.initialize()
    slave.set(u=float("nan"))
    with pytest.raises(FMICallException):
        slave.fmu.doStep(0.0, TS)
    assert "first non-finite input or parameter: u)" in slave.messages[-1]


def test_nan_at_initialisation_is_an_error(square_root_fmu, slave_factory):
    slave = slave_factory(square_root_fmu)
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(u=-4.0)
    with pytest.raises(FMICallException):
        slave.fmu.exitInitializationMode()
    assert "non-finite" in slave.messages[-1]


def test_a_model_discretised_for_its_period_rejects_another(fmu_dir, slave_factory):
    from cosim.fmus.library import sampled_integrator_spec

    slave = slave_factory(build_fmu(sampled_integrator_spec(0.01), fmu_dir))
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(sample_period_s=0.02)
    with pytest.raises(FMICallException):
        slave.fmu.exitInitializationMode()
    assert "discretised for sample_period_s = 0.01" in slave.messages[-1]
    # the same period computed another way is accepted
    other = slave_factory(build_fmu(sampled_integrator_spec(0.01), fmu_dir))
    other.initialize(sample_period_s=0.1 * 0.1)
    assert 0.1 * 0.1 != 0.01


def test_inconsistent_specs_are_rejected_when_building(fmu_dir):
    x = casadi.SX.sym("x")
    u = casadi.SX.sym("u")
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    step = casadi.Function("f", [x, u, p, t], [x, u])
    good = dict(inputs=(Port("u"),), outputs=(Port("y"),), states=(Port("x"),))
    with pytest.raises(ValueError, match="port 'y': unknown unit 'furlong'"):
        build_fmu(FmuSpec("bad_unit", step, **{**good, "outputs": (Port("y", "furlong"),)}), fmu_dir)
    with pytest.raises(ValueError, match=r"step input 0 \(x, 'i0'\) has 1 elements, the spec declares 2"):
        build_fmu(FmuSpec("bad_size", step, **{**good, "states": (Port("a"), Port("b"))}), fmu_dir)
    with pytest.raises(ValueError, match="used twice"):
        build_fmu(FmuSpec("bad_name", step, **{**good, "outputs": (Port("u"),)}), fmu_dir)
    with pytest.raises(ValueError, match="C identifier"):
        build_fmu(FmuSpec("bad name", step, **good), fmu_dir)
    with pytest.raises(ValueError, match="noise_size=1"):
        build_fmu(FmuSpec("bad_noise", step, noise_size=1, **good), fmu_dir)
    with pytest.raises(ValueError, match="static library 'nosuchlib' not found"):
        build_fmu(FmuSpec("bad_lib", step, static_libraries=("nosuchlib",), **good), fmu_dir)


def test_debug_logging_reports_initialisation(probe_fmu, slave_factory):
    slave = slave_factory(probe_fmu)
    slave.fmu.setDebugLogging(True, [])
    slave.initialize(start_time=1.0)
    assert "probe: initialised at t_start = 1 s, sample_period_s = 0.10000000000000001 s" in slave.messages[-1]


def test_instantiation_checks_the_guid_and_the_interface_type(probe_fmu, slave_factory):
    from ctypes import addressof, c_char_p, c_int, c_void_p

    from fmpy.fmi2 import FMU2Slave
    from fmu_harness import extracted

    from cosim.fmi_logging import InstanceCallbacks

    messages: list[str] = []
    callbacks = InstanceCallbacks(lambda status, category, message: messages.append(message))
    slave = slave_factory(probe_fmu)  # loads the library and provides the description
    identifier = slave.model_description.coSimulation.modelIdentifier
    wrong_guid = FMU2Slave(guid="{not-this-one}", unzipDirectory=extracted(probe_fmu),
                           modelIdentifier=identifier, instanceName="wrong-guid")
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong_guid.instantiate(callbacks=callbacks.struct)
    assert "GUID mismatch" in messages[-1]
    # FMU2Model would look for Model Exchange functions first: call fmi2Instantiate directly.
    instantiate = slave.fmu.dll.fmi2Instantiate
    instantiate.argtypes = [c_char_p, c_int, c_char_p, c_char_p, c_void_p, c_int, c_int]
    instantiate.restype = c_void_p
    component = instantiate(b"model-exchange", 0, slave.model_description.guid.encode(), b"",
                            addressof(callbacks.struct), 0, 0)
    assert component is None
    assert "only Co-Simulation is supported" in messages[-1]
    callbacks.release()


def test_names_with_quotes_and_non_ascii_reach_messages_intact(fmu_dir, slave_factory):
    x = casadi.SX.sym("x", 0)
    u = casadi.SX.sym("u")
    p = casadi.SX.sym("p", 0)
    t = casadi.SX.sym("t")
    name = 'torque "hip" \\ \u00e9?'
    spec = FmuSpec("odd_names", casadi.Function("f", [x, u, p, t], [x, 2 * u]),
                   inputs=(Port("u"),), outputs=(Port(name, "N.m"),))
    slave = slave_factory(build_fmu(spec, fmu_dir))
    slave.initialize()
    with pytest.raises(FMICallException):
        slave.set(**{name: 1.0})
    assert f"'{name}' is an output" in slave.messages[-1]


def test_parameter_checks_name_every_invalid_parameter_at_initialisation(fmu_dir, slave_factory):
    x, u, t = casadi.SX.sym("x", 0), casadi.SX.sym("u"), casadi.SX.sym("t")
    p = casadi.SX.sym("p", 2)  # gain, friction
    step = casadi.Function("checked", [x, u, p, t], [x, p[0] * u])
    checks = (("gain must be >= 0", casadi.Function("c0", [p], [p[0] + 1e-300])),
              ("friction must be > 0", casadi.Function("c1", [p], [p[1]])))
    spec = FmuSpec("checked_gain", step, inputs=(Port("u"),), outputs=(Port("y"),),
                   parameters=(Port("gain", "", 1.0), Port("friction", "", 0.5)), parameter_checks=checks)
    fmu = build_fmu(spec, fmu_dir)
    good = slave_factory(fmu)
    good.initialize()
    bad = slave_factory(fmu)
    bad.fmu.setupExperiment(startTime=0.0)
    bad.fmu.enterInitializationMode()
    bad.set(gain=-2.0, friction=0.0)
    with pytest.raises(FMICallException):
        bad.fmu.exitInitializationMode()
    assert bad.messages[-2:] == ["checked_gain: invalid parameters: gain must be >= 0",
                                 "checked_gain: invalid parameters: friction must be > 0"]
