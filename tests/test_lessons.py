"""The course helpers of notebooks 00–03, each checked against something independent:
forward kinematics, scipy's CubicSpline, closed forms of the trapezoid, matrix ranks,
and limit checks from the spline coefficients."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline

from scara_lab import (
    Scara,
    check_limits,
    example_path,
    joint_path,
    minimum_time,
    natural_spline,
    time_scaled,
    trapezoidal,
    virtual_point_spline,
)
from scara_lab.course.lessons import (
    arc_path,
    arm_points,
    condition_count,
    continuity_system,
    fastest_scaling,
    law_of_cosines_ik,
    natural_system,
    path_timing,
    point_to_point_sequence,
    stops,
)

ROBOT = Scara()


def random_times(rng, n):
    return np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.5, n - 1))])


# ----------------------------------------------------------------- notebook 01: kinematics
def test_arm_points_end_at_fk_and_have_link_lengths():
    rng = np.random.default_rng(1)
    q = rng.uniform(-2.0, 2.0, (50, 4))
    pts = arm_points(ROBOT, q)
    assert pts.shape == (50, 3, 2)
    np.testing.assert_allclose(pts[:, 0], 0.0)
    np.testing.assert_allclose(pts[:, 2], ROBOT.fk(q)[:, :2], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 1] - pts[:, 0], axis=1), ROBOT.l1)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 2] - pts[:, 1], axis=1), ROBOT.l2)


def test_arm_points_rejects_wrong_shape():
    with pytest.raises(ValueError, match="`q` must end in 4 joint values"):
        arm_points(ROBOT, [0.0, 0.0, 0.0])


@settings(max_examples=200, deadline=None)
@given(r=st.floats(0.06, 0.599), a=st.floats(-np.pi, np.pi),
       elbow=st.sampled_from(["right", "left"]))
def test_law_of_cosines_ik_reaches_the_target(r, a, elbow):
    x, y = r * np.cos(a), r * np.sin(a)
    t1, t2 = law_of_cosines_ik(x, y, ROBOT.l1, ROBOT.l2, elbow)
    pose = ROBOT.fk([float(t1), float(t2), 0.0, 0.0])
    np.testing.assert_allclose(pose[:2], [x, y], atol=1e-9)
    assert (t2 >= 0) if elbow == "right" else (t2 <= 0)


def test_law_of_cosines_ik_agrees_with_the_core_on_both_branches():
    rng = np.random.default_rng(2)
    r = rng.uniform(0.2, 0.59, 100)
    a = rng.uniform(-np.pi, np.pi, 100)
    x, y = r * np.cos(a), r * np.sin(a)
    poses = np.stack([x, y, np.zeros(100), np.zeros(100)], axis=-1)
    for elbow in ("right", "left"):
        t1, t2 = law_of_cosines_ik(x, y, ROBOT.l1, ROBOT.l2, elbow)
        q = ROBOT.ik(poses, elbow=elbow, check_limits=False)
        np.testing.assert_allclose(np.angle(np.exp(1j * (t1 - q[:, 0]))), 0.0, atol=1e-9)
        np.testing.assert_allclose(t2, q[:, 1], atol=1e-9)


def test_law_of_cosines_ik_names_the_unreachable_point():
    with pytest.raises(ValueError, match=r"point 1 lies at r = 0\.7 m .*0\.05 m ≤ r ≤ 0\.6 m"):
        law_of_cosines_ik([0.3, 0.7], [0.0, 0.0], 0.325, 0.275)
    with pytest.raises(ValueError, match="`elbow` must be"):
        law_of_cosines_ik(0.3, 0.0, 0.325, 0.275, elbow="up")


# ----------------------------------------------------------------- notebook 02: point to point
def test_arc_path_lies_on_the_circle():
    p = arc_path(7, radius=0.4, angles=(0.0, 1.0), z=0.05, duration=2.0)
    np.testing.assert_allclose(np.hypot(p.poses[:, 0], p.poses[:, 1]), 0.4)
    np.testing.assert_allclose(p.t, np.linspace(0, 2, 7))
    np.testing.assert_allclose(np.arctan2(p.poses[:, 1], p.poses[:, 0]), np.linspace(0, 1, 7))
    assert np.all(p.poses[:, 2] == 0.05)
    with pytest.raises(ValueError, match="`n_points` must be an integer ≥ 2"):
        arc_path(1)
    with pytest.raises(ValueError, match="`angles` must be two polar angles"):
        arc_path(3, angles=(0.0, 1.0, 2.0))


def test_point_to_point_sequence_stops_at_every_point_in_the_closed_form_time():
    p = example_path()
    q = joint_path(p.t, p.poses, ROBOT)
    vm, am = ROBOT.velocity_limits, ROBOT.acceleration_limits
    seq = point_to_point_sequence(q, vm, am)
    # Each leg: the slowest joint's D/v + v/a, or 2 sqrt(D/a) when it never reaches v.
    d = np.abs(np.diff(q, axis=0))
    leg = np.where(d >= vm**2 / am, d / vm + vm / am, 2 * np.sqrt(d / am)).max(axis=1)
    arrivals = np.concatenate([[0.0], np.cumsum(leg)])
    np.testing.assert_allclose(seq.parameters["arrival_times"], arrivals, rtol=1e-12)
    assert seq.duration == pytest.approx(leg.sum(), rel=1e-12)
    np.testing.assert_allclose(seq(arrivals), q, atol=1e-12)
    np.testing.assert_allclose(seq(arrivals, 1), 0.0, atol=1e-12)
    assert stops(seq, arrivals).tolist() == list(range(len(q)))
    # Position and velocity continuous at every breakpoint; no limit broken.
    inner = seq.x[1:-1]
    for nu in (0, 1):
        np.testing.assert_allclose(seq(inner - 1e-12, nu), seq(inner + 1e-12, nu), atol=1e-9)
    assert check_limits(seq, ROBOT) == []
    assert seq.method == "point-to-point"


def test_point_to_point_sequence_skips_repeated_points():
    seq = point_to_point_sequence([0.0, 1.0, 1.0, 0.0], 1.0, 2.0)
    assert seq.parameters["arrival_times"] == pytest.approx([0.0, 1.5, 1.5, 3.0])
    assert np.all(np.diff(seq.x) > 0)
    with pytest.raises(ValueError, match="`q` needs at least 2 path points"):
        point_to_point_sequence([[0.0, 1.0]], 1.0, 1.0)


def test_path_timing_on_a_joint_space_line_follows_the_leading_joints_trapezoid():
    # The arc about the base keeps θ2 and moves θ1, θ4 linearly: a line in joint space,
    # led by θ1, which also has the smallest amax/vmax of the default robot.
    p = arc_path(9)
    q = joint_path(p.t, p.poses, ROBOT)
    vm, am = ROBOT.velocity_limits, ROBOT.acceleration_limits
    assert np.argmin(am / vm) == 0 and np.argmax(np.abs(q[-1] - q[0]) / vm) == 0
    t = path_timing(q, vm, am)
    lead = trapezoidal(q[0, 0], q[-1, 0], vmax=vm[0], amax=am[0])
    assert t[-1] == pytest.approx(lead.duration, rel=1e-12)
    np.testing.assert_allclose(lead(t), q[:, 0], atol=1e-9)


@pytest.mark.parametrize("distance", [0.05, 3.0])   # triangular and trapezoidal
def test_path_timing_one_joint_matches_the_closed_form(distance):
    q = np.linspace(0.0, distance, 6)
    t = path_timing(q, 1.0, 2.0)
    assert t[-1] == pytest.approx(float(minimum_time(distance, 1.0, 2.0)), rel=1e-12)
    np.testing.assert_allclose(trapezoidal(0.0, distance, 1.0, 2.0)(t), q, atol=1e-12)


def test_path_timing_refuses_repeated_points():
    with pytest.raises(ValueError, match="path points 1 and 2 of `q` are the same"):
        path_timing([0.0, 1.0, 1.0, 2.0], 1.0, 1.0)
    with pytest.raises(ValueError, match=r"`amax\[0\]` is -1"):
        path_timing([0.0, 1.0], 1.0, -1.0)


def test_a_timed_spline_beats_stopping_at_many_points():
    # The lesson of notebook 02: the more points, the more stopping costs.
    vm, am = ROBOT.velocity_limits, ROBOT.acceleration_limits
    for n in (12, 48):
        p = arc_path(n)
        q = joint_path(p.t, p.poses, ROBOT)
        seq = point_to_point_sequence(q, vm, am)
        t = path_timing(q, vm, am)
        spline = fastest_scaling(virtual_point_spline(t, q), ROBOT)
        assert spline.duration < seq.duration
        tk = np.concatenate([spline.x[:1], spline.x[2:-2], spline.x[-1:]])   # the path points
        assert stops(spline, tk).tolist() == [0, n - 1]


def test_fastest_scaling_reaches_a_limit_exactly():
    p = example_path()
    q = joint_path(p.t, p.poses, ROBOT)
    for traj in (natural_spline(p.t, q), virtual_point_spline(p.t, q)):
        fast = fastest_scaling(traj, ROBOT)
        assert check_limits(fast, ROBOT) == []
        assert check_limits(time_scaled(fast, 0.99), ROBOT) != []
        np.testing.assert_allclose(fast(fast.x), traj(traj.x), atol=1e-12)


def test_fastest_scaling_with_explicit_limits_for_one_joint():
    traj = virtual_point_spline([0.0, 1.0, 2.5, 3.0], [0.0, 0.5, 2.0, 2.4])
    fast = fastest_scaling(traj, vmax=1.0, amax=2.0)
    # Sampled independently of the exact peak search: the tightest limit is met, none broken.
    t = np.union1d(np.linspace(fast.x[0], fast.x[-1], 20001), fast.x)
    v, a = np.abs(fast(t, 1)).max(), np.abs(fast(t, 2)).max()
    assert v <= 1.0 + 1e-9 and a <= 2.0 + 1e-9
    assert max(v / 1.0, a / 2.0) == pytest.approx(1.0, abs=1e-6)


def test_fastest_scaling_refuses_a_standstill_and_half_limits():
    with pytest.raises(ValueError, match="does not move"):
        fastest_scaling(natural_spline([0.0, 1.0], np.zeros((2, 4))), ROBOT)
    with pytest.raises(ValueError, match="give both `vmax` and `amax`"):
        fastest_scaling(natural_spline([0.0, 1.0], [0.0, 1.0]), vmax=1.0)
    with pytest.raises(ValueError, match="`amax` must be positive"):
        fastest_scaling(natural_spline([0.0, 1.0], [0.0, 1.0]), vmax=1.0, amax=0.0)


# ----------------------------------------------------------------- notebook 03: cubic splines
@pytest.mark.parametrize("n", [3, 4, 7, 12])
def test_natural_system_solves_to_scipys_accelerations(n):
    rng = np.random.default_rng(n)
    t = random_times(rng, n)
    q = rng.normal(size=(n, 3))
    A, b = natural_system(t, q)
    assert A.shape == (n - 2, n - 2) and b.shape == (n - 2, 3)
    np.testing.assert_allclose(A, A.T)
    assert np.count_nonzero(np.triu(A, 2)) == 0
    m = np.linalg.solve(A, b)
    np.testing.assert_allclose(m, CubicSpline(t, q, bc_type="natural")(t[1:-1], 2), atol=1e-10)


def test_natural_system_small_case_by_hand():
    # n = 3, Δ = (1, 2): one row, 2(1 + 2) M_2 = 6 [(q3 - q2)/2 - (q2 - q1)/1].
    A, b = natural_system([0.0, 1.0, 3.0], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(A, [[6.0]])
    np.testing.assert_allclose(b, [6.0 * (-0.5 - 1.0)])
    with pytest.raises(ValueError, match="`t` needs at least 3 points"):
        natural_system([0.0, 1.0], [0.0, 1.0])


@pytest.mark.parametrize("n", [2, 3, 5, 9])
def test_continuity_system_natural_and_clamped_equal_scipy(n):
    rng = np.random.default_rng(10 + n)
    t = random_times(rng, n)
    q = rng.normal(size=n)
    A, b, labels = continuity_system(t, q, ends="natural")
    assert A.shape == (4 * (n - 1), 4 * (n - 1)) == (len(labels), len(labels))
    c = np.linalg.solve(A, b).reshape(n - 1, 4).T
    np.testing.assert_allclose(c, CubicSpline(t, q, bc_type="natural").c, atol=1e-9)
    A, b, _ = continuity_system(t, q, ends="clamped", v0=0.3, vf=-1.0)
    c = np.linalg.solve(A, b).reshape(n - 1, 4).T
    ref = CubicSpline(t, q, bc_type=((1, 0.3), (1, -1.0)))
    np.testing.assert_allclose(c, ref.c, atol=1e-9)


def test_continuity_system_labels_use_the_papers_indices():
    _, _, labels = continuity_system([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], ends="natural")
    assert labels == ["P_1(t_1) = q_1", "P_1(t_2) = q_2", "P_2(t_2) = q_2", "P_2(t_3) = q_3",
                      "P_1'(t_2) = P_2'(t_2)", "P_1''(t_2) = P_2''(t_2)",
                      "P_1''(t_1) = 0", "P_2''(t_3) = 0"]


@pytest.mark.parametrize("degree", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("n", [2, 3, 6])
def test_condition_count_is_the_null_space_of_the_continuity_system(degree, n):
    rng = np.random.default_rng(degree * 10 + n)
    A, _, labels = continuity_system(random_times(rng, n), rng.normal(size=n), degree=degree)
    count = condition_count(n, degree)
    assert A.shape == (len(labels), count["unknowns"])
    assert len(labels) == count["positions"] + count["continuity"]
    rank = np.linalg.matrix_rank(A)
    assert rank == A.shape[0]                       # the conditions are independent
    assert A.shape[1] - rank == count["free"]


def test_condition_count_of_the_papers_virtual_points():
    for n in (2, 3, 6, 10):
        c = condition_count(n, 3, virtual_points=2)
        assert c["segments"] == n + 1
        assert c["unknowns"] == 4 * n + 4           # section 2: 4n + 4 equations, 4n + 4 unknowns
        assert c["free"] == 4                        # v and a at both ends
    assert [condition_count(5, d)["free"] for d in (1, 2, 3)] == [0, 1, 2]


def test_continuity_system_and_condition_count_reject_bad_arguments():
    with pytest.raises(ValueError, match="for cubics only"):
        continuity_system([0, 1, 2], [0, 1, 0], degree=2, ends="natural")
    with pytest.raises(ValueError, match="`ends` must be"):
        continuity_system([0, 1, 2], [0, 1, 0], ends="free")
    with pytest.raises(ValueError, match="`degree` must be an integer from 1 to 7"):
        continuity_system([0, 1, 2], [0, 1, 0], degree=0)
    with pytest.raises(ValueError, match="positions of one joint"):
        continuity_system([0, 1, 2], np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"`t` must be strictly increasing, but `t\[2\]`"):
        continuity_system([0, 1, 1], [0, 1, 0])
    with pytest.raises(ValueError, match="`n` must be an integer ≥ 2"):
        condition_count(1)


@pytest.mark.parametrize("call, match", [
    # Regressions: AttributeError, TypeError and int()'s own message before.
    (lambda: arm_points("scara", [0.0, 0.0, 0.0, 0.0]), "`robot` must be a scara_lab.Scara"),
    (lambda: stops("spline", [0.0, 1.0]), r"`traj` must be a trajectory \(a scipy PPoly\)"),
    (lambda: condition_count("four"), "`n` must be an integer ≥ 2, got 'four'"),
    (lambda: condition_count(4, degree=True), "`degree` must be an integer ≥ 1"),
    (lambda: continuity_system([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], degree="3"),
     "`degree` must be an integer from 1 to 7"),
])
def test_bad_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_whole_floats_still_count_as_integers():
    assert condition_count(4.0, degree=3.0) == condition_count(4, degree=3)
