"""Quintic segments, against scipy's BPoly.from_derivatives and a dense 6x6 solve."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.interpolate import BPoly

import scara_lab as sl
from scara_lab import heuristic_velocities, methods, quintic_spline
from scara_lab.trajectories.quintic import quintic_hermite_coefficients


def random_path(seed, n, joints):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 2.0, n)) - rng.uniform(0, 3)
    shape = (n, joints) if joints else (n,)
    return t, rng.normal(size=shape), rng.normal(scale=2.0, size=shape), \
        rng.normal(scale=5.0, size=shape)


def reference(t, q, qd, qdd):
    """scipy's construction: Bernstein polynomials matching the three derivatives at each end."""
    return BPoly.from_derivatives(t, np.stack([q, qd, qdd], axis=1))


def assert_same_function(ours, theirs, t, orders=(0, 1, 2, 3)):
    x = np.sort(np.concatenate([t, np.linspace(t[0], t[-1], 301), 0.5 * (t[:-1] + t[1:])]))
    for nu in orders:
        want = theirs(x, nu)
        scale = max(np.abs(want).max(), 1e-300)
        np.testing.assert_allclose(ours(x, nu), want, rtol=1e-10, atol=1e-10 * scale,
                                   err_msg=f"derivative {nu}")


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(2, 50), st.sampled_from([0, 1, 4]))
def test_quintic_spline_is_scipys_bpoly_from_derivatives(seed, n, joints):
    t, q, qd, qdd = random_path(seed, n, joints)
    ours = quintic_spline(t, q, qd, qdd)
    assert ours.degree == 5 and ours.method == "quintic"
    np.testing.assert_array_equal(ours.x, t)
    assert_same_function(ours, reference(t, q, qd, qdd), t)


def test_one_segment_coefficients_solve_the_six_conditions():
    rng = np.random.default_rng(2)
    for _ in range(50):
        q0, qd0, qdd0, q1, qd1, qdd1 = rng.normal(size=6)
        h = rng.uniform(0.05, 4.0)
        powers = np.arange(5, -1, -1)
        row = lambda tau, d: np.array([np.prod(range(p - d + 1, p + 1)) * tau ** (p - d)  # noqa
                                       if p >= d else 0.0 for p in powers])
        A = np.array([row(0.0, 0), row(0.0, 1), row(0.0, 2), row(h, 0), row(h, 1), row(h, 2)])
        want = np.linalg.solve(A, [q0, qd0, qdd0, q1, qd1, qdd1])
        got = quintic_hermite_coefficients(q0, qd0, qdd0, q1, qd1, qdd1, h)
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-9 * np.abs(want).max())
    # Rest to rest over one unit: the classic 10τ³ - 15τ⁴ + 6τ⁵, per joint by broadcasting.
    c = quintic_hermite_coefficients([0.0, 1.0], 0, 0, [1.0, 1.0], 0, 0, 1.0)
    np.testing.assert_allclose(c[:, 0], [6, -15, 10, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(c[:, 1], [0, 0, 0, 0, 0, 1], atol=1e-12)


def test_quintic_is_c2_and_its_jerk_jumps():
    t, q, qd, qdd = random_path(4, 6, 4)
    traj = quintic_spline(t, q, qd, qdd)
    np.testing.assert_allclose(traj(t), q, atol=1e-11)
    np.testing.assert_allclose(traj(t, 1), qd, atol=1e-10)
    np.testing.assert_allclose(traj(t, 2), qdd, atol=1e-9)
    # From the coefficients: each derivative at the end of segment i equals the start of i + 1.
    h = np.diff(t)[:, None]
    for nu in (0, 1, 2, 3):
        d = traj.derivative(nu) if nu else traj
        left = sum(d.c[k, :-1] * h[:-1] ** (d.degree - k) for k in range(d.degree + 1))
        gap = np.abs(left - d.c[-1, 1:]).max()
        if nu < 3:
            assert gap < 1e-8 * max(1.0, np.abs(d.c[-1]).max())
        else:
            assert gap > 1e-3                        # the jerk is free to jump


def test_free_entries_follow_the_heuristic_rule():
    t, q, qd, qdd = random_path(9, 6, 4)
    qd[[0, 2, 5]] = np.nan
    qdd[[0, 1, 5]] = np.nan
    traj = quintic_spline(t, q, qd, qdd)
    v = np.where(np.isnan(qd), heuristic_velocities(t, q), qd)
    a = np.where(np.isnan(qdd), heuristic_velocities(t, v), qdd)
    np.testing.assert_allclose(traj(t, 1), v, atol=1e-10)
    np.testing.assert_allclose(traj(t, 2), a, atol=1e-8)
    assert_same_function(traj, reference(t, q, v, a), t)
    # The registered method with nothing given: rest at both ends, everything computed.
    r = methods.get("quintic")(t, q)
    np.testing.assert_allclose(r(t[[0, -1]], 1), 0.0, atol=1e-12)
    np.testing.assert_allclose(r(t[[0, -1]], 2), 0.0, atol=1e-12)
    only_qd = methods.get("quintic")(t, q, qd=v)
    np.testing.assert_allclose(only_qd(t, 1), v, atol=1e-10)


@pytest.mark.parametrize("call, match", [
    (lambda: quintic_spline([0, 1], [0, 1], [0, 0], [0, 0, 0]),
     r"`qdd` must have the shape of `q`, \(2,\)"),
    (lambda: quintic_spline([0, 1], [0, 1], [0, np.inf], [0, 0]), r"`qd\[1\]` is inf"),
    (lambda: quintic_spline([1, 0], [0, 1], [0, 0], [0, 0]), "strictly increasing"),
    (lambda: quintic_spline([0, 1], [0, 1], "fast", [0, 0]), "`qd` must be an array"),
    (lambda: methods.get("quintic")([0, 1], [[0.0] * 4] * 2, v0=1.0),
     r"`v0`: the 'quintic' method .* takes `qd`, `qdd`"),
])
def test_bad_input_names_the_argument_and_index(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_registered_with_its_conditions():
    m = methods.get("quintic")
    assert [(c.name, c.shape, c.quantity, c.default) for c in m.conditions] == [
        ("qd", "per_point", "velocity", None), ("qdd", "per_point", "acceleration", None)]
    assert m.color not in {methods.get(n).color for n in ("natural", "virtual", "trapezoidal")}
    assert sl.quintic_spline is quintic_spline


def test_time_scaling_keeps_the_imposed_rates_consistent():
    t, q, qd, qdd = random_path(1, 5, 4)
    qd[2] = np.nan
    traj = methods.get("quintic")(t, q, qd=qd, qdd=qdd)
    slow = sl.time_scaled(traj, 2.0)
    p = slow.parameters
    assert p["qd"][2] == [None] * 4                   # free stays free (and JSON-able)
    again = methods.get("quintic")(t[0] + 2.0 * (t - t[0]), q, qd=p["qd"], qdd=p["qdd"])
    x = np.linspace(slow.x[0], slow.x[-1], 500)
    np.testing.assert_allclose(again(x), slow(x), atol=1e-10)
