"""Shared test set-up: FMUs built by the tests go to one temporary cache per session."""

import os
import tempfile

# Before anything imports the builder: keep test builds out of the user's FMU cache.
os.environ.setdefault("STS_COSIM_FMU_DIR", tempfile.mkdtemp(prefix="sts-cosim-test-fmus-"))
