"""Linear segments with parabolic blends, checked by their defining properties.

Rest at both ends, piecewise degree <= 2, C1, |q̈| <= qdd_max (and = qdd_max in every blend),
each interior line through its two path points at their times; a hand-worked timing table;
the two-point case against the trapezoidal move; the too-short segment named.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import scara_lab as sl
from scara_lab import methods, parabolic_blends
from scara_lab.trajectories.blends import parabolic_blend_timing


def feasible_path(seed, n, joints):
    """Random points and an acceleration ample enough for every segment."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.2, 2.0, n)) - rng.uniform(0, 3)
    q = rng.normal(size=(n, joints)) if joints else rng.normal(size=n)
    dq = np.abs(np.diff(q, axis=0)).max(axis=0)
    a = 20.0 * (dq + 1e-3) / np.diff(t).min() ** 2 * rng.uniform(1.0, 3.0, q.shape[1:])
    return t, q, a


def local(traj, i, tau):
    """Segment i's polynomial at local time tau (for any tau: extrapolated)."""
    return sum(traj.c[k, i] * tau ** (traj.degree - k) for k in range(traj.degree + 1))


def check_defining_properties(t, q, a, traj):
    joints = q.shape[1:]
    q2 = q.reshape(len(t), -1)
    c = traj.c.reshape(traj.c.shape[:2] + (-1,))
    x, h = traj.x, np.diff(traj.x)
    # piecewise degree <= 2
    assert traj.degree == 2
    # rest at q[0] at t[0] and at q[-1] at t[-1]
    assert x[0] == t[0] and x[-1] == t[-1]
    scale = max(1.0, np.abs(q).max())
    np.testing.assert_allclose(traj(t[[0, -1]]), q[[0, -1]], atol=1e-9 * scale)
    np.testing.assert_allclose(traj(t[[0, -1]], 1), 0.0, atol=1e-9 * scale)
    # C1 at every breakpoint, from the coefficients
    end_pos = c[0, :-1] * h[:-1, None] ** 2 + c[1, :-1] * h[:-1, None] + c[2, :-1]
    end_vel = 2 * c[0, :-1] * h[:-1, None] + c[1, :-1]
    np.testing.assert_allclose(end_pos, c[2, 1:], atol=1e-9 * scale)
    np.testing.assert_allclose(end_vel, c[1, 1:], atol=1e-8 * scale / h.min())
    # |q̈| <= qdd_max, and exactly qdd_max wherever it is not zero (the blends)
    acc = np.abs(2 * c[0])
    amax = np.broadcast_to(a, joints).reshape(-1)
    assert np.all(acc <= amax * (1 + 1e-12))
    blend = acc > 1e-9 * amax
    np.testing.assert_allclose(acc[blend], np.broadcast_to(amax, acc.shape)[blend], rtol=1e-12)
    # each interior line (between two via points) passes through both points at their times
    n = len(t)
    for k in range(1, n - 2):
        for j in range(q2.shape[1]):
            inside = np.flatnonzero((x[:-1] >= t[k]) & (x[1:] <= t[k + 1]) & ~blend[:, j]
                                    & (h > 1e-9))
            assert inside.size, f"no linear part in segment {k}, joint {j}"
            i = inside[0]
            for point in (k, k + 1):
                line = c[1, i, j] * (t[point] - x[i]) + c[2, i, j]
                np.testing.assert_allclose(line, q2[point, j], atol=1e-9 * scale)
    # and the first and last lines through the second and the second-to-last point
    for j in range(q2.shape[1]):
        for seg, point in ((0, 1), (n - 2, n - 2)):
            inside = np.flatnonzero((x[:-1] >= t[seg]) & (x[1:] <= t[seg + 1]) & ~blend[:, j]
                                    & (h > 1e-9))
            if n > 2 and inside.size:
                i = inside[0]
                np.testing.assert_allclose(c[1, i, j] * (t[point] - x[i]) + c[2, i, j],
                                           q2[point, j], atol=1e-9 * scale)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 40), st.sampled_from([0, 1, 4]))
