"""Sweep files: designs, derived seeds, and one-line errors with exit code 2 for bad files."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.sweep.design import derived_seed, plan_runs
from cosim.sweep.spec import load_sweep, parse_sweep

from conftest import DEMO_SERVO, demo_sweep_text, write


def test_grid_crosses_axes_and_links_keys_and_derives_seeds(demo_sweep):
    spec, base, _ = load_sweep(demo_sweep)
    plans = plan_runs(spec)
    assert [(p.point["period_s"], p.point["latency_s"]) for p in plans] == [
        (0.002, 0.0), (0.002, 0.02), (0.002, 0.04), (0.01, 0.0), (0.01, 0.02), (0.01, 0.04)]
    assert plans[3].overrides["components.controller.period_s"] == 0.01
    assert plans[3].overrides["components.controller.options.sample_period_s"] == 0.01
    assert [p.seed for p in plans] == [derived_seed(3, i) for i in range(6)]
    assert len({p.seed for p in plans}) == 6
    assert base["postprocess"] == "cosim.demo.metrics:servo_summary"


def test_latin_hypercube_puts_one_sample_in_each_stratum(tmp_path):
    text = f"""
base: {DEMO_SERVO}
design: lhs
samples: 8
seed: 11
axes:
  latency_s: {{key: links.feedback.latency_s, range: [0.0, 0.04]}}
  kp: {{key: components.controller.parameters.kp, range: [100.0, 300.0]}}
"""
    spec, _, _ = load_sweep(write(tmp_path / "lhs.yaml", text))
    plans = plan_runs(spec)
    latency = np.array([p.point["latency_s"] for p in plans])
    assert sorted(np.floor(latency / 0.005).astype(int)) == list(range(8))
    assert plans == plan_runs(spec), "the design is a function of the sweep seed"


def test_group_shares_seeds_between_facets_and_replicates_differ(tmp_path):
    text = demo_sweep_text(periods="[0.002]", latencies="[0.0]", extra="""
replicates: 2
group:
  tuning: {key: components.controller.parameters.kd, values: {soft: 10.0, stiff: 30.0}}
""")
    spec, _, _ = load_sweep(write(tmp_path / "g.yaml", text))
    plans = plan_runs(spec)
    assert [(p.point["tuning"], p.replicate) for p in plans] == [("soft", 0), ("soft", 1), ("stiff", 0), ("stiff", 1)]
    assert plans[0].seed == plans[2].seed != plans[1].seed == plans[3].seed


def test_a_component_swap_is_applied_before_the_keys_inside_it(tmp_path):
    text = demo_sweep_text(periods="[0.005]", latencies="[0.0]", extra="""
group:
  controller: {key: components.controller, values: {soft: {fmu: "builtin:demo_controller", parameters: {kd: 10.0}}}}
""")
    spec, _, _ = load_sweep(write(tmp_path / "swap.yaml", text))
    keys = list(plan_runs(spec)[0].overrides)
    assert keys.index("components.controller") < keys.index("components.controller.period_s")


GOOD = demo_sweep_text()

# (case, sweep text, key the error names, phrase it holds)
BAD = [
    ("unknown top-level key", GOOD + "colour: blue\n", "colour", "unknown key"),
    ("unknown axis key", GOOD.replace("    unit: s\n  latency_s:", "    unit: s\n    step: 2\n  latency_s:"),
     "axes.period_s.step", "unknown key"),
    ("misspelt scenario key", GOOD.replace("links.feedback.latency_s", "links.feedback.latency"),
     "axes.latency_s.key", "links.feedback.latency: unknown key"),
    ("key of an unknown link", GOOD.replace("links.feedback.latency_s", "links.fedback.latency_s"),
     "axes.latency_s.key", "links.fedback"),
    ("parameter the FMU does not have", GOOD.replace("links.feedback.latency_s", "components.controller.parameters.kpp"),
     "axes.latency_s.values[0]", "kpp"),
    ("empty axis", GOOD.replace("values: [0.0, 0.02, 0.04]", "values: []"), "axes.latency_s.values", "empty"),
    ("value of the wrong type", GOOD.replace("values: [0.0, 0.02, 0.04]", "values: [0.0, soon]"),
     "axes.latency_s.values[1]", "valid number"),
    ("negative latency", GOOD.replace("values: [0.0, 0.02, 0.04]", "values: [-0.01]"),
     "axes.latency_s.values[0]", "greater than or equal to 0"),
    ("lhs without samples", GOOD + "design: lhs\n", "samples", "needs 'samples'"),
    ("range without num on a grid", GOOD.replace("values: [0.0, 0.02, 0.04]", "range: [0.0, 0.04]"),
     "axes.latency_s.num", "needs 'num'"),
    ("reversed range", GOOD.replace("values: [0.0, 0.02, 0.04]", "range: [0.04, 0.0]\n    num: 3"),
     "axes.latency_s.range", "low < high"),
    ("metric expression calls code", GOOD.replace("metrics: [final_error_m, overshoot, stable]",
                                                  "metrics: {x: \"__import__('os')\"}"), "metrics", "may be called"),
    ("unknown map axis", GOOD.replace("x: latency_s", "x: delay_s"), "map.x", "not an axis"),
    ("missing base", GOOD.replace(f"base: {DEMO_SERVO}", "base: nowhere.yaml"), "base", "file not found"),
    ("prediction that does not load", GOOD.replace("prediction:servo_stability", "prediction:nothing"),
     "prediction.function", "cannot load"),
    ("post-processing that does not load", GOOD.replace("metrics:servo_summary", "metrics:nothing"),
     "set.postprocess", "cannot load"),
    ("axis named like a column", GOOD.replace("  latency_s:\n", "  status:\n"), "axes", "reserved"),
]


@pytest.mark.parametrize("case, text, key, phrase", BAD, ids=[b[0] for b in BAD])
def test_bad_sweep_file_is_one_line_naming_the_key_with_exit_2(case, text, key, phrase, tmp_path, capsys):
    path = write(tmp_path / "bad.yaml", text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--executor", "serial", "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith(f"{path}: {key}: "), err
    assert phrase in err, err
    assert not (tmp_path / "out").exists(), "nothing runs for a bad sweep file"


def test_schema_errors_without_files():
    with pytest.raises(ScenarioError, match=r"^s\.yaml: axes: "):
        parse_sweep({"base": "b.yaml", "axes": {}}, "s.yaml")
