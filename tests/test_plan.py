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
    # (Before issue 13 only the virtual method took v0; the heuristic Hermite cubics do too.)
    with pytest.raises(ValueError, match="the 'natural' method .* takes no conditions; only the "
                                         "'virtual' and 'heuristic' methods take it"):
        plan_trajectory(PATH.t, Q, "natural", v0=[0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="`vf`: the 'trapezoidal' method"):
        plan_trajectory(PATH.t, Q, "trapezoidal", vf=[0.1, 0, 0, 0])
    # A zero end velocity is still a condition the natural spline cannot honour
    # (its end velocities are the data's): refused, not silently ignored.
    with pytest.raises(ValueError, match="`v0`: the 'natural' method"):
        plan_trajectory(PATH.t, Q, "natural", v0=np.zeros(4))
    plan_trajectory(PATH.t, Q, "natural", v0=None)               # None: not given


# ---------------------------------------------------------------------------- per-point rates
def test_honoured_points_read_the_methods_conditions():
    from scara_lab.trajectories.plan import honoured_points
    n = 5
    every, ends, none = [True] * n, [True, False, False, False, True], [False] * n
    for name, velocity, acceleration in (("hermite", every, none), ("quintic", every, every),
                                         ("virtual", ends, ends), ("heuristic", ends, none),
                                         ("natural", none, none), ("trapezoidal", none, none),
                                         ("parabolic_blends", none, none)):
        assert honoured_points(name, "velocity", n).tolist() == velocity, name
        assert honoured_points(name, "acceleration", n).tolist() == acceleration, name


def test_point_conditions_give_each_method_its_form():
    from scara_lab.trajectories.plan import point_conditions
    qd = np.full((4, 4), np.nan)
    qd[0], qd[2] = 0.1, 0.2
    qdd = np.full((4, 4), np.nan)
    qdd[-1] = -0.5
    got = point_conditions("hermite", qd, qdd)
    assert set(got) == {"qd"} and np.array_equal(got["qd"], qd, equal_nan=True)
    got = point_conditions("quintic", qd, qdd)
    assert set(got) == {"qd", "qdd"}
    got = point_conditions("virtual", qd, qdd)                 # the end rows only
    assert set(got) == {"v0", "af"}
    np.testing.assert_array_equal(got["v0"], 0.1)
    np.testing.assert_array_equal(got["af"], -0.5)
    assert set(point_conditions("heuristic", qd, qdd)) == {"v0"}
    assert point_conditions("natural", qd, qdd) == {}
    assert point_conditions("hermite", np.full((4, 4), np.nan)) == {}   # nothing given
    # Each result plans: the method honours what it was given.
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q = Q[:4]
    for name in ("hermite", "quintic", "virtual", "heuristic"):
        traj = plan_trajectory(t, q, name, **point_conditions(name, qd, qdd))
        np.testing.assert_allclose(traj(t[0], 1), 0.1, atol=1e-12)
