"""Spline construction and sampling against scipy (issue 8, items 1 and 2).

1. ``natural_spline`` against ``CubicSpline(bc_type="natural")`` and
   ``virtual_point_spline`` against ``make_interp_spline`` on the two extra
   knots, at 10, 10^3 and 10^5 path points x 4 joints.  Goal: <= 1.0x at
   10^5, and linear growth (time per point roughly constant from 10^3 on).
2. ``sample`` of a 60 s trajectory at 1 ms against evaluating the same PPoly
   directly (position, velocity, acceleration).  Goal: <= 1.2x.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline, make_interp_spline

from _common import Row, interleaved, ratio_row
from scara_lab import natural_spline, sample, virtual_point_spline
from scara_lab import default_virtual_times
from scara_lab.trajectories.timing import sample_times


def _data(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    q = np.cumsum(rng.normal(scale=0.05, size=(n, 4)), axis=0)
    return t, q


def _bspline_virtual(t, q):
    tv = default_virtual_times(t)
    knots = np.r_[[t[0]] * 4, tv[0], t[1:-1], tv[1], [t[-1]] * 4]
    zero = np.zeros(4)
    return make_interp_spline(t, q, k=3, t=knots,
                              bc_type=([(1, zero), (2, zero)], [(1, zero), (2, zero)]))


def run(quick: bool = False) -> list[Row]:
    rows: list[Row] = []
    sizes = (10, 1000, 100_000) if not quick else (10, 1000, 20_000)
    per_point = {}
    for n in sizes:
        t, q = _data(n)
        repeat = 9 if n <= 1000 else 5
        goal = 1.0 if n >= 20_000 else float("inf")
        r = ratio_row(f"natural_spline, n = {n} x 4", "CubicSpline(natural)",
                      lambda: natural_spline(t, q), lambda: CubicSpline(t, q, bc_type="natural"),
                      goal, repeat)
        if goal == float("inf"):
            r.goal, r.ok = "(info)", True
        rows.append(r)
        per_point.setdefault("natural", []).append((n, r.ours_s / n))
        r = ratio_row(f"virtual_point_spline, n = {n} x 4", "make_interp_spline(extra knots)",
                      lambda: virtual_point_spline(t, q), lambda: _bspline_virtual(t, q), goal, repeat)
        if goal == float("inf"):
            r.goal, r.ok = "(info)", True
        rows.append(r)
        per_point.setdefault("virtual", []).append((n, r.ours_s / n))
    for name, pts in per_point.items():
        # Linear growth: time per point at the largest size within 3x of that at 10^3.
        small = dict(pts)[1000]
        big = pts[-1][1]
        g = big / small
        rows.append(Row(f"{name}: growth, time/point at n = {pts[-1][0]} vs 10^3", "itself at 10^3",
                        g, "<= 3x (linear)", g <= 3.0, big, small))

    # 2. sample() of a 60 s trajectory against direct PPoly evaluation.
    n = 61
    t = np.linspace(0.0, 60.0, n)
    q = np.sin(np.outer(t, [0.3, 0.5, 0.7, 0.9]))
    traj = virtual_point_spline(t, q)
    ts = sample_times(traj)

    def direct():
        return traj(ts), traj(ts, 1), traj(ts, 2)

    rows.append(ratio_row("sample, 60 s at 1 ms (q, qd, qdd)", "PPoly(t), PPoly(t, 1), PPoly(t, 2)",
                          lambda: sample(traj), direct, 1.2, 9 if not quick else 5))
    return rows
