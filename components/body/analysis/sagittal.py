"""The plane of motion: a sagittal frame found from the data, and the projection onto it.

The frame is the model's world frame of ``docs/conventions.md``: origin O on the floor under
the (mean) ankle, x anterior, y up. Up is the lab's vertical axis (known from the file); the
anterior direction is the horizontal direction along which the hip and shoulder moved most
(first principal axis of their horizontal displacement), signed so that the knees lie in front
of the ankles on average, which holds for any recording that includes sitting.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SagittalFrame:
    """Orthonormal frame of the plane of motion, in lab coordinates.

    Attributes
    ----------
    origin_m : (3,) float, m
        O: the ankle's mean position projected on the floor.
    anterior, vertical, lateral : (3,) float
        Unit vectors: x (forward), y (up) and z = x × y.
    out_of_plane_rms_m : float
        RMS distance of the landmarks' motion from the plane (how planar the movement is).
    """

    origin_m: np.ndarray
    anterior: np.ndarray
    vertical: np.ndarray
    lateral: np.ndarray
    out_of_plane_rms_m: float = 0.0

    def project(self, points_m: np.ndarray) -> np.ndarray:
        """Lab points (..., 3) m to sagittal coordinates (..., 2) m: (x anterior, y up)."""
        relative = np.asarray(points_m, float) - self.origin_m
        return np.stack([relative @ self.anterior, relative @ self.vertical], axis=-1)

    def project_vector(self, vectors: np.ndarray) -> np.ndarray:
        """Lab free vectors (..., 3) to (..., 2) sagittal components (no origin shift)."""
        vectors = np.asarray(vectors, float)
        return np.stack([vectors @ self.anterior, vectors @ self.vertical], axis=-1)

    def moment_z(self, points_m: np.ndarray, forces_n: np.ndarray) -> np.ndarray:
        """Moment about +z at O (N.m) of forces (..., 3) N applied at lab points (..., 3) m."""
        arm = np.asarray(points_m, float) - self.origin_m
        return np.cross(arm, np.asarray(forces_n, float)) @ self.lateral


def fit_sagittal_frame(landmarks: dict[str, np.ndarray], vertical_axis: int, floor_height_m: float = 0.0,
                       anterior: np.ndarray | None = None) -> SagittalFrame:
    """Find the plane of motion from landmark trajectories.

    Parameters
    ----------
    landmarks : dict of str to (n, 3) float, m
        Lab-frame trajectories with at least ``ankle``, ``knee`` and ``hip``.
    vertical_axis : int
        Lab axis (0, 1, 2) pointing up.
    floor_height_m : float
        Floor level along the vertical axis, m.
    anterior : (3,) float, optional
        Forward direction, when known; else found from the data. Its vertical part is dropped.

    Returns
    -------
    SagittalFrame
    """
    up = np.zeros(3)
    up[vertical_axis] = 1.0
    horizontal = lambda v: v - np.outer(v @ up, up) if v.ndim == 2 else v - (v @ up) * up  # noqa: E731

    if anterior is None:
        moving = [landmarks[k] for k in ("hip", "shoulder", "head") if k in landmarks]
        displacement = np.concatenate([horizontal(p - p.mean(axis=0)) for p in moving])
        # The largest right singular vector of the horizontal displacements is the direction
        # of travel of the trunk; the vertical part is zero by construction.
        _, _, vt = np.linalg.svd(displacement, full_matrices=False)
        forward = vt[0]
    else:
        forward = horizontal(np.asarray(anterior, float))
        if not np.linalg.norm(forward) > 1e-9:
            raise ValueError("the anterior direction must have a horizontal part")
    forward = forward / np.linalg.norm(forward)
    # Only a direction found from the data has an arbitrary sign; a given one is kept.
    if anterior is None and np.mean(horizontal(landmarks["knee"] - landmarks["ankle"]) @ forward) < 0:
        forward = -forward
    lateral = np.cross(forward, up)

    ankle_mean = landmarks["ankle"].mean(axis=0)
    origin = ankle_mean - (ankle_mean @ up - floor_height_m) * up
    spread = np.concatenate([(p - p.mean(axis=0)) @ lateral for p in landmarks.values()])
    return SagittalFrame(origin, forward, up, lateral, float(np.sqrt(np.mean(spread**2))))
