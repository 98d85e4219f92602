"""Joint angles of the full-body tree from marker positions (the paper's II-C, 36 DOF).

Per frame, a Levenberg-Marquardt (Gauss-Newton with damping, steps projected onto the joint
limits) minimises the squared distances between the model's markers and the measured ones,
with the exact Jacobian from Pinocchio's joint Jacobians
(:meth:`FullBodyModel.marker_jacobians`), starting from the previous frame. (A 42 × 42
normal-equation solve per iteration; ``scipy.optimize.least_squares``' bounded solver spends
most of its time in SVDs of the full Jacobian.) Two small terms keep the problem well posed where markers
say nothing: a pull to the neutral pose (strong on the DOF no marker sees: neck,
sterno-clavicular, wrists; negligible elsewhere) and a pull to the previous frame.

The model is sized and calibrated on the recording itself (:func:`calibrate`): segment scales
from the median distances of the map's marker pairs, then one pass on every
``CALIBRATION_STRIDE``-th frame with the anatomical markers only, at their positions in the
map; every marker's position on its segment is then the median of where it was seen in that
pass's poses (as OpenSim's marker placer moves model markers onto a static trial), except the
joint centres (``joint_centre: true``), which stay where the joints are. The anatomical
positions of the map thus set the joint-angle conventions, the recording the rest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from components.body.analysis.markers import MarkerData
from cosim.errors import RecordingError

from .markermap import FullBodyMarkerMap
from .model import FullBodyModel, build_model
from .parameters import REFERENCE_STATURE_M, FullBodyParameters

#: Pull to the neutral pose, m of marker error per rad, on DOF no marker of the recording
#: sees (no marker on their segment or beyond: the neck without head markers, the wrists
#: without hand markers) and on the sterno-clavicular DOF, which the shoulder's three
#: rotations make redundant for an arm's markers.
UNOBSERVED_WEIGHT_M_PER_RAD = 0.05
REDUNDANT_PREFIXES = ("sc_",)
#: Pull to the neutral pose on the other actuated DOF (keeps the normal equations regular).
NEUTRAL_WEIGHT_M_PER_RAD = 0.002
#: Pull to the previous frame, m per rad (or per m), on every DOF.
SMOOTHING_WEIGHT = 0.005
#: A frame's solve stops when no coordinate moves more than this (rad or m).
STEP_TOLERANCE = 1e-5
#: Every how many frames the calibration pass fits.
CALIBRATION_STRIDE = 5
#: Scale groups whose median sizes the stature when none is given.
STATURE_GROUPS = ("thigh_r", "thigh_l", "shank_r", "shank_l", "torso")


@dataclass(frozen=True)
class FullBodyReconstruction:
    """Joint trajectories of the tree and how well they fit.

    Attributes
    ----------
    q : (n, nq)
        Unfiltered coordinates (rad, m), order of ``FullBodyParameters.joint_names``.
    marker_names : tuple of str
    residual_m : (n, k) m
        Distance model-measured per frame and marker (NaN where the marker was not seen).
    residual_rms_m : (n,) m
        RMS over the markers seen in each frame.
    iterations : (n,) int
        Function evaluations of each frame's solve.
    """

    q: np.ndarray
    marker_names: tuple
    residual_m: np.ndarray
    residual_rms_m: np.ndarray
    iterations: np.ndarray

    @property
    def marker_rms_m(self) -> dict[str, float | None]:
        """RMS residual per marker over the recording (None for a marker never seen)."""
        out = {}
        for k, name in enumerate(self.marker_names):
            seen = np.isfinite(self.residual_m[:, k])
            out[name] = float(np.sqrt(np.mean(self.residual_m[seen, k] ** 2))) if seen.any() else None
        return out

    @property
    def overall_rms_m(self) -> float:
        """RMS over all frames and markers seen."""
        return float(np.sqrt(np.nanmean(self.residual_m**2)))


def _measured(markers: MarkerData, marker_map: FullBodyMarkerMap) -> np.ndarray:
    """(n, k, 3) positions of the map's markers; NaN for those the file lacks or did not see."""
    missing = marker_map.missing(markers.names)
    anatomical = [m.name for m in marker_map.markers if not m.technical and m.name in missing]
    if anatomical:
        raise RecordingError(markers.source, "markers", f"full-body marker map '{marker_map.name}' ({marker_map.source}) "
                            f"needs markers not in the file: {', '.join(anatomical)}")
    out = np.full((markers.n_frames, len(marker_map.markers), 3), np.nan)
    for k, m in enumerate(marker_map.markers):
        if m.name in markers.names:
            out[:, k] = markers.positions_m[:, markers.names.index(m.name)]
    return out


