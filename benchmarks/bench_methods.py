"""The methods of issue 13 against their scipy equivalents, at 10^5 path points x 4 joints.

1. ``hermite_spline`` against ``CubicHermiteSpline`` (same points and velocities).
2. the ``"heuristic"`` method (its velocity rule and the Hermite cubics) against
   ``PchipInterpolator``, scipy's own Hermite cubics through computed velocities
   (a harmonic-mean rule instead of the arithmetic one: the same work).
3. ``quintic_spline`` against ``BPoly.from_derivatives`` (same positions,
   velocities and accelerations).
Goal: <= 1.0x each, in the same run.  ``parabolic_blends`` has no scipy
equivalent; it is timed against ``CubicHermiteSpline`` on the same points
for information.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BPoly, CubicHermiteSpline, PchipInterpolator

from _common import Row, interleaved, ratio_row
from scara_lab import hermite_spline, methods, parabolic_blends, quintic_spline


def _data(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    q = np.cumsum(rng.normal(scale=0.05, size=(n, 4)), axis=0)
    qd = rng.normal(scale=0.3, size=(n, 4))
    qdd = rng.normal(scale=2.0, size=(n, 4))
    return t, q, qd, qdd


def run(quick: bool = False) -> list[Row]:
    n = 100_000 if not quick else 20_000
    repeat = 5
    t, q, qd, qdd = _data(n)
    heuristic = methods.get("heuristic").build
    label = f"n = {n} x 4"
    rows = [
        ratio_row(f"hermite_spline, {label}", "CubicHermiteSpline",
                  lambda: hermite_spline(t, q, qd), lambda: CubicHermiteSpline(t, q, qd),
                  1.0, repeat),
        ratio_row(f"heuristic (velocity rule + Hermite cubics), {label}", "PchipInterpolator",
                  lambda: heuristic(t, q), lambda: PchipInterpolator(t, q), 1.0, repeat),
    ]
    # scipy's from_derivatives builds each interval in a Python loop (about 10 s here): one
    # cold run of each is plenty for a ratio this far from its goal.
    t_ours, t_base = interleaved(lambda: quintic_spline(t, q, qd, qdd),
                                 lambda: BPoly.from_derivatives(t, np.stack([q, qd, qdd], axis=1)),
                                 repeat=1, warmup=0)
    r = t_ours / t_base
    rows.append(Row(f"quintic_spline, {label}", "BPoly.from_derivatives", r, "<= 1x", r <= 1.0,
                    t_ours, t_base, "(one cold run each)"))
    # Blends: an acceleration ample for every segment of the random path.
    a = 40.0 * np.abs(np.diff(q, axis=0)).max(axis=0) / np.diff(t).min() ** 2
    r = ratio_row(f"parabolic_blends, {label}", "CubicHermiteSpline (no scipy equivalent)",
                  lambda: parabolic_blends(t, q, a), lambda: CubicHermiteSpline(t, q, qd),
                  float("inf"), repeat)
    r.goal, r.ok = "(info)", True
    rows.append(r)
    return rows
