"""The motion analysis of the paper's section II, from a marker file to its quantities.

markers → landmarks (mean of both sides, gaps filled or refused) → sagittal plane → segment
lengths and inertial parameters → least-squares joint angles → zero-phase Butterworth →
velocities, accelerations → inertial − gravity wrench at O, angular momentum about the CoM,
rises and seat-off → ZMP after seat-off; with a force recording, the plate's wrench on the
same frames for Fig. 4.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from components.body.anthropometrics import BodyParameters
from components.body.symbolic import SymbolicBody
from components.forceplate.offline import zero_phase_lowpass
from cosim.errors import RecordingError

from .dynamics import ZMP_MIN_FORCE_FRACTION, MotionQuantities, motion_quantities, zero_moment_point
from .events import Rise, Sit, detect_movements, off_seat_mask
from .forces import ForceData, read_forces
from .landmarks import DEFAULT_MAX_GAP_FRAMES, MarkerMap, choose_marker_map, landmark_trajectories
from .markers import MarkerData, read_markers
from .reconstruction import FITTED, LandmarkModel, Reconstruction, reconstruct_joint_angles
from .sagittal import SagittalFrame, fit_sagittal_frame
from .segments import SegmentLengths, measure_segment_lengths, parameters_from_lengths, table_lengths


#: A median knee angle below minus this means the sagittal plane is mirrored.
KNEE_HYPEREXTENSION_RAD = np.radians(10.0)


@dataclass(frozen=True)
class AnalysisOptions:
    """Choices of the analysis; the defaults are the paper's.

    Attributes
    ----------
    cutoff_hz : float
        Low-pass cut-off of the zero-phase Butterworth (5 Hz).
    filter_order : int
        Order of one pass (6).
    max_gap_frames : int
        Longest marker gap interpolated (see :mod:`.landmarks`).
    lengths : {"measured", "table"}
        Segment lengths from the markers, or from the tables for ``height_m``.
    table : {"de_leva", "winter"}
        Anthropometric table of the inertial parameters.
    vertical_axis : {"x", "y", "z"} or None
        Lab up axis; None: from the file (see :mod:`.markers`).
    floor_height_m : float
        Floor level along the lab's vertical axis.
    anterior : (3,) float or None
        Lab direction the subject faces; None: found from the data (see :mod:`.sagittal`).
    """

    cutoff_hz: float = 5.0
    filter_order: int = 6
    max_gap_frames: int = DEFAULT_MAX_GAP_FRAMES
    lengths: str = "measured"
    table: str = "de_leva"
    vertical_axis: str | None = None
    floor_height_m: float = 0.0
    anterior: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Analysis:
    """Everything the analysis found, on the marker frames.

    Attributes
    ----------
    markers : MarkerData
    marker_map : MarkerMap
    frame : SagittalFrame
    landmarks : dict of str to (n, 2) m
        Measured landmarks in the sagittal frame.
    lengths : SegmentLengths
    params : BodyParameters
    reconstruction : Reconstruction
    motion : MotionQuantities
    rises : list of Rise
    sits : list of Sit
    off_seat : (n,) bool
    zmp_x, zmp_valid : (n,) m, 1
    plate : ForceData or None
        Plate wrench filtered like the motion, resampled on the marker frames.
    filled_frames : dict of str to int
        Markers whose gaps were interpolated, and how many frames.
    """

    markers: MarkerData
    marker_map: MarkerMap
    frame: SagittalFrame
    landmarks: dict[str, np.ndarray]
    lengths: SegmentLengths
    params: BodyParameters
    reconstruction: Reconstruction
    motion: MotionQuantities
    rises: list[Rise]
    sits: list[Sit]
    off_seat: np.ndarray
    zmp_x: np.ndarray
    zmp_valid: np.ndarray
    plate: ForceData | None = None
    filled_frames: dict[str, int] = field(default_factory=dict)
    options: AnalysisOptions = AnalysisOptions()

    @property
    def weight_n(self) -> float:
        return self.params.mass_kg * self.params.gravity_m_s2


def analyze_markers(markers: MarkerData, mass_kg: float, height_m: float | None = None,
                    forces: str | Path | ForceData | None = None,
                    marker_map: str | Path | MarkerMap | None = None,
                    options: AnalysisOptions = AnalysisOptions()) -> Analysis:
    """Run the analysis on marker data already read.

    Parameters
    ----------
    markers : MarkerData
    mass_kg : float
        Subject mass, kg.
    height_m : float, optional
        Stature, m. Needed with ``options.lengths == "table"``; with measured lengths it only
        sizes the feet in the tables (default: the model's standing height from the markers).
    forces : path or ForceData, optional
        Plate recording (``.csv`` or ``.c3d``, see :mod:`.forces`).
    marker_map : path or MarkerMap, optional
        Default: the first shipped map whose markers are all in the file.
    options : AnalysisOptions

    Returns
    -------
    Analysis
    """
    if markers.n_frames < 3 * (2 * ((options.filter_order + 1) // 2) + 1) + 1:
        raise RecordingError(markers.source, "data", f"{markers.n_frames} frames are too few to filter")
    chosen = choose_marker_map(markers, marker_map)
    lab, filled = landmark_trajectories(markers, chosen, options.max_gap_frames)
    up = markers.vertical_axis if options.vertical_axis is None else "xyz".index(options.vertical_axis.lower()[-1])
    try:
        frame = fit_sagittal_frame(lab, up, options.floor_height_m,
                                   None if options.anterior is None else np.asarray(options.anterior, float))
    except ValueError as exc:
        raise RecordingError(markers.source, "anterior", str(exc)) from None
    measured = {name: frame.project(p) for name, p in lab.items()}

    if options.lengths == "table":
        if height_m is None:
            raise RecordingError(markers.source, "height", "segment lengths from the tables need the subject's height")
        try:
            params = BodyParameters.from_subject(mass_kg, height_m, options.table)
        except ValueError as exc:
            raise RecordingError(markers.source, "subject", str(exc)) from None
        lengths = table_lengths(params)
    elif options.lengths == "measured":
        lengths = measure_segment_lengths(measured)
        try:
            params = parameters_from_lengths(mass_kg, lengths, height_m, options.table)
        except ValueError as exc:
            raise RecordingError(markers.source, "subject", str(exc)) from None
    else:
        raise RecordingError(markers.source, "lengths", f"expected 'measured' or 'table' (got {options.lengths!r})")

    body = SymbolicBody(params)
    fitted = tuple(name for name in FITTED if name in measured)
    model = LandmarkModel(body, fitted, lengths.shoulder_from_hip_m)
    reconstruction = reconstruct_joint_angles(model, measured)
    # Without joint limits, a mirrored plane fits as well with the knees bending backwards.
    if np.median(reconstruction.q[:, 1]) < -KNEE_HYPEREXTENSION_RAD:
        raise RecordingError(markers.source, "anterior", "the knees bend backwards in this plane: the anterior direction "
                            "is reversed")
    motion = motion_quantities(body, markers.time_s, reconstruction.q, markers.rate_hz,
                               options.cutoff_hz, options.filter_order)

    plate = None
    if forces is not None:
        data = forces if isinstance(forces, ForceData) else read_forces(forces, frame)
        data = data.resampled(markers.time_s)
        wrench = zero_phase_lowpass(data.wrench, markers.rate_hz, options.cutoff_hz, options.filter_order)
        plate = ForceData(data.source, data.time_s, wrench, data.chair_force_y_n, data.rate_hz, data.sign_note)

    weight = params.mass_kg * params.gravity_m_s2
    hip_height = zero_phase_lowpass(measured["hip"][:, 1], markers.rate_hz, options.cutoff_hz, options.filter_order)
    # The ZMP of the whole motion's wrench, for the dynamic seat-off (the feet alone carry it
    # once the seat is unloaded).
    loaded = motion.wrench[:, 1] > ZMP_MIN_FORCE_FRACTION * weight
    zmp_all = np.where(loaded, motion.wrench[:, 2] / np.where(loaded, motion.wrench[:, 1], 1.0), np.nan)
    rises, sits = detect_movements(markers.time_s, hip_height, motion.hat_angle,
                                   None if plate is None else plate.chair_force_y_n, weight,
                                   zmp_all, (params.heel_x_m, params.toe_x_m))
    off_seat = off_seat_mask(markers.time_s, rises, sits)
    zmp_x, zmp_valid = zero_moment_point(motion.wrench, off_seat, weight)
    return Analysis(markers, chosen, frame, measured, lengths, params, reconstruction, motion, rises, sits,
                    off_seat, zmp_x, zmp_valid, plate, filled, options)


def analyze_recording(markers_path: str | Path, mass_kg: float, height_m: float | None = None,
                      forces: str | Path | None = None, marker_map: str | Path | None = None,
                      options: AnalysisOptions = AnalysisOptions()) -> Analysis:
    """Read a ``.trc`` or ``.c3d`` marker file and run :func:`analyze_markers` on it."""
    markers = read_markers(markers_path, options.vertical_axis)
    return analyze_markers(markers, mass_kg, height_m, forces, marker_map, options)
