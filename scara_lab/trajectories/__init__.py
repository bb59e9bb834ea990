"""Trajectories through the joint path: the methods, sampling, limits and timing.

Section 2 of the paper (the natural and the virtual-point cubic splines) and
section 1 (the trapezoidal point-to-point move the robot shipped with).
"""
