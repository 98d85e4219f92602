"""From a file's markers to the model's landmarks: the marker map and the gap policy.

A marker map is a small YAML file::

    name: opencap
    landmarks:
      ankle: [r_ankle, L_ankle]
      knee: [r_knee, L_knee]
      hip: [R_HJC, L_HJC]
      shoulder: [R_Shoulder, L_Shoulder]
      head: [HEAD_TOP]          # optional: the vertex

Each landmark is the mean of its markers, left and right, because the model lumps both legs
into one. ``ankle``, ``knee`` and ``hip`` are required, and ``shoulder`` or ``head`` (or both)
for the trunk. The maps shipped in ``marker_maps/`` are tried in turn when none is given.

Gaps (frames where a marker is NaN) are filled per marker, before averaging, by cubic
interpolation when they span at most ``max_gap_frames`` frames (default 10, i.e. 0.1 s at
100 Hz), holding the nearest value when such a short gap touches the start or end of the
record. Longer gaps are refused with an error naming the marker and the frames.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.interpolate
import yaml

from cosim.errors import RecordingError

from .markers import MarkerData

LANDMARKS = ("ankle", "knee", "hip", "shoulder", "head")
REQUIRED = ("ankle", "knee", "hip")
TRUNK = ("shoulder", "head")
MAPS_DIR = Path(__file__).resolve().parent / "marker_maps"
DEFAULT_MAX_GAP_FRAMES = 10


@dataclass(frozen=True)
class MarkerMap:
    """Model landmark -> marker names averaged into it.

    Attributes
    ----------
    name : str
    landmarks : dict of str to tuple of str
    source : str
        File the map was read from.
    """

    name: str
    landmarks: dict[str, tuple[str, ...]]
    source: str

    def missing(self, markers: MarkerData) -> list[str]:
        """Markers the map names that the recording lacks."""
        present = set(markers.names)
        return [m for names in self.landmarks.values() for m in names if m not in present]


def load_marker_map(path: str | Path) -> MarkerMap:
    """Read and check a marker-map YAML file (format in the module docstring)."""
    source = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordingError(source, "", f"cannot read the marker map ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise RecordingError(source, "", f"not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict) or not isinstance(data.get("landmarks"), dict):
        raise RecordingError(source, "landmarks", "expected a mapping 'landmarks: {ankle: [...], knee: [...], ...}'")
    landmarks: dict[str, tuple[str, ...]] = {}
    for key, names in data["landmarks"].items():
        if key not in LANDMARKS:
            raise RecordingError(source, f"landmarks.{key}", f"unknown landmark (known: {', '.join(LANDMARKS)})")
        names = [names] if isinstance(names, str) else names
        if not isinstance(names, list) or not names or not all(isinstance(n, str) and n for n in names):
            raise RecordingError(source, f"landmarks.{key}", "expected a non-empty list of marker names")
        landmarks[key] = tuple(names)
    absent = [k for k in REQUIRED if k not in landmarks]
    if absent:
        raise RecordingError(source, "landmarks", f"missing {', '.join(absent)} (required: {', '.join(REQUIRED)})")
    if not any(k in landmarks for k in TRUNK):
        raise RecordingError(source, "landmarks", "needs 'shoulder' or 'head' for the trunk")
    return MarkerMap(str(data.get("name", Path(path).stem)), landmarks, source)


def default_maps() -> list[MarkerMap]:
    """The maps shipped with the package (``marker_maps/*.yaml``), by name."""
    return [load_marker_map(p) for p in sorted(MAPS_DIR.glob("*.yaml"))]


def choose_marker_map(markers: MarkerData, marker_map: str | Path | MarkerMap | None = None) -> MarkerMap:
    """The given map, checked against the recording, or the first shipped map that fits.

    Raises
    ------
    RecordingError
        When the map names markers the file lacks (listing them), or no shipped map fits.
    """
    if marker_map is not None:
        chosen = marker_map if isinstance(marker_map, MarkerMap) else load_marker_map(marker_map)
        missing = chosen.missing(markers)
        if missing:
            raise RecordingError(markers.source, "markers", f"marker map '{chosen.name}' ({chosen.source}) names markers "
                                f"not in the file: {', '.join(missing)}")
        return chosen
    candidates = default_maps()
    for candidate in candidates:
        if not candidate.missing(markers):
            return candidate
    closest = min(candidates, key=lambda c: len(c.missing(markers)))
    raise RecordingError(markers.source, "markers", f"no shipped marker map fits (closest '{closest.name}' lacks "
                        f"{', '.join(closest.missing(markers))}); give one with --marker-map")


def fill_gaps(trajectory: np.ndarray, max_gap_frames: int, source: str, name: str,
              rate_hz: float) -> tuple[np.ndarray, int]:
    """Fill the NaN gaps of one marker trajectory, or refuse.

    Parameters
    ----------
    trajectory : (n, 3) float, m
    max_gap_frames : int
        Longest gap filled, frames.
    source, name : str
        For the error message: file and marker.
    rate_hz : float
        Only to state times in the error message.

    Returns
    -------
    filled : (n, 3) float, m
    n_filled : int
        Number of frames filled.
    """
    missing = ~np.all(np.isfinite(trajectory), axis=1)
    if not missing.any():
        return trajectory, 0
    if missing.all():
        raise RecordingError(source, name, "marker never seen (all frames missing)")
    padded = np.concatenate([[False], missing, [False]])
    starts = np.nonzero(padded[1:-1] & ~padded[:-2])[0]
    ends = np.nonzero(padded[1:-1] & ~padded[2:])[0]
    for start, end in zip(starts, ends):
        length = end - start + 1
        if length > max_gap_frames:
            raise RecordingError(source, name, f"gap of {length} frames (frames {start + 1}-{end + 1}, "
                                f"{start / rate_hz:.2f}-{end / rate_hz:.2f} s) longer than the {max_gap_frames} "
                                "frames that are interpolated")
    seen = np.nonzero(~missing)[0]
    filled = trajectory.copy()
    if len(seen) >= 4:
        spline = scipy.interpolate.CubicSpline(seen, trajectory[seen], axis=0, extrapolate=False)
        filled[missing] = spline(np.nonzero(missing)[0])
    else:
        for axis in range(3):
            filled[missing, axis] = np.interp(np.nonzero(missing)[0], seen, trajectory[seen, axis])
    # Short gaps at the ends cannot be interpolated: hold the nearest seen value.
    filled[: seen[0]] = trajectory[seen[0]]
    filled[seen[-1] + 1:] = trajectory[seen[-1]]
    return filled, int(missing.sum())


def landmark_trajectories(markers: MarkerData, marker_map: MarkerMap,
                          max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """Lab-frame landmark trajectories, each the mean of its (gap-filled) markers.

    Returns
    -------
    landmarks : dict of str to (n, 3) float, m
    filled_frames : dict of str to int
        Per marker, the number of frames filled by interpolation (only markers with gaps).
    """
    landmarks, filled_frames = {}, {}
    for landmark, names in marker_map.landmarks.items():
        tracks = []
        for name in names:
            track, n_filled = fill_gaps(markers.marker(name), max_gap_frames, markers.source, name, markers.rate_hz)
            if n_filled:
                filled_frames[name] = n_filled
            tracks.append(track)
        landmarks[landmark] = np.mean(tracks, axis=0)
    return landmarks, filled_frames