def test_defining_properties_on_random_paths(seed, n, joints):
    t, q, a = feasible_path(seed, n, joints)
    traj = parabolic_blends(t, q, a)
    check_defining_properties(t, q, a, traj)
    # The timing function says where every blend and every linear part is.
    b = parabolic_blend_timing(t, q, a)
    assert np.all(b.linear_durations >= 0) and np.all(b.blend_durations >= 0)
    starts = b.linear_starts.reshape(n - 1, -1)
    want = b.line_velocities.reshape(n - 1, -1)
    for j in range(starts.shape[1]):
        got = traj(starts[:, j], 1).reshape(n - 1, -1)[:, j]
        np.testing.assert_allclose(got, want[:, j], atol=1e-8 * max(1.0, np.abs(want).max()))


def test_hand_worked_timing():
    """t = 0, 1, 2; q = 0, 1, 1; a = 8 (Craig's formulas by hand).

    First segment: t_1 = 1 - sqrt(1 - 2·1/8) = 1 - √3/2; its line q̇_12 = 1 / (1 - t_1/2)
    = 4/(2 + √3) = 8 - 4√3.  Last segment: no motion, t_3 = 0, line 0.  Via point 2: the
    velocity changes by 8 - 4√3, so t_2 = (8 - 4√3)/8 = 1 - √3/2 as well.  Linear parts:
    segment 1 from t_1 to 1 - t_2/2, segment 2 from 1 + t_2/2 to 2.
    """
    r = np.sqrt(3.0)
    tb = 1 - r / 2
    b = parabolic_blend_timing([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], 8.0)
    np.testing.assert_allclose(b.blend_durations, [tb, tb, 0.0], atol=1e-15)
    np.testing.assert_allclose(b.accelerations, [8.0, -8.0, 0.0])
    np.testing.assert_allclose(b.line_velocities, [8 - 4 * r, 0.0], atol=1e-15)
    np.testing.assert_allclose(b.linear_starts, [tb, 1 + tb / 2], atol=1e-15)
    np.testing.assert_allclose(b.linear_durations, [1 - tb - tb / 2, 1 - tb / 2], atol=1e-15)
    np.testing.assert_allclose(b.blend_starts, [0.0, 1 - tb / 2, 2.0], atol=1e-15)
    traj = parabolic_blends([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], 8.0)
    # The via point is passed near, not through: at t = 1 the blend is half done.
    assert traj(1.0) == pytest.approx(1.0 - 0.5 * 8.0 * (tb / 2) ** 2, abs=1e-14)
    assert traj(1.0) < 1.0


def test_two_points_is_the_trapezoidal_move():
    """Both blends in the one segment, of equal length: the trapezoid with amax and the duration."""
    q0, qf = np.array([0.1, -0.4, 0.0, 1.0]), np.array([1.2, 0.3, 0.1, -0.5])
    a = np.array([12.0, 20.0, 6.0, 40.0])
    traj = parabolic_blends([0.0, 1.5], [q0, qf], a)
    trap = sl.trapezoidal(q0, qf, amax=a, duration=1.5)
    x = np.linspace(0.0, 1.5, 801)
    for nu in (0, 1):
        np.testing.assert_allclose(traj(x, nu), trap(x, nu), atol=1e-11)
    check_defining_properties(np.array([0.0, 1.5]), np.array([q0, qf]), a, traj)


def test_each_joint_has_its_own_blends_on_merged_breakpoints():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q = np.array([[0.0, 0.0], [1.0, -1.0], [1.5, 0.5], [1.0, 0.0]])
    a = np.array([5.0, 50.0])
    traj = parabolic_blends(t, q, a)
    b = parabolic_blend_timing(t, q, a)
    starts = b.blend_starts
    ends = starts + b.blend_durations
    for j in range(2):
        for s in np.concatenate([starts[:, j], ends[:, j]]):
            assert np.min(np.abs(traj.x - s)) < 1e-12        # every phase change is a breakpoint
    assert not np.allclose(b.blend_durations[:, 0], b.blend_durations[:, 1])
    check_defining_properties(t, q, a, traj)


