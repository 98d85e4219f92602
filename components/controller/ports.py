"""The controller port contract shared by every controller FMU (see README.md)."""

from __future__ import annotations

from cosim.fmus.spec import Port

JOINTS = ("ankle", "knee", "hip")

JOINT_STATE_INPUTS = tuple(Port(f"q_{j}", "rad", 0.0, f"{j} joint angle") for j in JOINTS) + tuple(
    Port(f"dq_{j}", "rad/s", 0.0, f"{j} joint velocity") for j in JOINTS
)
TORQUE_OUTPUTS = tuple(Port(f"tau_{j}", "N.m", 0.0, f"{j} joint torque (both legs)") for j in JOINTS)
