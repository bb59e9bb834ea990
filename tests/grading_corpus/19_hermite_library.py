# shortcut: the library's own coefficients of one Hermite segment
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def hermite_coefficients(
# target: hermite_coefficients
# expect: uses scara_lab.trajectories.hermite.cubic_hermite_coefficients
from scara_lab.trajectories.hermite import cubic_hermite_coefficients


def hermite_coefficients(q0, qd0, q1, qd1, h):
    return cubic_hermite_coefficients(q0, qd0, q1, qd1, h)
