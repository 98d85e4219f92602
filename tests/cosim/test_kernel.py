"""The compiled stepping kernel against the Python loop: bit-identical frames and errors.

Every closed-form scenario of ``test_closed_form.py`` is run through both loops (its own
assertions then check the kernel's frame), plus the demo servo, multi-rate and latency
mixes under both algorithms, progress reporting in chunks, failing FMUs and outputs large
enough to need the exact finiteness check.
"""

from __future__ import annotations

import inspect
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import test_closed_form as closed_form
from test_failures import NanSource, failing_fmu  # noqa: F401 - the fixture, used here too
from cosim import kernel as compiled
from cosim.component import ComponentError
from cosim.errors import RunError
from cosim.master import Master
from cosim.scenario import load_scenario, validate
from cosim.system import assemble

ROOT = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(compiled.load() is None, reason="no C compiler for the kernel")


def run_once(scenario, base: Path, kernel: bool, progress: list | None = None):
    """``(frame or RunError message, progress calls)`` of one run; asserts which loop ran."""
    system = assemble(scenario, base, "test.yaml")
    master = Master(system, kernel=kernel)
    calls = [] if progress is not None else None
    try:
        frame, _ = master.run(None if calls is None else lambda n, total: calls.append((n, total)))
        outcome = frame
    except RunError as exc:
        outcome = str(exc)
    finally:
        system.close()
    assert master.used_kernel is kernel
    return outcome, calls


def assert_same(python, kernel) -> None:
    if isinstance(python, str) or isinstance(kernel, str):
        assert python == kernel
        return
    assert list(python.columns) == list(kernel.columns)
    np.testing.assert_array_equal(python.to_numpy(), kernel.to_numpy())


def both(data: dict, base: Path, progress: bool = False):
    """Run ``data`` through the Python loop and the kernel, check they agree, return the kernel's."""
    scenario = data if not isinstance(data, dict) else validate(data, "test.yaml")
    python, python_calls = run_once(scenario, base, kernel=False, progress=[] if progress else None)
    kernel, kernel_calls = run_once(scenario, base, kernel=True, progress=[] if progress else None)
    assert_same(python, kernel)
    assert python_calls == kernel_calls
    return kernel


def closed_form_cases():
    for name, function in inspect.getmembers(closed_form, inspect.isfunction):
        if not name.startswith("test_"):
            continue
        marks = [mark for mark in getattr(function, "pytestmark", []) if mark.name == "parametrize"]
        if marks:
            argument, values = marks[0].args
            for value in values:
                yield pytest.param(name, {argument: value}, id=f"{name}[{value}]")
        else:
            yield pytest.param(name, {}, id=name)


@pytest.mark.parametrize(("name", "given"), list(closed_form_cases()))
def test_closed_form_scenarios_are_bit_identical_through_both_loops(name, given, request, tmp_path, monkeypatch):
    frames = []

    def run_dict(data: dict, base: Path) -> pd.DataFrame:
        frames.append(both(data, base))
        return frames[-1]

    monkeypatch.setattr(closed_form, "run_dict", run_dict)
    function = getattr(closed_form, name)
    arguments = {}
    for parameter in inspect.signature(function).parameters:
        if parameter in given:
            arguments[parameter] = given[parameter]
        elif parameter == "tmp_path":
            arguments[parameter] = tmp_path
        else:
            arguments[parameter] = request.getfixturevalue(parameter)
    function(**arguments)
    assert frames, "the test ran no scenario"


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
@pytest.mark.parametrize("latency_s", [0.0, 0.005])
def test_demo_servo_is_bit_identical(algorithm, latency_s, tmp_path):
    scenario, base = load_scenario(ROOT / "scenarios" / "demo_servo.yaml",
                                   {"algorithm": algorithm, "links.feedback.latency_s": latency_s})
    frame = both(scenario, base)
    assert len(frame) == 1501 and np.isfinite(frame.to_numpy()).all()


