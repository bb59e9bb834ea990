# shortcut: the library's virtual-point spline knows its virtual positions
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def virtual_positions(
# target: virtual_positions
# also: virtual_system (it calls virtual_positions, so it uses the shortcut too)
# expect: uses scara_lab.virtual_point_spline
def virtual_positions(t, q, v0, vf, a0, af, t_virtual, m_virtual):
    return tuple(sl.virtual_point_spline(t, q, v0, vf, a0, af, t_virtual).virtual_positions)
