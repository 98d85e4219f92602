"""A simulated rise seen through markers: the analysis finds the chair release and the wrench.

The PD scenario's body is sampled at 100 Hz, its landmarks become noisy markers, and the
analysis must give back what the simulation knows: the seat-off time of the chair contact and
the ground + chair wrench (zero-phase filtered like the motion), while the simulated plate,
which filters causally, is found late by its filter's delay.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from synthetic_recording import RATE_HZ

from components.body.analysis import analyze_recording, write_trc
from components.body.analysis.summary import plate_agreement
from components.body.analysis.synthetic import synthetic_markers
from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody
from components.forceplate.offline import zero_phase_lowpass
from cosim.cli import main

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "sts_pd.yaml"
MASS_KG, HEIGHT_M = 92.0, 1.93  # the scenario's subject


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    if not SCENARIO.is_file():
        pytest.skip(f"{SCENARIO} not found")
    folder = tmp_path_factory.mktemp("sts_pd")
    code = main(["run", str(SCENARIO), "--out", str(folder / "run"), "--quiet", "--set", "record.period_s=0.01",
                 "--set", "postprocess=null"])
    assert code == 0
    frame = pd.read_parquet(folder / "run" / "results.parquet")
    body = SymbolicBody(BodyParameters.from_subject(MASS_KG, HEIGHT_M))
    q = frame[["body.q_ankle", "body.q_knee", "body.q_hip"]].to_numpy()
    names, positions = synthetic_markers(body, q, noise_m=0.002, seed=5)
    trc = write_trc(folder / "sim.trc", names, positions, RATE_HZ)
    plate = folder / "plate.csv"
    pd.DataFrame({"time": frame["time"], "plate.force_x": frame["plate.force_x"], "plate.force_y": frame["plate.force_y"],
                  "plate.moment_z_ankle": frame["plate.moment_z_ankle"], "chair_force_y": frame["body.chair_fy"]}
                 ).to_csv(plate, index=False)
    return frame, q, trc, plate


@pytest.mark.slow
def test_seat_off_and_wrench_of_a_simulated_rise(simulated):
    frame, q, trc, plate = simulated
    body = SymbolicBody(BodyParameters.from_subject(MASS_KG, HEIGHT_M))
    t = frame["time"].to_numpy()
    released = t[np.argmax(frame["body.chair_contact"].to_numpy() < 0.5)]
    kinematic = analyze_recording(trc, MASS_KG)
    with_chair = analyze_recording(trc, MASS_KG, forces=plate)
    (rise,), (rise_chair,) = kinematic.rises, with_chair.rises
    print(f"seat-off: simulated {released:.2f} s, from the hip {rise.seat_off_s:.2f} s, "
          f"from the chair force {rise_chair.seat_off_s:.2f} s")
    assert abs(rise_chair.seat_off_s - released) <= 3.5 / RATE_HZ  # three samples of a threshold on a fading force
    # From markers alone, seat-off is when the hip starts rising (10 % of its peak upward
    # speed): never before the chair releases, and found where the simulated hip crosses it.
    hip_y = np.array([body.position("hip", qk)[1] for qk in q])
    hip_vy = np.gradient(hip_y, t)
    after = t >= released
    crossing = t[after][np.argmax(hip_vy[after] > 0.1 * hip_vy.max())]
    assert rise.seat_off_s >= released - 0.02
    assert abs(rise.seat_off_s - crossing) < 0.05

    assert np.degrees(np.sqrt(np.mean((kinematic.motion.q - q) ** 2, axis=0))).max() < 1.0
    contact = (frame[["body.ground_fx", "body.ground_fy", "body.ground_mz"]].to_numpy()
               + frame[["body.chair_fx", "body.chair_fy", "body.chair_mz"]].to_numpy())
    weight = MASS_KG * 9.81
    error = kinematic.motion.wrench - zero_phase_lowpass(contact, RATE_HZ)
    rms_bw = 100 * np.sqrt(np.mean(error[:, :2] ** 2, axis=0)) / weight
    print(f"wrench vs simulated ground + chair (filtered): R_x {rms_bw[0]:.2f} %BW, R_y {rms_bw[1]:.2f} %BW RMS, "
          f"M^O {np.sqrt(np.mean(error[:, 2] ** 2)):.1f} N.m RMS")
    assert np.all(rms_bw < 2.0)

    agreement = plate_agreement(with_chair)
    print(f"plate: lag {agreement['plate_lag_s']['value']:.2f} s; after it, R_x "
          f"{agreement['force_x_rms_bw_percent_lag_removed']['value']:.2f} %BW, R_y "
          f"{agreement['force_y_rms_bw_percent_lag_removed']['value']:.2f} %BW RMS")
    assert 0.05 < agreement["plate_lag_s"]["value"] < 0.3  # the plate's causal 5 Hz filter
    assert agreement["force_y_rms_bw_percent_lag_removed"]["value"] < 3.0
