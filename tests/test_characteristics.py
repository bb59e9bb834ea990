"""Continuity classes, jerk peaks and method summaries, against scipy's own constructions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline, PPoly, make_interp_spline

import scara_lab as sl
from scara_lab.course.characteristics import (continuity_class, derivative_jumps,
                                              method_summaries, peak_jerk)

RNG = np.random.default_rng(12)
T = np.cumsum(RNG.uniform(0.3, 1.0, 7))
Q = RNG.normal(size=(7, 4))


def as_ppoly(spline):
    return PPoly.from_spline(spline) if hasattr(spline, "tck") else PPoly(spline.c, spline.x)


@pytest.mark.parametrize("make, k", [
    (lambda: make_interp_spline(T, Q[:, 0], k=1), 0),
    (lambda: CubicHermiteSpline(T, Q, RNG.normal(size=Q.shape)), 1),
    (lambda: CubicSpline(T, Q, bc_type="natural"), 2),
    (lambda: PPoly.from_bernstein_basis(BPoly.from_derivatives(
        T, np.stack([Q, RNG.normal(size=Q.shape), RNG.normal(size=Q.shape)], axis=1))), 2),
    (lambda: make_interp_spline(T, Q[:, 0], k=5), 4),
])
def test_continuity_class_of_scipys_splines(make, k):
    spline = make()
    pp = spline if isinstance(spline, PPoly) else as_ppoly(spline)
    assert continuity_class(pp) == k


def test_continuity_edge_cases():
    one = PPoly(np.array([[1.0], [2.0], [3.0]]), [0.0, 1.0])
    assert continuity_class(one) == 2                       # one polynomial: its degree
    steps = PPoly(np.array([[0.0, 1.0]]), [0.0, 1.0, 2.0])    # piecewise constant with a jump
    assert continuity_class(steps) == -1
    with pytest.raises(ValueError, match="`rtol` must be positive"):
        continuity_class(one, rtol=0.0)
    with pytest.raises(ValueError, match="must be a trajectory"):
        continuity_class("spline")


def test_derivative_jumps_and_peak_jerk_against_dense_evaluation():
    s = CubicHermiteSpline(T, Q, RNG.normal(size=Q.shape))
    pp = PPoly(s.c, s.x)
    eps = 1e-9
    jumps = derivative_jumps(pp, 2)
    inner = T[1:-1]
    np.testing.assert_allclose(jumps, pp(inner + eps, 2) - pp(inner - eps, 2), atol=1e-5)
    # A cubic's jerk is constant on each segment: 6 × the leading coefficient.
    np.testing.assert_allclose(peak_jerk(pp), np.abs(6 * s.c[0]).max(axis=0), rtol=1e-12)
    # A quintic's jerk varies: the exact peak is at least the densest sample and close to it.
    bp = BPoly.from_derivatives(T, np.stack([Q, 0 * Q, 0 * Q], axis=1))
    quintic = PPoly.from_bernstein_basis(bp)
    dense = np.abs(quintic(np.linspace(T[0], T[-1], 200_001), 3)).max(axis=0)
    peak = peak_jerk(quintic)
    assert np.all(peak >= dense * (1 - 1e-12)) and np.allclose(peak, dense, rtol=1e-3)
    # Degree 2: no jerk inside the segments.
    np.testing.assert_array_equal(peak_jerk(sl.parabolic_blends(T, Q, 50.0)), 0.0)


def test_method_summaries_on_the_example_path():
    path = sl.example_path()
    q = sl.joint_path(path.t, path.poses)
    rows = {r.name: r for r in method_summaries(path.t, q)}
    assert list(rows) == list(sl.methods.names())
    want = {"natural": 2, "virtual": 2, "trapezoidal": 1, "hermite": 1, "heuristic": 1,
            "quintic": 2, "parabolic_blends": 1}
    assert {n: r.continuity for n, r in rows.items()} == want
    assert rows["virtual"].continuity_name == "C²"
    for name in ("natural", "virtual", "hermite", "heuristic", "quintic"):
        assert rows[name].distance_from_points < 1e-12, name
    for name in ("natural", "virtual", "quintic"):
        np.testing.assert_allclose(rows[name].acceleration_jump, 0.0, atol=1e-9)
    assert rows["parabolic_blends"].distance_from_points > 1e-3    # near, not through
    assert rows["hermite"].acceleration_jump.max() > 0.1
    # Peaks are the package's exact ones.
    for r in rows.values():
        np.testing.assert_allclose(r.peak_velocity, sl.peak_values(r.trajectory)["velocity"])
    # What each needs: from the registry's conditions.
    assert rows["natural"].needs == ()
    assert [n.split(":")[0] for n in rows["virtual"].needs] == ["v0", "vf", "a0", "af",
                                                                 "t_virtual"]
    assert rows["quintic"].needs[1].startswith("qdd: ")
    assert rows["parabolic_blends"].needs[0].startswith("qdd_max: ")
    # Given conditions reach their method; a method not summarised is named.
    qd = np.zeros_like(q)
    r = method_summaries(path.t, q, ["hermite"], conditions={"hermite": {"qd": qd}})[0]
    np.testing.assert_allclose(r.trajectory(path.t, 1), 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="`conditions` names 'virtual'"):
        method_summaries(path.t, q, ["hermite"], conditions={"virtual": {}})
