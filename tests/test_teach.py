"""The teach-in model of notebook 06: edits, refusals, and the pipeline checked independently."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import scara_lab as sl
from scara_lab.course.teach import TeachInModel


@pytest.fixture
def model():
    return TeachInModel()


def fk_by_hand(q, l1=0.325, l2=0.275):
    """Forward kinematics written out (independent of Scara.fk)."""
    t1, t2, d3, t4 = q.T
    return np.stack([l1 * np.cos(t1) + l2 * np.cos(t1 + t2), l1 * np.sin(t1) + l2 * np.sin(t1 + t2),
                     d3, t1 + t2 + t4], axis=-1)


def same_angle(a, b):
    return np.allclose(np.cos(a), np.cos(b)) and np.allclose(np.sin(a), np.sin(b))


def test_starts_from_the_example_path(model):
    p = sl.example_path()
    r = model.result
    assert r.n_points == 6 and r.method == "virtual" and r.elbow == "right" and r.revision == 1
    assert np.array_equal(r.t, p.t) and np.array_equal(r.poses, p.poses)
    assert model.selected is None


def test_pipeline_passes_through_the_points(model):
    r = model.result
    # The joint positions reach the poses (angles modulo 2π for φ).
    p = fk_by_hand(r.q)
    assert np.allclose(p[:, :3], r.poses[:, :3]) and same_angle(p[:, 3], r.poses[:, 3])
    # The trajectory passes through them; its Cartesian path through the poses.
    assert np.allclose(r.trajectory(r.t), r.q)
    ts, qs, qds, qdds = r.samples
    assert np.allclose(r.cartesian, fk_by_hand(qs))
    # Rest to rest (virtual points, zero end conditions), checked by finite differences.
    h = 1e-6
    assert np.allclose((r.trajectory(h) - r.trajectory(0.0)) / h, 0.0, atol=1e-4)
    assert np.allclose(qds, r.trajectory(ts, 1)) and np.allclose(qdds, r.trajectory(ts, 2))


def test_natural_method_is_scipys_natural_spline(model):
    model.set_method("natural")
    r = model.result
    cs = CubicSpline(r.t, r.q, bc_type="natural")
    ts = r.samples[0]
    assert np.allclose(r.trajectory(ts), cs(ts)) and np.allclose(r.trajectory(ts, 2), cs(ts, 2))
    assert r.trajectory.method == "natural"


def test_add_point_appends_one_interval_later(model):
    i = model.add_point(-0.2, 0.4)
    assert i == 6 and model.selected == 6 and model.n_points == 7
    assert model.t[-1] == pytest.approx(3.6)
    assert np.allclose(model.poses[-1], [-0.2, 0.4, 0.03, 1.6])   # z, φ of the point before
    assert model.result.revision == 2


def test_add_point_with_time_inserts_in_order(model):
    i = model.add_point(0.3, 0.2, z=0.05, phi=0.2, t=1.5)
    assert i == 3 and np.all(np.diff(model.t) > 0)
    assert np.allclose(model.poses[3], [0.3, 0.2, 0.05, 0.2])
    with pytest.raises(ValueError, match="already the time of point 3"):
        model.add_point(0.3, 0.1, t=1.5)


@pytest.mark.parametrize("x, y, z, match", [
    (0.7, 0.0, None, "outside the reachable annulus"),
    (0.02, 0.04, None, "outside the reachable annulus"),
    (0.0, 0.1, None, r"r = 0.1 m, valid 0.1676 m ≤ r ≤ 0.6 m \(the elbow.s limit"),
    (-0.2, 0.4, 0.3, "outside the stroke"),
])
def test_unreachable_points_are_refused_and_nothing_changes(model, x, y, z, match):
    before = model.result
    with pytest.raises(sl.UnreachableError, match=match):
        model.add_point(x, y, z=z)
    assert model.result is before and model.n_points == 6
    with pytest.raises(sl.UnreachableError):
        model.move_point(2, x, y) if z is None else model.set_z(2, z)
    assert model.result is before


def test_move_point_and_orientation(model):
    model.move_point(2, 0.3, 0.1)
    r = model.result
    assert np.allclose(r.poses[2, :2], (0.3, 0.1))
    assert np.allclose(fk_by_hand(r.q[2:3])[0, :2], (0.3, 0.1))
    q_before = r.q[2].copy()
    model.set_orientation(2, 0.7 + 0.5)
    # φ = θ1 + θ2 + θ4: only the wrist turns, by the same angle.
    assert model.result.q[2, 3] - q_before[3] == pytest.approx(0.5)
    assert np.allclose(model.result.q[2, :3], q_before[:3])


def test_set_time_keeps_the_order(model):
    model.set_time(2, 1.0)
    assert model.t[2] == 1.0
    with pytest.raises(ValueError, match=r"point 2 must stay in order, strictly between 0.6 s "
                                         r"\(point 1\) and 1.8 s \(point 3\); got 1.9 s"):
        model.set_time(2, 1.9)
    with pytest.raises(ValueError, match=r"after 2.4 s \(point 4\)"):
        model.set_time(5, 2.0)
    with pytest.raises(ValueError, match=r"before 0.6 s \(point 1\)"):
        model.set_time(0, 0.7)
    assert model.t[2] == 1.0


def test_move_point_tz(model):
    model.move_point_tz(3, 1.7, 0.05)
    assert model.t[3] == 1.7 and model.poses[3, 2] == 0.05
    with pytest.raises(ValueError, match="stay in order"):
        model.move_point_tz(3, 2.5, 0.05)


def test_delete_point_and_selection(model):
    model.select(4)
    model.delete_point(1)
    assert model.n_points == 5 and model.selected == 3
    model.delete_point(3)
    assert model.selected == 3         # the next point takes its place
    model.delete_point(3)
    assert model.selected == 2         # the last one was deleted: the new last
    model.delete_point(0)
    assert model.n_points == 2
    with pytest.raises(ValueError, match="at least 2 points"):
        model.delete_point(0)


def test_insert_at_time_lies_on_the_path(model):
    expected = model.robot.fk(model.result.trajectory(1.5))
    i = model.insert_at_time(1.5, 0.05)
    assert i == 3
    assert np.allclose(model.poses[3], [expected[0], expected[1], 0.05, expected[3]])
    # Before the start / after the end: the first / last point's xy and φ.
    j = model.insert_at_time(5.0, 0.1)
    assert j == model.n_points - 1 and np.allclose(model.poses[j, [0, 1, 3]],
                                                   sl.example_path().poses[-1, [0, 1, 3]])
    k = model.insert_at_time(-0.5, 0.1)
    assert k == 0 and np.allclose(model.poses[0, [0, 1, 3]], sl.example_path().poses[0, [0, 1, 3]])


def test_hit_tests(model):
    x, y = model.poses[2, :2]
    assert model.nearest_point(x + 0.01, y, 0.02) == 2
    assert model.nearest_point(x + 0.05, y, 0.02) is None
    assert model.nearest_point_tz(1.21, 0.158, 0.05, 0.01) == 2
    assert model.nearest_point_tz(1.5, 0.158, 0.05, 0.01) is None


def test_elbow_switch(model):
    model.set_elbow("left")
    assert np.all(model.result.q[:, 1] < 0)
    assert np.allclose(fk_by_hand(model.result.q)[:, :3], model.poses[:, :3])


def test_elbow_switch_refused_when_a_point_is_out_of_reach_on_it(model):
    robot = model.robot
    # A point the right branch reaches and the left does not (found on a grid).
    grid = [(x, y) for x in np.linspace(-0.55, 0.55, 23) for y in np.linspace(-0.55, 0.55, 23)]
    for x, y in grid:
        pose = np.array([x, y, 0.03, 1.6])
        if robot.is_reachable(pose, "right") and not robot.is_reachable(pose, "left"):
            try:
                model.add_point(x, y)
                break
            except sl.UnreachableError:
                continue
    else:  # pragma: no cover
        pytest.fail("no point found that only the right elbow reaches")
    before = model.result
    with pytest.raises(sl.UnreachableError):
        model.set_elbow("left")
    assert model.elbow == "right" and model.result is before


def test_fit_times_to_limits(model):
    model.set_time(5, 2.55)            # a 0.15 s last interval
    assert any(v.quantity == "acceleration" for v in model.result.violations)
    t_before = model.t
    s = model.fit_times_to_limits()
    assert s > 1
    assert np.allclose(model.t, t_before * s)     # uniform stretch about t[0] = 0
    r = model.result
    assert not [v for v in r.violations if v.quantity != "position"]
    # Independent: dense sampling, and the worst joint sits at its limit.
    ts = np.linspace(r.t[0], r.t[-1], 100_001)
    v = np.abs(r.trajectory(ts, 1)).max(axis=0) / model.robot.velocity_limits
    a = np.abs(r.trajectory(ts, 2)).max(axis=0) / model.robot.acceleration_limits
    assert max(v.max(), a.max()) <= 1 + 1e-9
    assert max(v.max(), np.sqrt(a.max())) == pytest.approx(1.0, rel=1e-4)
    # Feasible already: nothing changes.
    assert model.fit_times_to_limits() == 1.0


def test_fastest_timing(model):
    poses, order = model.poses, model.t
    uniform = TeachInModel()
    uniform.fit_times_to_limits()
    fast = model.fastest_timing()
    r = model.result
    # The same points, in order, at new times; exactly within the limits (dense, independent).
    assert np.array_equal(model.poses, poses) and np.all(np.diff(model.t) > 0)
    assert model.t[0] == order[0] and r.feasible
    ts = np.linspace(r.t[0], r.t[-1], 100_001)
    v = np.abs(r.trajectory(ts, 1)).max(axis=0) / model.robot.velocity_limits
    a = np.abs(r.trajectory(ts, 2)).max(axis=0) / model.robot.acceleration_limits
    assert max(v.max(), a.max()) <= 1.0 and max(v.max(), a.max()) >= 1 - 1e-6
    # It is the library's minimum-time trajectory, and faster than the uniform stretch
    # of the starting path (which fit_times_to_limits would give after squeezing it).
    assert r.duration == pytest.approx(fast.duration, rel=1e-12)
    np.testing.assert_allclose(r.trajectory.c, fast.c, rtol=1e-9, atol=1e-9)
    assert r.duration < 0.7 * fast.parameters["fastest"]["uniform_duration"]
    assert model.virtual_fractions == tuple(fast.parameters["fastest"]["virtual_fractions"])
    # The virtual points follow their intervals through later edits; reset forgets them.
    model.add_point(-0.2, 0.4)
    fa, fb = model.virtual_fractions
    tv = model.result.trajectory.virtual_times
    t = model.t
    assert tv[0] == pytest.approx(t[0] + fa * (t[1] - t[0]))
    assert tv[1] == pytest.approx(t[-2] + fb * (t[-1] - t[-2]))
    assert model.fit_times_to_limits() > 1.0 and model.result.feasible
    model.reset()
    assert model.virtual_fractions is None
    assert np.array_equal(model.result.trajectory.virtual_times,
                          sl.default_virtual_times(sl.example_path().t))


def test_fastest_timing_refused_leaves_the_model_as_it_was(model):
    model.set_method("trapezoidal")
    before = model.result
    with pytest.raises(ValueError, match="does not apply to the 'trapezoidal' method"):
        model.fastest_timing()
    assert model.result is before
    model.set_method("natural")
    with pytest.raises(ValueError, match="`jerk_limits` must be positive"):
        model.fastest_timing(jerk_limits=-1.0)
    fast = model.fastest_timing(jerk_limits=100.0)
    assert sl.check_limits(model.result.trajectory, jerk_limits=100.0) == []
    assert model.virtual_fractions is None and fast.method == "natural"


def test_reset(model):
    model.add_point(-0.2, 0.4)
    model.set_method("natural")
    model.reset()
    assert model.n_points == 6 and np.array_equal(model.poses, sl.example_path().poses)
    assert model.method == "natural"


@pytest.mark.parametrize("call, match", [
    (lambda m: m.set_method("linear"), "`method`"),
    (lambda m: m.set_elbow("up"), "`elbow`"),
    (lambda m: m.move_point(6, 0.3, 0.1), "out of range"),
    (lambda m: m.move_point(True, 0.3, 0.1), "integer"),
    (lambda m: m.add_point(np.nan, 0.1), "`x`"),
    (lambda m: m.select(-1), "out of range"),
    (lambda m: m.add_point("left", 0.1), "`x` must be a number, got 'left'"),
    (lambda m: m.set_orientation(1, None), "`phi` must be a number, got None"),
    (lambda m: m.set_z(1, "up"), "`z` must be a number"),
    (lambda m: m.move_point(1, 0.3, None), "`y` must be a number, got None"),
    # Regression: numpy's UFuncTypeError for a string coordinate.
    (lambda m: m.nearest_point("a", 0.0, 0.02), "`x` must be a number"),
    (lambda m: m.nearest_point(0.0, 0.0, -1.0), "`radius` must not be negative"),
    (lambda m: m.nearest_point_tz(1.0, 0.1, 0.0, 0.01), "`t_radius` must be positive"),
])
def test_bad_input(model, call, match):
    with pytest.raises(ValueError, match=match):
        call(model)


def test_bad_construction():
    with pytest.raises(ValueError, match="PathPoints"):
        TeachInModel(points=[[0, 0, 0, 0]])
    with pytest.raises(ValueError, match="samples"):
        TeachInModel(samples=0)
    with pytest.raises(ValueError, match="`samples` must be a whole number"):
        TeachInModel(samples="many")
    with pytest.raises(ValueError, match="`robot` must be a scara_lab.Scara"):
        TeachInModel(robot="scara")


# ---------------------------------------------------------------------- per-point rates (section 3)
def tool_motion(traj, t, robot, h=1e-4):
    """Tool velocity and acceleration at t by one-sided differences of fk (independent of J)."""
    h = -h if t >= traj.x[-1] else h
    p = [robot.fk(traj(t + k * h)) for k in range(4)]
    return ((-3 * p[0] + 4 * p[1] - p[2]) / (2 * h),
            (2 * p[0] - 5 * p[1] + 4 * p[2] - p[3]) / (h * h))


def test_hermite_takes_a_velocity_at_every_point(model):
    model.set_method("hermite")
    assert model.takes("velocity").all() and not model.takes("acceleration").any()
    v = np.array([0.05, 0.2, 0.0, 0.5])
    model.set_velocity(2, v)
    np.testing.assert_array_equal(model.velocity(2), v)
    assert model.velocity(1) is None
    r = model.result
    np.testing.assert_allclose(tool_motion(r.trajectory, r.t[2], model.robot)[0], v, atol=1e-6)
    np.testing.assert_allclose(model.tool_rates(2)[0], v, atol=1e-12)
    assert set(r.conditions) == {"qd"} and np.isnan(r.conditions["qd"][1]).all()
    # A free point gets the heuristic velocity (in joint space).
    np.testing.assert_allclose(r.trajectory(r.t[3], 1), sl.heuristic_velocities(r.t, r.q)[3],
                               atol=1e-12)
    # Edits keep the imposed velocity with its point.
    model.add_point(0.3, 0.1, t=0.3)                  # inserted before point 2
    np.testing.assert_array_equal(model.velocity(3), v)
    model.delete_point(0)
    np.testing.assert_array_equal(model.velocity(2), v)
    model.set_velocity(2, None)
    assert model.velocity(2) is None and model.result.conditions == {}


def test_quintic_takes_velocity_and_acceleration(model):
    model.set_method("quintic")
    a = np.array([0.4, -0.3, 0.1, 0.0])
    model.set_acceleration(3, a)
    r = model.result
    np.testing.assert_allclose(tool_motion(r.trajectory, r.t[3], model.robot)[1], a, atol=1e-4)
    v = np.array([-0.2, 0.1, 0.0, 0.3])
    model.set_velocity(3, v)
    vel, acc = tool_motion(model.result.trajectory, r.t[3], model.robot)
    np.testing.assert_allclose(vel, v, atol=1e-6)
    np.testing.assert_allclose(acc, a, atol=1e-4)
    np.testing.assert_allclose(model.tool_rates(3)[1], a, atol=1e-10)


def test_end_conditions_methods_take_the_end_points_only(model):
    assert model.method == "virtual"
    np.testing.assert_array_equal(model.takes("velocity"), [1, 0, 0, 0, 0, 1])
    assert model.takes("acceleration", 0) and not model.takes("acceleration", 2)
    model.set_velocity(5, [0.0, 0.05, 0.0, 0.0])
    model.set_acceleration(0, [0.2, 0.0, 0.0, 0.0])
    r = model.result
    assert set(r.conditions) == {"vf", "a0"}
    np.testing.assert_allclose(tool_motion(r.trajectory, r.t[-1], model.robot)[0],
                               [0.0, 0.05, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(tool_motion(r.trajectory, r.t[0], model.robot)[1],
                               [0.2, 0.0, 0.0, 0.0], atol=1e-4)
    with pytest.raises(ValueError, match=r"point 2: the 'virtual' method .* takes a velocity at "
                                         r"the first and the last point only; choose 'hermite' "
                                         r"or 'quintic'"):
        model.set_velocity(2, [0.1, 0, 0, 0])
    model.set_method("heuristic")                      # takes v0, vf; no accelerations
    assert set(model.result.conditions) == {"vf"}
    with pytest.raises(ValueError, match="'heuristic' method .* takes an acceleration at no "
                                         "point; choose 'quintic'"):
        model.set_acceleration(0, [0.1, 0, 0, 0])
    # A method that takes none ignores what is held (kept for switching back).
    model.set_method("natural")
    assert model.result.conditions == {} and model.velocity(5) is not None
    model.set_method("virtual")
    assert set(model.result.conditions) == {"vf", "a0"}


def test_rates_refused_with_nothing_changed(model):
    model.set_method("hermite")
    before = model.result
    with pytest.raises(ValueError, match=r"`velocity` must be four numbers"):
        model.set_velocity(1, [0.1, 0.2])
    with pytest.raises(ValueError, match="`velocity` must hold finite numbers"):
        model.set_velocity(1, [0.1, np.nan, 0, 0])
    with pytest.raises(ValueError, match="out of range"):
        model.set_velocity(9, [0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="`quantity` must be"):
        model.takes("jerk", 1)
    assert model.result is before and model.velocity(1) is None
    # Near a singularity: refused by the Jacobian, naming the point.
    m = TeachInModel(sl.PathPoints([0.0, 1.0], [[0.599999, 0.0, 0.1, 0.0], [0.4, 0.2, 0.1, 0.0]]),
                     method="hermite")
    with pytest.raises(ValueError, match="point 0: .*singular"):
        m.set_velocity(0, [0.0, 0.1, 0.0, 0.0])
    assert m.velocity(0) is None


def test_fit_times_scales_the_imposed_rates_with_the_clock(model):
    model.set_method("quintic")
    model.set_time(5, 2.55)
    model.set_velocity(2, [0.3, 0.4, 0.0, 1.0])
    model.set_acceleration(2, [1.0, 0.0, 0.0, 0.0])
    s = model.fit_times_to_limits()
    assert s > 1
    np.testing.assert_allclose(model.velocity(2), np.array([0.3, 0.4, 0.0, 1.0]) / s)
    np.testing.assert_allclose(model.acceleration(2), np.array([1.0, 0, 0, 0]) / s**2)
    assert not [v for v in model.result.violations if v.quantity != "position"]


def test_points_with_rates_start_the_model_and_reset_restores_them():
    p = sl.example_path()
    vel = np.full((6, 4), np.nan)
    vel[3] = [0.0, 0.2, 0.0, 0.0]
    m = TeachInModel(sl.PathPoints(p.t, p.poses, vel), method="hermite")
    np.testing.assert_array_equal(m.velocity(3), [0.0, 0.2, 0.0, 0.0])
    m.set_velocity(3, None)
    m.reset()
    np.testing.assert_array_equal(m.velocity(3), [0.0, 0.2, 0.0, 0.0])
    np.testing.assert_array_equal(m.points().velocities[3], [0.0, 0.2, 0.0, 0.0])


@pytest.mark.parametrize("method", ["hermite", "heuristic", "quintic", "parabolic_blends"])
def test_every_new_method_runs_the_teach_in(model, method):
    model.set_method(method)
    r = model.result
    assert r.trajectory.method == method and r.method == method
    if methods_interpolate(method):
        np.testing.assert_allclose(r.trajectory(r.t), r.q, atol=1e-10)
    model.add_point(-0.2, 0.4)
    assert model.result.trajectory.method == method


def methods_interpolate(name):
    return sl.methods.get(name).interpolates


def test_fastest_timing_keeps_an_imposed_velocity():
    m = TeachInModel(method="hermite")
    m.set_velocity(2, [0.05, 0.02, 0.0, 0.1])          # the tool's velocity at point 2
    qd = m.result.trajectory(m.t[2], 1)
    fast = m.fastest_timing()
    assert m.result.feasible and fast.method == "hermite"
    np.testing.assert_allclose(m.result.trajectory(m.t[2], 1), qd, atol=1e-9)
    assert m.result.duration < 3.0
