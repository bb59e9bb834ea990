"""What a trajectory must be to go into a file, and the checks of a coefficient file's physics.

* :func:`writable_trajectory`: the writers' check of their input, any
  polynomial degree up to 5;
* :func:`breakpoints`: a coefficient file's durations and the times they make;
* :func:`join_problem`: consecutive segments must meet in position and
  velocity, within the float64 rounding of the terms involved;
* :func:`reference_limits`: a reference file's samples against the robot's
  limits.

Polynomials are evaluated with numpy's ``polynomial`` module (each segment in
its local time, all segments and joints at once).  The CRC-32s are zlib's
(:func:`zlib.crc32`), checked where the header is read.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.polynomial import polynomial as P

from .._validate import as_trajectory
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from .errors import Refusal
from .header import MAX_TIME
from .layout import MAX_DEGREE, MIN_DEGREE, Layout

__all__ = ["writable_trajectory", "breakpoints", "join_problem", "local_values",
           "reference_limits"]

_EPS = float(np.finfo(float).eps)
_WINDOW = 1 << 16


def local_values(c: np.ndarray, tau: np.ndarray, nu: int = 0) -> np.ndarray:
    """Derivative ``nu`` of each segment's polynomial at its local time ``tau``.

    ``c`` (degree + 1, segments, joints) highest power first, as a ``PPoly``
    holds it; ``tau`` broadcasts against (segments, joints).
    """
    low_first = c[::-1]
    if nu:
        low_first = P.polyder(low_first, nu, axis=0)
    return P.polyval(tau, low_first, tensor=False)


def join_problem(c: np.ndarray, durations: np.ndarray, span: float
                 ) -> tuple[str, str, int] | None:
    """The first segment that does not join its neighbours, as the damaged one.

    Returns (what, reason, segment) or None.  The tolerance is the writer's own
    float64 error: relative to the terms summed, plus the rounding of the
    breakpoints (absolute times up to ``span``) that the durations carry.

    A damaged start of segment ``k`` (its ``a0`` or ``a1``) breaks both joins of
    ``k``; anything else damaged in ``k`` (a higher coefficient, its duration)
    breaks only the join to ``k + 1``.  So where the joins before and after a
    segment fail on the same joint, that segment is the damaged one; where only
    the join of ``k`` to ``k + 1`` fails, it is ``k``; and when ``k + 1`` is the
    last segment (no join after it to tell) the message names both.
    """
    if c.shape[1] < 2:
        return None
    deg = c.shape[0] - 1
    here = c[:, :-1]
    d = durations[:-1, None]
    pos, vel, acc = (local_values(here, d, nu) for nu in range(3))
    terms_p = local_values(np.abs(here), d)
    terms_v = local_values(np.abs(here), d, 1)
    nxt0, nxt1 = c[deg, 1:], c[deg - 1, 1:]
    tol_p = (64.0 * _EPS * (terms_p + np.abs(nxt0))
             + 16.0 * _EPS * (np.abs(c[deg]).max(axis=0) + span * np.abs(vel)))
    # (velocities built from position differences carry the positions' errors / Δt)
    tol_v = (64.0 * _EPS * (terms_v + np.abs(nxt1) + (np.abs(here[deg]) + np.abs(nxt0)) / d)
             + 16.0 * _EPS * (np.abs(c[deg - 1]).max(axis=0) + span * np.abs(acc)))
    gap_p, gap_v = np.abs(pos - nxt0), np.abs(vel - nxt1)
    bad = ~((gap_p <= tol_p) & (gap_v <= tol_v))
    if not bad.any():
        return None
    s, j = (int(v) for v in np.argwhere(bad)[0])
    name, unit = JOINT_NAMES[j], JOINT_UNITS[j]

    def join(k: int) -> str:
        """How segment k + 1 (1-based) fails to meet segment k + 2."""
        if not gap_p[k, j] <= tol_p[k, j]:
            return (f"segment {k + 1} ends at {name} = {pos[k, j]:.17g} {unit} but segment "
                    f"{k + 2} starts at {nxt0[k, j]:.17g} {unit}")
        return (f"segment {k + 1} ends with {name} velocity {vel[k, j]:.17g} {unit}/s but "
                f"segment {k + 2} starts with {nxt1[k, j]:.17g} {unit}/s")

    if s + 1 < bad.shape[0] and bad[s + 1, j]:
        return (f"segment {s + 2} joins neither neighbour: {join(s)}; {join(s + 1)}", "join",
                s + 1)
    what = "position" if not gap_p[s, j] <= tol_p[s, j] else "velocity"
    last = s + 2 == c.shape[1]
    return (f"{join(s)}: the segments do not join in {what}"
            + (f"; segment {s + 1} or {s + 2} is damaged (the last segment has no join after "
               f"it to tell which)" if last else ""), "join", s)


def breakpoints(durations: np.ndarray, t0: float) -> np.ndarray:
    """The times ``t0 + Δt_0 + … + Δt_{k-1}`` of a coefficient file, checked.

    Every duration positive and the file within ±MAX_TIME; the rebuilt times
    strictly increasing, i.e. no segment shorter than float64 resolves at its
    time.  Raises :class:`Refusal` (reason ``"duration"``, row = the segment).
    """
    bad = ~((durations > 0) & (durations <= MAX_TIME))
    if bad.any():
        s = int(np.flatnonzero(bad)[0])
        raise Refusal(f"segment {s + 1} lasts {durations[s]!r} s: durations must be positive "
                      f"(and at most {MAX_TIME:g} s)", "duration", s)
    x = t0 + np.concatenate([[0.0], np.cumsum(durations)])
    beyond = abs(t0) + (x[1:] - t0) > MAX_TIME
    if beyond.any():
        s = int(np.flatnonzero(beyond)[0])
        raise Refusal(f"segment {s + 1} ends {x[s + 1] - t0!r} s after t0 = {t0!r} s: a file's "
                      f"times stay within ±{MAX_TIME:g} s", "duration", s)
    short = ~(np.diff(x) > 0)
    if short.any():
        s = int(np.flatnonzero(short)[0])
        raise Refusal(f"segment {s + 1} lasts {durations[s]!r} s, less than float64 resolves "
                      f"at t = {x[s]!r} s ({np.spacing(abs(x[s])):.2g} s): its breakpoints "
                      f"would coincide", "duration", s)
    return x


def writable_trajectory(traj: Any) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (degree + 1 ≥ 4, segments, 4) and breakpoints of a trajectory for a file.

    Raises
    ------
    ValueError
        Not a ``PPoly`` of 4 joints of degree at most 5, not finite, a segment
        of no duration, times beyond ±MAX_TIME, or segments that do not join
        in position and velocity.
    """
    as_trajectory("traj", traj, joints=4, max_degree=MAX_DEGREE)
    c, x = np.asarray(traj.c, dtype=float), np.asarray(traj.x, dtype=float)
    if c.shape[0] < MIN_DEGREE + 1:              # lower degrees are written as cubics
        c = np.concatenate([np.zeros((MIN_DEGREE + 1 - c.shape[0],) + c.shape[1:]), c])
    d = np.diff(x)
    span = abs(float(x[0])) + float(x[-1] - x[0])
    if span > MAX_TIME:
        raise ValueError(f"`traj` runs from t = {x[0]:g} s to {x[-1]:g} s: controller files take "
                         f"times within ±{MAX_TIME:g} s (where float64 still resolves 1e-10 s); "
                         f"shift it to start near 0")
    problem = join_problem(c, d, span)
    if problem is not None:
        raise ValueError(f"`traj` cannot go to the controller: {problem[0]}")
    return c, x


