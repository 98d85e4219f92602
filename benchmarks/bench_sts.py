"""Sit-to-stand wall time: start-up and stepping separately, real-time factors, master share.

For the nominal scenario (native Exudyn body), the same with the body as its FMU, and the PD
baseline: stepping time (median of repeats), real-time factor, and with per-component timing
the share of wall time spent inside the components versus in the master. Start-up: importing
the stack (fresh interpreter) and building the FMUs with a cold and a warm cache.
Run: ``python benchmarks/bench_sts.py [--repeats R]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import print_table, repeat  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("sts_nominal", "sts_body_fmu", "sts_pd")


def stepping(name: str, profile: bool = False) -> dict:
    from cosim.run import run_scenario
    from cosim.scenario import load_scenario

    scenario, base = load_scenario(ROOT / "scenarios" / f"{name}.yaml", {"postprocess": None})
    result = run_scenario(scenario, base, name, profile=profile)
    return result.info


def import_time() -> float:
    code = "import time; t=time.perf_counter(); import cosim.run, components.body.component, components.sts.report; print(time.perf_counter()-t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return float(out.stdout.strip())


def build_time(cold: bool) -> float:
    env = dict(os.environ)
    if cold:
        env["STS_COSIM_FMU_DIR"] = tempfile.mkdtemp(prefix="bench-cold-")
    code = ("import time; from cosim.components import builtin_fmu; t=time.perf_counter(); "
            "[builtin_fmu(n) for n in ('qp_controller', 'pd_controller', 'forceplate')]; print(time.perf_counter()-t)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT, env=env)
    return float(out.stdout.strip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=ROOT / "benchmarks" / "results" / "sts.json")
    args = parser.parse_args()
    rows = []
    for name in SCENARIOS:
        stepping(name)  # warm: FMUs built and cached, libraries loaded
        median, spread = repeat(lambda: stepping(name)["stepping_s"], args.repeats)
        info = stepping(name, profile=True)
        duration = info["scenario"]["duration_s"]
        inside = sum(info["component_s"].values())
        shares = ", ".join(f"{k} {v / info['stepping_s']:.0%}" for k, v in info["component_s"].items())
        rows.append([name, f"{median:.2f} ± {spread:.2f}", f"{duration / median:.1f}",
                     f"{1e6 * median / round(duration / 1e-3):.0f}", f"{1 - inside / info['stepping_s']:.0%}", shares])
    print_table(f"sit-to-stand stepping (median ± half IQR of {args.repeats} runs, start-up excluded)",
                ["scenario", "stepping s", "real-time factor", "µs per 1 ms step", "master share", "inside components"],
                rows, args.json.with_name("sts_stepping.json"))
    startup = [
        ["import cosim + body + report (fresh interpreter)", f"{import_time():.2f}"],
        ["build QP, PD and plate FMUs, cold cache", f"{build_time(cold=True):.2f}"],
        ["build QP, PD and plate FMUs, warm cache", f"{build_time(cold=False):.3f}"],
    ]
    print_table("sit-to-stand start-up (s)", ["what", "s"], startup, args.json.with_name("sts_startup.json"))


if __name__ == "__main__":
    main()
