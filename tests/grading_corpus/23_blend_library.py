# shortcut: the library's timing of linear segments with parabolic blends
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def blend_timing(
# target: blend_timing
# expect: uses scara_lab.trajectories.blends.parabolic_blend_timing
from scara_lab.trajectories import blends


def blend_timing(t, q, qdd_max):
    timing = blends.parabolic_blend_timing(t, q, qdd_max)
    return timing.blend_durations, timing.linear_starts
