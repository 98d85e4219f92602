"""An exclusive lock between processes that share a cache folder (``flock`` on a lock file).

Builds of the same FMU, kernel or library by several processes at once (a sweep's workers, a
``cosim run`` beside ``./dev test``) take turns: the first builds, the others find its result.
The kernel releases the lock when its holder dies, so a killed build never blocks the cache.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
from pathlib import Path


@contextlib.contextmanager
def locked(folder: str | Path, name: str):
    """Hold the lock ``name`` of ``folder`` (``folder/.locks/<hash of name>.lock``)."""
    locks = Path(folder) / ".locks"
    locks.mkdir(parents=True, exist_ok=True)
    path = locks / f"{hashlib.sha256(name.encode()).hexdigest()[:24]}.lock"
    descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX)
        yield
    finally:
        os.close(descriptor)
