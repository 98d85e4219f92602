"""The QP controller's defaults on a population: stand rate and human-range metrics per subject.

Draws the subjects and chairs of ``scenarios/sweep_population.yaml`` (its Latin hypercube, with
another ``--seed`` and ``--samples`` if given), runs each with the QP controller and reports
outcome and the issue-14 human ranges, computed by the sweep's own metric expressions. By
default the controller runs in-process (its CasADi step, the function the FMU is generated from,
wrapped as a native component: no FMU build per subject); ``--fmu`` uses the built FMUs as
``cosim sweep`` does. A measurement of the defaults, not a test: it asserts nothing.

    python benchmarks/population_qp.py --seed 3 --samples 40 [--workers 2] [--set name=value ...]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from components.sts.population import RANGES, plans, run_subject  # noqa: E402


def run_one(args) -> dict:
    *positional, sweep = args
    return run_subject(*positional, sweep=sweep)


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.2f}"
    return str(value)


def report(rows: list[dict]) -> None:
    stood = [r for r in rows if r.get("outcome") == "stood"]
    human = [r for r in stood if r.get("human_like")]
    print(f"stood {len(stood)}/{len(rows)}; every metric in range {len(human)}/{len(stood)}")
    print("outcomes:", dict(Counter(r.get("outcome") for r in rows)))
    for name in RANGES:
        out = [r for r in stood if not r.get(name)]
        print(f"  out of {name}: {len(out)}")
    for key in ("rise_time_s", "seat_off_fraction", "peak_feet_vertical_force_bw", "peak_hip_extensor_torque_nm_per_kg",
                "peak_knee_extensor_torque_nm_per_kg", "peak_trunk_flexion_deg", "knee_peak_from_seat_off_s"):
        values = np.array([r[key] for r in stood if isinstance(r.get(key), (int, float)) and r[key] is not None], float)
        if len(values):
            lo, med, hi = np.percentile(values, [5, 50, 95])
            print(f"  {key}: median {med:.3g} (5-95 % {lo:.3g} to {hi:.3g})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=14)
    parser.add_argument("--samples", type=int, default=100)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--count", type=int, default=None, help="at most this many subjects (<= 100)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--fmu", action="store_true", help="the built FMUs instead of the in-process step")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a controller parameter for every run")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--sweep", default=str(ROOT / "scenarios" / "sweep_population.yaml"),
                        help="another sweep file with a QP group value (e.g. scenarios/sweep_seat_height.yaml)")
    parser.add_argument("--slopes", action="store_true", help="also the seat-height slopes (components.sts.adaptation)")
    args = parser.parse_args()
    options = {k: float(v) for k, v in (item.split("=", 1) for item in args.set)}
    overrides = {} if args.duration is None else {"duration_s": args.duration}
    count = min(args.count or args.samples, 100, args.samples - args.first)
    sweep = Path(args.sweep).resolve()
    if args.count is None:
        count = min(count, len(plans(args.seed, args.samples, sweep)[3]) - args.first)
    jobs = [(args.seed, args.samples, i, overrides, args.fmu, options, sweep)
            for i in range(args.first, args.first + count)]
    started = time.time()
    if args.workers > 1:
        from multiprocessing import get_context

        with get_context("fork").Pool(args.workers) as pool:
            rows = list(pool.imap(run_one, jobs))
    else:
        rows = [run_one(job) for job in jobs]
    columns = ("index", "height_m", "bmi", "seat_knee_fraction", "ankle_behind_knee_m", "outcome", "rise_time_s",
               "seat_off_fraction", "peak_feet_vertical_force_bw", "peak_hip_extensor_torque_nm_per_kg",
               "peak_knee_extensor_torque_nm_per_kg", "peak_trunk_flexion_deg", "knee_peak_from_seat_off_s", "human_like")
    print(" ".join(c[:10] for c in columns))
    for r in rows:
        print(" ".join(_fmt(r.get(c)) for c in columns), "" if r.get("outcome") == "stood" else (r.get("why") or ""))
    report(rows)
    if args.slopes:
        import pandas as pd

        from components.sts.adaptation import slopes

        table = pd.DataFrame(rows)
        covariates = [c for c in ("height_m", "bmi", "ankle_behind_knee_m") if c in table and table[c].nunique() > 1]
        print(slopes(table.assign(controller="QP"), covariates).to_string(index=False))
    print(f"seed {args.seed}, {len(rows)} runs, {time.time() - started:.0f} s wall, load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
