"""The demo servo's period × latency sweep on 2 worker processes, its maps and the linear boundary."""

from __future__ import annotations

import json

import pandas as pd

from cosim.cli import main
from cosim.demo.prediction import _loop_parameters, max_stable_feedback_steps, spectral_radius
from cosim.sweep.store import Store


def test_sweep_on_two_workers_draws_maps_with_the_linear_boundary(demo_sweep, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["sweep", str(demo_sweep), "--workers", "2", "--out", str(out), "--quiet"]) == 0
    table = pd.read_parquet(out / "table.parquet")
    assert len(table) == 6 and (table["status"] == "complete").all()
    assert list(table.columns[:3]) == ["run_index", "period_s", "latency_s"]
    # no latency: the loop settles at the set point; 40 ms with a 10 ms controller: it rings
    first = table.set_index(["period_s", "latency_s"])
    assert first.loc[(0.002, 0.0), "stable"] and abs(first.loc[(0.002, 0.0), "final_error_m"]) < 1e-3
    assert not first.loc[(0.01, 0.04), "stable"] and not first.loc[(0.01, 0.04), "success"]
    maps = out / "maps"
    assert {p.name for p in maps.glob("*.png")} == {"map_success.png", "map_final_error_m.png",
                                                     "map_overshoot.png", "map_stable.png"}
    boundary = pd.read_csv(maps / "boundary.csv")
    assert list(boundary["period_s"]) == [0.002, 0.01]
    assert 0.02 < boundary["latency_s"].iloc[1] < 0.04 < boundary["latency_s"].iloc[0] + 0.005
    report = json.loads((maps / "disagreements.json").read_text())
    assert report["points"] == 6 and report["disagreements"] == 0

    for png in maps.glob("*.png"):
        png.unlink()
    assert main(["plot", str(out), "--quiet"]) == 0
    assert len(list(maps.glob("*.png"))) == 4, "cosim plot redraws the maps from the store"


def test_prediction_puts_the_boundary_between_simulated_stable_and_unstable(demo_sweep, tmp_path):
    """At a 2 ms controller period the linear loop loses stability between 40 and 50 ms of latency,
    as the simulated sweep of scenarios/sweep_demo_latency.yaml shows."""
    out = tmp_path / "out"
    assert main(["sweep", str(demo_sweep), "--executor", "serial", "--out", str(out), "--quiet"]) == 0
    with Store(out) as store:
        scenario = store.plan()["scenario"].iloc[0]
    p = _loop_parameters(scenario)
    assert p["period_s"] == 0.002 and p["feedback_steps"] == 0
    assert spectral_radius(p) < 1.0
    steps = max_stable_feedback_steps(p, 100)
    assert 40 <= steps < 50
    assert spectral_radius(p, steps) < 1.0 <= spectral_radius(p, steps + 1)


FACETED = """
group:
  controller:
    key: components.controller
    values:
      PID: {fmu: "builtin:demo_controller", parameters: {setpoint: 0.1}}
      PD: {fmu: "builtin:demo_controller", options: {ki_n_per_m_s: 0.0}, parameters: {setpoint: 0.1}}
"""


def test_controller_swap_as_group_gives_maps_side_by_side(tmp_path):
    from PIL import Image

    from conftest import demo_sweep_text, write

    text = demo_sweep_text(periods="[0.002, 0.005]", latencies="[0.0, 0.03]", extra=FACETED).replace(
        "  postprocess: cosim.demo.metrics:servo_summary\n",
        "  postprocess: cosim.demo.metrics:servo_summary\n  duration_s: 1.5\n")
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path / "faceted.yaml", text)), "--executor", "serial", "--out", str(out),
                 "--quiet"]) == 0
    table = pd.read_parquet(out / "table.parquet")
    assert list(table["controller"]) == ["PID", "PD"] * 4
    with Store(out) as store:
        scenarios = store.plan()["scenario"]
    pd_controller = scenarios.iloc[3]["components"]["controller"]
    assert pd_controller["options"] == {"ki_n_per_m_s": 0.0, "sample_period_s": 0.002}, \
        "the period axis still applies to the swapped-in controller"
    assert pd_controller["period_s"] == 0.002
    # without the integral, the spring leaves the steady-state error k r / (kp + k) = 4.8 mm
    settled = table[(table["latency_s"] == 0.0) & (table["period_s"] == 0.002)].set_index("controller")
    assert abs(settled.loc["PD", "final_error_m"] - 10 * 0.1 / 210) < 2e-4
    assert abs(settled.loc["PID", "final_error_m"]) < abs(settled.loc["PD", "final_error_m"])
    single = Image.open(out / "maps" / "map_success.png").size
    assert single[0] > 1.6 * single[1], "two panels side by side"


def test_disagreements_with_the_prediction_are_listed(tmp_path):
    from conftest import demo_sweep_text, write

    text = demo_sweep_text(periods="[0.002]", latencies="[0.0, 0.04]").replace(
        "cosim.demo.prediction:servo_stability", "pessimist:nothing_is_stable").replace(
        "  options: {period_axis: period_s, latency_axis: latency_s}\n", "").replace(
        "  postprocess: cosim.demo.metrics:servo_summary\n",
        "  postprocess: cosim.demo.metrics:servo_summary\n  duration_s: 1.0\n")
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path / "p.yaml", text)), "--executor", "serial", "--out", str(out),
                 "--quiet"]) == 0
    report = json.loads((out / "maps" / "disagreements.json").read_text())
    assert report["compared"] == "stable" and report["points"] == 2 and report["disagreements"] == 2
    assert [row["latency_s"] for row in report["rows"]] == [0.0, 0.04]
    assert all(row["simulated"] == 1.0 and row["predicted"] is False and row["reason"] == "pessimism"
               for row in report["rows"])
    assert not (out / "maps" / "boundary.csv").exists()


def test_latin_hypercube_sweep_is_drawn_as_scatter_maps(tmp_path, capsys):
    from conftest import DEMO_SERVO, write

    text = f"""
base: {DEMO_SERVO}
set: {{postprocess: "cosim.demo.metrics:servo_summary", duration_s: 0.5}}
design: lhs
samples: 4
axes:
  latency_s: {{key: links.feedback.latency_s, range: [0.0, 0.03], unit: s}}
  kd: {{key: components.controller.parameters.kd, range: [10.0, 40.0]}}
metrics: [overshoot]
"""
    out = tmp_path / "out"
    assert main(["sweep", str(write(tmp_path / "lhs.yaml", text)), "--executor", "serial", "--out", str(out),
                 "--quiet"]) == 0
    assert (out / "maps" / "map_overshoot.png").is_file()
    assert len(pd.read_parquet(out / "table.parquet")) == 4
    assert main(["plot", str(tmp_path)]) == 2
    assert "not a sweep folder" in capsys.readouterr().err