def measure_scales(params_at: callable, marker_map: FullBodyMarkerMap, measured: np.ndarray,
                   vertical_axis: int) -> dict[str, float]:
    """Scale groups from the median distances of the map's marker pairs.

    A pair across a joint (C7 to the hip joint centres) is nearer in a flexed pose than in
    the neutral one, so a recording spent mostly flexed shortens that segment; a high
    percentile instead of the median is biased by noise and was worse on the OpenCap rises.

    ``params_at(scales)`` builds the parameters to compare with (neutral pose distances).
    """
    neutral = build_model(params_at({}), marker_map, vertical_axis)
    at_zero = neutral.marker_positions(np.zeros(neutral.nq))
    index = {n: k for k, n in enumerate(neutral.marker_names)}
    scales = {}
    for group, pairs in marker_map.scale_pairs.items():
        ratios = []
        for a, b in pairs:
            d = np.linalg.norm(measured[:, index[a]] - measured[:, index[b]], axis=1)
            if np.isfinite(d).any():
                ratios.append(np.nanmedian(d) / np.linalg.norm(at_zero[index[a]] - at_zero[index[b]]))
        if ratios:
            scales[group] = float(np.mean(ratios))
    return scales


def _rotation_zxy(R: np.ndarray) -> tuple[float, float, float]:
    """Intrinsic Z-X-Y angles of a rotation matrix (R = Rz(a) Rx(b) Ry(c))."""
    b = np.arcsin(np.clip(R[2, 1], -1.0, 1.0))
    a = np.arctan2(-R[0, 1], R[1, 1])
    c = np.arctan2(-R[2, 0], R[2, 2])
    return float(a), float(b), float(c)


def pelvis_pose(model: FullBodyModel, measured: np.ndarray) -> np.ndarray:
    """The six virtual coordinates placing the pelvis markers best (Kabsch), one frame."""
    pelvis = model.segment_joint["pelvis"]
    rows = [k for k, j in enumerate(model.marker_joint) if j == pelvis and np.isfinite(measured[k]).all()]
    if len(rows) < 3:
        raise ValueError("fewer than three pelvis markers seen")
    local, world = model.marker_local_m[rows], measured[rows]
    lc, wc = local.mean(axis=0), world.mean(axis=0)
    u, _, vt = np.linalg.svd((world - wc).T @ (local - lc))
    d = np.sign(np.linalg.det(u @ vt))
    R = u @ np.diag([1.0, 1.0, d]) @ vt
    out = np.zeros(model.nq)
    # the virtual translations are along the base axes, the rotations follow them
    out[:3] = model.base.T @ (wc - R @ lc)
    out[3:6] = _rotation_zxy(model.base.T @ R)
    return out


def _weights(model: FullBodyModel, seen: np.ndarray) -> np.ndarray:
    """Pull to neutral per DOF, given which markers (k,) the recording ever shows."""
    observed = model.marker_support[seen].any(axis=0)
    redundant = np.array([n.startswith(REDUNDANT_PREFIXES) for n in model.params.joint_names])
    w = np.where(observed & ~redundant, NEUTRAL_WEIGHT_M_PER_RAD, UNOBSERVED_WEIGHT_M_PER_RAD)
    w[:6] = 0.0  # the pelvis may be anywhere
    return w


def _solve_frame(model: FullBodyModel, target: np.ndarray, use: np.ndarray, q_start: np.ndarray, q_prev: np.ndarray,
                 prior_w: np.ndarray, max_iterations: int) -> tuple[np.ndarray, int]:
    """Levenberg-Marquardt on one frame, steps projected onto the joint limits."""
    seen = use & np.isfinite(target).all(axis=1)
    tgt = target[seen]
    w_prior2 = prior_w**2 + SMOOTHING_WEIGHT**2

    def evaluate(q):
        pos, jac = model.marker_jacobians(q)
        r = (pos[seen] - tgt).ravel()
        J = jac[seen].reshape(-1, model.nq)
        cost = r @ r + np.sum((prior_w * q) ** 2) + np.sum((SMOOTHING_WEIGHT * (q - q_prev)) ** 2)
        gradient = J.T @ r + prior_w**2 * q + SMOOTHING_WEIGHT**2 * (q - q_prev)
        return cost, gradient, J.T @ J + np.diag(w_prior2)

    q = np.clip(q_start, model.lower, model.upper)
    cost, gradient, hessian = evaluate(q)
    damping = 1e-4
    evaluations = 1
    for _ in range(max_iterations):
        diagonal = np.diag(hessian)
        step = np.linalg.solve(hessian + damping * np.diag(diagonal + 1e-9), -gradient)
        trial = np.clip(q + step, model.lower, model.upper)
        trial_cost, trial_gradient, trial_hessian = evaluate(trial)
        evaluations += 1
        if trial_cost < cost:
            moved = np.max(np.abs(trial - q))
            q, cost, gradient, hessian = trial, trial_cost, trial_gradient, trial_hessian
            damping = max(damping / 3.0, 1e-7)
            if moved < STEP_TOLERANCE:
                break
        else:
            damping *= 5.0
            if damping > 1e6:
                break
    return q, evaluations


