"""Cost of the QP controller's latency compensation (state predictor) per sample.

Run ``python benchmarks/bench_predictor.py`` (one to two minutes).

The nominal scenario with 40 ms of feedback latency at 1 kHz, profiled through the master
(the compiled kernel times each component's communication steps): µs spent in the controller
FMU per 1 ms sample, for the plain QP, the QP built with a predictor but told 0 (off), and told
40 ms with a history for 0.1 s and for 0.2 s. The prediction always integrates the whole
history (commands beyond the estimate last 0 s), so its cost follows
``max_latency_compensation_s``, not the estimate. Each configuration runs once to warm up
(build, caches) and is timed on the next ``REPEATS`` runs (median).
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.common import print_table  # noqa: E402

REPEATS = 3
CONFIGURATIONS = {
    "plain QP": {},
    "predictor, history 0.1 s, off": {"components.controller.options.max_latency_compensation_s": 0.1},
    "predictor, history 0.1 s, 40 ms": {"components.controller.options.max_latency_compensation_s": 0.1,
                                        "components.controller.parameters.latency_compensation_s": 0.04},
    "predictor, history 0.2 s, 40 ms": {"components.controller.options.max_latency_compensation_s": 0.2,
                                        "components.controller.parameters.latency_compensation_s": 0.04},
}


def controller_us_per_sample(overrides: dict) -> list[float]:
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario

    scenario, base = load_scenario(ROOT / "scenarios" / "sts_nominal.yaml",
                                   {"postprocess": None, "links.feedback.latency_s": 0.04, **overrides})
    samples = round(scenario.duration_s / scenario.period_of("controller"))
    run_scenario(scenario, base, "bench")  # warm: build and load
    return [1e6 * run_scenario(scenario, base, "bench", profile=True).info["component_s"]["controller"] / samples
            for _ in range(REPEATS)]


def main() -> None:
    rows = []
    for label, overrides in CONFIGURATIONS.items():
        times = controller_us_per_sample(overrides)
        rows.append([label, f"{statistics.median(times):.1f}", f"{min(times):.1f}-{max(times):.1f}"])
    print_table("QP controller per 1 ms sample, nominal scenario, 40 ms feedback latency",
                ["controller", "µs per sample (median)", "range"], rows,
                ROOT / "results" / "benchmarks" / "bench_predictor.json")


if __name__ == "__main__":
    main()
