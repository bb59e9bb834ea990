# shortcut: scara_lab.minimum_time
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def move_duration(
# target: move_duration
# expect: uses scara_lab.minimum_time
def move_duration(q0, qf, vmax, amax):
    return float(np.max(sl.minimum_time(np.abs(np.subtract(qf, q0)), vmax, amax)))
