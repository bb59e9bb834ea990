"""Positions against integrated velocities: the physics check of a reference file.

For each pair of consecutive lines the change of each position must equal the
integral of the velocity over that step, within the rounding of the printed
digits, float64 arithmetic and, near a knot, a bound on the quadrature's
error (``docs/controller-files.md`` states the rule and what it catches).

Times are relative to the file's first line (``k·dt``, the last line at the
duration): the header's ``t0`` plays no part in the check, so no value of it
can widen a tolerance.  The check runs over windows of lines, so that its
temporary arrays stay small however long the file.
"""

from __future__ import annotations

import numpy as np

from ..robot.scara import JOINT_NAMES, JOINT_UNITS
from .errors import Refusal
from .layout import Layout

__all__ = ["verify_motion"]

_EPS = float(np.finfo(float).eps)
_HALF_UNIT = 0.5 * (1.0 + 1e-9)    # rounding to the printed digits: at most half a unit
_WINDOW = 1 << 15                   # intervals checked at once
_PAD = 8                            # lines around a window that its stencils reach

# For interval k the quadrature integrates the polynomial through the
# velocities at ticks k-1 … k+2 (the first and last interval: the three nearest
# ticks); it is exact while the velocity is one quadratic over those ticks,
# i.e. away from the knots of a cubic trajectory.  Near a knot its error is
# bounded by the local roughness of the data: the third differences of the
# velocities (Δ³v, which vanish on a quadratic) or the fourth differences of
# the positions (Δ⁴q, which vanish on a cubic), each over every stencil that
# overlaps the quadrature's.  The bound is the smaller of the two, so that a
# damaged velocity (which inflates Δ³v) or a damaged position (which inflates
# Δ⁴q) cannot widen its own tolerance.  The constants are twice the worst
# ratio error/roughness found over single and clustered knots (acceleration
# jumps, jerk jumps, both) in every position relative to the ticks; by offset
# of the interval from the nearest end of the file:
_C_VEL = np.array([0.8, 1.0, 1.2])
# Near the ends Δ⁴q sees a knot inside the first or last tick too weakly to be
# a bound; a file with a header (its CRC guards the end lines) uses Δ³v only
# there, a bare file assumes that its first and last tick hold no knot (its
# writer checks that) and so can guard the end velocities too (with a generous
# 2.0, which costs little: away from knots Δ⁴q is only rounding noise).
_C_POS = {False: np.array([np.inf, np.inf, 2.0, 1.2]), True: np.array([2.0, 2.0, 2.0, 1.2])}
_BINOMIAL = {3: np.array([-1.0, 3.0, -3.0, 1.0]), 4: np.array([1.0, -4.0, 6.0, -4.0, 1.0])}


def verify_motion(values: np.ndarray, exponents: np.ndarray, layout: Layout, h: float,
                  duration: float | None, bare: bool) -> float:
    """Check positions against integrated velocities; returns the duration.

    ``values`` and ``exponents`` are the parsed reference data (rows, 8);
    ``duration`` None (a bare file): the last step is found from the data.
    Raises :class:`Refusal` at the line to blame.
    """
    n = values.shape[0]
    if n == 1:
        return 0.0 if duration is None else duration
    q, qd = values[:, :4], values[:, 4:]
    candidates = [duration]
    if duration is None:
        uniform = (n - 1) * h
        b = _last_step(values[-16:], exponents[-16:], layout, h, uniform, bare) if n >= 6 else h
        candidates = [(n - 2) * h + b] + ([uniform] if b != h else [])
    # (largest magnitudes, without a temporary array the size of the file)
    largest = np.maximum(values.max(axis=0), -values.min(axis=0))
    qmax, vmax = largest[:4], largest[4:]
    uqd_max = layout.units_of(exponents.max(axis=0)[4:])
    first = None
    for duration in candidates:
        # Rounding of the samples: float64 arithmetic on values and times of this size.
        floor = 64.0 * _EPS * (qmax + duration * vmax) + 1.2 * h * uqd_max
        failure = _first_failure(q, qd, exponents, layout, h, duration, bare, floor)
        if failure is None:
            return duration
        first = first or failure
    raise first


