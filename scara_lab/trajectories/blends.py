r"""Linear segments with parabolic blends through via points (Craig's construction).

The classic alternative to the splines of section 2: each joint moves at a
constant velocity between path points and changes velocity in a *blend*
of constant acceleration ``|q̈| = q̈_max`` around each via point.  It needs
from the user the times and positions of the points and one acceleration
per joint; it starts and ends at rest, and it passes **near the via points,
not through them**: the blend cuts the corner.  (The paper's section 1
trapezoidal moves are its point-to-point relative, which stops at every
point.)

The construction (J. J. Craig, *Introduction to Robotics*, section 7.3,
"linear function with parabolic blends" for a path with via points), per
joint, with ``Δt_k = t_{k+1} - t_k`` and ``a = q̈_max``:

Interior segments (from via point ``j`` to via point ``k``): the line passes
through both points at their times, and the blend at via point ``k`` lasts
as long as the velocity change takes at ``a``::

    q̇_jk = (q_k - q_j) / Δt_j
    q̈_k  = sgn(q̇_kl - q̇_jk) a,      t_k = |q̇_kl - q̇_jk| / a     (blend duration)
    t_jk = Δt_j - t_j/2 - t_k/2                                   (linear duration)

First segment: the motion starts at rest at ``q_1`` with a blend of
duration ``t_1`` lying entirely in the segment, and the line after it passes
through the second point at its time::

    q̈_1 = sgn(q_2 - q_1) a,         t_1 = Δt_1 - sqrt(Δt_1² - 2 |q_2 - q_1| / a)
    q̇_12 = (q_2 - q_1) / (Δt_1 - t_1/2),   t_12 = Δt_1 - t_1 - t_2/2

Last segment, the mirror image (it ends at rest at ``q_n`` at ``t_n``)::

    t_n = Δt_{n-1} - sqrt(Δt_{n-1}² - 2 |q_n - q_{n-1}| / a)
    q̇_(n-1)n = (q_n - q_{n-1}) / (Δt_{n-1} - t_n/2),   t_(n-1)n = Δt_{n-1} - t_n - t_{n-1}/2

The linear part of a segment starts when the blend before it ends: at
``t_1 + t_1`` (the blend's duration after the first point) for the first
segment, at ``t_j + t_j/2`` for the others.  With two points only, both
blends are in the one segment and, by symmetry, of equal duration
``t_b = Δt/2 - sqrt(Δt²/4 - |q_2 - q_1| / a)`` (the trapezoid).  A segment
too short for ``a`` (a negative square root, or blends that overlap: a
negative linear duration) is a ValueError naming the segment and the joint.

Joints have their own blend durations, so the breakpoints of the resulting
piecewise quadratic are the union of every joint's phase changes.
Registered as ``"parabolic_blends"`` (``qdd_max`` defaults to the robot's
acceleration limits).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import as_path_values, as_per_joint, as_times
from . import methods
from .trajectory import Trajectory

__all__ = ["parabolic_blends", "parabolic_blend_timing", "BlendTiming"]


@dataclass(frozen=True)
class BlendTiming:
    """The timing of a linear-with-parabolic-blends trajectory, per point and segment.

    Arrays have the point (or segment) axis first and the joint axes of
    ``q`` after it.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times of the path points.
    blend_durations : ndarray, shape (n, ...)
        ``t_k``: how long the blend at point ``k`` lasts (the first one
        starts at ``t[0]``, the last one ends at ``t[-1]``, the others are
        centred on their point).
    accelerations : ndarray, shape (n, ...)
        The signed constant acceleration of each blend (± ``qdd_max``, or 0
        for a blend of no duration).
    line_velocities : ndarray, shape (n - 1, ...)
        The velocity of the linear part of each segment.
    linear_starts : ndarray, shape (n - 1, ...)
        When the linear part of each segment starts (the blend before it ends).
    linear_durations : ndarray, shape (n - 1, ...)
        How long the linear part of each segment lasts (≥ 0).
    """

    t: np.ndarray
    blend_durations: np.ndarray
    accelerations: np.ndarray
    line_velocities: np.ndarray
    linear_starts: np.ndarray
    linear_durations: np.ndarray

    @property
    def blend_starts(self) -> np.ndarray:
        """When each blend starts, shape (n, ...)."""
        tb = self.blend_durations
        t = self.t.reshape((-1,) + (1,) * (tb.ndim - 1))
        start = t - 0.5 * tb
        start[0] = t[0]
        start[-1] = t[-1] - tb[-1]
        return start


def parabolic_blend_timing(t: Any, q: Any, qdd_max: Any) -> BlendTiming:
    r"""Blend durations, line velocities and linear parts of Craig's construction.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.
    qdd_max : float or array_like, shape (joints,)
        The blends' acceleration magnitude per joint, > 0.

    Returns
    -------
    BlendTiming

    Raises
    ------
    ValueError
        Bad input, or a segment too short for ``qdd_max`` (naming the
        segment, its times and the joint).

    Examples
    --------
    >>> from scara_lab.trajectories.blends import parabolic_blend_timing
    >>> b = parabolic_blend_timing([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], 8.0)
    >>> b.blend_durations.round(4).tolist()          # t_1 = 1 - sqrt(1 - 2/8)
    [0.134, 0.134, 0.0]
    >>> float(b.linear_starts[0].round(4))
    0.134
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    a = as_per_joint("qdd_max", qdd_max, q.shape[1:], positive=True)
    return _timing(t, q, a)


