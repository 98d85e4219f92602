"""The recorded OpenCap rise against a simulated rise of a subject of the same mass and height.

The simulated subject is the nominal scenario with the recording's mass (78.2 kg) and the
model height of the recording's measured segments (1.98 m), on the nominal chair and feet:
the default law does not rise from the recorded chair and feet placement (the QP keeps the
subject seated there). Both rises are normalised from movement onset to standing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from components.body.analysis import analyze_recording
from components.body.analysis.compare import (RiseTrace, complete_rises, compare_rises, trace_from_analysis,
                                              trace_from_table, write_comparison)
from components.body.analysis.summary import summarize
from cosim.run import run_scenario
from cosim.scenario import load_scenario

MASS_KG = 78.2
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture(scope="module")
def analysis(opencap_dir):
    return analyze_recording(opencap_dir / "STS1.trc", MASS_KG)


@pytest.fixture(scope="module")
def simulated(analysis, tmp_path_factory):
    height = round(analysis.params.height_m, 2)
    scenario, base = load_scenario(SCENARIOS / "sts_nominal.yaml", {"values.mass_kg": MASS_KG, "values.height_m": height})
    out = tmp_path_factory.mktemp("sim") / "run"
    run_scenario(scenario, base, "sts_nominal", out)
    return out / "results.parquet"


def test_the_rise_cut_by_the_start_is_marked_and_left_out_of_the_statistics(analysis):
    summary = summarize(analysis)
    first = summary["rises"][0]
    assert first["complete"] is False
    assert first["rise_time_s"]["value"] is None and first["seat_off_fraction"]["value"] is None
    stats = summary["rise_statistics"]
    assert stats["rises_complete"] == 4 and stats["rises_cut_by_the_record"] == 1
    complete = [r["rise_time_s"]["value"] for r in summary["rises"] if r["complete"]]
    assert stats["rise_time_s"]["mean"] == pytest.approx(np.mean(complete))


def test_dynamic_seat_off_waits_for_the_zmp_to_enter_the_foot(analysis):
    """Without a chair force, the seat is off once the feet alone can carry the motion's
    wrench: from seat-off on, the ZMP stays in the foot for at least 0.1 s."""
    t = analysis.markers.time_s
    p = analysis.params
    wrench = analysis.motion.wrench
    for rise in analysis.rises:
        assert rise.seat_off_source == "zmp"
        k = int(np.argmin(np.abs(t - rise.seat_off_s)))
        zmp = wrench[k:k + 10, 2] / wrench[k:k + 10, 1]
        assert np.all((zmp >= p.heel_x_m) & (zmp <= p.toe_x_m))
        before = wrench[k - 1, 2] / wrench[k - 1, 1]
        assert not p.heel_x_m <= before <= p.toe_x_m


def test_a_rise_compared_with_itself_and_with_a_slower_copy():
    """r = 1 and no difference for the same rise; a copy played at half speed (same shape,
    twice as long) is the same once normalised; a different shape lowers r."""
    t = np.linspace(-1.0, 2.0, 301)
    s = np.clip((t + 0.5) / 1.5, 0, 1)
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    q = np.column_stack([-0.3 * np.sin(np.pi * shape), 1.9 * (1 - shape), -1.6 * (1 - shape) - 0.5 * np.sin(np.pi * shape)])
    com = 0.7 + 0.35 * shape
    trace = RiseTrace("a", t, q, None, None, com)
    same = compare_rises(trace, trace)
    assert all(j["r"] == pytest.approx(1.0) and j["rms_deg"] == pytest.approx(0.0, abs=1e-9) for j in same["joints"].values())
    slow = RiseTrace("slow", 2 * t, q, None, None, com)
    assert compare_rises(trace, slow)["joints"]["knee"]["r"] == pytest.approx(1.0, abs=1e-3)
    other = RiseTrace("other", t, np.column_stack([q[:, 0], q[:, 1] ** 3 / 4, q[:, 2]]), None, None, com)
    assert compare_rises(trace, other)["joints"]["knee"]["rms_deg"] > 5.0


def test_simulated_rise_against_the_recording(analysis, simulated, tmp_path):
    recorded = complete_rises(analysis)
    sim = trace_from_table(simulated)
    assert sim.events.complete
    found = [compare_rises(r, sim) for r in recorded]
    for f in found:
        j = f["joints"]
        print(f"{f['reference']}: r knee {j['knee']['r']:.3f}, hip {j['hip']['r']:.3f}, ankle {j['ankle']['r']:.3f}; "
              f"RMS knee {j['knee']['rms_deg']:.1f}, hip {j['hip']['rms_deg']:.1f}, ankle {j['ankle']['rms_deg']:.1f} deg; "
              f"seat-off {f['reference_timing']['seat_off_fraction']:.2f} vs {f['other_timing']['seat_off_fraction']:.2f}; "
              f"peak trunk flexion {f['reference_timing']['peak_trunk_flexion_deg']:.1f} deg at "
              f"{f['reference_timing']['peak_trunk_flexion_from_seat_off']:+.3f} vs "
              f"{f['other_timing']['peak_trunk_flexion_deg']:.1f} deg at {f['other_timing']['peak_trunk_flexion_from_seat_off']:+.3f}")
    # The knee and the hip follow the recorded curves (hip r 0.96-0.98 since the default law
    # extends the trunk from seat-off; 0.87-0.91 when it kept flexing).
    assert min(f["joints"]["knee"]["r"] for f in found) >= 0.9
    assert min(f["joints"]["hip"]["r"] for f in found) >= 0.9
    # Peak trunk flexion: the simulated subject, started with the feet 23 cm behind the knees
    # (sts_nominal), leans 14-22 deg less than the recorded one, who starts the rise already
    # leaning (the default law's seated drive stops once the extrapolated CoM is over the feet);
    # before it leaned ~11 deg more.
    assert max(abs(f["peak_trunk_flexion_difference_deg"]) for f in found) < 25.0
    written, lines = write_comparison(analysis, [simulated], tmp_path)
    assert {"compare", "compare_normalised", "compare_json"} <= set(written)
    assert lines and "r knee" in lines[0]
    assert trace_from_analysis(analysis).label == recorded[0].label
