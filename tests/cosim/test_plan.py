"""The execution plan: built once from the system, immutable, and the one place latency becomes steps."""

from __future__ import annotations

import dataclasses
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from cosim.master import Master
from cosim.plan import compile, feedback_loops, link_steps
from cosim.run import run_scenario
from cosim.scenario import load_scenario, validate
from cosim.system import assemble
from cosim.demo.prediction import _loop_parameters

ROOT = Path(__file__).resolve().parents[2]
SERVO = ROOT / "scenarios" / "demo_servo.yaml"


def servo(overrides: dict | None = None):
    scenario, base = load_scenario(SERVO, overrides)
    return scenario, assemble(scenario, base, str(SERVO))


def test_the_plan_lays_out_slots_links_and_records_before_any_set_up():
    scenario, system = servo()
    try:
        plan = compile(system)
        assert [slot.name for slot in plan.slots] == ["plant", "controller"]
        assert [slot.period_steps for slot in plan.slots] == [1, 2]
        # contiguous slices, in declaration order, covering the global arrays
        assert plan.slots[0].inputs.start == 0 and plan.slots[-1].inputs.stop == plan.n_in
        assert plan.slots[0].outputs.stop == plan.slots[1].outputs.start
        feedback = plan.link("feedback")
        assert feedback.delay_steps == 5 and feedback.latency_s == 5 * scenario.step_s and not feedback.ideal
        assert plan.link("command").ideal
        # the delayed link is the controller's manipulated link, the ideal one the plant's gather
        assert plan.slot("controller").links == (feedback,) and len(plan.slot("plant").gather_src) == 1
        assert plan.record.every == 2 and plan.record.rows == plan.total_steps // 2 + 1
        assert plan.record.names[-1] == "controller.force"
        with pytest.raises(dataclasses.FrozenInstanceError):
            plan.total_steps = 1
        with pytest.raises(ValueError):
            feedback.src[0] = 3  # index arrays are read-only
    finally:
        system.close()


def test_the_master_runs_the_plan_it_is_given():
    _, system = servo({"duration_s": 0.2})
    try:
        plan = compile(system)
        master = Master(system, plan=plan)
        frame, _ = master.run()
        assert master.plan is plan and len(frame) == plan.record.rows
    finally:
        system.close()


def test_off_grid_latency_becomes_the_same_steps_in_the_run_the_report_and_the_hooks(tmp_path):
    """0.0024 s on a 1 ms grid is 2 steps everywhere: run.json, the loop report and the demo hook."""
    overrides = {"links.feedback.latency_s": 0.0024, "duration_s": 0.1}
    with pytest.warns(UserWarning, match="not a multiple of step_s"):
        scenario, system = servo(overrides)
    try:
        plan = compile(system)
    finally:
        system.close()
    data = scenario.model_dump(mode="json", by_alias=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the hooks' conversion is silent: the run already warned
        steps = {link.name: link.delay_steps for link in link_steps(data)}
    assert steps == {link.name: link.delay_steps for link in plan.links} == {"feedback": 2, "command": 0}
    assert _loop_parameters(data)["feedback_steps"] == 2
    loop = next(loop for loop in feedback_loops(plan))
    assert loop.latency_s == 2 * scenario.step_s
    with pytest.warns(UserWarning):
        result = run_scenario(scenario, SERVO.parent, str(SERVO), tmp_path / "out")
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["links"]["feedback"]["latency_s"] == 2 * scenario.step_s == result.info["links"]["feedback"]["latency_s"]
    assert info["loops"][0]["delay_s"] == loop.total_s


def test_the_demo_hook_reads_a_list_valued_link():
    """``from: [plant.x, plant.v]`` is the same feedback link as ``from: plant.*``."""
    scenario, _ = load_scenario(SERVO)
    data = scenario.model_dump(mode="json", by_alias=True)
    data["links"]["feedback"] = {**data["links"]["feedback"], "from": ["plant.x", "plant.v"],
                                 "to": ["controller.x", "controller.v"], "latency_s": 0.01}
    data = validate(data, "list.yaml").model_dump(mode="json", by_alias=True)
    assert _loop_parameters(data)["feedback_steps"] == 10


def test_the_standing_hook_rounds_each_link_as_the_master_does():
    """Two links of 1.4 ms on a 1 ms grid are delayed 1 step each: 2 steps, not round(2.8) = 3."""
    from components.sts.prediction import standing_loop

    scenario, _ = load_scenario(ROOT / "scenarios" / "sts_nominal.yaml")
    data = scenario.model_dump(mode="json", by_alias=True)
    for name in ("feedback", "torques"):
        data["links"][name]["latency_s"] = 0.0014
    assert sum(link.delay_steps for link in link_steps(data)
               if {link.source, link.target} == {"body", "controller"}) == 2
    assert standing_loop(data).latency_steps == 2


def test_feedback_loops_add_periods_and_delays():
    _, system = servo()
    try:
        plan = compile(system)
    finally:
        system.close()
    (loop,) = feedback_loops(plan)
    assert loop.path == ("plant", "controller", "plant")
    assert np.isclose(loop.inherent_s, 0.001 + 0.002) and loop.latency_s == 0.005
