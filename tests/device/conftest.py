"""Device FMUs built once per session; instances freed after each test."""

from __future__ import annotations

import pytest
from device_fmus import Slave

from components.device.actuator import build_device_actuator
from components.device.controller import build_device_controller


@pytest.fixture(scope="session")
def actuator_fmu(tmp_path_factory):
    return build_device_actuator(tmp_path_factory.mktemp("device"))


@pytest.fixture(scope="session")
def controller_fmu(tmp_path_factory):
    return build_device_controller(tmp_path_factory.mktemp("device"), sample_period_s=0.001)


@pytest.fixture
def open_slave():
    opened = []

    def open_one(path, name="device"):
        slave = Slave(path, name)
        opened.append(slave)
        return slave

    yield open_one
    for slave in opened:
        slave.close()
