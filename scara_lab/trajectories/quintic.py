r"""Quintic segments: position, velocity **and acceleration** imposed at every path point.

The next step after the Hermite cubics (:mod:`.hermite`): section 3 of the
paper lets the user give "velocidade e/ou aceleração em cada ponto do
caminho" (velocity and/or acceleration at each path point).  Six conditions
per segment need six coefficients, a polynomial of degree five.

One quintic per segment
-----------------------
With ``(q, q̇, q̈)`` at both ends of a segment of duration ``h`` (local time
``τ = t - t_k``), ``P(τ) = Σ c_m τ^m`` has ``c_0 = q_k``, ``c_1 = q̇_k``,
``c_2 = q̈_k / 2`` from the start; what is left to reach the end is::

    D = q_{k+1} - q_k - q̇_k h - q̈_k h²/2        (position)
    V = q̇_{k+1} - q̇_k - q̈_k h                  (velocity)
    A = q̈_{k+1} - q̈_k                          (acceleration)

and the end conditions ``P(h), P'(h), P''(h)`` give the 3×3 system::

    c_3 h³ +   c_4 h⁴ +   c_5 h⁵ = D
    3 c_3 h² + 4 c_4 h³ + 5 c_5 h⁴ = V
    6 c_3 h + 12 c_4 h² + 20 c_5 h³ = A

whose solution is::

    c_3 = (10 D - 4 V h + A h²/2) / h³
    c_4 = (-15 D + 7 V h - A h²) / h⁴
    c_5 = (6 D - 3 V h + A h²/2) / h⁵

(:func:`quintic_hermite_coefficients`).  Neighbours share position,
velocity and acceleration at their common point: the trajectory is C²,
like the splines of section 2, but the jerk is free to jump at the points.

Free entries
------------
A velocity left free (NaN) is computed by the heuristic rule of
:func:`~scara_lab.heuristic_velocities` on the positions (0 at the ends:
rest); a free acceleration by the same rule on the velocities (the mean of
the neighbouring mean accelerations, 0 where the velocity turns back, 0 at
the ends).  Registered as ``"quintic"``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_path_values, as_shaped_like, as_times
from . import methods
from .hermite import _filled
from .trajectory import Trajectory

__all__ = ["quintic_spline", "quintic_hermite_coefficients"]


def quintic_hermite_coefficients(q0: Any, qd0: Any, qdd0: Any, q1: Any, qd1: Any, qdd1: Any,
                                 h: Any) -> np.ndarray:
    r"""The six coefficients of one quintic segment from ``(q, q̇, q̈)`` at both ends.

    Parameters
    ----------
    q0, qd0, qdd0 : float or array_like
        Position, velocity and acceleration at the segment's start.
    q1, qd1, qdd1 : float or array_like
        The same at its end.
    h : float or array_like
        Its duration, > 0.

    Returns
    -------
    ndarray, shape (6, ...)
        ``c_5 … c_0`` of ``P(τ) = Σ c_m τ^m``, highest power first (a PPoly's
        ``c`` layout); see the module docstring.

    Examples
    --------
    >>> from scara_lab.trajectories.quintic import quintic_hermite_coefficients
    >>> quintic_hermite_coefficients(0, 0, 0, 1, 0, 0, 1.0).tolist()   # 10τ³ - 15τ⁴ + 6τ⁵
    [6.0, -15.0, 10.0, 0.0, 0.0, 0.0]
    """
    q0, qd0, qdd0, q1, qd1, qdd1, h = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (q0, qd0, qdd0, q1, qd1, qdd1, h)))
    shape = q0.shape
    out = np.empty((6, q0.size))
    _quintic_into(out, *(v.reshape(-1) for v in (q0, qd0, qdd0, q1, qd1, qdd1, h)))
    return out.reshape((6,) + shape)


def _quintic_into(out: np.ndarray, q0: np.ndarray, qd0: np.ndarray, qdd0: np.ndarray,
                  q1: np.ndarray, qd1: np.ndarray, qdd1: np.ndarray, h: np.ndarray) -> None:
    """Fill ``out`` (6, ...) with the quintic coefficients, reusing its rows as scratch."""
    c5, c4, c3, c2, c1, c0 = out
    # c2 = q̈0/2 first; D, V, A in c0, c1, c3's places while they are needed.
    np.multiply(qdd0, 0.5, out=c2)
    D, V, A = c0, c1, c5
    np.multiply(c2, h, out=D)
    D += qd0
    D *= h
    np.subtract(q1, D, out=D)
    D -= q0                                            # q1 - q0 - q̇0 h - q̈0 h²/2
    np.multiply(qdd0, h, out=V)
    V += qd0
    np.subtract(qd1, V, out=V)                         # q̇1 - q̇0 - q̈0 h
    V *= h                                             # V h from here on
    np.subtract(qdd1, qdd0, out=A)
    A *= h
    A *= h                                             # A h² from here on
    # c3 h³ = 10 D - 4 V h + A h²/2; c4 h⁴ = -15 D + 7 V h - A h²; c5 h⁵ = 6 D - 3 V h + A h²/2.
    np.multiply(D, 10.0, out=c3)
    c3 -= 4.0 * V
    c3 += 0.5 * A
    np.multiply(D, -15.0, out=c4)
    c4 += 7.0 * V
    c4 -= A
    A *= 0.5
    A += 6.0 * D
    A -= 3.0 * V                                       # c5 h⁵, in c5's own place
    h2 = h * h
    h3 = h2 * h
    c3 /= h3
    c4 /= h3 * h
    c5 /= h3 * h2
    c1[...] = qd0
    c0[...] = q0


def quintic_spline(t: Any, q: Any, qd: Any, qdd: Any) -> Trajectory:
    r"""Quintic segments with position, velocity and acceleration imposed at every point (C²).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.
    qd, qdd : array_like, the shape of ``q``
        Joint velocities and accelerations at the path points.  NaN marks an
        entry left free: a velocity is computed by the heuristic rule
        (:func:`~scara_lab.heuristic_velocities`, 0 at the ends), an
        acceleration by the same rule on the velocities (0 at the ends).

    Returns
    -------
    Trajectory
        A PPoly of degree 5 with breakpoints ``t``, method ``"quintic"``.

    Raises
    ------
    ValueError
        Bad times, positions, velocities or accelerations (naming the
        argument and the index).

    Notes
    -----
    Each segment is :func:`quintic_hermite_coefficients`.  Equal to
    ``scipy.interpolate.BPoly.from_derivatives(t, [[q, q̇, q̈], …])``.

    Examples
    --------
    >>> from scara_lab import quintic_spline
    >>> s = quintic_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], [0.0, 0.5, 0.0], [0.0, -1.0, 0.0])
    >>> s.degree, float(s(1.0, 2))
    (5, -1.0)
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    qd = as_shaped_like("qd", qd, q.shape, "q", allow_nan=True)
    qdd = as_shaped_like("qdd", qdd, q.shape, "q", allow_nan=True)
    qd = _filled(t, q, qd)
    qdd = _filled(t, qd, qdd)
    h = np.diff(t).reshape((-1,) + (1,) * (q.ndim - 1))
    c = np.empty((6, t.size - 1) + q.shape[1:])
    _quintic_into(c, q[:-1], qd[:-1], qdd[:-1], q[1:], qd[1:], qdd[1:], h)
    return Trajectory(c, t, "quintic")


def _quintic_method(t: np.ndarray, q: np.ndarray, qd: Any = None, qdd: Any = None) -> Trajectory:
    """The registered "quintic": a condition not given is free at every point."""
    m = methods.get("quintic")
    joints = q.shape[1:]
    qd = np.full_like(q, np.nan) if qd is None else m.condition("qd").check(qd, t.size, joints)
    qdd = (np.full_like(q, np.nan) if qdd is None
           else m.condition("qdd").check(qdd, t.size, joints))
    return quintic_spline(t, q, qd, qdd)


methods.register(methods.Method(
    name="quintic",
    label="quintic segments (imposed q̇, q̈)",
    build=_quintic_method,
    color="C5",
    conditions=(
        methods.Condition("qd", "per_point", None, "velocity",
                          "joint velocity at every path point (NaN: heuristic rule, rest at "
                          "the ends)"),
        methods.Condition("qdd", "per_point", None, "acceleration",
                          "joint acceleration at every path point (NaN: the heuristic rule on "
                          "the velocities, 0 at the ends)"),
    ),
    summary="one quintic per segment with position, velocity and acceleration imposed at every "
            "point (C², the jerk jumps)",
))
