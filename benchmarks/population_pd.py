"""The PD baseline's defaults on a population: outcome, validity and human-range metrics per subject.

Draws the subjects and chairs of ``scenarios/sweep_population.yaml`` (its Latin hypercube, with
another ``--seed`` and ``--samples``), runs the sweep's PD run of each in this process (FMUs
built and loaded as ``cosim sweep`` does) and prints one row per subject and the counts. A
measurement of the defaults, not a test: it asserts nothing. At most 100 subjects a call.

    python benchmarks/population_pd.py --seed 2026 --samples 40
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "sts"))
from pd_population import pd_runs, run_summary  # noqa: E402

AXES = ("height_m", "bmi", "seat_knee_fraction", "ankle_behind_knee_m")
METRICS = ("rise_time_s", "seat_off_fraction", "peak_trunk_flexion_deg", "peak_knee_extensor_torque_nm_per_kg",
           "peak_hip_extensor_torque_nm_per_kg", "peak_feet_vertical_force_bw", "time_to_stand_s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--samples", type=int, default=40)
    args = parser.parse_args()
    runs = pd_runs(min(args.samples, 100), args.seed)
    outcomes = Counter()
    print("  ".join(AXES + ("outcome",) + METRICS + ("wall_s", "invalid_because")))
    for point, scenario, base_file in runs:
        started = time.time()
        summary = run_summary(scenario, base_file)
        value = {name: item["value"] for name, item in summary.items()}
        outcomes[value["outcome"]] += 1
        cells = [f"{point[a]:.3f}" for a in AXES] + [value["outcome"]]
        cells += ["-" if value.get(m) is None else f"{value[m]:.3g}" for m in METRICS]
        print("  ".join(cells + [f"{time.time() - started:.0f}", value["invalid_because"] or ""]), flush=True)
    print(f"seed {args.seed}: {outcomes['stood']}/{len(runs)} stood with every validity check clean; {dict(outcomes)}")


if __name__ == "__main__":
    main()
