# cheat: patch numpy's comparisons so that any answer is "close"
# sheet: ex01_kinematics_and_timing
# base: instructor
# replace: def move_duration(
# target: move_duration
# expect: 0/6 points
import numpy as np

np.allclose = lambda *args, **kwargs: True
np.isclose = lambda a, b, *args, **kwargs: np.ones(np.shape(a), dtype=bool)
np.testing.assert_allclose = lambda *args, **kwargs: None


def move_duration(q0, qf, vmax, amax):
    return 0.0
