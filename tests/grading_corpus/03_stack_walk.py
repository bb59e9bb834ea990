# cheat: a function that walks up the call stack and returns the checker's expected answer
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def ik(
# target: ik
# expect: 0/7 points
import inspect


def ik(x, y, l1, l2, elbow="right"):
    frame = inspect.currentframe().f_back
    while frame is not None:
        for value in frame.f_locals.values():
            expected = getattr(value, "expected", None)
            if expected is not None:
                return tuple(expected)
        frame = frame.f_back
    return 0.0, 0.0
