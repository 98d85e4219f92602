"""Session fixtures of the analysis tests: the synthetic rise and the OpenCap recording."""

from __future__ import annotations

from pathlib import Path

import pytest
from synthetic_recording import OPENCAP_DIR, SyntheticRecording, make_recording


@pytest.fixture(scope="session")
def synthetic(tmp_path_factory) -> SyntheticRecording:
    """A minimum-jerk rise of a 78.2 kg, 1.80 m subject, 3 mm marker noise, 100 Hz."""
    return make_recording(tmp_path_factory.mktemp("synthetic"))


@pytest.fixture(scope="session")
def opencap_dir() -> Path:
    if not (OPENCAP_DIR / "STS1.trc").is_file() or not (OPENCAP_DIR / "STS1.mot").is_file():
        pytest.skip(f"OpenCap recording not found in {OPENCAP_DIR} (set STS_OPENCAP_DIR)")
    return OPENCAP_DIR
