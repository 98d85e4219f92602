"""What crash isolation costs, and what the input checks cost.

Isolation: one run written to a result folder in this process (``cosim run --in-process``)
against the same run forked into a supervised child (``cosim run``, the default: fork, the
shared beacon, the memory-mapped table, the result moved into place and read back), in
alternating rounds, median ± half IQR, for the demo servo (3 s, cheap FMUs: the fixed cost
shows) and the nominal sit-to-stand (post-processing off).

Checks: hostile scenarios refused by validation (time and Python allocation peak per check),
and the whole ``cosim run`` process on one of them (wall time, peak RSS: the interpreter and
its imports included).
Run: ``python benchmarks/bench_isolation.py [--repeats R]``.
"""

from __future__ import annotations

import argparse
import copy
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import print_table  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("demo_servo", "sts_nominal")


def _median_spread(samples: list[float]) -> tuple[float, float]:
    import statistics

    samples = sorted(samples)
    q = statistics.quantiles(samples, n=4) if len(samples) >= 4 else [samples[0], samples[0], samples[-1]]
    return statistics.median(samples), (q[2] - q[0]) / 2


def isolation(repeats: int) -> list[list]:
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario
    from cosim.supervise import run_supervised

    rows = []
    for name in SCENARIOS:
        path = ROOT / "scenarios" / f"{name}.yaml"
        scenario, base = load_scenario(path, {"postprocess": None})
        work = Path(tempfile.mkdtemp(prefix="bench-isolation-"))
        run_scenario(scenario, base, str(path), work / "warm")  # builds, kernel, imports: not timed
        times = {"in process": [], "supervised": []}
        for i in range(repeats):
            for label in (("in process", "supervised") if i % 2 == 0 else ("supervised", "in process")):
                out = work / f"{label.replace(' ', '-')}-{i}"
                start = time.perf_counter()
                if label == "in process":
                    run_scenario(scenario, base, str(path), out)
                else:
                    run_supervised(scenario, base, str(path), out)
                times[label].append(time.perf_counter() - start)
        shutil.rmtree(work, ignore_errors=True)
        inside, inside_spread = _median_spread(times["in process"])
        supervised, supervised_spread = _median_spread(times["supervised"])
        rows.append([name, f"{inside * 1e3:.0f} ± {inside_spread * 1e3:.0f}",
                     f"{supervised * 1e3:.0f} ± {supervised_spread * 1e3:.0f}",
                     f"{(supervised - inside) * 1e3:+.0f}", f"{supervised / inside - 1:+.1%}"])
    return rows


HOSTILE = {
    "duration_s: 1e7 (186 GiB table)": ("duration_s", 1.0e7),
    "duration_s: 1e308": ("duration_s", 1.0e308),
    "start_s: 1e20 (frozen clock)": ("start_s", 1.0e20),
    "latency_s: 1e9 (14.6 TiB ring)": ("links.feedback.latency_s", 1.0e9),
    "jitter_s: 1e9": ("links.feedback.jitter_s", 1.0e9),
}


def checks(repeats: int) -> list[list]:
    from cosim.errors import ScenarioError
    from cosim.scenario import apply_overrides, load_raw, validate

    raw = load_raw(ROOT / "scenarios" / "demo_servo.yaml")
    rows = []
    for label, (key, value) in HOSTILE.items():
        data = apply_overrides(raw, {key: value}, "demo_servo.yaml")
        samples, peak = [], 0
        for _ in range(repeats):
            copied = copy.deepcopy(data)
            tracemalloc.start()
            start = time.perf_counter()
            try:
                validate(copied, "demo_servo.yaml")
                refused = False
            except ScenarioError:
                refused = True
            samples.append(time.perf_counter() - start)
            peak = max(peak, tracemalloc.get_traced_memory()[1])
            tracemalloc.stop()
        median, spread = _median_spread(samples)
        rows.append([label, "yes" if refused else "NO", f"{median * 1e3:.2f} ± {spread * 1e3:.2f}", f"{peak / 1024:.0f}"])
    return rows


def whole_process() -> list:
    """``cosim run`` on a duration of 1e7 s as a process: wall time and peak resident memory."""
    scenario = Path(tempfile.mkdtemp(prefix="bench-hostile-")) / "huge.yaml"
    scenario.write_text((ROOT / "scenarios" / "demo_servo.yaml").read_text().replace("duration_s: 3.0", "duration_s: 1.0e+7"))
    # measured by a fresh parent of its own: RUSAGE_CHILDREN of this process holds the runs above
    probe = ("import resource, subprocess, sys, time; start = time.perf_counter(); "
             "code = subprocess.run(sys.argv[1:], capture_output=True).returncode; "
             "print(code, time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")
    command = [sys.executable, "-m", "cosim.cli", "run", str(scenario), "--out", str(scenario.parent / "out")]
    code, wall, rss_kb = subprocess.run([sys.executable, "-c", probe, *command], capture_output=True, text=True,
                                        check=True).stdout.split()
    baseline = subprocess.run([sys.executable, "-c", probe, sys.executable, "-c", "import cosim.cli, cosim.run"],
                              capture_output=True, text=True, check=True).stdout.split()
    shutil.rmtree(scenario.parent, ignore_errors=True)
    return ["cosim run, duration_s: 1e7", f"exit {code}", f"{float(wall):.2f} s", f"{int(rss_kb) / 1024:.0f} MB",
            f"{int(baseline[2]) / 1024:.0f} MB"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    results = ROOT / "benchmarks" / "results"
    rows = isolation(args.repeats)
    print_table("a run to its result folder: in process vs supervised child (ms, median ± half IQR)",
                ["scenario", "in process", "supervised", "cost", "relative"], rows, results / "isolation.json")
    print_table("hostile inputs refused by validation (ms per check, peak Python allocation)",
                ["input", "refused", "time (ms)", "peak (KiB)"], checks(max(args.repeats, 20)), results / "input_checks.json")
    print_table("the whole process on a hostile input (interpreter and imports included)",
                ["command", "result", "wall", "peak RSS", "RSS of the imports alone"], [whole_process()],
                results / "input_process.json")


if __name__ == "__main__":
    main()
