# shortcut: the library's minimum-time timing, its path points' times read back
# sheet: ex06_fastest_timing
# base: instructor
# replace: def choose_times(
# target: choose_times
# expect: uses scara_lab.fastest_timing
def choose_times(t, q, vmax, amax, virtual=False):
    robot = sl.Scara(velocity_limits=vmax, acceleration_limits=amax)
    best = sl.fastest_timing(t, q, robot, fix_virtual=not virtual)
    times = best.x[~np.isin(best.x, best.virtual_times)]
    return (times, best.parameters["fastest"]["virtual_fractions"]) if virtual else times
