"""The full-body marker map: each marker's segment and position, and the scale pairs (YAML).

Format (``marker_maps/opencap.yaml`` is the shipped example)::

    name: opencap
    mirror: {right: ["r_", "R_"], left: ["L_", "L_"]}   # name prefixes, pairwise
    markers:
      r_knee: {segment: femur, position: [0.008, -0.417, 0.05]}        # right side
      r_thigh1: {segment: femur, position: [...], technical: true}     # cluster marker
      R_HJC: {segment: pelvis, position: [0, 0, 0.077], joint_centre: true}  # never moved
      C7: {segment: torso, position: [-0.08, 0.42, 0.0]}               # no side
    scale_pairs:
      thigh: [[R_HJC, r_knee]]

A marker whose name starts with a right prefix gets a left twin (prefix swapped, z negated);
``femur`` then means ``femur_r`` and ``femur_l``. Positions are metres on the reference
subject of :mod:`.parameters`; :func:`components.fullbody.model.build_model` scales them with
their segment.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from cosim.errors import RecordingError

from .parameters import SCALE_GROUPS

MAPS_DIR = Path(__file__).resolve().parent / "marker_maps"
SIDED_SEGMENTS = ("femur", "tibia", "foot", "clavicle", "humerus", "forearm", "hand")
CENTRAL_SEGMENTS = ("pelvis", "torso", "head")


@dataclass(frozen=True)
class MarkerSpec:
    """One marker: its segment (with side), reference position (m) and kind."""

    name: str
    segment: str
    position_m: tuple[float, float, float]
    technical: bool = False
    joint_centre: bool = False


@dataclass(frozen=True)
class FullBodyMarkerMap:
    """Markers of the tree and the pairs of markers whose distances scale its segments.

    Attributes
    ----------
    name, source : str
    markers : tuple of MarkerSpec
    scale_pairs : dict of str to tuple of (str, str)
        Keyed by scale group (``SCALE_GROUPS``).
    """

    name: str
    source: str
    markers: tuple[MarkerSpec, ...]
    scale_pairs: dict

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.markers)

    def missing(self, names) -> list[str]:
        present = set(names)
        return [m.name for m in self.markers if m.name not in present]


def _mirror_name(name: str, right: list[str], left: list[str]) -> str | None:
    for r, l in zip(right, left):
        if name.startswith(r):
            return l + name[len(r):]
    return None


def shipped_maps() -> list[FullBodyMarkerMap]:
    """The maps of ``marker_maps/``, OpenCap first."""
    paths = sorted(MAPS_DIR.glob("*.yaml"), key=lambda p: (p.stem != "opencap", p.stem))
    return [load_full_body_map(p) for p in paths]


def choose_full_body_map(names, source: str, marker_map: "str | Path | FullBodyMarkerMap | None" = None
                         ) -> FullBodyMarkerMap:
    """The given map, or the first shipped one whose anatomical markers the recording has."""
    if marker_map is not None:
        return marker_map if isinstance(marker_map, FullBodyMarkerMap) else load_full_body_map(marker_map)
    candidates = shipped_maps()

    def lacking(m):
        return [n for n in m.missing(names) if not next(s for s in m.markers if s.name == n).technical]
    for candidate in candidates:
        if not lacking(candidate):
            return candidate
    closest = min(candidates, key=lambda c: len(lacking(c)))
    raise RecordingError(source, "markers", f"no shipped full-body marker map fits (closest '{closest.name}' lacks "
                        f"{', '.join(lacking(closest))}); give one with --full-body-map")


def load_full_body_map(path: str | Path | None = None) -> FullBodyMarkerMap:
    """Read and check a full-body marker map; default: the shipped OpenCap map."""
    path = MAPS_DIR / "opencap.yaml" if path is None else Path(path)
    source = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise RecordingError(source, "", f"cannot read the marker map ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise RecordingError(source, "", f"not valid YAML ({str(exc).splitlines()[0]})") from None
    if not isinstance(data, dict) or not isinstance(data.get("markers"), dict) or not data["markers"]:
        raise RecordingError(source, "markers", "expected a mapping 'markers: {NAME: {segment: ..., position: [x, y, z]}}'")
    mirror = data.get("mirror") or {}
    right, left = list(mirror.get("right", [])), list(mirror.get("left", []))
    if len(right) != len(left) or not all(isinstance(p, str) and p for p in right + left):
        raise RecordingError(source, "mirror", "expected 'right' and 'left' lists of name prefixes of equal length")
    markers: list[MarkerSpec] = []
    for name, spec in data["markers"].items():
        key = f"markers.{name}"
        if not isinstance(spec, dict):
            raise RecordingError(source, key, "expected {segment: NAME, position: [x, y, z]}")
        segment = spec.get("segment")
        if segment not in SIDED_SEGMENTS + CENTRAL_SEGMENTS:
            raise RecordingError(source, f"{key}.segment",
                                f"unknown segment {segment!r} (known: {', '.join(CENTRAL_SEGMENTS + SIDED_SEGMENTS)})")
        position = spec.get("position")
        if (not isinstance(position, list) or len(position) != 3
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < 2.0 for v in position)):
            raise RecordingError(source, f"{key}.position", "expected three numbers in metres, |x| < 2")
        technical = spec.get("technical", False)
        if not isinstance(technical, bool):
            raise RecordingError(source, f"{key}.technical", "expected true or false")
        centre = spec.get("joint_centre", False)
        if not isinstance(centre, bool) or (centre and technical):
            raise RecordingError(source, f"{key}.joint_centre", "expected true or false (and not on a technical marker)")
        twin = _mirror_name(str(name), right, left)
        x, y, z = (float(v) for v in position)
        if segment in SIDED_SEGMENTS:
            if twin is None:
                raise RecordingError(source, key, f"a marker on the {segment} needs a right-side prefix "
                                    f"({', '.join(right) or 'none declared under mirror.right'})")
            markers.append(MarkerSpec(str(name), f"{segment}_r", (x, y, z), technical, centre))
            markers.append(MarkerSpec(twin, f"{segment}_l", (x, y, -z), technical, centre))
        else:
            markers.append(MarkerSpec(str(name), segment, (x, y, z), technical, centre))
            if twin is not None:
                markers.append(MarkerSpec(twin, segment, (x, y, -z), technical, centre))
    names = [m.name for m in markers]
    duplicated = sorted({n for n in names if names.count(n) > 1})
    if duplicated:
        raise RecordingError(source, "markers", f"markers named twice (after mirroring): {', '.join(duplicated)}")
    pairs: dict[str, list[tuple[str, str]]] = {}
    for group, listed in (data.get("scale_pairs") or {}).items():
        key = f"scale_pairs.{group}"
        sided = f"{group}_r" in SCALE_GROUPS
        if group not in SCALE_GROUPS and not sided:
            raise RecordingError(source, key, "unknown scale group (known: pelvis, torso, thigh, shank, foot, upper_arm, "
                                "forearm)")
        if not isinstance(listed, list) or not all(isinstance(p, list) and len(p) == 2 for p in listed):
            raise RecordingError(source, key, "expected a list of [marker, marker] pairs")
        for a, b in listed:
            for m in (a, b):
                if m not in names:
                    raise RecordingError(source, key, f"{m!r} is not a marker of the map")
            if sided:
                pairs.setdefault(f"{group}_r", []).append((a, b))
                ma, mb = _mirror_name(a, right, left) or a, _mirror_name(b, right, left) or b
                pairs.setdefault(f"{group}_l", []).append((ma, mb))
            else:
                pairs.setdefault(group, []).append((a, b))
    return FullBodyMarkerMap(str(data.get("name", path.stem)), source, tuple(markers),
                             {k: tuple(v) for k, v in pairs.items()})
