"""Fixtures for the framework tests: small sampled FMUs built once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.fmus import Port, build_fmu
from cosim.fmus.library import gain_spec, sampled_integrator_spec


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def integrator_fmu(fmu_dir) -> Path:
    """x_{k+1} = x_k + Ts u_k, y_k = x_k with Ts = 1 ms."""
    return build_fmu(sampled_integrator_spec(1e-3, model_name="integrator_1ms"), fmu_dir)


@pytest.fixture(scope="session")
def gain_fmu(fmu_dir) -> Path:
    """y_k = k u_k, sampled every 1 ms (k is a parameter, start 2)."""
    return build_fmu(gain_spec(2.0, model_name="gain_1ms", sample_period_s=1e-3), fmu_dir)


@pytest.fixture(scope="session")
def volt_gain_fmu(fmu_dir) -> Path:
    """A gain whose ports are in newtons, for unit-mismatch checks."""
    return build_fmu(
        gain_spec(1.0, model_name="volt_gain", input_port=Port("u", "N"), output_port=Port("y", "N")), fmu_dir
    )


@pytest.fixture(scope="session")
def metre_integrator_fmu(fmu_dir) -> Path:
    """An integrator whose output is in metres, for unit-mismatch checks."""
    return build_fmu(sampled_integrator_spec(1e-3, model_name="metre_integrator", input_port=Port("u", "m/s"),
                                             output_port=Port("y", "m")), fmu_dir)
