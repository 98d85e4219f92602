"""A known synthetic rise written as a TRC file: the ground truth of the analysis tests."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.body.analysis.markers import write_trc
from components.body.analysis.synthetic import SyntheticRise, minimum_jerk_rise, synthetic_markers
from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody

MASS_KG = 78.2
HEIGHT_M = 1.80
RATE_HZ = 100.0
NOISE_M = 0.003

#: The public OpenCap sit-to-stand recording (README.md there), next to the repository.
OPENCAP_DIR = Path(os.environ.get("STS_OPENCAP_DIR", Path(__file__).resolve().parents[3] / "shared" / "data" / "opencap-sts"))


@dataclass(frozen=True)
class SyntheticRecording:
    params: BodyParameters
    body: SymbolicBody
    rise: SyntheticRise
    names: list[str]
    positions_m: np.ndarray
    trc: Path


def make_recording(folder: Path, noise_m: float = NOISE_M, seed: int = 1, name: str = "rise.trc") -> SyntheticRecording:
    """A minimum-jerk rise of a 78.2 kg, 1.80 m subject seen by markers at 100 Hz."""
    params = BodyParameters.from_subject(MASS_KG, HEIGHT_M)
    body = SymbolicBody(params)
    rise = minimum_jerk_rise(params, RATE_HZ)
    names, positions = synthetic_markers(body, rise.q, noise_m=noise_m, seed=seed)
    trc = write_trc(folder / name, names, positions, RATE_HZ)
    return SyntheticRecording(params, body, rise, names, positions, trc)
