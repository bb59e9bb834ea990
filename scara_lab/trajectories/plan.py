r"""Planning: timed Cartesian path points to a joint trajectory (sections 3 and 1).

The offline tool of section 3 takes the points the user placed (a time and a
pose ``(x, y, z, φ)`` each), turns them into joint positions by inverse
kinematics and interpolates them with the method chosen: the natural spline,
the virtual-point spline (section 2) or, for comparison with the motion the
robot shipped with (section 1), trapezoidal moves that stop at every point.

* :func:`read_path_csv` reads the points from a CSV file;
* :func:`trapezoidal_path` chains synchronised trapezoidal moves;
* :func:`plan_trajectory` picks the method;
* :func:`tool_to_joint_velocity` converts a tool velocity to joint rates.

CSV layout (one header row, then one row per point)::

    t,x,y,z,phi[,vx,vy,vz,vphi]

in s, m, m, m, rad (and m/s, rad/s).  The optional velocity columns give the
tool's velocity at the first and the last point, the end conditions of the
virtual-point method; they must be empty or zero on the other rows.
"""

from __future__ import annotations

import csv
import math
import os
from typing import Any

import numpy as np

from .._validate import as_finite_array, as_path_values, as_per_joint, as_times
from ..robot.path import PathPoints
from .point_to_point import trapezoidal
from ..robot.scara import Scara
from .splines import Trajectory, natural_spline, virtual_point_spline

__all__ = ["METHODS", "read_path_csv", "trapezoidal_path", "plan_trajectory",
           "tool_to_joint_velocity"]

METHODS = ("virtual", "natural", "trapezoidal")

_POSE_COLUMNS = ("t", "x", "y", "z", "phi")
_VELOCITY_COLUMNS = ("vx", "vy", "vz", "vphi")


