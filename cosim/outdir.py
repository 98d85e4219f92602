"""Result folders: which ``--out`` may be written, checked before anything runs, and the atomic write.

A result folder (of ``cosim run``, ``cosim analyze`` or ``cosim export``) is written into a
temporary sibling and renamed into place, so a folder that exists is complete. It carries a
marker file, :data:`MARKER`, listing what was written. An existing ``--out`` is only ever
replaced when it is such a folder and holds nothing else (nothing a person added since): a
user's folder (``.``, ``~``, a project) is refused with one line before any work starts, and
its files and mode stay as they were.

Folders written before the marker existed are recognised by their signature file (a
``run.json`` of ours, an analysis ``summary.json`` beside ``trajectories.*``, an
``OspSystemStructure.xml``) when every other entry is a plain file of a kind we write.
"""

from __future__ import annotations

import json
import os
import shutil
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

from .errors import ScenarioError

#: Marker file of a result folder: ``{"kind": ..., "files": [...]}``.
MARKER = ".cosim-result.json"
#: What each verb writes; the kind is recorded in the marker.
KINDS = ("run", "analysis", "export")
#: Suffixes of the files a result folder of an older version may hold.
_LEGACY_SUFFIXES = {".json", ".parquet", ".csv", ".png", ".gif", ".html", ".xml", ".fmu", ".svg"}


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _entries(folder: Path) -> list[str]:
    return sorted(os.listdir(folder))


def _legacy_kind(folder: Path, names: list[str]) -> str | None:
    """The kind of a result folder written before the marker, or None."""
    for name in names:
        path = folder / name
        if path.is_symlink() or not path.is_file() or path.suffix not in _LEGACY_SUFFIXES:
            return None
    if "run.json" in names:
        try:
            info = json.loads((folder / "run.json").read_text())
        except (OSError, ValueError):
            return None
        if isinstance(info, dict) and {"status", "scenario", "versions"} <= set(info):
            return "run"
        return None
    if "summary.json" in names and any(n.startswith("trajectories.") for n in names):
        return "analysis"
    if "OspSystemStructure.xml" in names:
        return "export"
    return None


def result_kind(folder: Path) -> str | None:
    """The kind of result ``folder`` holds, if it is a result folder of ours and nothing else."""
    folder = Path(folder)
    try:
        names = _entries(folder)
    except OSError:
        return None
    if MARKER not in names:
        return _legacy_kind(folder, names)
    try:
        marker = json.loads((folder / MARKER).read_text())
        listed = set(marker["files"])
        kind = marker["kind"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if kind not in KINDS or not set(names) - {MARKER} <= listed:
        return None
    return kind


def _describe(names: list[str]) -> str:
    shown = ", ".join(names[:3])
    return shown + (f", ... ({len(names)} entries)" if len(names) > 3 else "")


def check_out(out: str | Path, key: str = "--out", accept: Callable[[Path], bool] | None = None,
              what: str = "a cosim result") -> Path:
    """Refuse an output folder that may not be written; returns it as an absolute path.

    Refused, each as one :class:`~cosim.errors.ScenarioError` line (exit code 2): a path
    whose name cannot be written as UTF-8 (Parquet, JSON), a path that is a file or lies
    below one, a place where no folder can be created (read-only, no permission), an
    existing non-empty folder that is not a result of ours, and a result folder that holds
    the current working directory. ``accept`` replaces the test of an existing non-empty
    folder (a sweep store is continued in place, never replaced), ``what`` names it.
    """
    text = str(out)
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise ScenarioError(key, repr(text), "the folder name is not valid UTF-8 (results cannot record it)") from None
    if not text.strip():
        raise ScenarioError(key, "", "empty folder name")
    path = Path(os.path.abspath(os.path.expanduser(text)))
    # the nearest existing ancestor decides whether the folder can be made at all
    existing = path
    while not os.path.lexists(existing):
        existing = existing.parent
    if existing != path and not existing.is_dir():
        raise ScenarioError(key, text, f"lies below {existing}, which is a file, not a folder")
    if existing == path:
        if not path.is_dir():
            raise ScenarioError(key, text, "is a file, not a folder")
        if not os.access(path, os.R_OK | os.X_OK):
            raise ScenarioError(key, text, "is a folder that cannot be read (permission denied)")
        names = _entries(path)
        if names:
            if not (accept(path) if accept is not None else result_kind(path) is not None):
                raise ScenarioError(key, text, f"is a folder that is not {what} ({_describe(names)}); "
                                    "nothing was written: choose a new or empty folder")
            cwd = Path.cwd().resolve()
            if accept is None and (cwd == path.resolve() or path.resolve() in cwd.parents):
                raise ScenarioError(key, text, "is (or holds) the current folder: it cannot be replaced from inside")
        if accept is not None:
            _check_writable(path, key, text)
            return path
        existing = path.parent
    _check_writable(existing, key, text)
    return path


def _check_writable(folder: Path, key: str, text: str) -> None:
    """A folder can be created in ``folder`` (tried: read-only file systems fool access())."""
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ScenarioError(key, text, f"cannot write in {folder} (permission denied)")
    try:
        probe = tempfile.mkdtemp(prefix=".cosim-probe-", dir=folder)
    except OSError as exc:
        raise ScenarioError(key, text, f"cannot write in {folder} ({exc.strerror or exc})") from None
    os.rmdir(probe)


def write_result_folder(out_dir: Path, fill: Callable[[Path], None], kind: str = "run") -> Path:
    """Create ``out_dir`` atomically: ``fill(tmp)`` writes the files, then ``tmp`` takes its place.

    ``out_dir`` must pass :func:`check_out` (checked again here). A new folder gets the
    usual mode (``0777 & ~umask``); a previous result being replaced keeps its mode; an
    empty existing folder stays (the files are moved into it).
    """
    out_dir = check_out(out_dir)
    parent = out_dir.parent
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", dir=parent))
    try:
        fill(tmp)
        names = _entries(tmp)
        (tmp / MARKER).write_text(json.dumps({"kind": kind, "files": names}) + "\n")
        if not out_dir.exists():
            os.chmod(tmp, 0o777 & ~_umask())
            os.replace(tmp, out_dir)
        elif not _entries(out_dir):
            for name in [*names, MARKER]:
                os.replace(tmp / name, out_dir / name)
            tmp.rmdir()
        else:
            os.chmod(tmp, stat.S_IMODE(out_dir.stat().st_mode))
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old.", dir=parent))
            os.replace(out_dir, old / "x")
            os.replace(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir
