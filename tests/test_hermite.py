"""Hermite cubics and the heuristic velocities, against scipy, a dense solve and a hand-worked table."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.interpolate import CubicHermiteSpline

import scara_lab as sl
from scara_lab import hermite_spline, heuristic_velocities, methods
from scara_lab.trajectories.hermite import cubic_hermite_coefficients


def random_path(seed, n, joints):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 2.0, n)) - rng.uniform(0, 3)
    shape = (n, joints) if joints else (n,)
    return t, rng.normal(size=shape), rng.normal(scale=2.0, size=shape)


def assert_same_function(ours, theirs, t, orders=(0, 1, 2, 3)):
    """Equal values and derivatives at the breakpoints and in between, to 1e-10 relative."""
    x = np.sort(np.concatenate([t, np.linspace(t[0], t[-1], 301),
                                0.5 * (t[:-1] + t[1:])]))
    for nu in orders:
        want = theirs(x, nu)
        scale = max(np.abs(want).max(), 1e-300)
        np.testing.assert_allclose(ours(x, nu), want, rtol=1e-10, atol=1e-10 * scale,
                                   err_msg=f"derivative {nu}")


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 50), st.sampled_from([0, 1, 4]))
def test_hermite_spline_is_scipys_cubic_hermite_spline(seed, n, joints):
    t, q, qd = random_path(seed, n, joints)
    ours = hermite_spline(t, q, qd)
    ref = CubicHermiteSpline(t, q, qd)
    assert ours.degree == 3 and ours.method == "hermite"
    np.testing.assert_array_equal(ours.x, t)
    assert_same_function(ours, ref, t)
    # The coefficients themselves (same local power basis), relative to each row's size.
    for k in range(4):
        scale = max(np.abs(ref.c[k]).max(), 1e-300)
        np.testing.assert_allclose(ours.c[k], ref.c[k], rtol=1e-10, atol=1e-10 * scale)


def test_one_segment_coefficients_solve_the_four_conditions():
    """Against a dense solve of P(0), P'(0), P(h), P'(h) for a, b, c, d."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        q0, qd0, q1, qd1 = rng.normal(size=4)
        h = rng.uniform(0.01, 5.0)
        A = np.array([[0, 0, 0, 1], [0, 0, 1, 0], [h**3, h**2, h, 1], [3 * h**2, 2 * h, 1, 0]])
        want = np.linalg.solve(A, [q0, qd0, q1, qd1])
        np.testing.assert_allclose(cubic_hermite_coefficients(q0, qd0, q1, qd1, h), want,
                                   rtol=1e-9, atol=1e-9 * np.abs(want).max())
    # Broadcasting: one segment per joint.
    c = cubic_hermite_coefficients([0.0, 1.0], 0.0, [1.0, 1.0], 0.0, 2.0)
    assert c.shape == (4, 2)
    np.testing.assert_allclose(c[:, 0], [-2 / 8, 3 / 4, 0, 0])      # 3τ²/h² - 2τ³/h³
    np.testing.assert_allclose(c[:, 1], [0, 0, 0, 1])               # at rest


# Worked by hand.  Slopes v_k = Δq/Δt; an interior point gets (v_k + v_{k+1})/2, or 0
# where the two slopes differ in sign or one of them is zero; the ends get v0, vf.
#   t = 0, 1, 3, 4, 6, 7      q = 0, 2, 6, 6, 2, 3
#   slopes:  2/1 = 2,  4/2 = 2,  0/1 = 0,  -4/2 = -2,  1/1 = 1
#   point 1: (2 + 2)/2 = 2      point 2: slope 0 after -> 0
#   point 3: slope 0 before -> 0      point 4: -2 then +1, signs differ -> 0
HAND_T = [0.0, 1.0, 3.0, 4.0, 6.0, 7.0]
HAND_Q = [0.0, 2.0, 6.0, 6.0, 2.0, 3.0]
HAND_QD = [0.5, 2.0, 0.0, 0.0, 0.0, -1.0]          # with v0 = 0.5, vf = -1
#   second table, non-uniform times, same signs throughout:
#   t = 0, 0.5, 2, 2.5      q = 1, 2, 5, 4   slopes 2, 2, -2 -> point 1: 2, point 2: 0
#   t = 0, 0.5, 2, 2.5      q = 1, 2, 2.3, 2.4   slopes 2, 0.2, 0.2 -> 1.1, 0.2
HAND_2 = ([0.0, 0.5, 2.0, 2.5], [[1.0, 1.0], [2.0, 2.0], [5.0, 2.3], [4.0, 2.4]],
          [[0.0, 0.0], [2.0, 1.1], [0.0, 0.2], [0.0, 0.0]])


def test_heuristic_velocities_hand_worked_table():
    np.testing.assert_allclose(heuristic_velocities(HAND_T, HAND_Q, v0=0.5, vf=-1.0), HAND_QD,
                               rtol=0, atol=1e-15)
    t, q, want = HAND_2
    np.testing.assert_allclose(heuristic_velocities(t, q), want, rtol=1e-14, atol=1e-15)
    # Per-joint end velocities; two tiny slopes of one sign are not "zero" (no underflow).
    out = heuristic_velocities([0.0, 1.0, 2.0], [[0.0, 0.0], [1e-200, 1.0], [2e-200, 2.0]],
                               v0=[1.0, 2.0], vf=[3.0, 4.0])
    np.testing.assert_array_equal(out, [[1.0, 2.0], [1e-200, 1.0], [3.0, 4.0]])
    assert heuristic_velocities([0.0, 1.0], [0.0, 1.0]).tolist() == [0.0, 0.0]


