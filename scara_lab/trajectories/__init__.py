"""Trajectories through the joint path: the methods, sampling, limits and timing.

Section 2 of the paper (the natural and the virtual-point cubic splines),
section 1 (the trapezoidal point-to-point move the robot shipped with) and
the classic alternatives that take section 3's velocities and accelerations
at every path point (Hermite cubics, computed velocities, quintics) or pass
near the via points (linear segments with parabolic blends).  Each
method module registers itself in :mod:`.methods` when it is imported; the
order below is the registry's order.
"""

from . import methods
from .trajectory import MAX_DEGREE, Trajectory
from .natural import natural_spline
from .virtual_points import default_virtual_times, virtual_point_spline
from .point_to_point import minimum_time, trapezoidal, trapezoidal_path
from .hermite import cubic_hermite_coefficients, hermite_spline, heuristic_velocities
from .quintic import quintic_hermite_coefficients, quintic_spline
from .blends import BlendTiming, parabolic_blend_timing, parabolic_blends
from .timing import (LimitViolation, check_limits, peak_values, sample, sample_times,
                     scale_to_limits, time_scaled)
from .plan import plan_trajectory

__all__ = ["methods", "MAX_DEGREE", "Trajectory", "natural_spline", "virtual_point_spline",
           "default_virtual_times", "trapezoidal", "minimum_time", "trapezoidal_path",
           "hermite_spline", "heuristic_velocities", "cubic_hermite_coefficients",
           "quintic_spline", "quintic_hermite_coefficients", "parabolic_blends",
           "parabolic_blend_timing", "BlendTiming",
           "LimitViolation", "check_limits", "peak_values", "sample", "sample_times",
           "scale_to_limits", "time_scaled", "plan_trajectory"]