def reference_limits(values: np.ndarray, exponents: np.ndarray, layout: Layout, h: float,
                     duration: float, robot: Scara) -> None:
    """Joint, velocity and acceleration limits at the samples (acceleration: Δq̇/Δt per tick).

    Raises :class:`Refusal` at the first line beyond a limit.
    """
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    vlim, alim = robot.velocity_limits, robot.acceleration_limits
    rtol = 1e-9
    scale = np.maximum(np.abs(robot.joint_limits).max(axis=1), 1.0)
    n = values.shape[0]
    for a in range(0, n, _WINDOW):
        s, b = max(a - 1, 0), min(n, a + _WINDOW)
        units = layout.units_of(exponents[s:b])
        q, qd, uq, uqd = values[s:b, :4], values[s:b, 4:], units[:, :4], units[:, 4:]
        problems = []
        out = (q < lo - rtol * scale - uq) | (q > hi + rtol * scale + uq)
        if out.any():
            i, j = (int(v) for v in np.argwhere(out)[0])
            problems.append((s + i, f"{JOINT_NAMES[j]} = {q[i, j]:.6g} {JOINT_UNITS[j]} is "
                                    f"beyond its joint limit [{lo[j]:.4g}, {hi[j]:.4g}] "
                                    f"{JOINT_UNITS[j]}"))
        fast = np.abs(qd) > vlim * (1 + rtol) + uqd
        if fast.any():
            i, j = (int(v) for v in np.argwhere(fast)[0])
            problems.append((s + i, f"{JOINT_NAMES[j]} velocity {qd[i, j]:.6g} "
                                    f"{JOINT_UNITS[j]}/s is beyond the limit {vlim[j]:.4g} "
                                    f"{JOINT_UNITS[j]}/s"))
        if b - s > 1:
            steps = np.full(b - s - 1, h)
            if b == n:
                steps[-1] = duration - (n - 2) * h
            acc = (qd[1:] - qd[:-1]) / steps[:, None]
            hard = np.abs(acc) > alim * (1 + rtol) + (uqd[1:] + uqd[:-1]) / steps[:, None]
            if hard.any():
                i, j = (int(v) for v in np.argwhere(hard)[0])
                problems.append((s + i + 1, f"{JOINT_NAMES[j]} acceleration {acc[i, j]:.6g} "
                                            f"{JOINT_UNITS[j]}/s² (the mean over the tick before "
                                            f"this line) is beyond the limit {alim[j]:.4g} "
                                            f"{JOINT_UNITS[j]}/s²"))
        if problems:
            row, text = min(problems)
            raise Refusal(f"the trajectory breaks the robot's limits: {text}", "limits", row)
