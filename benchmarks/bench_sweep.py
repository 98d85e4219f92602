"""Sweep throughput and worker memory: runs per minute on 1 and 2 workers, RSS over a long sweep.

The sweep is the demo servo (scenarios/demo_servo.yaml under the demo metrics hook) over a
grid of controller period × feedback latency × set point, each run a few seconds of simulated
time, executed on the embedded Dask cluster and committed to a store in a temporary folder,
exactly as ``cosim sweep`` does. Rates count the execution phase only (the cluster's start-up
and the workers' first imports are reported apart); parallel efficiency is ``rate(2) / (2 rate(1))``. Memory: the resident
set size of every worker process, sampled every ``--sample-every`` runs of the long sweep.

Run: ``python benchmarks/bench_sweep.py [--runs 100] [--long-runs 300] [--duration 3]``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import print_table  # noqa: E402

from cosim.sweep.design import plan_runs
from cosim.sweep.executors import DaskExecutor
from cosim.sweep.resolve import make_tasks
from cosim.sweep.spec import load_sweep
from cosim.sweep.store import Store

ROOT = Path(__file__).resolve().parents[1]


def sweep_file(folder: Path, runs: int, duration_s: float) -> Path:
    """A demo servo sweep of about ``runs`` distinct runs (5 periods × 4 latencies × set points)."""
    setpoints = [round(0.05 + 0.01 * i, 4) for i in range(max(1, -(-runs // 20)))]
    path = folder / f"bench_{runs}.yaml"
    path.write_text(f"""
base: {ROOT / 'scenarios' / 'demo_servo.yaml'}
set: {{postprocess: "cosim.demo.metrics:servo_summary", duration_s: {duration_s}}}
timeout_s: 120
axes:
  period_s:
    key: [components.controller.period_s, components.controller.options.sample_period_s]
    values: [0.001, 0.002, 0.005, 0.01, 0.02]
  latency_s: {{key: links.feedback.latency_s, values: [0.0, 0.01, 0.02, 0.03]}}
  setpoint: {{key: components.controller.parameters.setpoint, values: {setpoints}}}
metrics: [final_error_m, stable]
""")
    return path


def worker_rss_mb(executor: DaskExecutor) -> list[float]:
    """Resident set size of each worker process (MB)."""

    def rss() -> float:
        import psutil

        return psutil.Process().memory_info().rss / 2**20

    return sorted(executor.client.run(rss).values())


def worker_cpu_s(executor: DaskExecutor) -> float:
    """CPU time (user + system) used so far by all worker processes together (s)."""

    def cpu() -> float:
        import psutil

        times = psutil.Process().cpu_times()
        return times.user + times.system

    return sum(executor.client.run(cpu).values())


def warm_up() -> None:
    """Import what a run imports (about 2 s per fresh process), before the clock starts."""
    import importlib

    for module in ("cosim.run", "cosim.sweep.task", "fmpy", "pyarrow.parquet", "cosim.demo.metrics"):
        importlib.import_module(module)


def execute(path: Path, workers: int, store_dir: Path, sample_every: int | None = None):
    """Run the sweep at ``path`` on ``workers`` workers; returns timings and RSS samples."""
    spec, base, base_file = load_sweep(path)
    plans = plan_runs(spec)
    _, tasks = make_tasks(spec, base, base_file, plans)
    started = time.perf_counter()
    samples = []
    with DaskExecutor(workers=workers) as executor, Store(store_dir) as store:
        executor.client.run(warm_up)  # workers persist: the steady rate is the one that matters
        ready = time.perf_counter()
        done = 0
        cpu_before, driver_before = worker_cpu_s(executor), time.process_time()
        run_started = time.perf_counter()
        for outcome in executor.execute(tasks):
            store.commit(outcome)
            done += 1
            if sample_every and (done == 1 or done % sample_every == 0):
                samples.append((done, worker_rss_mb(executor)))
        run_s = time.perf_counter() - run_started
        workers_cpu = worker_cpu_s(executor) - cpu_before
        driver_cpu = time.process_time() - driver_before
    return {"runs": len(tasks), "startup_s": ready - started, "run_s": run_s, "rss": samples,
            "worker_cpu_s": workers_cpu, "driver_cpu_s": driver_cpu}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100, help="runs of the throughput sweeps")
    parser.add_argument("--long-runs", type=int, default=300, help="runs of the memory sweep")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds per run")
    parser.add_argument("--sample-every", type=int, default=50, help="runs between RSS samples")
    parser.add_argument("--out", type=Path, help="write the tables as JSON here")
    args = parser.parse_args()

    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        tmp = Path(tmp)
        path = sweep_file(tmp, args.runs, args.duration)
        load_sweep(path)  # builds every FMU once, outside the timings
        results = {n: execute(path, n, tmp / f"store{n}") for n in (1, 2)}
        rate = {n: 60 * r["runs"] / r["run_s"] for n, r in results.items()}
        rows = [[n, results[n]["runs"], f"{results[n]['startup_s']:.1f}", f"{results[n]['run_s']:.1f}",
                 f"{rate[n]:.0f}", f"{rate[n] / (n * rate[1]):.2f}",
                 f"{results[n]['worker_cpu_s'] / (n * results[n]['run_s']):.2f}",
                 f"{1e3 * results[n]['driver_cpu_s'] / results[n]['runs']:.1f}"] for n in (1, 2)]
        # a worker busy less than 1.0 of the time waited: for the driver, or for a core
        # taken by another process on a shared machine
        print_table(f"sweep throughput (demo servo, {args.duration:g} s simulated per run)",
                    ["workers", "runs", "cluster start + imports s", "execution s", "runs/min", "efficiency",
                     "worker CPU / wall", "driver CPU ms/run"], rows,
                    args.out / "sweep_throughput.json" if args.out else None)

        long_path = sweep_file(tmp, args.long_runs, args.duration)
        load_sweep(long_path)
        long = execute(long_path, 2, tmp / "store_long", args.sample_every)
        rows = [[done, *[f"{mb:.0f}" for mb in rss]] for done, rss in long["rss"]]
        first, last = long["rss"][0][1], long["rss"][-1][1]
        growth = max(b - a for a, b in zip(first, last))
        print_table(f"worker memory over a {long['runs']}-run sweep on 2 workers "
                    f"({60 * long['runs'] / long['run_s']:.0f} runs/min); largest growth {growth:.0f} MB",
                    ["runs done", "worker 1 RSS MB", "worker 2 RSS MB"], rows,
                    args.out / "sweep_memory.json" if args.out else None)


if __name__ == "__main__":
    main()
