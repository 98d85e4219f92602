"""The paper's check of the 3-R model: the same recording reconstructed with 36 DOF.

:func:`analyze_full_body` runs the full-body reconstruction and dynamics on the markers of a
3-R :class:`~components.body.analysis.pipeline.Analysis`, in its sagittal frame (same O, same
axes) and with its filter, so that both wrenches and momenta are on the same frames;
:func:`model_comparison` says how much they differ over each rise (and from the plate when
there is one): the quantitative answer to "is the 3-R model good enough for this rise?".
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from components.body.analysis.pipeline import Analysis

from .dynamics import FullBodyMotion, motion_quantities
from .markermap import FullBodyMarkerMap, choose_full_body_map
from .model import FullBodyModel
from .reconstruction import FullBodyReconstruction, calibrate, reconstruct

WRENCH = ("force_x", "force_y", "moment_z_ankle")


@dataclass(frozen=True)
class FullBodyAnalysis:
    """Full-body reconstruction and dynamics of a recording analysed with the 3-R model."""

    model: FullBodyModel
    marker_map: FullBodyMarkerMap
    reconstruction: FullBodyReconstruction
    motion: FullBodyMotion

    @property
    def weight_n(self) -> float:
        return self.model.params.mass_kg * self.model.params.gravity_m_s2


def analyze_full_body(analysis: Analysis, marker_map: str | Path | FullBodyMarkerMap | None = None,
                      height_m: float | None = None) -> FullBodyAnalysis:
    """Full-body analysis of the recording behind a 3-R ``analysis``.

    Parameters
    ----------
    analysis : Analysis
        Gives the markers, the subject's mass, the sagittal frame and the filter.
    marker_map : path or FullBodyMarkerMap, optional
        Default: the first shipped map (OpenCap, Plug-in Gait) that fits the markers.
    height_m : float, optional
        Stature; default: from the measured segment scales.
    """
    chosen = choose_full_body_map(analysis.markers.names, analysis.markers.source, marker_map)
    up = int(np.argmax(np.abs(analysis.frame.vertical)))  # the lab axis the 3-R analysis took as up
    model, measured = calibrate(analysis.markers, chosen, analysis.params.mass_kg, height_m,
                                analysis.params.gravity_m_s2, up)
    reconstruction = reconstruct(model, measured, analysis.markers.source)
    motion = motion_quantities(model, analysis.markers.time_s, reconstruction.q, analysis.markers.rate_hz,
                               analysis.frame, analysis.options.cutoff_hz, analysis.options.filter_order)
    return FullBodyAnalysis(model, chosen, reconstruction, motion)


def _difference(a: np.ndarray, b: np.ndarray, weight: float) -> dict:
    d = a - b
    rms = np.sqrt(np.mean(d**2, axis=0))
    peak = np.max(np.abs(d), axis=0)
    out = {}
    for i, name in enumerate(WRENCH):
        unit, scale = ("N.m", 1.0) if i == 2 else ("BW", 1.0 / weight)
        out[f"{name}_rms"] = {"value": float(rms[i] * scale), "unit": unit}
        out[f"{name}_max"] = {"value": float(peak[i] * scale), "unit": unit}
    return out


def model_comparison(analysis: Analysis, full: FullBodyAnalysis) -> dict:
    """3-R against full-body wrench and momentum over each rise and the whole record (JSON-ready).

    Forces in body weights (BW), moments at O in N.m, angular momentum in kg.m2/s; with a
    plate, each model's RMS difference from it as well.
    """
    t = analysis.markers.time_s
    weight = analysis.weight_n
    three, fb = analysis.motion, full.motion

    def window_entry(mask: np.ndarray) -> dict:
        entry = _difference(three.wrench[mask], fb.wrench[mask], weight)
        dh = three.angular_momentum_com[mask] - fb.angular_momentum_com[mask]
        entry["angular_momentum_com_rms"] = {"value": float(np.sqrt(np.mean(dh**2))), "unit": "kg.m2/s"}
        entry["angular_momentum_com_max"] = {"value": float(np.max(np.abs(dh))), "unit": "kg.m2/s"}
        entry["com_distance_rms"] = {"value": float(np.sqrt(np.mean(np.sum((three.com_m[mask] - fb.com_m[mask]) ** 2,
                                                                           axis=1)))), "unit": "m"}
        if analysis.plate is not None:
            entry["plate_vs_3r"] = _difference(three.wrench[mask], analysis.plate.wrench[mask], weight)
            entry["plate_vs_full_body"] = _difference(fb.wrench[mask], analysis.plate.wrench[mask], weight)
        return entry

    rises = []
    for k, rise in enumerate(analysis.rises, start=1):
        mask = (t >= rise.onset_s) & (t <= rise.standing_s)
        rises.append({"rise": k, "onset_s": rise.onset_s, "standing_s": rise.standing_s, "complete": rise.complete,
                      **window_entry(mask)})
    return {"whole_record": window_entry(np.ones(len(t), bool)), "rises": rises}


def full_body_summary(full: FullBodyAnalysis) -> dict:
    """Model, reconstruction and dynamics figures of the full-body analysis (JSON-ready)."""
    p, rec = full.model.params, full.reconstruction
    return {
        "marker_map": full.marker_map.name,
        "dof": {"virtual": 6, "actuated": p.n_dof - 6},
        "subject": {"mass_kg": p.mass_kg, "model_height_m": p.height_m},
        "segment_scales": dict(p.scales),
        "reconstruction": {
            "markers": list(rec.marker_names),
            "residual_rms_m": {"value": rec.overall_rms_m, "unit": "m"},
            "residual_frame_rms_max_m": {"value": float(np.nanmax(rec.residual_rms_m)), "unit": "m"},
            "per_marker_rms_m": rec.marker_rms_m,
            "evaluations_per_frame_mean": float(rec.iterations.mean()),
        },
        "mean_vertical_force_bw": {"value": float(full.motion.wrench[:, 1].mean() / full.weight_n), "unit": "BW"},
    }
