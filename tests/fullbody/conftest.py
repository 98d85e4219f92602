"""Fixtures of the full-body tests: the OpenCap recording (skipped when absent), the parameters."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))  # reference_tree

OPENCAP_DIR = Path(os.environ.get("STS_OPENCAP_DIR", Path(__file__).resolve().parents[3] / "shared" / "data" / "opencap-sts"))


@pytest.fixture(scope="session")
def opencap_dir() -> Path:
    if not (OPENCAP_DIR / "STS1.trc").is_file() or not (OPENCAP_DIR / "STS1.mot").is_file():
        pytest.skip(f"OpenCap recording not found in {OPENCAP_DIR} (set STS_OPENCAP_DIR)")
    return OPENCAP_DIR
