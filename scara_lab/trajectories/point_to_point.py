"""The trapezoidal point-to-point move the robot shipped with (section 1).

Each joint accelerates at a constant rate, cruises, and decelerates at the
same rate; all joints start and finish together.  The result is a
:class:`~.trajectory.Trajectory` of degree 2 (piecewise quadratic) that
samples and exports like the splines.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .._validate import as_finite_array, as_path_values, as_per_joint, as_times
from ..robot.scara import Scara
from . import methods
from .trajectory import Trajectory

__all__ = ["trapezoidal", "minimum_time", "trapezoidal_path"]


def minimum_time(distance: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> np.ndarray:
    r"""Shortest duration of a rest-to-rest move of ``distance`` under the limits.

    ``T = D/v + v/a`` when the cruise speed is reached (``D ≥ v²/a``),
    else the triangular ``T = 2 sqrt(D/a)``.
    """
    d = np.abs(distance)
    trapezoid = d >= vmax**2 / amax
    return np.where(trapezoid, d / vmax + vmax / amax, 2.0 * np.sqrt(d / amax))


def trapezoidal(
    q0: Any,
    qf: Any,
    vmax: Any = None,
    amax: Any = None,
    duration: float | None = None,
) -> Trajectory:
    r"""A synchronised trapezoidal move from ``q0`` to ``qf``.

    Parameters
    ----------
    q0, qf : float or array_like, shape (joints,)
        Start and end positions.
    vmax, amax : float or array_like, shape (joints,), optional
        Speed and acceleration limits (positive), a scalar or one per joint.
    duration : float, optional
        The move's duration.  Without it, the duration is the minimum that
        respects ``vmax`` and ``amax`` for the slowest joint.

    Returns
    -------
    Trajectory
        Piecewise quadratic (degree 2), starting at t = 0.

    Raises
    ------
    ValueError
        Missing limits, non-positive limits or a duration too short for them.

    Notes
    -----
    With a common duration ``T``, every joint that has ``amax`` accelerates at
    its ``amax`` and cruises at the speed that covers its distance in ``T``,
    ``v = (a T - sqrt(a² T² - 4 a D))/2``; it is below ``vmax`` whenever ``T``
    is at least that joint's minimum time, so no joint breaks a limit.  For
    a short move (``D < v²/a``) the profile is triangular.  Given only a
    duration, each joint accelerates for a third of it (cruise speed
    ``1.5 D/T``).  A null move (``q0 == qf``) with no duration takes no time.

    Examples
    --------
    >>> from scara_lab import trapezoidal
    >>> m = trapezoidal(0.0, 1.0, vmax=1.0, amax=2.0)
    >>> m.duration                        # 1/1 + 1/2
    1.5
    """
    q0 = as_finite_array("q0", q0, ndim=(0, 1))
    qf = as_finite_array("qf", qf, ndim=(0, 1))
    if q0.shape != qf.shape:
        raise ValueError(f"`q0` and `qf` must have the same shape, got {q0.shape} and {qf.shape}")
    shape = q0.shape
    dist = qf - q0
    d = np.abs(dist)
    limits = {}
    for name, value in (("vmax", vmax), ("amax", amax)):
        if value is not None:
            v = as_per_joint(name, value, shape)
            if np.any(v <= 0):
                j = int(np.argmax(np.atleast_1d(v) <= 0))
                raise ValueError(f"`{name}` must be positive, but `{name}[{j}]` is "
                                 f"{np.atleast_1d(v)[j]}")
            limits[name] = v
    vm, am = limits.get("vmax"), limits.get("amax")

    if duration is None:
        if vm is None or am is None:
            raise ValueError("give `duration`, or both `vmax` and `amax` to find the shortest move")
        T = float(np.max(minimum_time(d, vm, am), initial=0.0))
    else:
        T = float(as_finite_array("duration", duration, ndim=0))
        if T < 0 or (T == 0 and np.any(d > 0)):
            raise ValueError(f"`duration` must be positive for a move, got {T:g}")
        if am is not None:
            t_min = float(np.max(minimum_time(d, vm if vm is not None else np.inf, am), initial=0))
            if T < t_min * (1 - 1e-12):
                raise ValueError(f"`duration` = {T:g} s is too short for the limits: "
                                 f"valid duration ≥ {t_min:.6g} s")

    if T == 0:
        c = np.zeros((3, 1) + shape)
        c[2] = q0
        return Trajectory(c, np.array([0.0, 0.0]), "trapezoidal",
                                            _params(q0, qf, vm, am, T))

    # Per joint: acceleration a, acceleration time ta (≤ T/2), cruise speed v.
    if am is not None:
        a = np.broadcast_to(am, shape).astype(float)
        disc = a * a * T * T - 4.0 * a * d
        # disc = 0 is the triangular profile of the joint that sets T; rounding
        # leaves it at ±1e-16 (aT)², whose square root would open a cruise phase
        # of ~1e-8 T.  Snap it: ta = T/2 with a = 4D/T² lands exactly on qf.
        tri = disc <= 1e-12 * (a * T) ** 2
        v = np.where(tri, 2.0 * d / T, 0.5 * (a * T - np.sqrt(np.maximum(disc, 0.0))))
        a = np.where(tri, 4.0 * d / (T * T), a)
        ta = np.where(d > 0, np.where(tri, 0.5 * T, v / np.where(a > 0, a, 1.0)), 0.0)
    else:
        ta = np.full(shape, T / 3.0)
        v = 1.5 * d / T
        a = np.where(d > 0, v / ta, 0.0)
        if vm is not None and np.any(v > vm * (1 + 1e-12)):
            j = int(np.argmax(np.atleast_1d(v / vm)))
            need = 1.5 * np.atleast_1d(d)[j] / np.atleast_1d(vm)[j]
            raise ValueError(f"`duration` = {T:g} s needs {np.atleast_1d(v)[j]:.4g} on joint {j}, "
                             f"beyond `vmax`; valid duration ≥ {need:.6g} s (or give `amax`)")
    sign = np.sign(dist)

    # Common breakpoints: every joint's phase changes, merged.
    cuts = np.concatenate([[0.0, T], np.atleast_1d(ta), T - np.atleast_1d(ta)])
    x = np.unique(np.clip(cuts, 0.0, T))
    x = x[np.concatenate([[True], np.diff(x) > 1e-12 * T])]
    x[-1] = T
    start = x[:-1][:, None] if shape else x[:-1]
    mid = 0.5 * (x[:-1] + x[1:])
    mid = mid[:, None] if shape else mid
    acc = np.where(mid < ta, a, np.where(mid > T - ta, -a, 0.0)) * sign
    pos, vel = _trapezoid_state(start, T, ta, v, sign, q0)
    c = np.empty((3, x.size - 1) + shape)
    c[0], c[1], c[2] = 0.5 * acc, vel, pos
    return Trajectory(c, x, "trapezoidal", _params(q0, qf, vm, am, T))


def _trapezoid_state(t, T, ta, v, sign, q0):
    """Position and velocity of the synchronised trapezoid at times ``t``."""
    a = np.divide(v, ta, out=np.zeros_like(v, dtype=float), where=ta > 0)
    t_dec = T - t
    pos_acc = 0.5 * a * t * t
    pos_cru = 0.5 * a * ta * ta + v * (t - ta)
    pos_dec = v * (T - ta) - 0.5 * a * t_dec * t_dec
    pos = np.where(t < ta, pos_acc, np.where(t > T - ta, pos_dec, pos_cru))
    vel = np.where(t < ta, a * t, np.where(t > T - ta, a * t_dec, v))
    return q0 + sign * pos, sign * vel


def _params(q0, qf, vm, am, T) -> dict[str, Any]:
    return {
        "q0": np.atleast_1d(q0).tolist(),
        "qf": np.atleast_1d(qf).tolist(),
        "vmax": None if vm is None else np.atleast_1d(vm).tolist(),
        "amax": None if am is None else np.atleast_1d(am).tolist(),
        "duration": T,
    }


def trapezoidal_path(t: Any, q: Any, robot: Scara | None = None) -> Trajectory:
    r"""Point-to-point moves that stop at every path point (the robot's own motion, section 1).

    Each move is a synchronised trapezoid of the :func:`~scara_lab.trapezoidal`
    kind with its duration imposed: every joint accelerates for the first
    third, cruises and decelerates for the last third, so that all joints
    switch together.  A move lasts the time between its two points when that
    respects the robot's limits, and else the shortest time that does (the
    later points are then reached later).

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the points, n ≥ 2.
    q : array_like, shape (n, 4)
        Joint positions at the points.
    robot : Scara, optional
        Whose velocity and acceleration limits bound each move (default
        ``Scara()``).

    Returns
    -------
    Trajectory
        Method ``"trapezoidal"``; its parameters hold each move's
        ``durations``, the ``arrival_times`` at the points and the ``delays``
        against the requested times.

    Notes
    -----
    With the third-each profile a move of distance ``D`` in ``T`` cruises at
    ``1.5 D/T`` and accelerates at ``4.5 D/T²``, so it respects ``vmax`` and
    ``amax`` when ``T ≥ max(1.5 D/vmax, sqrt(4.5 D/amax))`` for every joint.

    Examples
    --------
    >>> from scara_lab import trapezoidal_path
    >>> traj = trapezoidal_path([0.0, 1.0], [[0, 0, 0, 0], [0.5, 0, 0, 0]])
    >>> traj.duration, float(traj(0.5, 1)[0])        # cruise at 1.5 D / T
    (1.0, 0.75)
    """
    robot = Scara() if robot is None else robot
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"`q` must have 4 joint columns, got shape {q.shape}")
    vmax, amax = robot.velocity_limits, robot.acceleration_limits
    coefficients, breaks = [], [np.array([t[0]])]
    start = t[0]
    durations, arrivals = [], [float(t[0])]
    for i in range(t.size - 1):
        d = np.abs(q[i + 1] - q[i])
        shortest = float(np.max(np.maximum(1.5 * d / vmax, np.sqrt(4.5 * d / amax))))
        duration = max(float(t[i + 1] - t[i]), shortest * (1 + 1e-12))
        move = trapezoidal(q[i], q[i + 1], vmax=vmax, duration=duration)
        coefficients.append(move.c)
        breaks.append(start + move.x[1:])
        durations.append(duration)
        start = start + duration
        arrivals.append(float(start))
    x = np.concatenate(breaks)
    c = np.concatenate(coefficients, axis=1)
    params = {"profile": "thirds", "durations": durations, "arrival_times": arrivals,
              "delays": (np.array(arrivals) - t).tolist()}
    return Trajectory(c, x, "trapezoidal", params)


methods.register(methods.Method(
    name="trapezoidal",
    label="trapezoidal moves",
    build=trapezoidal_path,
    color="C2",
    uses_robot=True,
    parameter_quantities={"durations": "duration", "arrival_times": "time",
                          "delays": "duration", "duration": "duration"},
    summary="synchronised trapezoidal moves that stop at every point, the motion the robot "
            "shipped with (section 1)",
))