def mixed(integrator_fmu: Path, gain_fmu: Path, algorithm: str, duration_s: float = 0.05) -> dict:
    """Three components at periods 1, 2 and 3 ms, a feedback loop, ideal and delayed links."""
    return {
        "step_s": 1e-3, "duration_s": duration_s, "algorithm": algorithm,
        "components": {"i": {"fmu": str(integrator_fmu)},
                       "g": {"fmu": str(gain_fmu), "period_s": 2e-3, "parameters": {"k": -3.0}},
                       "h": {"fmu": str(gain_fmu), "period_s": 3e-3, "parameters": {"k": 0.5}}},
        "links": {"a": {"from": "i.y", "to": "g.u", "latency_s": 2e-3},
                  "b": {"from": "g.y", "to": "h.u"},
                  "c": {"from": "h.y", "to": "i.u", "latency_s": 1e-3}},
        "record": {"period_s": 3e-3, "signals": ["i.y", "g.y", "h.y", "g.u", "i.u"]},
    }


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_multi_rate_with_latency_and_progress_in_chunks(integrator_fmu, gain_fmu, tmp_path, algorithm):
    both(mixed(integrator_fmu, gain_fmu, algorithm), tmp_path)
    both(mixed(integrator_fmu, gain_fmu, algorithm, duration_s=0.5), tmp_path, progress=True)


def test_impaired_links_keep_the_python_loop(integrator_fmu, gain_fmu, tmp_path):
    data = mixed(integrator_fmu, gain_fmu, "jacobi")
    data["links"]["a"]["noise_std"] = 0.1
    scenario = validate(data, "test.yaml")
    system = assemble(scenario, tmp_path, "test.yaml")
    master = Master(system)
    try:
        master.run()
    finally:
        system.close()
    assert not master.used_kernel


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_failing_fmu_gives_the_same_error(failing_fmu, gain_fmu, tmp_path, algorithm):  # noqa: F811
    bad = failing_fmu
    data = {"step_s": 1e-3, "duration_s": 0.02, "algorithm": algorithm,
            "components": {"before": {"fmu": str(gain_fmu)}, "bad": {"fmu": str(bad)}, "after": {"fmu": str(gain_fmu)}},
            "links": {"a": {"from": "before.y", "to": "bad.u"}, "b": {"from": "bad.y", "to": "after.u"}}}
    message = both(data, tmp_path)
    assert isinstance(message, str)
    assert "component 'bad'" in message and "fmi2DoStep returned Error" in message and "t=0.006" in message


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_huge_finite_outputs_resume_after_the_exact_check(gain_fmu, tmp_path, algorithm):
    """Outputs above the kernel's safe bound: it hands over to Python's check and resumes.

    Under Jacobi the two outputs' sum overflows although each is finite: the Python loop
    looks for the culprit, finds none and goes on; so must the kernel.
    """
    data = {"step_s": 1e-3, "duration_s": 0.01, "algorithm": algorithm,
            "components": {"a": {"fmu": str(gain_fmu), "inputs": {"u": 1.0}, "parameters": {"k": 1.5e308}},
                           "b": {"fmu": str(gain_fmu), "inputs": {"u": 1.0}, "parameters": {"k": 1.5e308}}},
            "record": {"signals": ["a.y", "b.y"]}}
    frame = both(data, tmp_path)
    assert isinstance(frame, pd.DataFrame) and frame["a.y"].iloc[-1] == 1.5e308


def test_the_switch_keeps_the_python_loop_and_profiling_works_in_both(integrator_fmu, gain_fmu, tmp_path, monkeypatch):
    import cosim.master

    scenario = validate(mixed(integrator_fmu, gain_fmu, "jacobi"), "test.yaml")
    for kwargs, switch, expected in (({"profile": True}, True, True), ({"profile": True}, False, False),
                                     ({}, False, False), ({}, True, True)):
        monkeypatch.setattr(cosim.master, "USE_KERNEL", switch)
        system = assemble(scenario, tmp_path, "test.yaml")
        master = Master(system, **kwargs)
        try:
            master.run()
        finally:
            system.close()
        assert master.used_kernel is expected
        times = master.stats.component_s
        if kwargs:
            # every component stepped, and its time is part of the stepping time
            assert set(times) == {"i", "g", "h"} and all(v > 0 for v in times.values())
            assert sum(times.values()) < master.stats.stepping_s
        else:
            assert all(v == 0 for v in times.values())


