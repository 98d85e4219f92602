"""Checks of an FMU archive before anything is extracted from it.

An FMU is a zip file from somebody else. Before it is unpacked (by :class:`cosim.fmu.
FmuComponent`, ``cosim validate`` or an export) every entry is checked: no absolute path, no
``..`` component, no symbolic link, no more than :data:`~cosim.limits.MAX_FMU_ENTRIES`
entries and no more than :data:`~cosim.limits.MAX_FMU_UNPACKED_BYTES` unpacked in all (a zip
bomb declares small entries that inflate to gigabytes). Only the central directory is read.
"""

from __future__ import annotations

import stat
import zipfile
from pathlib import Path, PurePosixPath

from .limits import MAX_FMU_ENTRIES, MAX_FMU_UNPACKED_BYTES, MAX_MODEL_DESCRIPTION_BYTES, byte_size


class ArchiveError(ValueError):
    """An FMU archive that is not safe to unpack; the message names the entry."""


def check_fmu_archive(path: str | Path) -> None:
    """Raise :class:`ArchiveError` if the archive at ``path`` is not safe to unpack."""
    try:
        with zipfile.ZipFile(path) as archive:
            entries = archive.infolist()
    except (zipfile.BadZipFile, OSError) as exc:
        raise ArchiveError(f"not a readable zip archive ({exc})") from None
    if len(entries) > MAX_FMU_ENTRIES:
        raise ArchiveError(f"{len(entries)} entries (at most {MAX_FMU_ENTRIES})")
    total = 0
    for entry in entries:
        name = entry.filename
        unix = name.replace("\\", "/")
        if unix.startswith("/") or (len(unix) > 1 and unix[1] == ":"):
            raise ArchiveError(f"entry '{name}' has an absolute path")
        if ".." in PurePosixPath(unix).parts:
            raise ArchiveError(f"entry '{name}' points outside the archive ('..')")
        if stat.S_ISLNK(entry.external_attr >> 16):
            raise ArchiveError(f"entry '{name}' is a symbolic link")
        if unix == "modelDescription.xml" and entry.file_size > MAX_MODEL_DESCRIPTION_BYTES:
            raise ArchiveError(f"entry '{name}' is {byte_size(entry.file_size)} "
                               f"(at most {byte_size(MAX_MODEL_DESCRIPTION_BYTES)}: it is parsed whole)")
        total += entry.file_size
        if total > MAX_FMU_UNPACKED_BYTES:
            raise ArchiveError(f"unpacks to more than {byte_size(MAX_FMU_UNPACKED_BYTES)} (at entry '{name}')")
