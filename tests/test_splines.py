"""Natural and virtual-point splines, checked from their coefficients against
independent constructions: scipy's CubicSpline, make_interp_spline on the
extra knots, and a dense solve of all 4(n+1) polynomial coefficients."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline, PPoly, make_interp_spline

from scara_lab import Trajectory, default_virtual_times, natural_spline, virtual_point_spline
from spline_cases import random_case


# ----------------------------------------------------------------- independent constructions
def dense_virtual_point_spline(t, q, v0, vf, a0, af, tv):
    """All 4(n+1) coefficients of the n+1 cubics from one dense linear system.

    Unknowns per segment k: (p3, p2, p1, p0) of the local-time cubic.
    Equations: interpolation of the n path points, continuity of position,
    velocity and acceleration at every interior knot (virtual ones included,
    whose positions are free), and v, a imposed at both ends.
    """
    t, q = np.asarray(t, float), np.asarray(q, float)
    x = np.concatenate([t[:1], tv[:1], t[1:-1], tv[1:], t[-1:]])
    m = x.size - 1                       # segments
    h = np.diff(x)
    N = 4 * m
    A = np.zeros((N, N))
    B = np.zeros(N)
    row = 0

    def val(k, tau, der):
        """Row vector: derivative `der` of segment k at local time tau."""
        r = np.zeros(N)
        powers = [3, 2, 1, 0]
        for i, p in enumerate(powers):
            if p >= der:
                coef = np.prod(np.arange(p, p - der, -1)) if der else 1.0
                r[4 * k + i] = coef * tau ** (p - der)
        return r

    def add(r, b):
        nonlocal row
        A[row], B[row] = r, b
        row += 1

    # Path points: q_1 at knot 0, q_2..q_{n-1} at knots 2..n-1, q_n at the last.
    real_knots = [0] + list(range(2, m - 1)) + [m]
    for qi, kn in zip(q, real_knots):
        if kn < m:
            add(val(kn, 0.0, 0), qi)
        else:
            add(val(m - 1, h[-1], 0), qi)
    # Continuity of q, q', q'' at every interior knot.
    for kn in range(1, m):
        for der in range(3):
            add(val(kn - 1, h[kn - 1], der) - val(kn, 0.0, der), 0.0)
    add(val(0, 0.0, 1), v0)
    add(val(0, 0.0, 2), a0)
    add(val(m - 1, h[-1], 1), vf)
    add(val(m - 1, h[-1], 2), af)
    assert row == N
    c = np.linalg.solve(A, B).reshape(m, 4).T
    return PPoly(c, x)


def bspline_virtual(t, q, v0, vf, a0, af, tv):
    """make_interp_spline on the knots with the two extra ones: same spline space."""
    knots = np.r_[[t[0]] * 4, tv[0], t[1:-1], tv[1], [t[-1]] * 4]
    return make_interp_spline(t, q, k=3, t=knots, bc_type=([(1, v0), (2, a0)], [(1, vf), (2, af)]))




def assert_c2(pp, rtol=1e-9):
    """Position, velocity and acceleration continuous at every knot, from the coefficients."""
    c, x = pp.c, pp.x
    h = np.diff(x)[:-1].reshape((-1,) + (1,) * (c.ndim - 2))
    p3, p2, p1, p0 = c[0, :-1], c[1, :-1], c[2, :-1], c[3, :-1]
    end_q = ((p3 * h + p2) * h + p1) * h + p0
    end_v = (3 * p3 * h + 2 * p2) * h + p1
    end_a = 6 * p3 * h + 2 * p2
    scale = 1.0 + np.abs(c).max()
    np.testing.assert_allclose(end_q, c[3, 1:], rtol=rtol, atol=rtol * scale)
    np.testing.assert_allclose(end_v, c[2, 1:], rtol=rtol, atol=rtol * scale)
    np.testing.assert_allclose(end_a, 2 * c[1, 1:], rtol=rtol, atol=rtol * scale)


def rel_close(a, b, rtol=1e-9):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(1.0, np.abs(b).max())
    assert np.abs(a - b).max() <= rtol * scale, np.abs(a - b).max()


# ----------------------------------------------------------------- natural spline
@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 30), joints=st.sampled_from([0, 1, 4]), seed=st.integers(0, 2**31))
def test_natural_equals_scipy_cubicspline(n, joints, seed):
    rng = np.random.default_rng(seed)
    t, q, _, _ = random_case(rng, n, joints)
    ours = natural_spline(t, q)
    ref = CubicSpline(t, q, bc_type="natural")
    assert isinstance(ours, PPoly) and isinstance(ours, Trajectory)
    assert ours.c.shape == ((4, n - 1, joints) if joints else (4, n - 1))
    rel_close(ours.c, ref.c)
    np.testing.assert_array_equal(ours.x, t)
    assert_c2(ours)
    rel_close(ours(t), q)
    rel_close(ours(t[[0, -1]], 2), 0.0 * q[[0, -1]])


def test_natural_leaves_end_velocities_uncontrolled():
    s = natural_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    assert abs(float(s(0.0, 1))) > 0.5      # the course's point: it does not start at rest


def test_natural_two_points_is_the_straight_line():
    s = natural_spline([1.0, 3.0], [0.0, 2.0])
    np.testing.assert_allclose(s(np.linspace(1, 3, 5)), np.linspace(0, 2, 5))


# ----------------------------------------------------------------- virtual points
@settings(max_examples=80, deadline=None)
@given(n=st.integers(2, 20), joints=st.sampled_from([0, 4]), seed=st.integers(0, 2**31))
def test_virtual_equals_dense_solve_and_bspline(n, joints, seed):
    rng = np.random.default_rng(seed)
    t, q, (v0, vf, a0, af), tv = random_case(rng, n, joints)
    ours = virtual_point_spline(t, q, v0=v0, vf=vf, a0=a0, af=af, t_virtual=tv)
    assert ours.x.size == n + 2
    np.testing.assert_allclose(ours.virtual_times, tv)
    tt = np.linspace(t[0], t[-1], 301)
    for j in range(joints) if joints else [None]:
        pick = (lambda a: a[..., j]) if j is not None else (lambda a: a)
        e = [pick(np.asarray(v)) for v in (v0, vf, a0, af)]
        dense = dense_virtual_point_spline(t, pick(q), *e, tv)
        rel_close(pick(ours.c), dense.c)
        rel_close(pick(ours(tt)), bspline_virtual(t, pick(q), *e, tv)(tt), rtol=1e-8)
    assert_c2(ours)
    rel_close(ours(t), q)
    rel_close(ours(t[0], 1), v0)
    rel_close(ours(t[-1], 1), vf)
    rel_close(ours(t[0], 2), a0)
    rel_close(ours(t[-1], 2), af)
    # The virtual positions are where the spline passes at the virtual times.
    rel_close(ours(tv), ours.virtual_positions)


def test_virtual_default_rest_to_rest_and_attributes():
    t = np.array([0.0, 1.0, 2.5, 3.0])
    q = np.array([0.0, 1.0, -0.5, 0.2])
    s = virtual_point_spline(t, q)
    assert s.virtual_positions.shape == (2,)
    np.testing.assert_allclose(s.virtual_times, [0.5, 2.75])
    for nu in (1, 2):
        assert abs(float(s(0.0, nu))) < 1e-12 and abs(float(s(3.0, nu))) < 1e-12
    q4 = np.stack([q, 2 * q, q + 1, -q], axis=1)
    s4 = virtual_point_spline(t, q4, v0=[0, 1, 0, 0], af=0.5)
    assert s4.virtual_positions.shape == (2, 4)
    assert s4.c.shape == (4, 5, 4)
    np.testing.assert_allclose(s4(0.0, 1), [0, 1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(s4(3.0, 2), [0.5] * 4, atol=1e-12)


def test_virtual_two_points_default_thirds():
    s = virtual_point_spline([0.0, 3.0], [1.0, 4.0])
    np.testing.assert_allclose(s.virtual_times, [1.0, 2.0])
    np.testing.assert_allclose(s.x, [0, 1, 2, 3])
    assert_c2(s)
    np.testing.assert_allclose(s([0.0, 3.0]), [1.0, 4.0])
    np.testing.assert_allclose(s([0.0, 3.0], 1), [0.0, 0.0], atol=1e-12)
    # Symmetric rest-to-rest move: the midpoint is halfway.
    assert abs(float(s(1.5)) - 2.5) < 1e-12


@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_cubic_reproduced_exactly(n):
    """A cubic with matching end conditions is its own virtual-point and natural spline."""
    rng = np.random.default_rng(n)
    t = np.sort(rng.uniform(0, 4, n)) + np.arange(n)
    p = np.poly1d([0.7, -1.3, 0.4, 2.0])
    dp, ddp = p.deriv(), p.deriv(2)
    s = virtual_point_spline(t, p(t), v0=dp(t[0]), vf=dp(t[-1]), a0=ddp(t[0]), af=ddp(t[-1]))
    tt = np.linspace(t[0], t[-1], 200)
    np.testing.assert_allclose(s(tt), p(tt), rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(s(tt, 2), ddp(tt), rtol=1e-9, atol=1e-8)
    # A linear function with zero second derivative is reproduced by the natural spline.
    line = np.poly1d([0.5, -1.0])
    np.testing.assert_allclose(natural_spline(t, line(t))(tt), line(tt), atol=1e-12)


def test_default_virtual_times():
    np.testing.assert_allclose(default_virtual_times([0, 2, 3, 7]), [1.0, 5.0])
    np.testing.assert_allclose(default_virtual_times([0, 3]), [1.0, 2.0])


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(t=[0, 1, 1, 2], q=[0, 1, 2, 3]), r"`t` must be strictly increasing, but `t\[2\]`"),
        (dict(t=[0, 2, 1], q=[0, 1, 2]), r"`t\[2\]` = 1 is not after `t\[1\]` = 2"),
        (dict(t=[0.0], q=[1.0]), r"`t` needs at least 2 points, got 1"),
        (dict(t=[0, np.nan, 2], q=[0, 1, 2]), r"`t\[1\]` is nan"),
        (dict(t=[0, 1, 2], q=[0, np.inf, 2]), r"`q\[1\]` is inf"),
        (dict(t=[0, 1, 2], q=[[0, 0], [1, np.nan], [2, 2]]), r"`q\[\(1, 1\)\]` is nan"),
        (dict(t=[0, 1, 2], q=[0, 1]), r"`q` must have one row per time in `t` \(3\)"),
        (dict(t=[[0, 1], [2, 3]], q=[0, 1]), r"`t` must be 1-D"),
        (dict(t=[0, 1, 2], q="abc"), r"`q` must be an array of real numbers"),
    ],
)
@pytest.mark.parametrize("fn", [natural_spline, virtual_point_spline])
def test_bad_input_names_argument_and_index(fn, kwargs, match):
    with pytest.raises(ValueError, match=match):
        fn(**kwargs)


@pytest.mark.parametrize(
    "tv, match",
    [
        ([0.0, 2.5], r"`t_virtual\[0\]` = 0 must lie strictly inside the first interval \(0, 1\)"),
        ([0.5, 3.0], r"`t_virtual\[1\]` = 3 must lie strictly inside the last interval \(2, 3\)"),
        ([0.5], r"`t_virtual` must be two times"),
        ([0.5, np.nan], r"`t_virtual\[1\]` is nan"),
    ],
)
def test_bad_virtual_times(tv, match):
    with pytest.raises(ValueError, match=match):
        virtual_point_spline([0, 1, 2, 3], [0, 1, 0, 1], t_virtual=tv)


def test_bad_virtual_times_two_points_order():
    with pytest.raises(ValueError, match="must come before"):
        virtual_point_spline([0, 1], [0, 1], t_virtual=[0.7, 0.3])


def test_bad_end_condition_shape():
    with pytest.raises(ValueError, match=r"`v0` must be a scalar or have one value per joint \(shape \(4,\)\)"):
        virtual_point_spline([0, 1, 2], np.zeros((3, 4)), v0=[1, 2])


def test_input_not_modified_or_reordered():
    t = np.array([0.0, 1.0, 2.0])
    q = np.array([0.0, 1.0, 0.0])
    virtual_point_spline(t, q)
    natural_spline(t, q)
    np.testing.assert_array_equal(t, [0, 1, 2])
    np.testing.assert_array_equal(q, [0, 1, 0])
