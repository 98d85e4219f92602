"""Force-plate recordings, brought onto the marker frames in the sagittal frame.

Two sources:

- **CSV** already in the model's frame (what a simulated plate records): a ``time`` column
  (s) and ``force_x``, ``force_y`` (N, on the subject, so ≈ +m g at rest) and
  ``moment_z_ankle`` (N.m about +z at O). Column names may carry a component prefix
  (``plate.force_y``). An optional ``chair_force_y`` (N, the chair's vertical force on the
  subject) is used for seat-off.
- **C3D** force platforms (``ezc3d``): each platform's force and centre of pressure in the lab
  frame, projected on the sagittal frame and summed; the moment at O is that of each force at
  its CoP (a free moment about the vertical has no component about the lateral axis).
  Plates and exporters differ on action versus reaction, so the sign is chosen so that the
  summed vertical force on the subject is upward on average (it carries the body weight);
  the choice is kept in ``ForceData.sign_note``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cosim.errors import RecordingError

from .markers import UNIT_TO_M, _open_c3d, _parameter
from .sagittal import SagittalFrame

CHANNELS = ("force_x", "force_y", "moment_z_ankle")


@dataclass(frozen=True)
class ForceData:
    """Plate wrench on the subject, in the sagittal frame, on its own time base.

    Attributes
    ----------
    source : str
    time_s : (n,) s
    wrench : (n, 3) N, N, N.m
        ``force_x, force_y, moment_z_ankle``.
    chair_force_y_n : (n,) N or None
    rate_hz : float
    sign_note : str
        How the file's force sign was read.
    """

    source: str
    time_s: np.ndarray
    wrench: np.ndarray
    chair_force_y_n: np.ndarray | None
    rate_hz: float
    sign_note: str = "as in the file (force on the subject)"

    def resampled(self, time_s: np.ndarray) -> ForceData:
        """Linear interpolation onto ``time_s``; refuses times outside the recording."""
        time_s = np.asarray(time_s, float)
        slack = 0.5 / self.rate_hz
        if time_s[0] < self.time_s[0] - slack or time_s[-1] > self.time_s[-1] + slack:
            raise RecordingError(self.source, "time", f"forces cover {self.time_s[0]:.3f}-{self.time_s[-1]:.3f} s, the "
                                f"markers {time_s[0]:.3f}-{time_s[-1]:.3f} s")
        wrench = np.column_stack([np.interp(time_s, self.time_s, self.wrench[:, i]) for i in range(3)])
        chair = None if self.chair_force_y_n is None else np.interp(time_s, self.time_s, self.chair_force_y_n)
        rate = 1.0 / float(np.median(np.diff(time_s))) if len(time_s) > 1 else self.rate_hz
        return ForceData(self.source, time_s, wrench, chair, rate, self.sign_note)


def _column(frame: pd.DataFrame, name: str) -> str | None:
    matches = [c for c in frame.columns if c == name or c.endswith("." + name)]
    return matches[0] if matches else None


def read_force_csv(path: str | Path) -> ForceData:
    """Read a plate CSV in the model's frame (format in the module docstring)."""
    source = str(path)
    try:
        frame = pd.read_csv(path)
    except (OSError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise RecordingError(source, "", f"cannot read the CSV ({exc})") from None
    columns = {name: _column(frame, name) for name in ("time", *CHANNELS, "chair_force_y")}
    missing = [n for n in ("time", *CHANNELS) if columns[n] is None]
    if missing:
        raise RecordingError(source, "columns", f"missing {', '.join(missing)} (has: {', '.join(map(str, frame.columns[:10]))})")
    data = frame[[columns[n] for n in ("time", *CHANNELS)]].to_numpy(float)
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise RecordingError(source, f"row {int(np.argmax(bad)) + 2}", f"{int(bad.sum())} rows with empty or NaN values")
    time = data[:, 0]
    if len(time) < 2 or np.any(np.diff(time) <= 0):
        raise RecordingError(source, columns["time"], "time must increase from row to row")
    chair = frame[columns["chair_force_y"]].to_numpy(float) if columns["chair_force_y"] else None
    return ForceData(source, time, data[:, 1:], chair, 1.0 / float(np.median(np.diff(time))))


def read_c3d_forces(path: str | Path, frame: SagittalFrame) -> ForceData:
    """Force platforms of a C3D file, summed, on the subject, in ``frame``."""
    source = str(path)
    c3d = _open_c3d(path)
    platforms = c3d["data"].get("platform", [])
    if not platforms:
        raise RecordingError(source, "FORCE_PLATFORM", "the file has no force platform")
    analog_rate = float(_parameter(c3d["parameters"]["ANALOG"], "RATE", c3d["header"]["analogs"]["frame_rate"]))
    total_force, total_moment = 0.0, 0.0
    for platform in platforms:
        scale = UNIT_TO_M.get(str(platform["unit_position"]).lower(), None)
        if scale is None:
            raise RecordingError(source, "POINT:UNITS", f"unknown position unit {platform['unit_position']!r} of the platform")
        force = np.asarray(platform["force"], float).T  # (n, 3), lab frame
        cop = np.asarray(platform["center_of_pressure"], float).T * scale
        cop = np.where(np.isfinite(cop), cop, 0.0)  # an unloaded plate has no CoP, and no moment
        total_force = total_force + force
        total_moment = total_moment + frame.moment_z(cop, force)
    sagittal = frame.project_vector(total_force)
    vertical_mean = float(np.mean(sagittal[:, 1]))
    if abs(vertical_mean) < 1e-6:
        raise RecordingError(source, "FORCE_PLATFORM", "the platforms carry no vertical load")
    sign = 1.0 if vertical_mean > 0 else -1.0
    note = "as in the file" if sign > 0 else "reversed (the file gives the force on the plate)"
    n = len(sagittal)
    wrench = sign * np.column_stack([sagittal, total_moment])
    return ForceData(source, np.arange(n) / analog_rate, wrench, None, analog_rate, note)


def read_forces(path: str | Path, frame: SagittalFrame) -> ForceData:
    """Read plate data from a ``.csv`` or ``.c3d`` file (see the module docstring)."""
    suffix = Path(path).suffix.lower()
    if not Path(path).is_file():
        raise RecordingError(str(path), "", "no such file")
    if suffix == ".csv":
        return read_force_csv(path)
    if suffix == ".c3d":
        return read_c3d_forces(path, frame)
    raise RecordingError(str(path), "", f"unknown force file type {suffix!r} (expected .csv or .c3d)")
