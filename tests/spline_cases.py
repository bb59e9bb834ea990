"""Random spline data shared by the spline and symbolic tests (not collected by pytest)."""

import numpy as np


def random_case(rng, n, joints=4, start=-0.3):
    """Times, positions, end conditions (v0, vf, a0, af) and virtual times for a random path.

    ``joints = 0`` gives 1-D positions.  The virtual times lie strictly
    inside the first and last intervals (for n = 2, both in the one interval).
    """
    t = np.cumsum(rng.uniform(0.1, 2.0, n)) + start
    q = rng.normal(size=(n, joints)) if joints else rng.normal(size=n)
    shape = (joints,) if joints else ()
    ends = [rng.normal(size=shape) for _ in range(4)]
    if n == 2:
        u = np.sort(rng.uniform(0.05, 0.95, 2))
        tv = t[0] + u * (t[1] - t[0])
    else:
        tv = np.array([t[0] + rng.uniform(0.05, 0.95) * (t[1] - t[0]),
                       t[-2] + rng.uniform(0.05, 0.95) * (t[-1] - t[-2])])
    return t, q, ends, tv
