"""Outputs read in initialisation mode are computed from the values set so far (FMI 2.0's
initial unknowns), as fmi2ExitInitializationMode computes them, and nothing is committed."""

from __future__ import annotations

import casadi
import pytest

from cosim.fmus import FmuSpec, Port, build_fmu


@pytest.fixture(scope="module")
def primed_fmu(fmu_dir):
    """x0 = 2 u (initial state from the input), y = x + k u, with a rule k >= 0."""
    x, u, p, t = casadi.SX.sym("x"), casadi.SX.sym("u"), casadi.SX.sym("k"), casadi.SX.sym("t")
    step = casadi.Function("primed", [x, u, p, t], [x + u, x + p * u])
    init = casadi.Function("primed_init", [p, u], [2 * u])
    spec = FmuSpec("primed", step, inputs=(Port("u"),), outputs=(Port("y"),), parameters=(Port("k", "", 1.0),),
                   states=(Port("x"),), initial_state=init,
                   parameter_checks=(("k must be >= 0", casadi.Function("c", [p], [p + 1e-300])),))
    return build_fmu(spec, fmu_dir)


def enter(slave, **values):
    slave.fmu.setupExperiment(startTime=0.0)
    slave.fmu.enterInitializationMode()
    slave.set(**values)


def test_outputs_in_initialisation_mode_follow_the_inputs_set(primed_fmu, slave_factory):
    slave = slave_factory(primed_fmu)
    enter(slave, u=1.5, k=3.0)
    assert slave.get("y") == [2 * 1.5 + 3.0 * 1.5]
    slave.set(u=2.0)
    assert slave.get("y") == [2 * 2.0 + 3.0 * 2.0]
    assert slave.get("x") == [0.0], "a preview commits no state"
    slave.fmu.exitInitializationMode()
    assert slave.get("y") == [10.0] and slave.get("x") == [4.0]


def test_invalid_parameters_preview_silently_and_fail_at_the_exit(primed_fmu, slave_factory):
    from fmpy.fmi1 import FMICallException

    slave = slave_factory(primed_fmu)
    enter(slave, u=1.0, k=-1.0)
    assert slave.get("y") == [0.0]  # left as it was, no error yet
    assert slave.messages == []
    with pytest.raises(FMICallException):
        slave.fmu.exitInitializationMode()
    assert slave.messages[-1] == "primed: invalid parameters: k must be >= 0"