def _timing(t: np.ndarray, q: np.ndarray, a: np.ndarray) -> BlendTiming:
    n = t.size
    shape = (-1,) + (1,) * (q.ndim - 1)
    dt = np.diff(t).reshape(shape)                    # Δt_k, one per segment
    dq = np.diff(q, axis=0)
    tb = np.empty_like(q)                             # blend durations t_k
    acc = np.empty_like(q)
    v = dq / dt                                       # interior lines: through both points
    if n == 2:
        # Both blends in the one segment, equal by symmetry: a t_b (Δt - t_b) = |Δq|.
        disc = 0.25 * dt[0] ** 2 - np.abs(dq[0]) / a
        _refuse_short(t, 0, disc, lambda j: 2.0 * np.sqrt(np.abs(dq[0]) / a)[j], a)
        tb[0] = tb[1] = 0.5 * dt[0] - np.sqrt(np.maximum(disc, 0.0))
        v[0] = dq[0] / (dt[0] - tb[0])
        acc[0] = np.sign(dq[0]) * a
        acc[1] = -acc[0]
        linear_starts = t[0] + tb[:1]
        linear = dt - 2.0 * tb[:1]
    else:
        # First and last segments: from and to rest, the line through the via point.
        for k, end in ((0, 0), (n - 2, n - 1)):
            disc = dt[k] ** 2 - 2.0 * np.abs(dq[k]) / a
            _refuse_short(t, k, disc, lambda j, k=k: np.sqrt(2.0 * np.abs(dq[k]) / a)[j], a)
            tb[end] = dt[k] - np.sqrt(np.maximum(disc, 0.0))
            v[k] = dq[k] / (dt[k] - 0.5 * tb[end])
        acc[0] = np.sign(dq[0]) * a
        acc[-1] = -np.sign(dq[-1]) * a
        # Via points: the blend turns one line's velocity into the next one's.
        change = v[1:] - v[:-1]
        acc[1:-1] = np.sign(change) * a
        tb[1:-1] = np.abs(change) / a
        half = 0.5 * tb
        linear = dt - half[:-1] - half[1:]
        linear[0] -= half[0]                          # the first blend lies wholly in segment 0
        linear[-1] -= half[-1]
        linear_starts = t[:-1].reshape(shape) + half[:-1]
        linear_starts[0] = t[0] + tb[0]
    # Blends that overlap leave no room for the line: the segment is too short.
    tol = 1e-12 * (t[-1] - t[0])
    bad = linear < -tol
    if bad.any():
        k, *j = np.argwhere(bad)[0]
        j = tuple(int(i) for i in j)
        need = float((dt[k] - linear[k])[j])
        raise ValueError(
            f"`t`: segment {k} (t[{k}] = {t[k]:g} s to t[{k + 1}] = {t[k + 1]:g} s) is too short "
            f"for {_joint(j)} at `qdd_max{_index(j)}` = {a[j]:g}: its blends need {need:.4g} s of "
            f"its {float(dt[k, ...].ravel()[0]):.4g} s; give it more time or a larger `qdd_max`")
    linear = np.maximum(linear, 0.0)
    acc[tb == 0] = 0.0
    return BlendTiming(t=t, blend_durations=tb, accelerations=acc, line_velocities=v,
                       linear_starts=linear_starts, linear_durations=linear)


