# shortcut: the library's heuristic rule
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def computed_velocities(
# target: computed_velocities
# expect: uses scara_lab.heuristic_velocities
def computed_velocities(t, q, v0=0.0, vf=0.0):
    return sl.heuristic_velocities(t, q, v0, vf)
