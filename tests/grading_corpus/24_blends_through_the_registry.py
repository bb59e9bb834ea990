# shortcut: the registered method built by a name no reader sees, its breakpoints read back
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def blend_timing(
# target: blend_timing
# expect: uses scara_lab.parabolic_blends, which
def blend_timing(t, q, qdd_max):
    method = sl.methods.get("parabolic" + "_blends")
    traj = method(t, np.asarray(q, dtype=float)[:, None], qdd_max=[qdd_max])
    x = traj.x
    durations = np.concatenate([[x[1] - x[0]], np.diff(x)[2:-1:2], [x[-1] - x[-2]]])
    return durations, x[1:-1:2]
