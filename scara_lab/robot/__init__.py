"""The robot: the SCARA's parameters and kinematics, and path points in its workspace.

Section 3 of the paper: the user places timed Cartesian points; inverse
kinematics turns them into joint positions (:mod:`.scara`, :mod:`.path`).
"""

from .path import PathPoints, example_path, joint_path, random_path
from .scara import JOINT_NAMES, JOINT_UNITS, POSE_NAMES, Elbow, Scara, UnreachableError

__all__ = ["Scara", "UnreachableError", "Elbow", "JOINT_NAMES", "JOINT_UNITS", "POSE_NAMES",
           "PathPoints", "example_path", "joint_path", "random_path"]
