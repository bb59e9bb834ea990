"""The trapezoidal move: closed-form durations, synchronisation, limits, the triangular case."""

import numpy as np
import pytest
from scipy.interpolate import PPoly
from hypothesis import given, settings
from hypothesis import strategies as st

from scara_lab import (Scara, check_limits, example_path, joint_path, minimum_time, peak_values,
                       sample, trapezoidal, trapezoidal_path)


def test_classic_trapezoid_closed_form():
    m = trapezoidal(0.0, 1.0, vmax=1.0, amax=2.0)
    assert m.duration == pytest.approx(1.5)          # D/v + v/a
    # Phases: accelerate 0.5 s to 1 m/s, cruise 0.5 s, decelerate 0.5 s.
    np.testing.assert_allclose(m.x, [0, 0.5, 1.0, 1.5])
    assert float(m(0.25)) == pytest.approx(0.5 * 2 * 0.25**2)
    assert float(m(0.75, 1)) == pytest.approx(1.0)
    assert float(m(1.5)) == pytest.approx(1.0)
    assert float(m(1.25, 2)) == pytest.approx(-2.0)


def test_triangular_case_for_short_moves():
    m = trapezoidal(0.0, 0.2, vmax=1.0, amax=2.0)      # D < v²/a = 0.5
    T = 2 * np.sqrt(0.2 / 2.0)
    assert m.duration == pytest.approx(T)
    np.testing.assert_allclose(m.x, [0, T / 2, T])
    peak = float(m(T / 2, 1))
    assert peak == pytest.approx(2.0 * T / 2) and peak < 1.0


def test_negative_and_null_moves():
    m = trapezoidal(1.0, -1.0, vmax=1.0, amax=1.0)
    assert m.duration == pytest.approx(3.0)
    assert float(m(1.5, 1)) == pytest.approx(-1.0)
    still = trapezoidal([0.3, 0.4], [0.3, 0.4], vmax=1.0, amax=1.0)
    assert still.duration == 0.0
    t, q, qd, _ = sample(still)
    assert t.size == 1 and np.allclose(q, [[0.3, 0.4]]) and np.allclose(qd, 0)
    timed = trapezoidal(0.5, 0.5, duration=2.0)
    assert timed.duration == 2.0 and np.allclose(timed(np.linspace(0, 2, 5)), 0.5)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**31), joints=st.integers(1, 4))
def test_synchronised_move_respects_limits_and_slowest_joint(seed, joints):
    rng = np.random.default_rng(seed)
    q0 = rng.uniform(-2, 2, joints)
    qf = rng.uniform(-2, 2, joints)
    vmax = rng.uniform(0.5, 3, joints)
    amax = rng.uniform(1, 10, joints)
    m = trapezoidal(q0, qf, vmax=vmax, amax=amax)
    # Duration: the slowest joint's minimum time, from the closed form.
    d = np.abs(qf - q0)
    tmin = np.where(d >= vmax**2 / amax, d / vmax + vmax / amax, 2 * np.sqrt(d / amax))
    assert m.duration == pytest.approx(tmin.max(), rel=1e-12)
    t = np.linspace(0, m.duration, 2001)
    np.testing.assert_allclose(m(0.0), q0, atol=1e-12)
    np.testing.assert_allclose(m(m.duration), qf, atol=1e-9)
    np.testing.assert_allclose(m([0.0, m.duration], 1), 0.0, atol=1e-9)
    assert np.all(np.abs(m(t, 1)) <= vmax * (1 + 1e-9))
    assert np.all(np.abs(m(t, 2)) <= amax * (1 + 1e-9))
    # Continuous position and velocity (sampled finely across the breakpoints).
    eps = 1e-9
    for b in m.x[1:-1]:
        np.testing.assert_allclose(m(b - eps), m(b + eps), atol=1e-7)
        np.testing.assert_allclose(m(b - eps, 1), m(b + eps, 1), atol=1e-6)


def test_duration_given_with_and_without_limits():
    m = trapezoidal([0, 0], [1, 2], amax=[4, 4], duration=3.0)
    assert m.duration == 3.0
    np.testing.assert_allclose(m(3.0), [1, 2], atol=1e-12)
    plain = trapezoidal(0.0, 3.0, duration=2.0)        # a third accelerating: v = 1.5 D/T
    assert float(plain(1.0, 1)) == pytest.approx(1.5 * 3.0 / 2.0)
    np.testing.assert_allclose(plain.x, [0, 2 / 3, 4 / 3, 2])


