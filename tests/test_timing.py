"""Sampling on the 1 ms clock, limit checks found exactly, time scaling."""

import numpy as np
import pytest

from scara_lab import (Scara, check_limits, example_path, joint_path, natural_spline, sample,
                       scale_to_limits, time_scaled, trapezoidal, virtual_point_spline)
from scara_lab.trajectories.timing import peak_values, sample_times


def example_traj():
    path = example_path()
    return virtual_point_spline(path.t, joint_path(path.t, path.poses))


def test_sample_matches_ppoly_and_includes_final_instant():
    traj = example_traj()
    t, q, qd, qdd = sample(traj)
    assert t.size == 3001 and t[0] == 0.0 and t[-1] == 3.0
    np.testing.assert_allclose(np.diff(t), 1e-3, atol=1e-12)
    np.testing.assert_allclose(q, traj(t), atol=1e-13)
    np.testing.assert_allclose(qd, traj(t, 1), atol=1e-12)
    np.testing.assert_allclose(qdd, traj(t, 2), atol=1e-10)
    assert q.shape == (3001, 4)


def test_sample_odd_duration_ends_on_final_instant():
    traj = natural_spline([0.0, 0.0105], [0.0, 1.0])
    t = sample_times(traj)
    assert t.size == 12 and t[-1] == 0.0105 and t[-2] == pytest.approx(0.010)
    with pytest.raises(ValueError, match="`dt` must be a positive period"):
        sample(traj, dt=0.0)


def test_check_limits_finds_exact_peaks():
    robot = Scara()
    # One joint moving 1 rad in 0.2 s: way beyond θ1's 3 rad/s.
    t = np.array([0.0, 0.1, 0.2])
    q = np.zeros((3, 4))
    q[:, 0] = [0.0, 0.5, 1.0]
    q[:, 2] = 0.1
    traj = virtual_point_spline(t, q)
    viol = check_limits(traj, robot)
    kinds = {(v.joint, v.quantity) for v in viol}
    assert (0, "velocity") in kinds and (0, "acceleration") in kinds
    assert all(v.joint == 0 for v in viol)
    # The reported peak is the true peak, checked on a dense grid.
    tt = np.linspace(0, 0.2, 200001)
    vmax_dense = np.abs(traj(tt, 1)[:, 0]).max()
    worst = max(abs(v.value) for v in viol if v.quantity == "velocity")
    assert worst == pytest.approx(vmax_dense, rel=1e-6)
    assert all(abs(v.value) > abs(v.limit) for v in viol)
    assert "theta1 velocity" in str(viol[0]) or "theta1 acceleration" in str(viol[0])


def test_check_limits_position_and_clean_case():
    robot = Scara()
    assert check_limits(scale_to_limits(example_traj(), robot), robot) == []
    t = np.array([0.0, 5.0, 10.0])
    q = np.zeros((3, 4))
    q[:, 2] = [0.1, 0.25, 0.1]            # the quill goes above its 0.2 m stroke
    viol = check_limits(natural_spline(t, q), robot)
    assert [(v.joint, v.quantity) for v in viol] == [(2, "position")]   # one stretch, one report
    assert viol[0].time == pytest.approx(5.0) and viol[0].value == pytest.approx(0.25)
    assert viol[0].limit == 0.2
    with pytest.raises(ValueError, match="no time scaling can fix"):
        scale_to_limits(natural_spline(t, q), robot)


