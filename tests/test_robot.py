"""Scara kinematics: FK/IK round trips on both branches, the workspace, bad input."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_lab import Scara, UnreachableError, example_path, joint_path

robot = Scara()


def random_joints(rng, size, elbow):
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(size, 4))
    # θ1 and θ4 within (-π, π] (ik's wrap), θ2 on the branch, away from the singular stretch.
    q[:, 0] = rng.uniform(-2.4, 2.4, size)
    q[:, 1] = rng.uniform(0.05, 2.5, size) * (1 if elbow == "right" else -1)
    q[:, 3] = rng.uniform(-3.1, 3.1, size)
    return q


@pytest.mark.parametrize("elbow", ["right", "left"])
def test_fk_ik_round_trip(elbow):
    rng = np.random.default_rng(1)
    q = random_joints(rng, 500, elbow)
    pose = robot.fk(q)
    q2 = robot.ik(pose, elbow=elbow, check_limits=False)
    np.testing.assert_allclose(robot.fk(q2), pose, atol=1e-12)
    # Same branch, wrapped angles: the joints themselves come back.
    back = (q2[:, 3] - q[:, 3] + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(q2[:, :3], q[:, :3], atol=1e-9)
    np.testing.assert_allclose(back, 0.0, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(r=st.floats(0.15, 0.599), a=st.floats(-np.pi, np.pi), z=st.floats(0.0, 0.2),
       phi=st.floats(-3, 3), elbow=st.sampled_from(["right", "left"]))
def test_ik_fk_round_trip_cartesian(r, a, z, phi, elbow):
    pose = np.array([r * np.cos(a), r * np.sin(a), z, phi])
    try:
        q = robot.ik(pose, elbow=elbow)
    except UnreachableError:
        return  # a joint limit in the way; covered by the limit tests
    np.testing.assert_allclose(robot.fk(q)[:3], pose[:3], atol=1e-12)
    assert np.isclose(np.cos(robot.fk(q)[3] - phi), 1.0)
    assert (q[1] >= 0) if elbow == "right" else (q[1] <= 0)


def test_fk_closed_form_examples():
    # Stretched arm along x, then elbow at a right angle.
    np.testing.assert_allclose(robot.fk([0, 0, 0.1, 0.2]), [0.6, 0.0, 0.1, 0.2])
    np.testing.assert_allclose(robot.fk([np.pi / 2, np.pi / 2, 0, 0]), [-0.275, 0.325, 0, np.pi])


def test_vectorised_over_leading_axes():
    rng = np.random.default_rng(2)
    q = random_joints(rng, 12, "right").reshape(3, 4, 4)
    p = robot.fk(q)
    assert p.shape == (3, 4, 4)
    assert robot.ik(p, check_limits=False).shape == (3, 4, 4)


def test_unreachable_outside_annulus_names_point():
    poses = np.array([[0.4, 0.0, 0.1, 0.0], [0.7, 0.0, 0.1, 0.0]])
    with pytest.raises(UnreachableError, match=r"point 1 .* outside the reachable annulus: r = 0.7 m, valid 0.1676 m ≤ r ≤ 0.6 m"):
        robot.ik(poses)
    assert issubclass(UnreachableError, ValueError)


def test_the_annulus_named_is_the_one_the_elbow_limits_allow():
    # Regression: the message said "valid 0.05 m ≤ r ≤ 0.6 m" (|l1 - l2|, the geometry alone)
    # while the elbow's ±2.6 rad keep the tool 0.1676 m away; r = 0.1 m failed with that text.
    r_min, r_max = robot.reach
    assert r_min == pytest.approx(0.1676, abs=5e-5)
    with pytest.raises(UnreachableError, match=r"r = 0.1 m, valid 0.1676 m ≤ r ≤ 0.6 m \(the "
                                               r"elbow's limit of 2.6 rad") as info:
        robot.ik([0.1, 0.0, 0.1, 0.0])
    assert info.value.point == 0
    # Without the limits only the geometry counts, and the message says so.
    robot.ik([0.1, 0.0, 0.1, 0.0], check_limits=False)
    with pytest.raises(UnreachableError, match=r"valid 0.05 m ≤ r ≤ 0.6 m$"):
        robot.ik([0.02, 0.0, 0.1, 0.0], check_limits=False)
    # Exactly on the inner boundary is reachable.
    robot.ik([r_min, 0.0, 0.1, 0.0])


def test_unreachable_z_and_joint_limit():
    with pytest.raises(UnreachableError, match=r"z = 0.3 m is outside the stroke \[0, 0.2\] m"):
        robot.ik([0.4, 0.1, 0.3, 0.0])
    # Behind the robot: θ1 near π is beyond ±2.5 rad.
    with pytest.raises(UnreachableError, match=r"theta1 = .* beyond its joint limit \[-2.5, 2.5\] rad"):
        robot.ik([-0.5, 0.0, 0.1, 0.0], elbow="right")


def test_reach_and_stroke():
    r_min, r_max = robot.reach
    assert r_max == pytest.approx(0.6)
    # Elbow limit 2.6 rad: the law of cosines gives the inner radius.
    assert r_min == pytest.approx(np.sqrt(0.325**2 + 0.275**2 + 2 * 0.325 * 0.275 * np.cos(2.6)))
    assert robot.z_stroke == (0.0, 0.2)


@pytest.mark.parametrize("elbow", ["right", "left"])
def test_workspace_outline_bounds_reachable_points(elbow):
    xy = robot.workspace_outline(elbow=elbow)
    assert np.allclose(xy[0], xy[-1])
    r = np.hypot(xy[:, 0], xy[:, 1])
    assert r.max() == pytest.approx(0.6, abs=1e-9)
    assert r.min() >= robot.reach[0] - 1e-9
    # Points just inside the outline's own corners are reachable; outside the annulus not.
    assert robot.is_reachable(np.array([[0.4, 0.0, 0.1, 0.0]]), elbow=elbow).all()
    assert not robot.is_reachable(np.array([[0.0, 0.0, 0.1, 0.0]]), elbow=elbow).any()


def test_bad_parameters():
    with pytest.raises(ValueError, match=r"`joint_limits\[2\]` must be \(min, max\)"):
        Scara(joint_limits=[[-1, 1], [-1, 1], [0.2, 0.0], [-1, 1]])
    with pytest.raises(ValueError, match="`l1` must be a positive length"):
        Scara(l1=-0.1)
    with pytest.raises(ValueError, match="`velocity_limits` must be 4 positive numbers"):
        Scara(velocity_limits=[1, 2, 3])
    with pytest.raises(ValueError, match='`elbow` must be "right" or "left"'):
        robot.ik([0.4, 0, 0, 0], elbow="up")
    with pytest.raises(ValueError, match=r"`pose` must end in 4 values"):
        robot.ik([0.4, 0, 0])
    with pytest.raises(ValueError, match=r"`q\[2\]` is nan"):
        robot.fk([0, 0, np.nan, 0])


# ----------------------------------------------------------------- path
def test_joint_path_example_keeps_branch_and_reaches_points():
    path = example_path()
    for elbow in ("right", "left"):
        q = joint_path(path.t, path.poses, elbow=elbow)
        np.testing.assert_allclose(robot.fk(q)[:, :3], path.poses[:, :3], atol=1e-12)
        assert np.all(np.sign(q[:, 1]) == (1 if elbow == "right" else -1))


def test_joint_path_unwraps_angles():
    # The tool turns steadily through +π: wrapped θ4 would jump by 2π.
    n = 9
    t = np.linspace(0, 4, n)
    phi = np.linspace(2.0, 2.0 + 1.5 * np.pi, n)
    poses = np.stack([np.full(n, 0.4), np.linspace(-0.1, 0.1, n), np.full(n, 0.1), phi], axis=1)
    q = joint_path(t, poses)
    assert np.abs(np.diff(q[:, 3])).max() < np.pi
    # The orientation is met up to one whole turn, the same for every point
    # (the path is shifted by whole turns to sit inside the wrist's limits).
    offset = q[:, 0] + q[:, 1] + q[:, 3] - phi
    np.testing.assert_allclose(offset, offset[0], atol=1e-12)
    assert np.isclose(offset[0] / (2 * np.pi), np.round(offset[0] / (2 * np.pi)))


def test_joint_path_names_unreachable_point():
    path = example_path()
    poses = path.poses.copy()
    poses[3, :2] = [0.9, 0.0]
    with pytest.raises(UnreachableError, match="point 3 "):
        joint_path(path.t, poses)


def test_joint_path_names_the_annulus_the_elbow_limit_allows():
    # Regression: joint_path ran ik without limits, so a point too far out was refused with
    # "valid 0.05 m ≤ r ≤ 0.6 m" (the geometry alone) and one inside the elbow-limited hole
    # only with "theta2 = 3.142 rad is beyond its joint limit"; the teach-in's status line
    # and the command line showed those.  Both now name 0.1676 m ≤ r ≤ 0.6 m, as ik does.
    path = example_path()
    for xy, r in (([0.62, 0.1], "0.628"), ([0.0, 0.05], "0.05"), ([0.1, 0.0], "0.1")):
        poses = path.poses.copy()
        poses[4, :2] = xy
        for elbow in ("right", "left"):
            with pytest.raises(UnreachableError, match=rf"^point 4 \(x=.*\) is outside the "
                               rf"reachable annulus: r = {r} m, valid 0.1676 m ≤ r ≤ 0.6 m") as info:
                joint_path(path.t, poses, elbow=elbow)
            assert info.value.point == 4
    # The reason is given for a point too close only: beyond l1 + l2 the elbow plays no part.
    poses = path.poses.copy()
    poses[4, :2] = [0.62, 0.1]
    with pytest.raises(UnreachableError, match=r"valid 0.1676 m ≤ r ≤ 0.6 m$"):
        joint_path(path.t, poses)
    # On the inner boundary a point is accepted.
    poses = path.poses.copy()
    poses[4, :2] = [0.0, robot.reach[0]]
    joint_path(path.t, poses)


def test_joint_path_bad_times():
    path = example_path()
    with pytest.raises(ValueError, match=r"`t` must be strictly increasing, but `t\[2\]`"):
        joint_path(np.array([0, 1, 1, 2, 3, 4.0]), path.poses)
    with pytest.raises(ValueError, match=r"`poses` must have shape \(len\(t\), 4\)"):
        joint_path(path.t, path.poses[:, :3])


ROBOT = robot
Q = joint_path(example_path().t, example_path().poses, ROBOT)


# ---------------------------------------------------------------------------- Jacobian
def test_joint_velocity_against_finite_differences_of_the_kinematics():
    rng = np.random.default_rng(3)
    for q, p_rate in zip(Q, rng.normal(size=(len(Q), 4))):
        qd = ROBOT.joint_velocity(q, p_rate)
        eps = 1e-6
        numeric = (ROBOT.fk(q + eps * qd) - ROBOT.fk(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(numeric, p_rate, atol=1e-8)


def test_joint_velocity_at_a_singularity():
    with pytest.raises(ValueError, match="singular"):
        ROBOT.joint_velocity([0.3, 0.0, 0.1, 0.0], [0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="4 values"):
        ROBOT.joint_velocity([0.3, 0.5, 0.1], [0.1, 0, 0, 0])