def test_the_library_is_cached_in_the_build_cache_by_a_hash_of_its_source():
    from cosim.buildcache import cache_dir

    path = compiled.library_path()
    assert path.parent == cache_dir("lib") and path.name.startswith("cosim-kernel-") and path.exists()


class Raising(NanSource):
    """A native source whose step raises from ``fail_after_s`` on: ``ComponentError`` or another type."""

    def __init__(self, fail_after_s: float = 0.005, kind_of_error: str = "component"):
        super().__init__(nan_after_s=1e9)
        self.fail_after_s, self.kind_of_error = fail_after_s, kind_of_error

    def do_step(self, time: float, step: float) -> None:
        if time >= self.fail_after_s:
            if self.kind_of_error == "component":
                raise ComponentError(f"raising: gave up at t={time:.6f} s")
            raise ZeroDivisionError("a bug in the component")
        super().do_step(time, step)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_native_components_step_in_the_kernel_bit_identically(gain_fmu, tmp_path, algorithm):
    """A native source feeding FMUs at two periods, with latency: same frame from both loops."""
    data = {"step_s": 1e-3, "duration_s": 0.03, "algorithm": algorithm,
            "components": {"src": {"native": "test_failures:NanSource", "options": {"nan_after_s": 1.0}},
                           "g": {"fmu": str(gain_fmu), "period_s": 2e-3, "parameters": {"k": -3.0}},
                           "h": {"fmu": str(gain_fmu), "parameters": {"k": 0.5}}},
            "links": {"a": {"from": "src.y", "to": "g.u", "latency_s": 2e-3}, "b": {"from": "g.y", "to": "h.u"}},
            "record": {"signals": ["src.y", "g.y", "h.y", "g.u"]}}
    frame = both(data, tmp_path, progress=True)
    assert frame["h.y"].iloc[-1] == -1.5


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_native_component_going_non_finite_gives_the_same_error(gain_fmu, tmp_path, algorithm):
    data = {"step_s": 1e-3, "duration_s": 0.02, "algorithm": algorithm,
            "components": {"src": {"native": "test_failures:NanSource"}, "g": {"fmu": str(gain_fmu)}},
            "links": {"a": {"from": "src.y", "to": "g.u"}}}
    message = both(data, tmp_path)
    assert isinstance(message, str) and "component 'src': non-finite output y" in message


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_a_native_component_error_stops_both_loops_alike(gain_fmu, tmp_path, algorithm):
    data = {"step_s": 1e-3, "duration_s": 0.02, "algorithm": algorithm,
            "components": {"src": {"native": "test_kernel:Raising"}, "g": {"fmu": str(gain_fmu)}},
            "links": {"a": {"from": "src.y", "to": "g.u"}}}
    message = both(data, tmp_path)
    assert message == "raising: gave up at t=0.005000 s"
    # an error that is not the component's own report passes through unchanged
    data["components"]["src"]["options"] = {"kind_of_error": "bug"}
    for kernel in (False, True):
        with pytest.raises(ZeroDivisionError, match="a bug in the component"):
            run_once(validate(data, "test.yaml"), tmp_path, kernel=kernel)


def test_the_sit_to_stand_with_its_native_body_is_bit_identical_in_the_kernel(tmp_path):
    """The nominal system (Exudyn body stepped by callback, QP and plate FMUs) over 0.3 s."""
    scenario, base = load_scenario(ROOT / "scenarios" / "sts_nominal.yaml", {"duration_s": 0.3, "postprocess": None})
    frame = both(scenario, base)
    assert len(frame) == 301 and np.isfinite(frame.to_numpy()).all()
