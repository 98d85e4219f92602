"""The full-body tree as a Pinocchio model, with its markers.

Pinocchio (``pin`` on PyPI) supplies the rigid-body algorithms: forward kinematics and joint
Jacobians for the reconstruction, RNEA/ABA and the centroidal momentum and its derivative
for the dynamics. Every DOF is a one-axis joint (``JointModelPX/PY/PZ`` and
``JointModelRevoluteUnaligned``), so the configuration is a plain vector of angles and
translations, ``nq == nv``, with box limits; segments with several DOF hang on massless
intermediate bodies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .markermap import FullBodyMarkerMap
from .parameters import REFERENCE_STATURE_M, FullBodyParameters


def _joint_model(joint) -> pin.JointModel:
    axis = np.asarray(joint.axis, float)
    if joint.prismatic:
        return {0: pin.JointModelPX, 1: pin.JointModelPY, 2: pin.JointModelPZ}[int(np.argmax(np.abs(axis)))]()
    return pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis))


@dataclass
class FullBodyModel:
    """Pinocchio model and data of a :class:`FullBodyParameters`, and its markers.

    Attributes
    ----------
    params : FullBodyParameters
    model, data : pinocchio.Model, pinocchio.Data
    segment_joint : dict of str to int
        Pinocchio joint carrying each segment (the last of its DOF).
    marker_names : tuple of str
    marker_joint : (k,) int
        Joint of each marker's segment.
    marker_local_m : (k, 3) m
        Marker positions in their segment's frame (scaled).
    technical : (k,) bool
        Cluster markers (positions calibrated on the recording).
    lower, upper : (nq,)
        Joint limits.
    base : (3, 3)
        Lab orientation of the virtual DOF's axes (:func:`base_rotation`).
    """

    params: FullBodyParameters
    model: pin.Model
    data: pin.Data
    segment_joint: dict
    marker_names: tuple
    marker_joint: np.ndarray
    marker_local_m: np.ndarray
    technical: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    base: np.ndarray

    @property
    def nq(self) -> int:
        return self.model.nq

    def with_marker_positions(self, local_m: np.ndarray) -> "FullBodyModel":
        """The same model with other marker positions (the calibrated clusters)."""
        return FullBodyModel(self.params, self.model, self.model.createData(), self.segment_joint, self.marker_names,
                             self.marker_joint, np.array(local_m, float), self.technical, self.lower, self.upper,
                             self.base)

    def __post_init__(self):
        # Which DOF move each marker (the support of its joint), for the world Jacobian.
        self._support = np.zeros((len(self.marker_joint), self.model.nv))
        for k, j in enumerate(self.marker_joint):
            for i in self.model.supports[int(j)]:
                if i > 0:
                    self._support[k, self.model.idx_vs[i]] = 1.0
        self._joints, self._marker_slot = np.unique(self.marker_joint, return_inverse=True)

    @property
    def marker_support(self) -> np.ndarray:
        """(k, nv) bool: which DOF move each marker."""
        return self._support > 0.5

    def _positions(self) -> np.ndarray:
        rotations = np.array([self.data.oMi[int(j)].rotation for j in self._joints])[self._marker_slot]
        origins = np.array([self.data.oMi[int(j)].translation for j in self._joints])[self._marker_slot]
        return np.einsum("kij,kj->ki", rotations, self.marker_local_m) + origins

    def marker_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (k, 3) m of the markers at configuration ``q``."""
        pin.forwardKinematics(self.model, self.data, q)
        return self._positions()

    def marker_jacobians(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Marker positions (k, 3) and their Jacobians (k, 3, nv) at ``q``.

        From Pinocchio's joint Jacobians in the world frame (spatial velocities at the lab
        origin, one column per DOF): the velocity of a point p moved by DOF i is
        v_i + ω_i × p, for the DOF in the support of the point's joint.
        """
        J = pin.computeJointJacobians(self.model, self.data, q)
        positions = self._positions()
        (vx, vy, vz), (wx, wy, wz) = J[:3], J[3:]  # rows (nv,)
        px, py, pz = (positions[:, i, None] for i in range(3))  # (k, 1)
        jac = np.stack([vx + wy * pz - wz * py, vy + wz * px - wx * pz, vz + wx * py - wy * px], axis=1)
        return positions, jac * self._support[:, None, :]

    def joint_positions(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World origin (3,) m of every segment (its proximal joint centre)."""
        pin.forwardKinematics(self.model, self.data, q)
        return {name: self.data.oMi[j].translation.copy() for name, j in self.segment_joint.items()}


def base_rotation(vertical_axis: int) -> np.ndarray:
    """Lab orientation of the model's neutral axes: y along the lab's up, x and z the other two.

    The identity for a +Y-up lab (OpenSim's, the TRC default), so that the pelvis angles are
    OpenSim's there; in a +Z-up lab (C3D) x is the lab's y. The virtual rotations then start
    from an upright body whatever the lab, far from the list angle's ±90° singularity.
    """
    R = np.zeros((3, 3))
    R[(vertical_axis + 2) % 3, 0] = 1.0
    R[vertical_axis, 1] = 1.0
    R[:, 2] = np.cross(R[:, 0], R[:, 1])
    return R


def build_model(params: FullBodyParameters, marker_map: FullBodyMarkerMap | None = None,
                vertical_axis: int = 1) -> FullBodyModel:
    """Pinocchio model of ``params`` in a lab frame whose ``vertical_axis`` points up.

    Parameters
    ----------
    params : FullBodyParameters
    marker_map : FullBodyMarkerMap, optional
        Markers to place (scaled like their segment); none when omitted.
    vertical_axis : int
        Lab axis (0, 1, 2) opposite to gravity.
    """
    model = pin.Model()
    model.name = "full_body"
    gravity = np.zeros(3)
    gravity[vertical_axis] = -params.gravity_m_s2
    model.gravity = pin.Motion(gravity, np.zeros(3))
    segment_joint: dict[str, int] = {}
    lower, upper = [], []
    for seg in params.segments:
        parent = 0 if not seg.parent else segment_joint[seg.parent]
        placement = pin.SE3(np.eye(3) if seg.parent else base_rotation(vertical_axis), np.asarray(seg.origin_m, float))
        for k, joint in enumerate(seg.joints):
            if k > 0:
                model.appendBodyToJoint(parent, pin.Inertia.Zero(), pin.SE3.Identity())
            parent = model.addJoint(parent, _joint_model(joint), placement, joint.name)
            placement = pin.SE3.Identity()
            lower.append(joint.lower)
            upper.append(joint.upper)
        inertia = pin.Inertia(seg.mass_kg, np.asarray(seg.com_m, float), np.diag(np.asarray(seg.inertia_kgm2, float)))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        segment_joint[seg.name] = parent
    data = model.createData()

    names, joints, local, technical = [], [], [], []
    if marker_map is not None:
        stature = params.height_m / REFERENCE_STATURE_M
        by_name = {s.name: s for s in params.segments}
        for m in marker_map.markers:
            seg = by_name[m.segment]
            names.append(m.name)
            joints.append(segment_joint[seg.name])
            local.append(np.asarray(m.position_m) * stature * params.scales[seg.scale_group])
            technical.append(m.technical)
    return FullBodyModel(params, model, data, segment_joint, tuple(names), np.array(joints, int),
                         np.array(local, float).reshape(-1, 3), np.array(technical, bool),
                         np.array(lower), np.array(upper), base_rotation(vertical_axis))
