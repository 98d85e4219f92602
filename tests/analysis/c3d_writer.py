"""Write small C3D files (markers and one force platform) with ezc3d, for the reader tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

ezc3d = __import__("pytest").importorskip("ezc3d")


def _integer_parameter(c3d, group: str, name: str, values) -> None:
    # ezc3d's add_parameter stores numbers as FLOAT; force-platform parameters must be INT.
    c3d.add_parameter(group, name, np.array(values, dtype=float))
    c3d["parameters"][group][name]["type"] = ezc3d.ezc3d.INT
    c3d["parameters"][group][name]["value"] = np.array(values, dtype=int)


def write_c3d(path: Path, names: list[str], positions_m: np.ndarray, rate_hz: float, up: str = "+Z",
              plate_force_n: np.ndarray | None = None, plate_cop_m: np.ndarray | None = None,
              plate_centre_m=(0.4, 0.0, 0.0), plate_size_m=(0.9, 0.6)) -> Path:
    """Markers in mm, and optionally one TYPE-2 plate aligned with the lab axes (z up).

    ``plate_force_n`` (n, 3) is the force on the plate in the lab frame and ``plate_cop_m``
    (n, 3) where it acts, on the plate surface (z = 0); the channels are the force and its
    moment about the surface centre (the transducer origin), in N and N.mm.
    """
    c3d = ezc3d.c3d()
    n = positions_m.shape[0]
    c3d["parameters"]["POINT"]["RATE"]["value"] = np.array([rate_hz])
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(names)
    points = np.ones((4, len(names), n))
    points[:3] = np.transpose(positions_m * 1000.0, (2, 1, 0))
    c3d["data"]["points"] = points
    c3d.add_parameter("POINT", "UNITS", "mm")
    c3d.add_parameter("POINT", "X_SCREEN", "+X")
    c3d.add_parameter("POINT", "Y_SCREEN", up)
    if plate_force_n is not None:
        centre = np.asarray(plate_centre_m, float) * 1000.0
        half = np.array([plate_size_m[0], plate_size_m[1], 0.0]) * 500.0
        signs = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
        corners = np.array([centre + half * np.array([sx, sy, 0.0]) for sx, sy in signs]).T
        arm = plate_cop_m * 1000.0 - centre
        moment = np.cross(arm, plate_force_n)  # N.mm about the surface centre
        c3d["parameters"]["ANALOG"]["RATE"]["value"] = np.array([rate_hz])
        c3d["parameters"]["ANALOG"]["LABELS"]["value"] = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
        c3d["parameters"]["ANALOG"]["SCALE"]["value"] = np.ones(6)
        c3d["parameters"]["ANALOG"]["OFFSET"]["value"] = np.zeros(6, dtype=int)
        c3d["data"]["analogs"] = np.concatenate([plate_force_n, moment], axis=1).T[None, :, :]
        _integer_parameter(c3d, "FORCE_PLATFORM", "USED", [1])
        _integer_parameter(c3d, "FORCE_PLATFORM", "TYPE", [2])
        _integer_parameter(c3d, "FORCE_PLATFORM", "ZERO", [1, 0])
        _integer_parameter(c3d, "FORCE_PLATFORM", "CHANNEL", [[1], [2], [3], [4], [5], [6]])
        c3d.add_parameter("FORCE_PLATFORM", "CORNERS", corners.reshape(3, 4, 1))
        c3d.add_parameter("FORCE_PLATFORM", "ORIGIN", np.zeros((3, 1)))
        c3d.add_parameter("FORCE_PLATFORM", "CAL_MATRIX", np.zeros((6, 6, 1)))
    c3d.write(str(path))
    return path
