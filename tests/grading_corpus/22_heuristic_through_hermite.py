# shortcut: the Hermite spline fills velocities left free (NaN) by the rule; only the ends to set
# sheet: ex05_hermite_and_blends
# base: instructor
# replace: def computed_velocities(
# target: computed_velocities
# expect: uses scara_lab.hermite_spline
def computed_velocities(t, q, v0=0.0, vf=0.0):
    free = np.full(len(q), np.nan)
    qd = sl.hermite_spline(t, q, free)(t, 1)
    qd[0], qd[-1] = v0, vf
    return qd