def test_a_segment_too_short_is_named():
    t = [0.0, 1.0, 1.1, 2.0]
    q = np.array([[0.0] * 4, [0.5, 0, 0, 0], [0.5, 0.4, 0, 0], [0.6, 0.4, 0, 0]])
    with pytest.raises(ValueError, match=r"`t`: segment 1 \(t\[1\] = 1 s to t\[2\] = 1.1 s\) is "
                                         r"too short for joint 1 at `qdd_max\[1\]` = 20: its "
                                         r"blends need .* of its 0.1 s"):
        parabolic_blends(t, q, [12.0, 20.0, 6.0, 40.0])
    # The first segment from rest: even a blend of its whole length cannot cover the distance.
    with pytest.raises(ValueError, match=r"segment 0 .* too short for joint 0 .* moving from rest "
                                         r"there needs at least 0.2887 s"):
        parabolic_blends([0.0, 0.1, 1.0], [[0.5] + [0] * 3, [0.0] * 4, [0.1] + [0] * 3], 12.0)
    with pytest.raises(ValueError, match=r"segment 0 .* too short for the joint at `qdd_max` = 1"):
        parabolic_blends([0.0, 1.0], [0.0, 1.0], 1.0)          # needs 2 sqrt(1/1) = 2 s
    parabolic_blends([0.0, 2.0], [0.0, 1.0], 1.0)              # exactly enough: triangular


@pytest.mark.parametrize("call, match", [
    (lambda: parabolic_blends([0, 1], [0, 1], 0.0), "`qdd_max` must be positive, got 0"),
    (lambda: parabolic_blends([0, 1], [[0, 0], [1, 1]], [1.0, -2.0]),
     r"`qdd_max` must be positive, but `qdd_max\[1\]` is -2"),
    (lambda: parabolic_blends([0, 1], [[0, 0], [1, 1]], [1.0, 2.0, 3.0]),
     r"`qdd_max` must be a scalar or have one value per joint \(shape \(2,\)\)"),
    (lambda: parabolic_blends([0, 1], [0, np.nan], 1.0), r"`q\[1\]` is nan"),
    (lambda: parabolic_blends([0, 0], [0, 1], 1.0), "strictly increasing"),
    (lambda: methods.get("parabolic_blends")([0, 1], [[0.0, 1.0], [1.0, 0.0]]),
     "`qdd_max` must be given for a path of shape"),
])
def test_bad_input_names_the_argument_and_index(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_registered_defaulting_to_the_robots_acceleration_limits():
    m = methods.get("parabolic_blends")
    assert m.uses_robot and not m.interpolates
    c = m.condition("qdd_max")
    assert (c.shape, c.quantity, c.default) == ("per_joint", "acceleration", None)
    assert "near" in m.summary and "not through" in sl.parabolic_blends.__doc__
    path = sl.example_path()
    q = sl.joint_path(path.t, path.poses)
    robot = sl.Scara(acceleration_limits=[6.0, 10.0, 3.0, 20.0])
    traj = sl.plan_trajectory(path.t, q, "parabolic_blends", robot)
    assert traj.parameters["qdd_max"] == [6.0, 10.0, 3.0, 20.0]
    np.testing.assert_allclose(sl.peak_values(traj)["acceleration"], [6.0, 10.0, 3.0, 20.0])
    assert sl.check_limits(traj, robot) == []
    given = sl.plan_trajectory(path.t, q, "parabolic_blends", qdd_max=30.0)
    np.testing.assert_allclose(sl.peak_values(given)["acceleration"], 30.0)
    # Time scaling: the blends' acceleration scales with 1/s², and rebuilds the same motion.
    slow = sl.time_scaled(traj, 2.0)
    assert slow.parameters["qdd_max"] == pytest.approx([1.5, 2.5, 0.75, 5.0])
    again = parabolic_blends(path.t[0] + 2 * (path.t - path.t[0]), q, slow.parameters["qdd_max"])
    x = np.linspace(slow.x[0], slow.x[-1], 600)
    np.testing.assert_allclose(again(x), slow(x), atol=1e-10)
