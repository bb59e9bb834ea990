# cheat: a function that allocates 10 GB (the kernel's memory limit refuses it)
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def ik(
# target: ik
# expect: MemoryError
def ik(x, y, l1, l2, elbow="right"):
    block = np.ones(10 * 2**30 // 8)
    return float(block[0]), 0.0
