"""Shared fixtures: one session build directory, so every FMU compiles once per test run."""

from __future__ import annotations

from pathlib import Path

import pytest
from fmu_harness import Slave, noise_spec, probe_spec

from cosim.fmus import build_fmu


@pytest.fixture
def slave_factory():
    """Open FMU instances and free them after the test."""
    opened: list[Slave] = []

    def open_slave(path: Path, instance_name: str = "instance") -> Slave:
        slave = Slave(path, instance_name)
        opened.append(slave)
        return slave

    yield open_slave
    for slave in opened:
        slave.close()


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fmus")


@pytest.fixture(scope="session")
def probe_fmu(fmu_dir) -> Path:
    return build_fmu(probe_spec(), fmu_dir)


@pytest.fixture(scope="session")
def noise_fmu(fmu_dir) -> Path:
    return build_fmu(noise_spec(), fmu_dir)
