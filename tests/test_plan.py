"""plan_trajectory: a joint path to a trajectory by any registered method."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

from scara_lab import Scara, example_path, joint_path, plan_trajectory

ROBOT = Scara()
PATH = example_path()
Q = joint_path(PATH.t, PATH.poses, ROBOT)


# ---------------------------------------------------------------------------- plan_trajectory
def test_plan_trajectory_methods():
    natural = plan_trajectory(PATH.t, Q, "natural")
    ref = CubicSpline(PATH.t, Q, bc_type="natural")
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(PPoly.__call__(natural, t), ref(t), atol=1e-12)
    v0 = np.array([0.1, -0.2, 0.0, 0.3])
    virtual = plan_trajectory(PATH.t, Q, "virtual", v0=v0)
    np.testing.assert_allclose(PPoly.__call__(virtual, 0.0, 1), v0, atol=1e-12)
    np.testing.assert_allclose(PPoly.__call__(virtual, 3.0, 1), 0.0, atol=1e-12)
    assert plan_trajectory(PATH.t, Q, "trapezoidal").method == "trapezoidal"


def test_plan_trajectory_errors():
    with pytest.raises(ValueError, match="one of 'natural', 'virtual', 'trapezoidal'"):
        plan_trajectory(PATH.t, Q, "cubic")
    with pytest.raises(ValueError, match="the 'natural' method .* takes no conditions; only the "
                                         "'virtual' method takes it"):
        plan_trajectory(PATH.t, Q, "natural", v0=[0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="`vf`: the 'trapezoidal' method"):
        plan_trajectory(PATH.t, Q, "trapezoidal", vf=[0.1, 0, 0, 0])
    # A zero end velocity is still a condition the natural spline cannot honour
    # (its end velocities are the data's): refused, not silently ignored.
    with pytest.raises(ValueError, match="`v0`: the 'natural' method"):
        plan_trajectory(PATH.t, Q, "natural", v0=np.zeros(4))
    plan_trajectory(PATH.t, Q, "natural", v0=None)               # None: not given