def test_heuristic_method_is_the_hermite_cubic_through_those_velocities():
    t, q = np.array(HAND_T), np.array(HAND_Q)
    traj = methods.get("heuristic")(t, q, v0=0.5, vf=-1.0)
    assert traj.method == "heuristic" and traj.label == "Hermite cubics (heuristic q̇)"
    assert traj.parameters["v0"] == 0.5 and traj.parameters["vf"] == -1.0
    np.testing.assert_allclose(traj(t), q, atol=1e-12)
    np.testing.assert_allclose(traj(t, 1), HAND_QD, atol=1e-12)
    assert_same_function(traj, CubicHermiteSpline(t, q, HAND_QD), t)


def test_free_velocities_are_the_heuristic_ones():
    t, q, qd = random_path(5, 7, 4)
    qd[[0, 3, 6], :] = np.nan                       # the two ends and one interior point free
    qd[2, 1] = np.nan                               # and one joint of another point
    traj = hermite_spline(t, q, qd)
    want = heuristic_velocities(t, q)               # rest at the ends
    got = traj(t, 1)
    free = np.isnan(qd)
    np.testing.assert_allclose(got[free], want[free], atol=1e-12)
    np.testing.assert_allclose(got[~free], qd[~free], atol=1e-12)
    # The registered method without qd: every velocity computed.
    all_free = methods.get("hermite")(t, q)
    np.testing.assert_allclose(all_free.c, methods.get("heuristic")(t, q).c, atol=1e-12)
    # The registry takes a per-point condition with None (a file header's NaN).
    listed = [[None] * 4 if np.isnan(r).all() else r.tolist() for r in np.where(free, 0.0, qd)]
    assert methods.get("hermite")(t, q, qd=listed).c.shape == traj.c.shape


def test_hermite_is_c1_with_acceleration_jumps_at_the_points():
    t, q, qd = random_path(11, 6, 4)
    traj = hermite_spline(t, q, qd)
    h = np.diff(t)[:, None]
    for nu in (0, 1):
        d = traj.derivative(nu) if nu else traj
        left = sum(d.c[k, :-1] * h[:-1] ** (d.degree - k) for k in range(d.degree + 1))
        np.testing.assert_allclose(left, d.c[-1, 1:], rtol=1e-10, atol=1e-10)
    acc = traj.derivative(2)
    left = acc.c[0, :-1] * h[:-1] + acc.c[1, :-1]
    assert np.abs(left - acc.c[1, 1:]).max() > 1e-3      # C1 only, in general


@pytest.mark.parametrize("call, match", [
    (lambda: hermite_spline([0, 1, 1], [0, 1, 2], [0, 0, 0]),
     r"`t` must be strictly increasing, but `t\[2\]`"),
    (lambda: hermite_spline([0, 1, 2], [0, np.nan, 2], [0, 0, 0]), r"`q\[1\]` is nan"),
    (lambda: hermite_spline([0, 1, 2], [0, 1, 2], [0, 0]), "`qd` must have the shape of `q`"),
    (lambda: hermite_spline([0, 1, 2], [[0, 1]] * 3, [0, 0, 0]),
     r"`qd` must have the shape of `q`, \(3, 2\)"),
    (lambda: hermite_spline([0, 1, 2], [0, 1, 2], [0, np.inf, 0]), r"`qd\[1\]` is inf"),
    (lambda: hermite_spline([0, 1, 2], [0, 1, 2], None), "`qd` must be an array"),
    (lambda: heuristic_velocities([0, 1, 2], [[0, 1]] * 3, v0=[1, 2, 3]),
     r"`v0` must be a scalar or have one value per joint \(shape \(2,\)\)"),
    (lambda: heuristic_velocities([0], [0]), "`t` needs at least 2 points"),
    (lambda: methods.get("hermite")([0, 1, 2], [[0.0] * 4] * 3, qd=np.zeros((2, 4))),
     "`qd` must have one row per time"),
    (lambda: methods.get("heuristic")([0, 1, 2], [[0.0] * 4] * 3, qd=np.zeros((3, 4))),
     r"`qd`: the 'heuristic' method .* takes `v0`, `vf`; only the 'hermite' and 'quintic'"),
])
def test_bad_input_names_the_argument_and_index(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_registered_with_conditions_and_distinct_colours():
    h, k = methods.get("hermite"), methods.get("heuristic")
    assert h.condition("qd").shape == "per_point" and h.condition("qd").quantity == "velocity"
    assert h.condition("qd").default is None
    assert [(c.name, c.shape, c.default) for c in k.conditions] == [("v0", "end", 0.0),
                                                                     ("vf", "end", 0.0)]
    assert h.interpolates and k.interpolates
    taken = {methods.get(n).color for n in ("natural", "virtual", "trapezoidal")}
    assert {h.color, k.color}.isdisjoint(taken) and h.color != k.color
    assert sl.hermite_spline is hermite_spline and sl.heuristic_velocities is heuristic_velocities