def test_bad_input():
    with pytest.raises(ValueError, match="give `duration`, or both `vmax` and `amax`"):
        trapezoidal(0, 1, vmax=1.0)
    with pytest.raises(ValueError, match=r"`duration` = 0.5 s is too short for the limits: valid duration ≥ 1.5"):
        trapezoidal(0, 1, vmax=1.0, amax=2.0, duration=0.5)
    with pytest.raises(ValueError, match=r"`amax` must be positive, but `amax\[1\]` is -1"):
        trapezoidal([0, 0], [1, 1], vmax=1.0, amax=[1.0, -1.0])
    with pytest.raises(ValueError, match="`q0` and `qf` must have the same shape"):
        trapezoidal([0, 0], [1, 1, 1], duration=1.0)
    with pytest.raises(ValueError, match=r"`qf\[1\]` is nan"):
        trapezoidal([0, 0], [1, np.nan], duration=1.0)
    with pytest.raises(ValueError, match="beyond `vmax`; valid duration ≥ 3"):
        trapezoidal(0.0, 2.0, vmax=1.0, duration=1.0)


def test_minimum_time_formula():
    np.testing.assert_allclose(minimum_time(np.array([0.0, 0.2, 1.0]), 1.0, 2.0),
                               [0.0, 2 * np.sqrt(0.1), 1.5])


def test_short_move_has_no_sliver_of_cruise():
    """Regression: rounding in the triangular case opened a 1e-8 s cruise segment."""
    for d in (0.3, 0.123, 1e-3, 0.49):
        m = trapezoidal(0.0, d, vmax=1.0, amax=2.0)
        assert m.x.size == 3, m.x
        assert float(m(m.duration)) == pytest.approx(d, rel=1e-14)
    m = trapezoidal([0.0, 0.0], [0.3, 0.1], vmax=1.0, amax=2.0)
    assert np.diff(m.x).min() > 1e-3


ROBOT = Scara()
PATH = example_path()
Q = joint_path(PATH.t, PATH.poses, ROBOT)


# ---------------------------------------------------------------------------- trapezoidal path
def test_trapezoidal_path_stops_at_every_point_on_time():
    traj = trapezoidal_path(PATH.t, Q, ROBOT)
    assert traj.method == "trapezoidal"
    assert traj.parameters["durations"] == pytest.approx(np.diff(PATH.t).tolist())
    assert traj.parameters["delays"] == pytest.approx([0.0] * len(PATH.t))
    np.testing.assert_allclose(PPoly.__call__(traj, PATH.t), Q, atol=1e-12)
    np.testing.assert_allclose(PPoly.__call__(traj, PATH.t, 1), 0.0, atol=1e-12)
    assert check_limits(traj, ROBOT) == []
    # Thirds: all joints cruise over the middle third at 1.5 D / T.
    for i in range(len(PATH.t) - 1):
        t0, t1 = PATH.t[i], PATH.t[i + 1]
        T = t1 - t0
        for frac in (0.4, 0.5, 0.6):
            np.testing.assert_allclose(PPoly.__call__(traj, t0 + frac * T, 1),
                                       1.5 * (Q[i + 1] - Q[i]) / T, atol=1e-12)
        # ... and switch together, at T/3 and 2T/3.
        np.testing.assert_allclose(PPoly.__call__(traj, t0 + T / 6, 2),
                                   4.5 * (Q[i + 1] - Q[i]) / T**2, atol=1e-9)


def test_trapezoidal_path_lengthens_moves_the_limits_forbid():
    fast_t = PATH.t * 0.1
    traj = trapezoidal_path(fast_t, Q, ROBOT)
    delays = np.array(traj.parameters["delays"])
    assert delays[-1] > 0 and np.all(np.diff(delays) >= -1e-15)
    assert check_limits(traj, ROBOT) == []
    # A lengthened move takes its shortest time: one joint reaches one limit.
    peaks = peak_values(traj)
    ratio = max(np.max(peaks["velocity"] / ROBOT.velocity_limits),
                np.max(peaks["acceleration"] / ROBOT.acceleration_limits))
    assert ratio == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(PPoly.__call__(traj, traj.parameters["arrival_times"]), Q,
                               atol=1e-12)


def test_trapezoidal_path_dwells_when_nothing_moves():
    q = np.array([Q[0], Q[0], Q[1]])
    traj = trapezoidal_path([0.0, 0.5, 1.5], q, ROBOT)
    np.testing.assert_allclose(PPoly.__call__(traj, np.linspace(0, 0.5, 11)), Q[0][None, :].repeat(
        11, axis=0), atol=1e-15)


def test_trapezoidal_path_checks_its_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        trapezoidal_path([0.0, 0.0], Q[:2])
    with pytest.raises(ValueError, match="4 joint columns"):
        trapezoidal_path([0.0, 1.0], [0.0, 1.0])
