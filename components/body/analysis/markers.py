"""Marker trajectories from motion-capture files: OpenSim TRC (text) and C3D (binary).

Every reader returns a :class:`MarkerData` in metres, with the lab's vertical axis named, so
that the rest of the analysis never sees a file's own units or axis order. Problems with a
file (unknown unit, truncated header, unreadable numbers) raise
:class:`cosim.errors.RecordingError` naming the file and the offending header key.

Axes: TRC files carry no axis description; OpenSim writes them with +Y up, which is the
default here. C3D files name their screen axes in ``POINT:X_SCREEN`` / ``POINT:Y_SCREEN``; the
``Y_SCREEN`` axis is taken as up when present, else +Z (the usual Vicon set-up).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cosim.errors import RecordingError

#: Length units a file may declare, to metres. Lower-cased before the look-up.
UNIT_TO_M = {"mm": 1e-3, "millimeters": 1e-3, "millimetres": 1e-3, "cm": 1e-2, "centimeters": 1e-2,
             "centimetres": 1e-2, "m": 1.0, "meters": 1.0, "metres": 1.0}

AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class MarkerData:
    """Marker positions of one recording, uniformly sampled.

    Attributes
    ----------
    source : str
        The file the data came from (used in error messages).
    names : tuple of str
        Marker labels, in the order of the second axis of ``positions_m``.
    positions_m : (n_frames, n_markers, 3) float, m
        Lab-frame coordinates; NaN where a marker was not seen.
    rate_hz : float
        Sampling rate.
    vertical_axis : int
        Index (0, 1, 2) of the lab axis pointing up.
    time_s : (n_frames,) float, s
        Time of each frame (from the file when it has a time column).
    """

    source: str
    names: tuple[str, ...]
    positions_m: np.ndarray
    rate_hz: float
    vertical_axis: int
    time_s: np.ndarray

    @property
    def n_frames(self) -> int:
        return int(self.positions_m.shape[0])

    def marker(self, name: str) -> np.ndarray:
        """Trajectory (n_frames, 3) m of marker ``name``; RecordingError if absent."""
        try:
            index = self.names.index(name)
        except ValueError:
            raise RecordingError(self.source, name, f"no marker named {name!r} in the file "
                                f"({len(self.names)} markers: {', '.join(self.names[:8])}...)") from None
        return self.positions_m[:, index, :]


def _unit_scale(source: str, key: str, unit: str) -> float:
    scale = UNIT_TO_M.get(unit.strip().lower())
    if scale is None:
        raise RecordingError(source, key, f"unknown length unit {unit!r} (known: mm, cm, m)")
    return scale


def _axis_index(source: str, axis: str) -> int:
    index = AXES.get(axis.strip().lstrip("+-").lower())
    if index is None:
        raise RecordingError(source, "vertical_axis", f"expected x, y or z (got {axis!r})")
    return index


def read_trc(path: str | Path, vertical_axis: str | None = None) -> MarkerData:
    """Read an OpenSim TRC marker file.

    Parameters
    ----------
    path : str or Path
    vertical_axis : {"x", "y", "z"}, optional
        Lab axis pointing up; default ``"y"`` (OpenSim's convention for TRC files).

    Returns
    -------
    MarkerData

    Notes
    -----
    The layout is: a ``PathFileType`` line, a line of header keys (``DataRate``,
    ``NumFrames``, ``NumMarkers``, ``Units``, ...), the line of their values, a line
    ``Frame# Time name1 <tab> <tab> name2 ...``, a line of ``X1 Y1 Z1 ...`` and the data rows.
    Empty fields and rows shorter than the header (markers lost at the end of a row) are read
    as NaN.
    """
    source = str(path)
    try:
        lines = Path(path).read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise RecordingError(source, "", f"cannot read the file ({exc.strerror})") from None
    header_row = next((i for i, line in enumerate(lines[:10]) if line.split("\t")[0].strip() == "DataRate"), None)
    if header_row is None or header_row + 3 >= len(lines):
        raise RecordingError(source, "header", "not a TRC file: no 'DataRate' header line in the first lines")
    keys = [k.strip() for k in lines[header_row].split("\t")]
    values = [v.strip() for v in lines[header_row + 1].split("\t")]
    header = dict(zip(keys, values))
    for key in ("DataRate", "Units"):
        if not header.get(key):
            raise RecordingError(source, key, "missing from the header")
    try:
        rate = float(header["DataRate"])
    except ValueError:
        raise RecordingError(source, "DataRate", f"not a number ({header['DataRate']!r})") from None
    if not (np.isfinite(rate) and rate > 0):
        raise RecordingError(source, "DataRate", f"must be > 0 Hz (got {rate!r})")
    scale = _unit_scale(source, "Units", header["Units"])

    label_fields = lines[header_row + 2].split("\t")
    if len(label_fields) < 3 or label_fields[0].strip() != "Frame#":
        raise RecordingError(source, "Frame#", "the marker-name line should start with 'Frame#', 'Time'")
    names = tuple(n.strip() for n in label_fields[2:] if n.strip())
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise RecordingError(source, "markers", f"duplicated marker names: {', '.join(dup)}")
    width = 2 + 3 * len(names)

    rows = []
    for number, line in enumerate(lines[header_row + 4:], start=header_row + 5):
        if not line.strip():
            continue
        fields = line.split("\t")[:width]
        fields += [""] * (width - len(fields))
        try:
            rows.append([float(f) if f.strip() else np.nan for f in fields])
        except ValueError:
            raise RecordingError(source, f"line {number}", "a field is not a number") from None
    if not rows:
        raise RecordingError(source, "data", "no data rows")
    data = np.array(rows)
    time = data[:, 1]
    if not np.all(np.isfinite(time)):
        time = np.arange(len(data)) / rate
    positions = data[:, 2:].reshape(len(data), len(names), 3) * scale
    up = _axis_index(source, vertical_axis or "y")
    return MarkerData(source, names, positions, rate, up, time - time[0])


def read_c3d(path: str | Path, vertical_axis: str | None = None) -> MarkerData:
    """Read the 3-D points of a C3D file with ``ezc3d``.

    Parameters
    ----------
    path : str or Path
    vertical_axis : {"x", "y", "z"}, optional
        Lab axis pointing up; default from ``POINT:Y_SCREEN``, else ``"z"``.

    Returns
    -------
    MarkerData
        Points whose residual is negative (the C3D flag of a marker not seen) are NaN.
    """
    source = str(path)
    c3d = _open_c3d(path)
    point = c3d["parameters"]["POINT"]
    unit = _parameter(point, "UNITS", "mm")
    scale = _unit_scale(source, "POINT:UNITS", unit)
    rate = float(_parameter(point, "RATE", c3d["header"]["points"]["frame_rate"]))
    names = tuple(str(n).strip() for n in point["LABELS"]["value"])
    points = np.asarray(c3d["data"]["points"], dtype=float)  # (4, n_markers, n_frames)
    xyz = np.transpose(points[:3], (2, 1, 0)) * scale
    residuals = c3d["data"]["meta_points"]["residuals"] if "meta_points" in c3d["data"] else None
    if residuals is not None:
        lost = np.transpose(np.asarray(residuals)[0], (1, 0)) < 0
        xyz[lost] = np.nan
    if vertical_axis is None:
        vertical_axis = str(_parameter(point, "Y_SCREEN", "+Z"))
    up = _axis_index(source, vertical_axis)
    n = xyz.shape[0]
    return MarkerData(source, names[: xyz.shape[1]], xyz, rate, up, np.arange(n) / rate)


def _open_c3d(path: str | Path):
    source = str(path)
    try:
        import ezc3d
    except ImportError:
        raise RecordingError(source, "", "reading C3D needs the 'ezc3d' package (pip install ezc3d)") from None
    if not Path(path).is_file():
        raise RecordingError(source, "", "no such file")
    try:
        return ezc3d.c3d(str(path), extract_forceplat_data=True)
    except Exception as exc:  # noqa: BLE001 - ezc3d raises bare RuntimeErrors on bad files
        raise RecordingError(source, "", f"not a readable C3D file ({exc})") from None


def _parameter(group: dict, name: str, default):
    """First value of a C3D parameter, or ``default`` when absent or empty."""
    entry = group.get(name)
    if entry is None:
        return default
    value = entry["value"]
    if isinstance(value, str):
        return value or default
    value = list(np.ravel(value)) if not isinstance(value, list) else value
    return value[0] if len(value) else default


def read_markers(path: str | Path, vertical_axis: str | None = None) -> MarkerData:
    """Read a marker file, choosing the reader from its extension (``.trc`` or ``.c3d``)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".trc":
        return read_trc(path, vertical_axis)
    if suffix == ".c3d":
        return read_c3d(path, vertical_axis)
    raise RecordingError(str(path), "", f"unknown marker file type {suffix!r} (expected .trc or .c3d)")


def write_trc(path: str | Path, names: list[str], positions_m: np.ndarray, rate_hz: float,
              units: str = "mm") -> Path:
    """Write marker trajectories as an OpenSim TRC file (the inverse of :func:`read_trc`).

    Parameters
    ----------
    path : str or Path
    names : list of str
    positions_m : (n_frames, n_markers, 3) float, m
        NaN entries are written as empty fields (a marker not seen).
    rate_hz : float
    units : {"mm", "m"}
        Unit written in the header and used for the numbers.
    """
    scale = 1.0 / _unit_scale(str(path), "units", units)
    n, m, _ = positions_m.shape
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{Path(path).name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames",
        f"{rate_hz:g}\t{rate_hz:g}\t{n}\t{m}\t{units}\t{rate_hz:g}\t1\t{n}",
        "Frame#\tTime\t" + "\t\t\t".join(names) + "\t\t",
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(m)),
        "",
    ]
    body = []
    for frame in range(n):
        values = positions_m[frame].ravel() * scale
        fields = ["" if not np.isfinite(v) else f"{v:.5f}" for v in values]
        body.append(f"{frame + 1}\t{frame / rate_hz:.8f}\t" + "\t".join(fields))
    out = Path(path)
    out.write_text("\n".join(head + body) + "\n", encoding="utf-8")
    return out