def read_path_csv(path: str | os.PathLike) -> tuple[PathPoints, np.ndarray | None]:
    """Timed Cartesian path points from a CSV file.

    Parameters
    ----------
    path : path-like
        A CSV file with the header ``t,x,y,z,phi`` (any order, any case) and
        optionally ``vx,vy,vz,vphi``; one row per point, at least two.

    Returns
    -------
    points : PathPoints
        Times (s) and poses ``(x, y, z, φ)`` (m, m, m, rad).
    end_velocities : ndarray, shape (2, 4), or None
        The tool's velocity ``(ẋ, ẏ, ż, φ̇)`` at the first and the last
        point, when the file has velocity columns.

    Raises
    ------
    ValueError
        Naming the file and line: a missing or unknown column, a value that
        is not a finite number, fewer than two points, times that do not
        increase, or a velocity given on an interior point.
    OSError
        The file cannot be read.
    """
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file") from None
    rows = [(i + 1, row) for i, row in enumerate(rows) if any(cell.strip() for cell in row)]
    if not rows:
        raise ValueError(f"{path}: the file is empty; expected a header row "
                         f"'{','.join(_POSE_COLUMNS)}' and one row per point")
    line0, header = rows[0]
    names = [h.strip().lower() for h in header]
    known = _POSE_COLUMNS + _VELOCITY_COLUMNS
    for name in names:
        if name not in known:
            hint = " (is the header row missing?)" if _is_number(name) else ""
            raise ValueError(f"{path}, line {line0}: unknown column {name!r}{hint}; the columns "
                             f"are {','.join(_POSE_COLUMNS)} and optionally "
                             f"{','.join(_VELOCITY_COLUMNS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{path}, line {line0}: a column appears twice in {header}")
    missing = [n for n in _POSE_COLUMNS if n not in names]
    if missing:
        raise ValueError(f"{path}, line {line0}: missing column(s) {','.join(missing)}; the "
                         f"header must name {','.join(_POSE_COLUMNS)}")
    has_velocity = any(n in names for n in _VELOCITY_COLUMNS)
    if has_velocity and not all(n in names for n in _VELOCITY_COLUMNS):
        raise ValueError(f"{path}, line {line0}: give all four velocity columns "
                         f"{','.join(_VELOCITY_COLUMNS)} or none")
    data = rows[1:]
    if len(data) < 2:
        raise ValueError(f"{path}: {len(data)} point(s); a path needs at least two")
    values = np.zeros((len(data), len(known)))
    for r, (line, row) in enumerate(data):
        if len(row) != len(names):
            raise ValueError(f"{path}, line {line}: {len(row)} values, but the header names "
                             f"{len(names)} columns")
        for name, cell in zip(names, row):
            text = cell.strip()
            col = known.index(name)
            if text == "" and name in _VELOCITY_COLUMNS:
                continue
            try:
                value = float(text)
            except ValueError:
                raise ValueError(f"{path}, line {line}: {name} = {text!r} is not a number"
                                 ) from None
            if not math.isfinite(value):
                raise ValueError(f"{path}, line {line}: {name} = {text!r} is not a finite number")
            values[r, col] = value
    t = values[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}, line {data[i][0]}: t = {t[i]:g} s does not come after the "
                         f"previous point's t = {t[i - 1]:g} s; times must increase")
    end_velocities = None
    if has_velocity:
        vel = values[:, 5:]
        inner = np.flatnonzero(np.any(vel[1:-1] != 0, axis=1))
        if inner.size:
            line = data[int(inner[0]) + 1][0]
            raise ValueError(f"{path}, line {line}: a velocity on an interior point; the "
                             f"velocity columns give the end conditions only (first and last "
                             f"point) — leave them empty or 0 on the other rows")
        end_velocities = vel[[0, -1]].copy()
    return PathPoints(t, values[:, 1:5]), end_velocities


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def tool_to_joint_velocity(robot: Scara, q: Any, pose_rate: Any) -> np.ndarray:
    r"""Joint rates ``q̇`` that give the tool velocity ``ṗ = (ẋ, ẏ, ż, φ̇)`` at ``q``.

    Solves ``J(q) q̇ = ṗ`` with the SCARA's Jacobian (differentiating the
    kinematics of :mod:`scara_lab.robot.scara`)::

        ẋ = -(l1 s1 + l2 s12) θ̇1 - l2 s12 θ̇2
        ẏ =  (l1 c1 + l2 c12) θ̇1 + l2 c12 θ̇2
        ż = ḋ3,   φ̇ = θ̇1 + θ̇2 + θ̇4

    Raises
    ------
    ValueError
        At a singular configuration (arm stretched or folded, ``sin θ2 ≈ 0``),
        where no joint rate gives an arbitrary planar tool velocity.
    """
    q = as_finite_array("q", q, ndim=1)
    p = as_finite_array("pose_rate", pose_rate, ndim=1)
    if q.shape != (4,) or p.shape != (4,):
        raise ValueError(f"`q` and `pose_rate` must be 4 values each, got shapes {q.shape} and "
                         f"{p.shape}")
    t1, t2 = q[0], q[1]
    s1, c1 = math.sin(t1), math.cos(t1)
    s12, c12 = math.sin(t1 + t2), math.cos(t1 + t2)
    det = robot.l1 * robot.l2 * math.sin(t2)
    if abs(det) < 1e-9 * robot.l1 * robot.l2:
        raise ValueError(f"θ2 = {t2:.4g} rad is a singular configuration (sin θ2 ≈ 0): no joint "
                         f"rates give the tool velocity there")
    a11, a12 = -(robot.l1 * s1 + robot.l2 * s12), -robot.l2 * s12
    a21, a22 = robot.l1 * c1 + robot.l2 * c12, robot.l2 * c12
    # Cramer's rule on the planar 2 × 2 block (its determinant is l1 l2 sin θ2).
    w1 = (p[0] * a22 - a12 * p[1]) / det
    w2 = (a11 * p[1] - a21 * p[0]) / det
    return np.array([w1, w2, p[2], p[3] - w1 - w2])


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
    >>> from scara_lab.trajectories.plan import trapezoidal_path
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
    return Trajectory.from_coefficients(c, x, "trapezoidal", params)


def plan_trajectory(t: Any, q: Any, method: str = "virtual", robot: Scara | None = None, *,
                    v0: Any = None, vf: Any = None) -> Trajectory:
    """The joint trajectory through the path points by the chosen method.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the points.
    q : array_like, shape (n, 4)
        Joint positions at the points (e.g. from :func:`scara_lab.joint_path`).
    method : {"virtual", "natural", "trapezoidal"}
        The virtual-point spline (rest to rest unless ``v0``/``vf`` say
        otherwise, zero end accelerations), the natural spline (whose end
        velocities the data decide), or :func:`trapezoidal_path`.
    robot : Scara, optional
        Only used by the trapezoidal method (its limits).
    v0, vf : array_like, shape (4,), optional
        Joint velocities at the start and the end; only the virtual-point
        method can impose them.

    Raises
    ------
    ValueError
        An unknown method, or end velocities with a method that cannot
        impose them.
    """
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {', '.join(METHODS)}, got {method!r}")
    if method != "virtual":
        for name, value in (("v0", v0), ("vf", vf)):
            if value is not None and np.any(as_per_joint(name, value, (4,)) != 0):
                raise ValueError(f"`{name}`: only the virtual-point method imposes end "
                                 f"velocities; the {method} method "
                                 + ("stops at every point" if method == "trapezoidal"
                                    else "leaves them to the data"))
    if method == "natural":
        return natural_spline(t, q)
    if method == "trapezoidal":
        return trapezoidal_path(t, q, robot)
    return virtual_point_spline(t, q, v0=0.0 if v0 is None else v0, vf=0.0 if vf is None else vf)