def test_scale_to_limits_makes_feasible_and_touches_a_limit():
    robot = Scara()
    t = np.array([0.0, 0.2, 0.5, 0.6])
    q = np.array([[0.0, 0.5, 0.05, 0.0], [0.6, 1.0, 0.1, 1.0], [1.0, 1.5, 0.15, 0.5], [1.2, 1.2, 0.1, 0.0]])
    traj = virtual_point_spline(t, q)
    assert check_limits(traj, robot)
    scaled = scale_to_limits(traj, robot)
    assert check_limits(scaled, robot) == []
    s = scaled.duration / traj.duration
    assert s > 1 and scaled.parameters["time_scale"] == pytest.approx(s)
    peaks = peak_values(scaled)
    ratio = max((peaks["velocity"] / robot.velocity_limits).max(),
                (peaks["acceleration"] / robot.acceleration_limits).max())
    assert ratio == pytest.approx(1.0, rel=1e-9)
    # Same path: positions at scaled times match.
    np.testing.assert_allclose(scaled(s * t), q, atol=1e-12)
    np.testing.assert_allclose(scaled.virtual_times, s * traj.virtual_times)


def test_time_scaled_derivatives_scale():
    traj = example_traj()
    slow = time_scaled(traj, 2.0)
    np.testing.assert_allclose(slow(3.0, 1), 0.5 * traj(1.5, 1), atol=1e-12)
    np.testing.assert_allclose(slow(3.0, 2), 0.25 * traj(1.5, 2), atol=1e-12)


def test_trapezoid_within_limits_of_robot():
    robot = Scara()
    m = trapezoidal([0, 0, 0, 0], [1, -1, 0.1, 2], vmax=robot.velocity_limits,
                    amax=robot.acceleration_limits)
    assert check_limits(m, robot) == []


def test_check_limits_needs_four_joints():
    with pytest.raises(ValueError, match="`traj` must have 4 joints"):
        check_limits(natural_spline([0, 1], [0, 1]), Scara())


def test_check_limits_reports_a_peak_on_a_knot_once():
    """Regression: a peak on a knot shared by two segments was reported twice."""
    robot = Scara()
    fast = time_scaled(scale_to_limits(example_traj(), robot), 0.5)
    viol = check_limits(fast, robot)
    keys = [(v.joint, v.quantity, round(v.time, 9)) for v in viol]
    assert viol and len(keys) == len(set(keys))


def test_peak_values_per_segment_and_jerk():
    traj = example_traj()
    whole = peak_values(traj)
    seg = peak_values(traj, per_segment=True)
    assert seg["velocity"].shape == (traj.c.shape[1], 4)
    for key in ("velocity", "acceleration", "jerk", "position_max"):
        np.testing.assert_array_equal(seg[key].max(axis=0), whole[key])
    # A cubic's jerk is 6 c[0] on each segment (the coefficients are of (t - x_i)^(3 - k)).
    np.testing.assert_allclose(seg["jerk"], 6 * np.abs(traj.c[0]), rtol=1e-12)


def test_peak_values_of_any_degree():
    # Degree 6 (beyond the controller's quintics): t^6 on [0, 1] has peak jerk 120.
    from scipy.interpolate import PPoly
    c = np.zeros((7, 1, 4))
    c[0] = 1.0
    peaks = peak_values(PPoly(c, [0.0, 1.0]))
    np.testing.assert_allclose(peaks["jerk"], 120.0)
    np.testing.assert_allclose(peaks["velocity"], 6.0)


def test_check_limits_with_jerk_limits():
    traj = example_traj()
    jerk = peak_values(traj)["jerk"]
    loose = check_limits(traj, Scara(), jerk_limits=jerk * 1.01)
    assert all(v.quantity != "jerk" for v in loose)
    viol = [v for v in check_limits(traj, Scara(), jerk_limits=jerk * 0.5) if v.quantity == "jerk"]
    assert {v.joint for v in viol} == {0, 1, 2, 3}
    worst = max(abs(v.value) for v in viol if v.joint == 0)
    assert worst == pytest.approx(jerk[0], rel=1e-12)
    assert "rad/s³" in str(viol[0]) or "m/s³" in str(viol[0])
    with pytest.raises(ValueError, match=r"`jerk_limits` must be positive.*`jerk_limits\[1\]`"):
        check_limits(traj, Scara(), jerk_limits=[1.0, 0.0, 1.0, 1.0])
