"""The one cache of everything built from C: FMUs, the compiled kernel, shared libraries.

A build output is named by a hash of every input of the build (:func:`digest`), so a file
that exists is the right one; :func:`build_once` builds a missing one under a lock shared by
the processes using the cache, in a work folder inside it, and renames the result into place
complete, so a failed or killed build leaves nothing half-built.

Where: ``$STS_COSIM_CACHE/<kind>`` (default ``~/.cache/sts-cosim/<kind>``) for the kinds
``fmus`` (FMUs and the index of project FMUs) and ``lib`` (the kernel and other shared
libraries). ``STS_COSIM_FMU_DIR`` and ``STS_COSIM_LIB_DIR`` name one kind's folder directly
and take precedence (the older spelling, still honoured). The C compiler is ``$STS_COSIM_CC``
(default ``gcc``).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

from .filelock import locked

#: The cache's root folder.
ENV = "STS_COSIM_CACHE"
#: One kind's folder, overriding ``$STS_COSIM_CACHE/<kind>``.
KIND_ENV = {"fmus": "STS_COSIM_FMU_DIR", "lib": "STS_COSIM_LIB_DIR"}


def cache_dir(kind: str) -> Path:
    """The folder of one kind of build output (``fmus`` or ``lib``), see the module doc."""
    if kind not in KIND_ENV:
        raise ValueError(f"unknown kind of build output {kind!r} (known: {', '.join(KIND_ENV)})")
    direct = os.environ.get(KIND_ENV[kind])
    if direct:
        return Path(direct).expanduser()
    root = os.environ.get(ENV)
    return (Path(root).expanduser() if root else Path.home() / ".cache" / "sts-cosim") / kind


def compiler() -> str:
    """The C compiler command: ``$STS_COSIM_CC`` or ``gcc``."""
    return os.environ.get("STS_COSIM_CC", "gcc")


@lru_cache(maxsize=1)
def compiler_version() -> str:
    """The compiler's first ``--version`` line (part of every build's hash)."""
    command = compiler()
    try:
        result = subprocess.run([command, "--version"], capture_output=True, text=True, check=True)
    except (OSError, subprocess.CalledProcessError) as error:
        raise RuntimeError(f"C compiler {command!r} is not usable: {error}") from error
    return result.stdout.splitlines()[0] if result.stdout else command


def digest(parts: list[tuple[str, bytes]]) -> str:
    """Hex SHA-256 of labelled parts (each label and length hashed too, so parts cannot run together)."""
    h = hashlib.sha256()
    for label, content in parts:
        h.update(label.encode() + b"\0" + len(content).to_bytes(8, "little") + content)
    return h.hexdigest()


def build_once(target: Path, build: Callable[[Path, Path], None]) -> Path:
    """``target``, built first by ``build(output, work)`` if it does not exist.

    ``build`` writes ``output`` (a temporary name next to ``target``) using ``work``, an
    empty folder removed afterwards; ``output`` is then renamed to ``target``. Processes
    sharing the cache take turns: the first builds, the others find its result. An
    exception of ``build`` propagates and leaves neither ``output`` nor ``work`` behind.
    """
    target = Path(target)
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with locked(target.parent, target.name):
        if target.is_file():
            return target
        work = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.stem}-build-"))
        output = work.with_name(work.name + target.suffix)
        try:
            build(output, work)
            os.replace(output, target)
        finally:
            shutil.rmtree(work, ignore_errors=True)
            if output.exists():
                output.unlink()
    return target
