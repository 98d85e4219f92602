"""Motion analysis of recorded sit-to-stand (paper, section II).

Marker files (TRC, C3D) → the model's landmarks → sagittal plane → segment lengths and inertial
parameters → least-squares joint angles of the 3-R model → zero-phase 6th-order 5 Hz
Butterworth → velocities and accelerations → inertial − gravity wrench at O (Fig. 4), angular
momentum about the CoM (Fig. 5), seat-off and phases, ZMP after seat-off; compared with a
force plate when one is recorded. ``cosim analyze`` runs it from the command line.
"""

from .events import Rise, Sit, detect_movements
from .forces import ForceData, read_forces
from .landmarks import MarkerMap, load_marker_map
from .markers import MarkerData, read_markers, write_trc
from .pipeline import Analysis, AnalysisOptions, analyze_markers, analyze_recording
from .reconstruction import LandmarkModel, Reconstruction, reconstruct_joint_angles
from .segments import SegmentLengths, measure_segment_lengths, parameters_from_lengths, with_segment_lengths

__all__ = [
    "Analysis", "AnalysisOptions", "ForceData", "LandmarkModel", "MarkerData", "MarkerMap", "Reconstruction", "Rise",
    "SegmentLengths", "Sit", "analyze_markers", "analyze_recording", "detect_movements", "load_marker_map",
    "measure_segment_lengths", "parameters_from_lengths", "read_forces", "read_markers", "reconstruct_joint_angles",
    "with_segment_lengths", "write_trc",
]