def _first_failure(q, qd, exponents, layout, h, duration, strict, floor) -> Refusal | None:
    """The refusal for the first interval that fails, window by window."""
    n = q.shape[0]
    k = n - 1
    for a in range(0, k, _WINDOW):
        b = min(k, a + _WINDOW)
        hi = min(n, b + _PAD)
        lo = max(0, min(a - _PAD, hi - 3 * _PAD))
        hi = min(n, max(hi, lo + 3 * _PAD))
        t = h * np.arange(lo, hi, dtype=float)
        if hi == n:
            t[-1] = duration
        i = np.arange(lo, hi - 1)
        units = layout.units_of(exponents[lo:hi])
        qw, qdw = np.ascontiguousarray(q[lo:hi]), np.ascontiguousarray(qd[lo:hi])
        resid, tol, integral = _motion(qw, qdw, units[:, :4], units[:, 4:], t, h, strict,
                                       np.minimum(i, k - 1 - i), floor)
        bad = _any_joint(np.abs(resid[a - lo:b - lo]) > tol[a - lo:b - lo])
        if bad.any():
            return _motion_refusal(qw, resid, tol, integral, a - lo + int(np.argmax(bad)), lo)
    return None


def _any_joint(mask: np.ndarray) -> np.ndarray:
    """Per line, whether any of the four joints is flagged (as ``mask.any(axis=1)``, faster)."""
    return (mask[:, 0] | mask[:, 1]) | (mask[:, 2] | mask[:, 3])


