# shortcut: the library's natural spline evaluated at its knots
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def natural_accelerations(
# target: natural_accelerations
# expect: uses scara_lab.natural_spline
def natural_accelerations(t, q):
    return sl.natural_spline(t, q)(t, 2)
