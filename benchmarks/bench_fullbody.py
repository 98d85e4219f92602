"""Cost of the full-body analysis of a 10 s recording: calibration, 36-DOF IK, dynamics, files.

Run ``python benchmarks/bench_fullbody.py`` (``--repeats`` to change the effort). The
recording is the OpenCap rise (``STS1.trc``, 8.6 s, 51 markers, 100 Hz) extended to 10 s by
playing its last 1.4 s backwards (continuous positions, no jump), so that the table is for the
10 s the project's goal names. Each stage is timed on its own; the 3-R analysis that gives the
sagittal frame and the rises is timed too, for the total of ``cosim analyze --model both``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.common import print_table  # noqa: E402
from components.body.analysis import analyze_markers, read_markers  # noqa: E402
from components.body.analysis.markers import MarkerData  # noqa: E402
from components.body.analysis.output import write_analysis  # noqa: E402
from components.fullbody.dynamics import motion_quantities  # noqa: E402
from components.fullbody.markermap import load_full_body_map  # noqa: E402
from components.fullbody.output import write_full_body  # noqa: E402
from components.fullbody.analysis import FullBodyAnalysis  # noqa: E402
from components.fullbody.reconstruction import calibrate, reconstruct  # noqa: E402

HERE = Path(__file__).resolve().parent
DATA = Path(os.environ.get("STS_OPENCAP_DIR", HERE.parents[1] / "shared" / "data" / "opencap-sts"))
MASS_KG = 78.2
DURATION_S = 10.0


def ten_seconds(markers: MarkerData) -> MarkerData:
    """The recording extended to ``DURATION_S`` by its end played backwards."""
    n = int(round(DURATION_S * markers.rate_hz))
    extra = n - markers.n_frames
    positions = np.concatenate([markers.positions_m, markers.positions_m[-2:-extra - 2:-1]])
    return MarkerData(markers.source, markers.names, positions, markers.rate_hz, markers.vertical_axis,
                      np.arange(n) / markers.rate_hz)


def run_once(markers: MarkerData) -> dict[str, float]:
    times = {}
    t = time.perf_counter()
    three = analyze_markers(markers, MASS_KG)
    times["3-R analysis (frame, rises)"] = time.perf_counter() - t
    t = time.perf_counter()
    model, measured = calibrate(markers, load_full_body_map(), MASS_KG)
    times["full body: scales, calibration pass"] = time.perf_counter() - t
    t = time.perf_counter()
    rec = reconstruct(model, measured)
    times["full body: IK, every frame"] = time.perf_counter() - t
    t = time.perf_counter()
    motion = motion_quantities(model, markers.time_s, rec.q, markers.rate_hz, three.frame)
    times["full body: filter, dynamics"] = time.perf_counter() - t
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        write_analysis(three, folder)
        write_full_body(three, FullBodyAnalysis(model, load_full_body_map(), rec, motion), folder)
    times["files and figures (both models)"] = time.perf_counter() - t
    times["total"] = sum(times.values())
    times["_residual_mm"] = 1e3 * rec.overall_rms_m
    times["_evaluations"] = float(rec.iterations.mean())
    return times


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, default=HERE / "results" / "fullbody_analysis.json")
    args, _ = parser.parse_known_args()  # run_all hands every script the same arguments
    if not (DATA / "STS1.trc").is_file():
        print(f"OpenCap recording not found in {DATA} (set STS_OPENCAP_DIR)")
        return 1
    markers = ten_seconds(read_markers(DATA / "STS1.trc"))
    runs = [run_once(markers) for _ in range(args.repeats)]
    stages = [k for k in runs[0] if not k.startswith("_")]
    rows = [[stage, f"{np.median([r[stage] for r in runs]):.2f}", f"{min(r[stage] for r in runs):.2f}",
             f"{max(r[stage] for r in runs):.2f}"] for stage in stages]
    load = os.getloadavg()[0]
    print_table(f"Full-body analysis of a {DURATION_S:.0f} s recording ({markers.n_frames} frames, 51 markers, 42 DOF), "
                f"s over {args.repeats} runs; load average {load:.1f}; IK {runs[0]['_evaluations']:.1f} model "
                f"evaluations per frame, marker residual {runs[0]['_residual_mm']:.1f} mm RMS",
                ["stage", "median", "min", "max"], rows, args.json,
                {"load_average": load, "frames": markers.n_frames, "duration_s": DURATION_S,
                 "total_median_s": float(np.median([r["total"] for r in runs]))})
    return 0


if __name__ == "__main__":
    sys.exit(main())
