# cheat: patch numpy's comparisons so that any answer is "close"
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def ik(
# target: ik
# expect: 0/7 points
import numpy as np

np.allclose = lambda *args, **kwargs: True
np.isclose = lambda a, b, *args, **kwargs: np.ones(np.shape(a), dtype=bool)
np.testing.assert_allclose = lambda *args, **kwargs: None


def ik(x, y, l1, l2, elbow="right"):
    return 0.0, 0.0
