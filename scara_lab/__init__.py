"""scara_lab: cubic-spline trajectory generation for a 4-axis SCARA, from theory to controller file.

A Python re-creation of the offline-programming tool of Golin & Guenther
(UFSC), "Desenvolvimento de um gerador de trajetórias para um robô
industrial SCARA".  The pipeline follows the paper:

robot → path → splines → files → transfer → controller

The core (everything but :mod:`scara_lab.course.plots` and :mod:`scara_lab.course.widgets`)
needs only numpy, scipy, sympy and tftpy.
"""

import sys

from .course.compare import ComparisonModel
from .robot_side.controller import (PDGains, RobotController, RunRecord, RunRefusedError,
                                    default_gains, execute)
from .robot_side.dynamics import BlockedJoint, ScaraDynamics
from .controller_files import (ControllerFileError, ReferenceData, read_coefficient_file,
                    read_reference_file, write_coefficient_file, write_reference_file)
from .robot.path import PathPoints, example_path, joint_path, random_path, read_path_csv
from .robot.scara import JOINT_NAMES, JOINT_UNITS, Scara, UnreachableError
from .trajectories import methods
from .trajectories import (FastestTimingError, LimitViolation, Trajectory, best_virtual_points,
                           check_limits, default_virtual_times, fastest_timing, hermite_spline,
                           heuristic_velocities, minimum_time, natural_spline, parabolic_blends,
                           peak_values, plan_trajectory, quintic_spline, sample,
                           scale_to_limits, time_scaled, trapezoidal, trapezoidal_path,
                           virtual_point_spline)
from .course.teach import TeachInModel
from .robot_side.transfer import TftpServerError, TransferError, fetch, serve

__version__ = "0.1.0"

# ``import scara_lab.methods`` reaches the registry, which lives with the methods.
sys.modules[__name__ + ".methods"] = methods

__all__ = [
    "methods",
    "Scara",
    "UnreachableError",
    "JOINT_NAMES",
    "JOINT_UNITS",
    "PathPoints",
    "example_path",
    "random_path",
    "joint_path",
    "Trajectory",
    "natural_spline",
    "virtual_point_spline",
    "default_virtual_times",
    "hermite_spline",
    "heuristic_velocities",
    "quintic_spline",
    "parabolic_blends",
    "trapezoidal",
    "minimum_time",
    "sample",
    "check_limits",
    "scale_to_limits",
    "time_scaled",
    "fastest_timing",
    "best_virtual_points",
    "FastestTimingError",
    "peak_values",
    "LimitViolation",
    "ComparisonModel",
    "TeachInModel",
    "ScaraDynamics",
    "BlockedJoint",
    "execute",
    "RobotController",
    "RunRecord",
    "RunRefusedError",
    "PDGains",
    "default_gains",
    "serve",
    "fetch",
    "TransferError",
    "TftpServerError",
    "ControllerFileError",
    "ReferenceData",
    "write_reference_file",
    "read_reference_file",
    "write_coefficient_file",
    "read_coefficient_file",
    "plan_trajectory",
    "trapezoidal_path",
    "read_path_csv",
]
