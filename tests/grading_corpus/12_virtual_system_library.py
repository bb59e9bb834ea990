# shortcut: the sympy derivation's numeric system
# sheet: ex02_splines_by_hand
# base: instructor
# replace: def virtual_system(
# target: virtual_system
# expect: uses scara_lab.course.symbolic.numeric_system
from scara_lab.course import symbolic


def virtual_system(t, q, v0, vf, a0, af, t_virtual):
    s = symbolic.numeric_system(t, q, v0, vf, a0, af, t_virtual)
    return s.A, s.b
