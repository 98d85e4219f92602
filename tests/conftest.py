"""Shared test set-up: every cache the tests write goes to one temporary folder per session.

FMUs, the compiled kernel and the compiled libraries (``STS_COSIM_FMU_DIR``,
``STS_COSIM_LIB_DIR``) are built into it, never into the user's ``~/.cache/sts-cosim``; a
value set by the caller (a worktree's private cache) is kept.
"""

import os
import tempfile

import pytest

# Before anything imports the builder: keep test builds out of the user's caches.
os.environ.setdefault("STS_COSIM_FMU_DIR", tempfile.mkdtemp(prefix="sts-cosim-test-fmus-"))
os.environ.setdefault("STS_COSIM_LIB_DIR", tempfile.mkdtemp(prefix="sts-cosim-test-lib-"))


@pytest.fixture(scope="session")
def faulty_fmu(tmp_path_factory):
    """The misbehaving C FMU of ``tests/faulty_fmu.py`` (parameter ``mode``, see there)."""
    from faulty_fmu import build_faulty_fmu

    return build_faulty_fmu(tmp_path_factory.mktemp("faulty"))