def _refuse_short(t: np.ndarray, k: int, disc: np.ndarray, need: Any, a: np.ndarray) -> None:
    """A ValueError when the end segment ``k`` cannot be covered from rest (``disc < 0``)."""
    bad = disc < 0
    if not bad.any():
        return
    j = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if bad.ndim else ()
    raise ValueError(
        f"`t`: segment {k} (t[{k}] = {t[k]:g} s to t[{k + 1}] = {t[k + 1]:g} s) is too short for "
        f"{_joint(j)} at `qdd_max{_index(j)}` = {a[j]:g}: moving from rest there needs at least "
        f"{float(need(j)):.4g} s; give it more time or a larger `qdd_max`")


def _joint(j: tuple[int, ...]) -> str:
    return f"joint {j[0]}" if len(j) == 1 else ("the joint" if not j else f"joint {j}")


def _index(j: tuple[int, ...]) -> str:
    return "" if not j else f"[{', '.join(map(str, j))}]"


def parabolic_blends(t: Any, q: Any, qdd_max: Any) -> Trajectory:
    r"""Linear segments with parabolic blends near the via points (Craig's construction).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.
    qdd_max : float or array_like, shape (joints,)
        The acceleration magnitude of every blend, per joint, > 0.

    Returns
    -------
    Trajectory
        A piecewise quadratic (degree 2), method ``"parabolic_blends"``:
        at rest at ``q[0]`` at ``t[0]`` and at ``q[-1]`` at ``t[-1]``, C¹,
        ``|q̈|`` equal to ``qdd_max`` in the blends and 0 on the lines; each
        interior line passes through its two path points at their times.
        The via points themselves are passed **near, not through**: the
        blend around a via point cuts its corner.  Breakpoints are every
        joint's blend starts and ends, merged.

    Raises
    ------
    ValueError
        Bad input, or a segment whose duration is too short for ``qdd_max``
        (the message names the segment, its times and the joint).

    Notes
    -----
    The formulas are in the module docstring; the timing alone is
    :func:`parabolic_blend_timing`.

    References
    ----------
    J. J. Craig, *Introduction to Robotics: Mechanics and Control*, 3rd ed.,
    Pearson, 2005, section 7.3.

    Examples
    --------
    >>> from scara_lab import parabolic_blends
    >>> s = parabolic_blends([0.0, 1.0, 2.0], [0.0, 1.0, 1.0], 8.0)
    >>> s.degree, float(s(0.0, 1)), float(s(2.0)), round(float(s(1.0)), 4)   # 1.0 is not reached
    (2, 0.0, 1.0, 0.9821)
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    a = as_per_joint("qdd_max", qdd_max, q.shape[1:], positive=True)
    timing = _timing(t, q, a)
    x, c = _pieces(timing, q)
    return Trajectory(c, x, "parabolic_blends", {"qdd_max": np.asarray(a).tolist()})


def _pieces(b: BlendTiming, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merged breakpoints and local quadratic coefficients of every joint's phases."""
    t = b.t
    n = t.size
    qq = q.reshape(n, -1)                              # (n, J)
    J = qq.shape[1]
    tb = b.blend_durations.reshape(n, J)
    acc = b.accelerations.reshape(n, J)
    v = b.line_velocities.reshape(n - 1, J)
    blend_start = b.blend_starts.reshape(n, J)
    line_start = b.linear_starts.reshape(n - 1, J)
    # Phases in time order: blend 0, line 0, blend 1, …, line n-2, blend n-1.
    starts = np.empty((2 * n - 1, J))
    starts[0::2], starts[1::2] = blend_start, line_start
    # Each line's position from a point it passes through: the via point at its start
    # (line 0: at its end; with two points only: the midpoint, by symmetry).
    if n == 2:
        anchor_t, anchor_q = np.full((1, J), 0.5 * (t[0] + t[1])), 0.5 * (qq[:1] + qq[1:])
    else:
        anchor_t = np.broadcast_to(t[:-1, None], (n - 1, J)).copy()
        anchor_q = qq[:-1].copy()
        anchor_t[0], anchor_q[0] = t[1], qq[1]
    pos = np.empty((2 * n - 1, J))
    vel = np.empty((2 * n - 1, J))
    a = np.zeros((2 * n - 1, J))
    pos[1::2] = anchor_q + v * (line_start - anchor_t)
    vel[1::2] = v
    # Blends start on the line before them (the first from rest at q_1).
    pos[0], vel[0] = qq[0], 0.0
    pos[2::2] = anchor_q + v * (blend_start[1:] - anchor_t)
    vel[2::2] = v
    a[0::2] = acc
    # Merged breakpoints: every joint's phase changes, near-duplicates dropped.
    span = t[-1] - t[0]
    x = np.unique(np.concatenate([starts.ravel(), [t[0], t[-1]]]))
    x = x[(x >= t[0]) & (x <= t[-1])]
    x = x[np.concatenate([[True], np.diff(x) > 1e-12 * span])]
    x[0], x[-1] = t[0], t[-1]
    if x.size < 2:                                     # pragma: no cover - t is increasing
        x = t[[0, -1]]
    mid = 0.5 * (x[:-1] + x[1:])
    c = np.empty((3, x.size - 1, J))
    for j in range(J):
        phase = np.clip(np.searchsorted(starts[:, j], mid, side="right") - 1, 0, 2 * n - 2)
        tau = x[:-1] - starts[phase, j]
        aj, vj, pj = a[phase, j], vel[phase, j], pos[phase, j]
        c[0, :, j] = 0.5 * aj
        c[1, :, j] = vj + aj * tau
        c[2, :, j] = pj + (vj + 0.5 * aj * tau) * tau
    return x, c.reshape((3, x.size - 1) + q.shape[1:])


def _blends_method(t: np.ndarray, q: np.ndarray, qdd_max: Any = None,
                   robot: Any = None) -> Trajectory:
    """The registered "parabolic_blends": ``qdd_max`` defaults to the robot's limits."""
    if qdd_max is None:
        from ..robot.scara import as_robot
        limits = as_robot(robot).acceleration_limits
        if q.shape[1:] != limits.shape:
            raise ValueError(f"`qdd_max` must be given for a path of shape {q.shape}: the "
                             f"default, the robot's acceleration limits, is for 4 joints")
        qdd_max = limits
    return parabolic_blends(t, q, qdd_max)


methods.register(methods.Method(
    name="parabolic_blends",
    label="linear + parabolic blends",
    build=_blends_method,
    color="C6",
    conditions=(
        methods.Condition("qdd_max", "per_joint", None, "acceleration",
                          "blend acceleration |q̈| per joint (default: the robot's "
                          "acceleration limits)"),
    ),
    uses_robot=True,
    interpolates=False,
    summary="straight lines between the points joined by blends of constant acceleration "
            "(Craig); starts and ends at rest, passes near the via points, not through (C¹)",
))