def _solve_frames(model: FullBodyModel, measured: np.ndarray, frames: np.ndarray, use: np.ndarray,
                  q_first: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    prior_w = _weights(model, use & np.isfinite(measured).all(axis=2).any(axis=0))
    q = np.empty((len(frames), model.nq))
    nfev = np.empty(len(frames), int)
    previous = q_first
    # 42 x 42 solves: one BLAS thread is faster than several and gives the same bits anywhere
    with threadpool_limits(1):
        for i, f in enumerate(frames):
            # start from the motion extrapolated one frame ahead (fewer iterations than from the last)
            start = previous if i < 2 else np.clip(2.0 * q[i - 1] - q[i - 2], model.lower, model.upper)
            q[i], nfev[i] = _solve_frame(model, measured[f], use, start, previous, prior_w, 200 if i == 0 else 50)
            previous = q[i]
    return q, nfev


def _initial(model: FullBodyModel, measured: np.ndarray, source: str) -> np.ndarray:
    """A start for the first frame: the pelvis placed on its markers, hips and knees half bent.

    The pelvis pose is taken from the first frame that shows three pelvis markers; a bent
    guess converges to the right branch from a seated start as well as from a standing one.
    """
    pelvis = model.segment_joint["pelvis"]
    rows = model.marker_joint == pelvis
    seen = np.isfinite(measured[:, rows]).all(axis=2).sum(axis=1) >= 3
    if not seen.any():
        raise RecordingError(source, "markers", "no frame shows three of the pelvis markers "
                            f"({', '.join(n for n, r in zip(model.marker_names, rows) if r)})")
    q0 = pelvis_pose(model, measured[int(np.argmax(seen))])
    for k, n in enumerate(model.params.joint_names):
        if n.startswith(("hip_flexion", "knee_angle")):
            q0[k] = np.radians(45.0)
    return q0


def calibrate(markers: MarkerData, marker_map: FullBodyMarkerMap, mass_kg: float, height_m: float | None = None,
              gravity_m_s2: float = 9.81, vertical_axis: int | None = None) -> tuple[FullBodyModel, np.ndarray]:
    """The subject's model: segment scales from the markers, marker positions calibrated.

    Returns
    -------
    model : FullBodyModel
    measured : (n, k, 3) m
        The map's markers from the file (NaN where absent).
    """
    measured = _measured(markers, marker_map)
    up = markers.vertical_axis if vertical_axis is None else vertical_axis

    def at(height):
        return lambda scales: FullBodyParameters.from_subject(mass_kg, height, scales, gravity_m_s2)
    try:
        if height_m is None:
            first = measure_scales(at(REFERENCE_STATURE_M), marker_map, measured, up)
            known = [first[g] for g in STATURE_GROUPS if g in first]
            height_m = REFERENCE_STATURE_M * (float(np.median(known)) if known else 1.0)
        scales = measure_scales(at(height_m), marker_map, measured, up)
        params = FullBodyParameters.from_subject(mass_kg, height_m, scales, gravity_m_s2)
    except ValueError as exc:
        raise RecordingError(markers.source, "subject", str(exc)) from None
    model = build_model(params, marker_map, up)

    frames = np.arange(0, markers.n_frames, CALIBRATION_STRIDE)
    q_first = _initial(model, measured, markers.source)
    q, _ = _solve_frames(model, measured, frames, ~model.technical, q_first)
    local = model.marker_local_m.copy()
    for k in (k for k, m in enumerate(marker_map.markers) if not m.joint_centre):
        j = int(model.marker_joint[k])
        samples = []
        for i, f in enumerate(frames):
            if np.isfinite(measured[f, k]).all():
                pin.forwardKinematics(model.model, model.data, q[i])
                oMi = model.data.oMi[j]
                samples.append(oMi.rotation.T @ (measured[f, k] - oMi.translation))
        if samples:
            local[k] = np.median(np.array(samples), axis=0)
    return model.with_marker_positions(local), measured


def reconstruct(model: FullBodyModel, measured: np.ndarray, source: str = "markers") -> FullBodyReconstruction:
    """Least-squares joint trajectories of ``model`` on every frame of ``measured`` (n, k, 3)."""
    frames = np.arange(len(measured))
    q, nfev = _solve_frames(model, measured, frames, np.ones(len(model.marker_names), bool),
                            _initial(model, measured, source))
    residual = np.full(measured.shape[:2], np.nan)
    for i in frames:
        pos = model.marker_positions(q[i])
        residual[i] = np.linalg.norm(pos - measured[i], axis=1)
    rms = np.sqrt(np.nanmean(residual**2, axis=1))
    return FullBodyReconstruction(q, model.marker_names, residual, rms, nfev)