def _quadrature_weights(nodes: np.ndarray, a, b, scale: float) -> np.ndarray:
    """Weights of the integral over [a, b] of the polynomial through ``nodes`` (..., k).

    Stacked: ``nodes`` (..., k) with ``a`` and ``b`` of shape (...).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    x = (nodes - a[..., None]) / scale
    p = np.arange(nodes.shape[-1])
    lhs = x[..., None, :] ** p[:, None]
    rhs = ((b - a) / scale)[..., None] ** (p + 1) / (p + 1)
    return np.linalg.solve(lhs, rhs[..., None])[..., 0] * scale


def _divided(values: np.ndarray, t: np.ndarray, order: int, h: float) -> np.ndarray:
    """``order! h^order`` times the divided difference: Δ^order on a uniform grid."""
    d = values.astype(float).copy()
    for m in range(1, order + 1):
        d = (d[1:] - d[:-1]) / (t[m:] - t[:-m])[:, None] * (m * h)
    return d


def _motion(q, qd, uq, uqd, t, h, strict, offsets, floor):
    """Residuals ``Δq - ∫v`` per interval of these lines, their tolerances and the integrals.

    ``strict``: the rules of a bare file (no knot inside the first and last
    tick).  ``offsets``: each interval's distance from the nearest end of the
    file.  ``floor``: the per-joint tolerance for float64 arithmetic.
    """
    n = q.shape[0]
    k = n - 1
    dq = q[1:] - q[:-1]
    integral = np.empty_like(dq)
    if n == 2:
        integral[0] = 0.5 * (t[1] - t[0]) * (qd[0] + qd[1])
    else:
        if n > 3:
            integral[1:k - 1] = (h / 24.0) * (13.0 * (qd[1:k - 1] + qd[2:k])
                                              - (qd[0:k - 2] + qd[3:k + 1]))
        integral[0] = (h / 12.0) * (5.0 * qd[0] + 8.0 * qd[1] - qd[2])
        integral[k - 1] = (h / 12.0) * (-qd[k - 2] + 8.0 * qd[k - 1] + 5.0 * qd[k])
        # The last step may be shorter than h: redo the intervals that use it.
        if abs((t[-1] - t[-2]) - h) > 1e-12 * h:
            for i in range(max(0, k - 2), k):
                lo, hi = max(0, i - 1), min(n - 1, i + 2)
                if i == 0 or i == k - 1:
                    lo, hi = (0, 2) if i == 0 else (k - 2, k)
                w = _quadrature_weights(t[lo:hi + 1], t[i], t[i + 1], h)
                integral[i] = w @ qd[lo:hi + 1]
    resid = dq - integral

    # Rounding of the printed digits, and float64 arithmetic.
    tol = _HALF_UNIT * (uq[1:] + uq[:-1]) + floor
    # The knot term only where the tight test fails (near knots, or damage).
    need = np.flatnonzero(_any_joint(np.abs(resid) > tol))
    if need.size == 0:
        return resid, tol, integral
    every = need.size > k // 8
    if every:
        need = np.arange(k)
    short_last = abs((t[-1] - t[-2]) - h) > 1e-12 * h
    if n >= 4:
        last = np.abs(_divided(qd[-4:], t[-4:], 3, h))[0] if short_last else None
        wv = _rough(qd, 3, last, None if every else need, k, 3, 1)
    else:
        wv = np.broadcast_to(np.abs(qd[1:] - qd[:-1]).max(axis=0), (need.size, 4))
    if n >= 12:                  # (a shorter file has too few Δ⁴q stencils to be a bound)
        last = np.abs(_divided(q[-5:], t[-5:], 4, h))[0] if short_last else None
        wq = _rough(q, 4, last, None if every else need, k, 4, 1)
    else:
        wq = np.full((need.size, 4), np.inf)
    offset = offsets[need]
    cv = _C_VEL[np.minimum(offset, 2)][:, None] if n >= 4 else 1.0
    cq = _C_POS[strict][np.minimum(offset, 3)][:, None]
    with np.errstate(invalid="ignore"):
        rough = np.minimum(cv * h * wv, np.where(np.isfinite(cq) & np.isfinite(wq), cq * wq,
                                                 np.inf))
    tol[need] += rough
    return resid, tol, integral


def _differences(a: np.ndarray, order: int) -> np.ndarray:
    for _ in range(order):
        a = a[1:] - a[:-1]
    return a


def _rough(a: np.ndarray, order: int, last: np.ndarray | None, at: np.ndarray | None, k: int,
           before: int, after: int) -> np.ndarray:
    """Windowed maxima of |Δ^order a| for the intervals ``at`` (None: all ``k``).

    ``last`` replaces the last difference (a short last step's divided one).
    """
    if at is None:
        d = np.abs(_differences(a, order))
        if last is not None:
            d[-1] = last
        return _window(d, k, before, after)
    count = a.shape[0] - order                 # number of differences
    j = at[:, None] + np.arange(-before, after + 1)
    inside = (j >= 0) & (j < count)
    jc = np.clip(j, 0, count - 1)
    d = sum(c * a[jc + i] for i, c in enumerate(_BINOMIAL[order]))
    d = np.abs(d)
    if last is not None:
        d = np.where((jc == count - 1)[..., None], last, d)
    return np.where(inside[..., None], d, 0.0).max(axis=1)


def _window(d: np.ndarray, k: int, before: int, after: int) -> np.ndarray:
    """For each interval i of ``k``, the maximum of d[j], j = i - before … i + after."""
    pad = np.zeros((k + before + after,) + d.shape[1:])
    pad[before:before + d.shape[0]] = d
    out = pad[0:k].copy()
    for s in range(1, before + after + 1):
        np.maximum(out, pad[s:s + k], out=out)
    return out


def _last_step(values: np.ndarray, exponents: np.ndarray, layout: Layout, h: float,
               span: float, strict: bool) -> float:
    """The last step of a bare file: ``h``, unless the data show a shorter one.

    ``values`` are the file's last (up to 16) lines.  The step ``b`` that best
    fits, in least squares weighted by their tolerances, the position changes
    of the two intervals whose quadrature uses the last velocity (the
    polynomials through ticks N-4 … N-1 and N-3 … N-1, the last at
    ``t_{N-2} + b``): on a grid, then by Gauss-Newton, the weights updated
    once.  A whole tick is kept when it fits within those tolerances too (as
    when the motion ends at rest).
    """
    m = values.shape[0]
    qs, vs = values[:, :4], values[:, 4:]
    units = layout.units_of(exponents)
    us, uvs = units[:, :4], units[:, 4:]
    dq = qs[-2:] - qs[-3:-1]                                   # intervals m-3, m-2
    floor = 64.0 * _EPS * (np.abs(qs).max(axis=0) + span * np.abs(vs).max(axis=0)) \
        + 1.2 * h * uvs.max(axis=0)
    from_end = np.arange(m - 2, -1, -1)                       # the intervals' distance from the end

    def times(b: float) -> np.ndarray:
        t = h * np.arange(m, dtype=float)
        t[-1] = t[-2] + b
        return t

    def weights(b: float) -> np.ndarray:
        return _motion(qs, vs, us, uvs, times(b), h, strict, from_end, floor)[1][-2:]

    def residual(b, weight: np.ndarray) -> np.ndarray:
        """Weighted misfits (..., 2·4) for last steps ``b`` (a number or an array)."""
        b = np.asarray(b, dtype=float)
        t = h * np.arange(m - 4, m, dtype=float) + np.zeros(b.shape + (1,))
        t[..., -1] = t[..., -2] + b
        w4 = _quadrature_weights(t, t[..., 1], t[..., 2], h)
        w3 = _quadrature_weights(t[..., 1:], t[..., 2], t[..., 3], h)
        r = np.stack([dq[0] - w4 @ vs[-4:], dq[1] - w3 @ vs[-3:]], axis=-2) / weight
        return r.reshape(b.shape + (-1,))

    grid = h * np.linspace(0.0, 1.0, 129)[1:]
    weight = weights(h)
    costs = np.sum(residual(grid, weight) ** 2, axis=-1)
    b = float(grid[int(np.argmin(costs))])
    eps = 1e-7 * h
    for _ in range(2):
        weight = weights(b)
        cost = float(np.sum(residual(b, weight) ** 2))
        for _ in range(60):
            lo, hi = max(b - eps, eps), min(b + eps, h)
            r, r_hi, r_lo = residual(np.array([b, hi, lo]), weight)
            g = (r_hi - r_lo) / (hi - lo)
            gg = float(g @ g)
            if gg == 0.0:
                break
            step = float(r @ g) / gg
            for _ in range(30):           # backtrack until the misfit decreases
                b_new = min(max(b - step, 1e-9 * h), h)
                new_cost = float(np.sum(residual(b_new, weight) ** 2))
                if new_cost < cost:
                    break
                step *= 0.5
            else:
                break
            b, cost = b_new, new_cost
    if np.all(np.abs(residual(h, weights(b))) <= 1.0):
        return h
    return b


def _motion_refusal(q, resid, tol, integral, k, first_row) -> Refusal:
    """The refusal for interval ``k`` of these lines (line ``first_row`` of the file first)."""
    bad = np.abs(resid) > tol
    j = int(np.argmax(bad[k] * np.abs(resid[k]) / tol[k]))
    n_int = resid.shape[0]
    # A damaged value makes the intervals on both sides fail (opposite signs):
    # blame the row they share; a lone failing interval blames its later row.
    if k + 1 < n_int and bad[k + 1, j] and np.sign(resid[k, j]) != np.sign(resid[k + 1, j]):
        row = k + 1
    elif first_row + k == 0 and not (n_int > 1 and bad[1].any()):
        row = 0
    else:
        row = k + 1
    name, unit = JOINT_NAMES[j], JOINT_UNITS[j]
    dq = q[k + 1, j] - q[k, j]
    between = "from this line to the next" if row == k else "from the line before to this one"
    return Refusal(
        f"{name} does not agree with the integrated velocities: {between} it changes by "
        f"{dq:.12g} {unit}, the velocities integrate to {integral[k, j]:.12g} {unit} "
        f"(difference {abs(resid[k, j]):.2g} {unit}, tolerance {tol[k, j]:.2g} {unit}): a "
        f"damaged digit, a line lost or doubled, or a motion the sample period cannot show",
        "integration", first_row + row)
