"""Comparison with OpenSim inverse kinematics (``.mot`` coordinate files).

OpenSim's frames share ours in the sagittal plane: x forward, y up, z = x × y, so a positive
rotation about z turns a segment backwards in both. What differs is which segments the
angles join:

- ``knee_angle`` (flexion > 0) is our ``q_knee``;
- ``ankle_angle`` is dorsiflexion > 0, the shank leaning forward over the foot, while our
  ``q_ankle`` < 0 then: ``q_ankle = −ankle_angle``;
- ``hip_flexion`` joins the femur to the *pelvis*; our ``q_hip`` joins the thigh to the
  *HAT line* (hip joint centre to shoulder). The thigh's absolute angle is
  ``pelvis_tilt + hip_flexion`` and the torso's ``pelvis_tilt + lumbar_extension``, so the
  comparable hip angle is ``lumbar_extension − hip_flexion`` (``pelvis_tilt`` cancels), with
  a constant offset between OpenSim's torso axis and the hip–shoulder line.

Left and right sides are averaged, as the model lumps both legs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from cosim.errors import RecordingError


def read_mot(path: str | Path) -> pd.DataFrame:
    """Read an OpenSim ``.mot``/``.sto`` table; angles converted to radians.

    Returns
    -------
    pandas.DataFrame
        One column per coordinate, ``time`` first; rotational values in rad when the header
        says ``inDegrees=yes`` (translations, named ``*_tx``, ``*_ty``, ``*_tz``, untouched).
    """
    source = str(path)
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise RecordingError(source, "endheader", "not an OpenSim table: no 'endheader' line") from None
    in_degrees = any(line.strip().lower() == "indegrees=yes" for line in lines[:end])
    names = lines[end + 1].split()
    data = np.array([[float(v) for v in line.split()] for line in lines[end + 2:] if line.strip()])
    table = pd.DataFrame(data, columns=names)
    if in_degrees:
        for name in names[1:]:
            if not name.endswith(("_tx", "_ty", "_tz")):
                table[name] = np.radians(table[name])
    return table


def _both_sides(table: pd.DataFrame, stem: str) -> np.ndarray:
    sides = [table[f"{stem}_{side}"].to_numpy() for side in ("r", "l") if f"{stem}_{side}" in table]
    if not sides:
        raise KeyError(f"no {stem}_r or {stem}_l column")
    return np.mean(sides, axis=0)


def opensim_joint_angles(table: pd.DataFrame) -> dict[str, np.ndarray]:
    """OpenSim coordinates turned into the model's angles (rad), see the module docstring.

    Returns
    -------
    dict
        ``time``, ``q_ankle``, ``q_knee``, ``q_hip`` (before removing the hip's constant
        offset), ``thigh`` (absolute), ``hat`` (absolute, OpenSim torso axis).
    """
    hip_flexion = _both_sides(table, "hip_flexion")
    tilt = table["pelvis_tilt"].to_numpy()
    lumbar = table["lumbar_extension"].to_numpy()
    return {
        "time": table["time"].to_numpy(),
        "q_ankle": -_both_sides(table, "ankle_angle"),
        "q_knee": _both_sides(table, "knee_angle"),
        "q_hip": lumbar - hip_flexion,
        "thigh": tilt + hip_flexion,
        "hat": tilt + lumbar,
    }


def rms_difference(ours: np.ndarray, theirs: np.ndarray, mask: np.ndarray | None = None,
                   remove_offset: bool = False) -> float:
    """RMS of ``ours − theirs`` over ``mask`` (same units), optionally after removing the mean."""
    difference = np.asarray(ours, float) - np.asarray(theirs, float)
    if mask is not None:
        difference = difference[mask]
    if remove_offset:
        difference = difference - difference.mean()
    return float(np.sqrt(np.mean(difference**2)))
