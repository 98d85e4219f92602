"""Serial, local-cluster and Dask-scheduler executions give the same results, bit for bit."""

from __future__ import annotations

import pandas as pd

from cosim.sweep import run_sweep
from cosim.sweep.store import Store

from conftest import demo_sweep_text, write

# noise and losses on the feedback link: the derived seeds must reach every run
NOISY = demo_sweep_text(periods="[0.002, 0.005]", latencies="[0.01]", extra="""
replicates: 2
""").replace("  postprocess: cosim.demo.metrics:servo_summary\n",
             "  postprocess: cosim.demo.metrics:servo_summary\n"
             "  links.feedback.noise_std: 0.0005\n  links.feedback.loss_probability: 0.2\n"
             "  duration_s: 1.0\n")

COMPARED = ["run_index", "period_s", "latency_s", "replicate", "seed", "final_error_m", "overshoot",
            "stable", "success", "status", "key"]


def _results(folder):
    with Store(folder) as store:
        table = store.table()
        frames = {key: store.frame(key) for key in table["key"]}
    return table, frames


def test_serial_local_and_dask_results_are_identical(tmp_path, dask_scheduler):
    sweep = write(tmp_path / "noisy.yaml", NOISY)
    reports = {
        "serial": run_sweep(sweep, tmp_path / "serial", executor="serial"),
        "local": run_sweep(sweep, tmp_path / "local", executor="local", workers=2),
        "dask": run_sweep(sweep, tmp_path / "dask", executor="dask", scheduler=dask_scheduler),
    }
    assert all(r.complete == 4 and r.failed == 0 for r in reports.values())
    assert reports["local"].workers == reports["dask"].workers == 2
    from distributed import Client

    with Client(dask_scheduler) as client:
        assert client.run_on_scheduler(lambda dask_scheduler: dask_scheduler.allowed_failures) == 3, \
            "a shared scheduler gets its retry setting back"
    table, frames = _results(tmp_path / "serial")
    assert table["seed"].nunique() == 4, "each replicate of each point has its own seed"
    assert table.groupby("period_s")["final_error_m"].nunique().eq(2).all(), "noise differs between replicates"
    for name in ("local", "dask"):
        other_table, other_frames = _results(tmp_path / name)
        pd.testing.assert_frame_equal(table[COMPARED], other_table[COMPARED], check_exact=True)
        for key, frame in frames.items():
            pd.testing.assert_frame_equal(frame, other_frames[key], check_exact=True)
            assert (tmp_path / "serial" / "runs" / key / "results.parquet").read_bytes() == \
                   (tmp_path / name / "runs" / key / "results.parquet").read_bytes()
