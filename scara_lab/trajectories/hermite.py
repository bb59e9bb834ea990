r"""Cubic Hermite segments: position **and velocity** imposed at every path point.

Section 3 of the paper lets the user give, at each path point, "tempo,
orientação, velocidade e/ou aceleração em cada ponto do caminho, conforme a
técnica de interpolação escolhida" (time, orientation, velocity and/or
acceleration at each path point, depending on the interpolation technique
chosen); section 2 calls the cubic techniques that take them well known and
does not present them (Sciavicco & Siciliano 1996, the interpolation chapter).
This module is the first of them.

One cubic per segment
---------------------
With the positions ``q_k`` and velocities ``q̇_k`` at both ends of segment
``k`` (``h = t_{k+1} - t_k``, local time ``τ = t - t_k``), the cubic
``P(τ) = a τ³ + b τ² + c τ + d`` has four conditions and four unknowns::

    P(0) = q_k      →  d = q_k
    P'(0) = q̇_k     →  c = q̇_k
    P(h) = q_{k+1}  →  a h³ + b h² = q_{k+1} - q_k - q̇_k h
    P'(h) = q̇_{k+1} →  3 a h² + 2 b h = q̇_{k+1} - q̇_k

and with the mean slope ``s = (q_{k+1} - q_k)/h`` the last two give::

    b = (3 s - 2 q̇_k - q̇_{k+1}) / h
    a = (q̇_k + q̇_{k+1} - 2 s) / h²

(:func:`cubic_hermite_coefficients`).  Neighbouring segments share the
position and the velocity at their common point, so the trajectory is C¹;
its acceleration jumps at the points (unlike the C² splines of section 2,
which spend their freedom on acceleration continuity instead of on the
velocities).

Computed velocities
-------------------
Where the user gives no velocity, the textbook rule computes one from the
positions alone (Sciavicco & Siciliano; Biagiotti & Melchiorri,
*Trajectory Planning for Automatic Machines and Robots*, 2008, section 4.4):
with the segment slopes ``v_k = (q_k - q_{k-1}) / (t_k - t_{k-1})``, an
interior point gets::

    q̇_k = 0                    where v_k and v_{k+1} differ in sign, or either is zero
    q̇_k = (v_k + v_{k+1}) / 2  otherwise

and the ends get the imposed ``v0``, ``vf`` (:func:`heuristic_velocities`).
The zero keeps the trajectory from overshooting a point where the path turns
back; scipy's ``PchipInterpolator`` follows the same idea with a harmonic
mean instead of the arithmetic one.

Registered methods: ``"hermite"`` (velocities imposed at every point; a
point left free, NaN, gets the heuristic velocity, rest at the two ends)
and ``"heuristic"`` (every velocity computed, ``v0``/``vf`` at the ends).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_path_values, as_per_joint, as_shaped_like, as_times
from . import methods
from .trajectory import Trajectory

__all__ = ["hermite_spline", "heuristic_velocities", "cubic_hermite_coefficients"]


def cubic_hermite_coefficients(q0: Any, qd0: Any, q1: Any, qd1: Any, h: Any) -> np.ndarray:
    r"""The four coefficients of one cubic segment from ``(q, q̇)`` at both ends.

    Parameters
    ----------
    q0, qd0 : float or array_like
        Position and velocity at the segment's start.
    q1, qd1 : float or array_like
        Position and velocity at its end.
    h : float or array_like
        Its duration, > 0 (broadcast against the others).

    Returns
    -------
    ndarray, shape (4, ...)
        ``(a, b, c, d)`` of ``P(τ) = a τ³ + b τ² + c τ + d`` in local time
        ``τ = t - t_start``, highest power first (a PPoly's ``c`` layout)::

            a = (q̇0 + q̇1 - 2 s) / h²,   b = (3 s - 2 q̇0 - q̇1) / h,
            c = q̇0,                     d = q0,          s = (q1 - q0) / h

    Examples
    --------
    >>> import numpy as np
    >>> from scara_lab.trajectories.hermite import cubic_hermite_coefficients
    >>> cubic_hermite_coefficients(0.0, 0.0, 1.0, 0.0, 1.0).tolist()   # rest to rest: 3τ² - 2τ³
    [-2.0, 3.0, 0.0, 0.0]
    """
    q0, qd0, q1, qd1, h = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                                for v in (q0, qd0, q1, qd1, h)))
    shape = q0.shape
    out = np.empty((4, q0.size))
    _hermite_into(out, *(v.reshape(-1) for v in (q0, qd0, q1, qd1, h)))
    return out.reshape((4,) + shape)


def _hermite_into(out: np.ndarray, q0: np.ndarray, qd0: np.ndarray, q1: np.ndarray,
                  qd1: np.ndarray, h: np.ndarray) -> None:
    """Fill ``out`` (4, ...) with the Hermite coefficients, with no large temporaries."""
    a, b, c, d = out
    np.subtract(q1, q0, out=d)
    d /= h                                             # d as scratch: s = (q1 - q0) / h
    np.add(qd0, qd1, out=a)
    a -= d
    a -= d                                             # q̇0 + q̇1 - 2 s
    np.multiply(d, 3.0, out=b)
    b -= qd0
    b -= qd0
    b -= qd1                                           # 3 s - 2 q̇0 - q̇1
    b /= h
    a /= h
    a /= h
    c[...] = qd0
    d[...] = q0


def heuristic_velocities(t: Any, q: Any, v0: Any = 0.0, vf: Any = 0.0) -> np.ndarray:
    r"""Velocities at the path points by the textbook rule (mean of the neighbouring slopes).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Positions at the path points.
    v0, vf : float or array_like, shape (joints,)
        The velocities imposed at the first and the last point.

    Returns
    -------
    ndarray, the shape of ``q``
        ``q̇_k``: with the slopes ``v_k = (q_k - q_{k-1}) / (t_k - t_{k-1})``,
        0 at an interior point where ``v_k`` and ``v_{k+1}`` differ in sign
        or either is zero, else ``(v_k + v_{k+1}) / 2``; ``v0`` and ``vf`` at
        the ends.

    Examples
    --------
    >>> from scara_lab import heuristic_velocities
    >>> heuristic_velocities([0, 1, 2, 3], [0.0, 1.0, 3.0, 2.0]).tolist()
    [0.0, 1.5, 0.0, 0.0]
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    joints = q.shape[1:]
    v0 = as_per_joint("v0", v0, joints)
    vf = as_per_joint("vf", vf, joints)
    return _heuristic(t, q, v0, vf)


def _heuristic(t: np.ndarray, q: np.ndarray, v0: Any, vf: Any) -> np.ndarray:
    """The rule on checked arrays (shared with the free entries of :func:`hermite_spline`)."""
    slope = np.diff(q, axis=0)
    slope /= np.diff(t).reshape((-1,) + (1,) * (q.ndim - 1))
    before, after = slope[:-1], slope[1:]
    out = np.empty_like(q)
    np.add(before, after, out=out[1:-1])
    out[1:-1] *= 0.5
    # Compare signs, not the product: two tiny slopes would underflow to a "zero" product.
    turn = (np.sign(before) != np.sign(after)) | (before == 0)
    out[1:-1][turn] = 0.0
    out[0], out[-1] = v0, vf
    return out


def _filled(t: np.ndarray, q: np.ndarray, given: np.ndarray) -> np.ndarray:
    """``given`` with each NaN replaced by the heuristic value (rest, 0, at the two ends)."""
    free = np.isnan(given)
    if not free.any():
        return given
    return np.where(free, _heuristic(t, q, 0.0, 0.0), given)


def hermite_spline(t: Any, q: Any, qd: Any) -> Trajectory:
    r"""Cubic Hermite segments through the path points with the given velocities (C¹).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.
    qd : array_like, the shape of ``q``
        Joint velocities at the path points.  NaN marks a velocity left
        free: it is computed by :func:`heuristic_velocities` (0 at the first
        and last point: rest).

    Returns
    -------
    Trajectory
        A cubic PPoly with breakpoints ``t``, method ``"hermite"``, through
        every ``(t_k, q_k)`` with velocity ``q̇_k``; the acceleration jumps
        at the interior points.

    Raises
    ------
    ValueError
        Bad times, positions or velocities (naming the argument and the index).

    Notes
    -----
    Each segment is :func:`cubic_hermite_coefficients` (module docstring).
    Equal to ``scipy.interpolate.CubicHermiteSpline(t, q, qd)``.

    Examples
    --------
    >>> from scara_lab import hermite_spline
    >>> s = hermite_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], [0.0, 0.5, 0.0])
    >>> float(s(1.0)), float(s(1.0, 1))
    (1.0, 0.5)
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    qd = as_shaped_like("qd", qd, q.shape, "q", allow_nan=True)
    return _build(t, q, _filled(t, q, qd), "hermite")


def _build(t: np.ndarray, q: np.ndarray, qd: np.ndarray, method: str) -> Trajectory:
    h = np.diff(t).reshape((-1,) + (1,) * (q.ndim - 1))
    c = np.empty((4, t.size - 1) + q.shape[1:])
    _hermite_into(c, q[:-1], qd[:-1], q[1:], qd[1:], h)
    return Trajectory(c, t, method)


def _hermite_method(t: np.ndarray, q: np.ndarray, qd: Any = None) -> Trajectory:
    """The registered "hermite": no ``qd`` at all means every velocity computed."""
    if qd is None:
        qd = np.full_like(q, np.nan)
    return hermite_spline(t, q, methods.get("hermite").condition("qd").check(qd, t.size,
                                                                            q.shape[1:]))


def _heuristic_method(t: np.ndarray, q: np.ndarray, v0: Any = 0.0, vf: Any = 0.0) -> Trajectory:
    """The registered "heuristic": the Hermite cubic through the heuristic velocities."""
    qd = heuristic_velocities(t, q, v0, vf)
    traj = _build(t, q, qd, "heuristic")
    traj.parameters.update(v0=np.asarray(qd[0]).tolist(), vf=np.asarray(qd[-1]).tolist())
    return traj


methods.register(methods.Method(
    name="hermite",
    label="Hermite cubics (imposed q̇)",
    build=_hermite_method,
    color="C3",
    conditions=(
        methods.Condition("qd", "per_point", None, "velocity",
                          "joint velocity at every path point (NaN: computed by the heuristic "
                          "rule, rest at the two ends)"),
    ),
    summary="one cubic per segment with position and velocity imposed at every point (C¹; "
            "free velocities by the heuristic rule)",
))

methods.register(methods.Method(
    name="heuristic",
    label="Hermite cubics (heuristic q̇)",
    build=_heuristic_method,
    color="C4",
    conditions=(
        methods.Condition("v0", "end", 0.0, "velocity", "start velocity"),
        methods.Condition("vf", "end", 0.0, "velocity", "end velocity"),
    ),
    summary="Hermite cubics through velocities computed from the positions: mean of the "
            "neighbouring slopes, 0 where the path turns back (C¹)",
))
