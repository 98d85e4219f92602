"""The same FMU in libcosim (the Open Simulation Platform's C++ master) gives fmpy's numbers."""

from __future__ import annotations

import numpy as np
import pytest

libcosim_execution = pytest.importorskip("libcosimpy.CosimExecution")
from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

from cosim.fmus.library import build_demo_controller, build_demo_plant  # noqa: E402

NS = 1_000_000_000  # libcosim counts time in integer nanoseconds


@pytest.fixture(autouse=True)
def quiet_libcosim():
    log_output_level(CosimLogLevel.ERROR)


class LibcosimRun:
    """A libcosim execution with a time-series observer on every Real output."""

    def __init__(self, step_ns: int):
        self.execution = libcosim_execution.CosimExecution.from_step_size(step_ns)
        self.observer = CosimObserver.create_time_series()
        self.execution.add_observer(self.observer)
        self.slaves: list = []  # libcosim keeps pointers: the Python objects must live on
        self.references: dict[tuple[int, str], int] = {}

    def add(self, path, instance_name: str) -> int:
        slave = CosimLocalSlave(fmu_path=str(path), instance_name=instance_name)
        self.slaves.append(slave)
        index = self.execution.add_local_slave(slave)
        for variable in self.execution.slave_variables(index):
            self.references[(index, variable.name.decode())] = variable.reference
            if variable.causality == 2 and variable.type == CosimVariableType.REAL.value:
                self.observer.start_time_series(index, variable.reference, CosimVariableType.REAL)
        return index

    def series(self, index: int, name: str, n: int) -> np.ndarray:
        _, _, values = self.observer.time_series_real_samples(
            index, self.references[(index, name)], from_step=1, sample_count=n)
        return np.array(values)


def fmpy_series(slave, step: float, n: int, names: tuple[str, ...]) -> np.ndarray:
    rows = []
    for i in range(n):
        slave.fmu.doStep(i * step, step)
        rows.append(slave.get(*names))
    return np.array(rows)


def test_probe_in_libcosim_equals_fmpy_with_a_step_not_a_multiple_of_the_period(
        probe_fmu, slave_factory):
    n, step_ns = 30, 250_000_000  # 2.5 Ts
    run = LibcosimRun(step_ns)
    index = run.add(probe_fmu, "probe")
    assert run.execution.real_initial_value(index, run.references[(index, "u")], 3.0)
    assert run.execution.simulate_until(n * step_ns)
    slave = slave_factory(probe_fmu)
    slave.initialize(u=3.0)
    names = ("sample_index", "sample_time", "sampled_input")
    expected = fmpy_series(slave, step_ns / NS, n, names)
    got = np.column_stack([run.series(index, name, n) for name in names])
    assert got.shape[0] >= n - 1
    np.testing.assert_array_equal(got, expected[: got.shape[0]])


def test_noise_in_libcosim_equals_fmpy_for_the_same_seed(noise_fmu, slave_factory):
    n, step_ns = 50, 3_000_000  # 3 samples per step
    run = LibcosimRun(step_ns)
    index = run.add(noise_fmu, "noise")
    assert run.execution.integer_initial_value(index, run.references[(index, "seed")], 42)
    assert run.execution.simulate_until(n * step_ns)
    slave = slave_factory(noise_fmu)
    slave.initialize(seed=42)
    names = ("w0", "w1", "sum0", "sum1")
    expected = fmpy_series(slave, step_ns / NS, n, names)
    got = np.column_stack([run.series(index, name, n) for name in names])
    assert got.shape[0] >= n - 1
    np.testing.assert_array_equal(got, expected[: got.shape[0]])


def test_closed_loop_demo_in_libcosim_equals_a_jacobi_loop_in_fmpy(fmu_dir, slave_factory):
    plant_fmu, controller_fmu = build_demo_plant(fmu_dir), build_demo_controller(fmu_dir)
    n, step_ns = 300, 1_000_000
    run = LibcosimRun(step_ns)
    plant = run.add(plant_fmu, "plant")
    controller = run.add(controller_fmu, "controller")
    ref = run.references
    for name in ("position", "velocity"):
        run.execution.connect_real_variables(plant, ref[(plant, name)], controller, ref[(controller, name)])
    run.execution.connect_real_variables(controller, ref[(controller, "force")], plant, ref[(plant, "force")])
    assert run.execution.simulate_until(n * step_ns)

    p, c = slave_factory(plant_fmu, "plant"), slave_factory(controller_fmu, "controller")
    p.initialize()
    c.initialize()
    h = step_ns / NS

    def transfer():
        position, velocity = p.get("position", "velocity")
        (force,) = c.get("force")
        p.set(force=force)
        c.set(position=position, velocity=velocity)
        return [position, velocity, force]

    # libcosim's fixed-step algorithm: outputs move to inputs after initialisation and after
    # every step, in which all slaves step from the same communication point.
    transfer()
    rows = []
    for i in range(n):
        p.fmu.doStep(i * h, h)
        c.fmu.doStep(i * h, h)
        rows.append(transfer())
    expected = np.array(rows)
    got = np.column_stack([run.series(plant, "position", n), run.series(plant, "velocity", n),
                           run.series(controller, "force", n)])
    assert got.shape[0] >= n - 1
    np.testing.assert_array_equal(got, expected[: got.shape[0]])
    assert np.max(expected[:, 0]) > 0.05  # the loop did move the mass towards 0.1 m
