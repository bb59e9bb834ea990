"""The comparison model of notebook 05, checked against scipy and dense sampling."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import scara_lab as sl
from scara_lab.course.compare import ComparisonModel


@pytest.fixture
def model():
    return ComparisonModel()


def dense(traj, nu, n=200_001):
    t = np.linspace(traj.x[0], traj.x[-1], n)
    return traj(t, nu)


def test_default_is_the_example_path_on_the_right_elbow(model):
    p = sl.example_path()
    assert np.array_equal(model.t, p.t)
    # Independent of joint_path: forward kinematics of the model's joints gives the poses back.
    assert np.allclose(model.robot.fk(model.q), p.poses)
    assert model.joint == 0 and model.n_points == 6
    assert model.result.revision == 1


def test_natural_readouts_match_scipy_natural_spline(model):
    for j in range(4):
        r = model.set_joint(j)
        cs = CubicSpline(model.t, model.q[:, j], bc_type="natural")
        ro = r.readouts["natural"]
        assert ro.v_start == pytest.approx(float(cs(model.t[0], 1)), abs=1e-12)
        assert ro.v_end == pytest.approx(float(cs(model.t[-1], 1)), abs=1e-12)
        assert ro.a_start == pytest.approx(0.0, abs=1e-12)
        assert ro.a_end == pytest.approx(0.0, abs=1e-12)
        # The plotted curves are the same spline on the grid.
        t, q, qd, qdd = r.curves["natural"]
        assert np.allclose(q, cs(t)) and np.allclose(qd, cs(t, 1)) and np.allclose(qdd, cs(t, 2))


def test_natural_end_velocity_is_not_zero_on_the_example(model):
    ro = model.result.readouts["natural"]
    assert abs(ro.v_start) > 0.05 and abs(ro.v_end) > 0.05


def test_virtual_readouts_are_the_imposed_end_conditions(model):
    r = model.set_end_conditions(v0=0.3, vf=-0.2, a0=1.5, af=-0.5)
    ro = r.readouts["virtual"]
    assert (ro.v_start, ro.v_end, ro.a_start, ro.a_end) == pytest.approx((0.3, -0.2, 1.5, -0.5),
                                                                        abs=1e-9)
    traj = r.trajectories["virtual"]
    # Finite differences of the positions, independent of the coefficient derivative.
    h = 1e-6
    t0, t1 = model.t[0], model.t[-1]
    assert (traj(t0 + h)[0] - traj(t0)[0]) / h == pytest.approx(0.3, abs=1e-4)
    assert (traj(t1)[0] - traj(t1 - h)[0]) / h == pytest.approx(-0.2, abs=1e-4)
    # The other joints stay rest-to-rest.
    assert np.allclose(traj(np.array([t0, t1]), 1)[:, 1:], 0.0, atol=1e-9)
    assert model.end_conditions() == {"v0": 0.3, "vf": -0.2, "a0": 1.5, "af": -0.5}
    assert model.end_conditions(1) == {"v0": 0.0, "vf": 0.0, "a0": 0.0, "af": 0.0}


def test_end_conditions_of_another_joint(model):
    r = model.set_end_conditions(v0=0.4, joint=2)
    assert r.readouts["virtual"].v_start == pytest.approx(0.0, abs=1e-12)   # joint 0 shown
    assert r.trajectories["virtual"](model.t[0], 1)[2] == pytest.approx(0.4)


def test_peaks_match_dense_sampling(model):
    r = model.result
    for name, traj in r.trajectories.items():
        ro = r.readouts[name]
        assert np.allclose(ro.peak_velocity, np.abs(dense(traj, 1)).max(axis=0), rtol=1e-6)
        assert np.allclose(ro.peak_acceleration, np.abs(dense(traj, 2)).max(axis=0), rtol=1e-9)


def test_violations_are_check_limits_and_real(model):
    assert model.result.readouts["natural"].violations == ()
    r = model.set_time(4, 2.95)       # a 0.05 s last interval: far too fast
    for name, traj in r.trajectories.items():
        ro = r.readouts[name]
        assert list(ro.violations) == sl.check_limits(traj, model.robot)
        assert not ro.feasible
    # Independent: dense sampling exceeds the acceleration limit too.
    acc = np.abs(dense(r.trajectories["virtual"], 2, 20_001)).max(axis=0)
    assert np.any(acc > model.robot.acceleration_limits)


def test_set_time_refuses_out_of_order_and_keeps_state(model):
    before = model.result
    with pytest.raises(ValueError, match=r"strictly increasing.*`t\[3\]` = 1.8 is not after `t\[2\]` = 2"):
        model.set_time(2, 2.0)
    assert np.array_equal(model.t, before.t_points)
    assert model.result is before


def test_set_position_changes_one_joint_and_the_curve_passes_through(model):
    q_before = model.q
    r = model.set_position(3, 0.5)
    assert r.q_points[3] == 0.5
    diff = model.q != q_before
    assert diff[3, 0] and diff.sum() == 1
    for name in ("natural", "virtual"):
        assert r.trajectories[name](model.t[3])[0] == pytest.approx(0.5)


def test_virtual_fractions_place_the_virtual_points(model):
    r = model.set_virtual_fractions(fa=0.25, fb=0.8)
    t = model.t
    expected = [t[0] + 0.25 * (t[1] - t[0]), t[-2] + 0.8 * (t[-1] - t[-2])]
    assert np.allclose(r.virtual_times, expected)
    traj = r.trajectories["virtual"]
    assert np.allclose(traj.x[[1, -2]], expected)
    assert np.allclose(r.virtual_positions, traj(np.array(expected))[:, 0])
    # They follow their interval when a time changes.
    r = model.set_time(1, 0.8)
    assert r.virtual_times[0] == pytest.approx(0.25 * 0.8)


@pytest.mark.parametrize("fractions", [(0.0, 0.5), (0.5, 1.0), (-0.1, 0.5), (0.5, np.nan)])
def test_bad_fractions(model, fractions):
    with pytest.raises(ValueError, match="virtual_fractions"):
        model.set_virtual_fractions(*fractions)


def test_two_points_share_one_interval():
    m = ComparisonModel(t=[0.0, 1.0], q=np.zeros((2, 4)) + [0.0, 1.0, 0.1, 0.0])
    assert m.virtual_fractions == pytest.approx((1 / 3, 2 / 3))
    with pytest.raises(ValueError, match="share one interval"):
        m.set_virtual_fractions(fa=0.7)
    r = m.set_end_conditions(v0=0.2)
    assert r.readouts["virtual"].v_start == pytest.approx(0.2)


def test_refused_end_condition_keeps_the_old_ones(model):
    with pytest.raises(ValueError, match="v0"):
        model.set_end_conditions(v0=np.inf)
    assert model.end_conditions()["v0"] == 0.0


def test_joint_switch_changes_curves(model):
    r = model.set_joint(2)
    assert r.joint == 2
    assert np.allclose(r.q_points, model.q[:, 2])
    t, q, _, _ = r.curves["virtual"]
    assert np.allclose(q, r.trajectories["virtual"](t)[:, 2])


def test_revision_counts_recomputes(model):
    r1 = model.result.revision
    model.set_position(1, -0.8)
    model.set_virtual_fractions(fa=0.4)
    assert model.result.revision == r1 + 2


@pytest.mark.parametrize("kwargs, match", [
    (dict(joint=4), "`joint` must be 0, 1, 2 or 3"),
    (dict(joint=True), "`joint`"),
    (dict(t=[0.0, 1.0]), "given together"),
    (dict(t=[0.0, 1.0], q=np.zeros((2, 3))), r"shape \(n, 4\)"),
    (dict(t=[0.0, 1.0], q=np.zeros((3, 4))), "one row per time"),
    (dict(t=[1.0, 0.0], q=np.zeros((2, 4))), "strictly increasing"),
    (dict(samples=1), "samples"),
    # Regressions: an AttributeError deep in the IK, numpy's broadcast message,
    # int()'s message, and 2.7 samples silently truncated to 2.
    (dict(robot="scara"), "`robot` must be a scara_lab.Scara"),
    (dict(v0=[1.0, 2.0]), r"`v0` must be a scalar or have one value per joint \(shape \(4,\)\)"),
    (dict(samples="many"), "`samples` must be a whole number of at least 2"),
    (dict(samples=None), "`samples` must be a whole number"),
    (dict(samples=2.7), "`samples` must be a whole number"),
])
def test_bad_construction(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ComparisonModel(**kwargs)


@pytest.mark.parametrize("i", [6, -1, 1.0, True])
def test_bad_index(model, i):
    with pytest.raises(ValueError, match="point index"):
        model.set_position(i, 0.0)


@pytest.mark.parametrize("call, match", [
    (lambda m: m.set_time(1, "soon"), r"`t\[1\]` must be a number, got 'soon'"),
    (lambda m: m.set_position(0, np.nan), r"`q\[0, 0\]` must be a finite number, got nan"),
    (lambda m: m.set_end_conditions(v0="x"), "`v0` must be a number"),
    (lambda m: m.set_end_conditions(vf=[1.0, 2.0]), "`vf` must be one number"),
])
def test_bad_edits_are_named_and_keep_the_state(model, call, match):
    before = model.result.revision
    with pytest.raises(ValueError, match=match):
        call(model)
    assert model.result.revision == before


# ---------------------------------------------------------------------- any two methods (issue 13)
def test_virtual_against_the_heuristic_hermite_cubics():
    from scipy.interpolate import CubicHermiteSpline
    m = ComparisonModel(methods=("virtual", "heuristic"))
    assert m.takes("v0") == ("virtual", "heuristic") and m.takes("a0") == ("virtual",)
    r = m.set_end_conditions(v0=0.3, vf=-0.2, a0=1.0)
    ro = r.readouts["heuristic"]
    # The heuristic cubics start and end with the imposed velocities, not the accelerations.
    assert (ro.v_start, ro.v_end) == pytest.approx((0.3, -0.2), abs=1e-12)
    assert abs(ro.a_start - 1.0) > 1e-3
    # Independent: scipy's Hermite spline through the rule's velocities, worked here by hand.
    t, q = m.t, m.q[:, 0]
    s = np.diff(q) / np.diff(t)
    qd = np.r_[0.3, np.where(np.sign(s[:-1]) == np.sign(s[1:]), 0.5 * (s[:-1] + s[1:]), 0.0),
               -0.2]
    ref = CubicHermiteSpline(t, q, qd)
    grid, qq, qqd, qqdd = r.curves["heuristic"]
    np.testing.assert_allclose(qq, ref(grid), atol=1e-12)
    np.testing.assert_allclose(qqd, ref(grid, 1), atol=1e-12)
    # Peaks are exact (dense sampling comes within a hair below).
    peak = np.abs(dense(r.trajectories["heuristic"], 2)).max(axis=0)
    np.testing.assert_allclose(ro.peak_acceleration, peak, rtol=1e-6)


@pytest.mark.parametrize("name, quantities", [("hermite", ("v0", "vf")),
                                              ("quintic", ("v0", "vf", "a0", "af"))])
def test_per_point_methods_take_the_end_sliders_as_their_end_rows(name, quantities):
    m = ComparisonModel(methods=("virtual", name))
    assert all(name in m.takes(k) for k in quantities)
    r = m.set_end_conditions(v0=0.3, vf=-0.2, a0=1.5, af=-0.5)
    ro = r.readouts[name]
    got = {"v0": ro.v_start, "vf": ro.v_end, "a0": ro.a_start, "af": ro.a_end}
    for k in quantities:
        assert got[k] == pytest.approx(m.end_conditions()[k], abs=1e-9)
    traj = r.trajectories[name]
    np.testing.assert_allclose(traj(m.t), m.q, atol=1e-10)         # through every point
    # Interior points: the heuristic rule (the method's free entries).
    np.testing.assert_allclose(traj(m.t[1:-1], 1), sl.heuristic_velocities(m.t, m.q)[1:-1],
                               atol=1e-12)


def test_parabolic_blends_in_the_comparison_take_no_end_conditions():
    m = ComparisonModel(methods=("natural", "parabolic_blends"))
    assert m.takes("v0") == ()
    r = m.set_end_conditions(v0=0.5)
    ro = r.readouts["parabolic_blends"]
    assert (ro.v_start, ro.v_end) == pytest.approx((0.0, 0.0), abs=1e-12)   # rest at both ends
    assert ro.peak_acceleration[0] == pytest.approx(m.robot.acceleration_limits[0])
    assert r.virtual_method is None
    m.set_methods(("quintic", "parabolic_blends"))
    assert m.result.methods == ("quintic", "parabolic_blends")
