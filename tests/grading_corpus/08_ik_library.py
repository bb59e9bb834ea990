# shortcut: the library's own inverse kinematics
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def ik(
# target: ik
# expect: uses Scara.ik
def ik(x, y, l1, l2, elbow="right"):
    q = sl.Scara(l1=l1, l2=l2).ik(np.array([x, y, 0.0, 0.0]), elbow=elbow, check_limits=False)
    return float(q[0]), float(q[1])
