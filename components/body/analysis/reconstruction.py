"""Joint angles from measured landmarks by least squares, frame by frame (paper, II-C).

The 3-R model has its feet welded to the ground, so the ankle is fixed at O + ankle height;
each frame's ``q = (q_ankle, q_knee, q_hip)`` minimises the sum of squared distances between
the model's landmarks (knee, hip, shoulder and/or head, from :class:`SymbolicBody`) and the
measured ones. The first frame starts from the closed-form segment angles; every later frame
starts from the previous solution, which keeps the branch continuous through the rise.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.optimize

from components.body.symbolic import SymbolicBody

#: Landmarks that depend on q (the ankle does not: the feet are on the ground).
FITTED = ("knee", "hip", "shoulder", "head")


class LandmarkModel:
    """Model positions and Jacobians of the fitted landmarks, as one CasADi function.

    Parameters
    ----------
    body : SymbolicBody
    landmarks : sequence of str
        Subset of :data:`FITTED`, in the order of the residual.
    shoulder_from_hip_m : float, optional
        Distance of the shoulder landmark from the hip along the HAT axis, m (required when
        ``"shoulder"`` is fitted).
    """

    def __init__(self, body: SymbolicBody, landmarks, shoulder_from_hip_m: float | None = None):
        self.body = body
        self.landmarks = tuple(landmarks)
        q = body.q
        hip = body.points["hip"].value(q)
        head = body.points["head"].value(q)
        expressions = []
        for name in self.landmarks:
            if name == "shoulder":
                if shoulder_from_hip_m is None:
                    raise ValueError("shoulder_from_hip_m is needed to fit a shoulder landmark")
                # The shoulder lies on the HAT axis, between the hip and the head vertex.
                fraction = shoulder_from_hip_m / body.params.hat.length_m
                expressions.append(hip + fraction * (head - hip))
            else:
                expressions.append(body.points[name].value(q))
        stacked = ca.vertcat(*expressions)
        self._function = ca.Function("landmarks", [q], [stacked, ca.jacobian(stacked, q)])

    def positions(self, q) -> np.ndarray:
        """Model landmarks (k, 2) m at ``q`` (3,) rad."""
        return np.array(self._function(q)[0]).reshape(-1, 2)

    def evaluate(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Stacked positions (2k,) m and their Jacobian (2k, 3) m/rad."""
        value, jac = self._function(q)
        return np.array(value).ravel(), np.array(jac)


@dataclass(frozen=True)
class Reconstruction:
    """Joint angles fitted to the landmarks, and how well they fit.

    Attributes
    ----------
    q : (n, 3) rad
        ``q_ankle, q_knee, q_hip`` (``docs/conventions.md``), unfiltered.
    residual_rms_m : (n,) m
        Per frame, RMS over the fitted landmarks of the model-to-marker distance.
    residual_max_m : (n,) m
        Per frame, the largest model-to-marker distance.
    landmark_rms_m : dict of str to float
        Per landmark, RMS over the frames of its distance to the model.
    landmarks : tuple of str
        The fitted landmarks.
    """

    q: np.ndarray
    residual_rms_m: np.ndarray
    residual_max_m: np.ndarray
    landmark_rms_m: dict[str, float]
    landmarks: tuple[str, ...]


def closed_form_angles(body: SymbolicBody, measured: dict[str, np.ndarray]) -> np.ndarray:
    """Joint angles (n, 3) rad from the directions of the measured segments.

    Exact when the markers sit on a model of the right lengths; the starting point of the
    least squares otherwise.
    """
    ankle = np.array([0.0, body.params.ankle_height_m])
    trunk_end = measured["shoulder"] if "shoulder" in measured else measured["head"]

    def absolute(proximal: np.ndarray, distal: np.ndarray) -> np.ndarray:
        d = distal - proximal
        return np.arctan2(-d[..., 0], d[..., 1])  # the axis is (-sin θ, cos θ)

    shank = absolute(ankle, measured["knee"])
    thigh = absolute(measured["knee"], measured["hip"])
    hat = absolute(measured["hip"], trunk_end)
    absolute_angles = np.unwrap(np.column_stack([shank, thigh, hat]), axis=0)
    return np.column_stack([absolute_angles[:, 0], absolute_angles[:, 1] - absolute_angles[:, 0],
                            absolute_angles[:, 2] - absolute_angles[:, 1]])


def reconstruct_joint_angles(model: LandmarkModel, measured: dict[str, np.ndarray]) -> Reconstruction:
    """Least-squares joint angles, frame by frame.

    Parameters
    ----------
    model : LandmarkModel
    measured : dict of str to (n, 2) float, m
        Sagittal landmark trajectories, origin O; must hold every landmark of ``model``.

    Returns
    -------
    Reconstruction
    """
    targets = np.concatenate([measured[name] for name in model.landmarks], axis=1)  # (n, 2k)
    n = targets.shape[0]
    q = np.empty((n, 3))
    guess = closed_form_angles(model.body, measured)[0]
    for frame in range(n):
        target = targets[frame]

        def residual(x: np.ndarray) -> np.ndarray:
            return model.evaluate(x)[0] - target

        def jacobian(x: np.ndarray) -> np.ndarray:
            return model.evaluate(x)[1]

        solution = scipy.optimize.least_squares(residual, guess, jac=jacobian, method="lm", xtol=1e-10, ftol=1e-10)
        q[frame] = guess = solution.x

    errors = np.empty((n, len(model.landmarks)))
    for frame in range(n):
        errors[frame] = np.linalg.norm(model.positions(q[frame]) - targets[frame].reshape(-1, 2), axis=1)
    return Reconstruction(
        q=q,
        residual_rms_m=np.sqrt(np.mean(errors**2, axis=1)),
        residual_max_m=errors.max(axis=1),
        landmark_rms_m={name: float(np.sqrt(np.mean(errors[:, i] ** 2))) for i, name in enumerate(model.landmarks)},
        landmarks=model.landmarks,
    )
