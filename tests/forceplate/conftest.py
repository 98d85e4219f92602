"""Build the force plate FMUs once per session."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from forceplate_harness import PlateFmu

from components.forceplate.fmu import build_forceplate


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("forceplate_fmus")


@pytest.fixture(scope="session")
def plate(fmu_dir) -> Iterator[PlateFmu]:
    """The FMU with the default build options (100 Hz, 6th-order 5 Hz low-pass)."""
    fmu = PlateFmu(build_forceplate(fmu_dir))
    yield fmu
    fmu.close()


@pytest.fixture(scope="session")
def unfiltered_plate(fmu_dir) -> Iterator[PlateFmu]:
    """The FMU built without low-pass filter, to see the converter's effects directly."""
    fmu = PlateFmu(build_forceplate(fmu_dir, filter_order=0, max_delay_samples=4))
    yield fmu
    fmu.close()
