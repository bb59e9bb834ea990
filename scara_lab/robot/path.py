"""Cartesian path points to a joint-space path (section 3 of the paper).

The user places points ``(x, y, z, φ)`` with a time each (with the mouse, or
in a CSV file read by :func:`read_path_csv`); inverse kinematics turns them
into joint positions.  One elbow branch is kept for the whole path, and the
revolute joints are unwrapped so that consecutive values never jump by 2π (a
jump would make the spline swing the arm a whole turn).

CSV layout (one header row, then one row per point)::

    t,x,y,z,phi[,vx,vy,vz,vphi]

in s, m, m, m, rad (and m/s, rad/s).  The optional velocity columns give the
tool's velocity at the first and the last point, the end conditions of the
virtual-point method; they must be empty or zero on the other rows.  Numbers
are plain decimal ASCII (``1.5``, ``-2e-3``); Python's ``float`` also takes
``1_5`` or other scripts' digits, which a path file never means.
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass

import numpy as np

from .._validate import as_finite_array, as_times
from .scara import Elbow, Scara, UnreachableError

__all__ = ["PathPoints", "joint_path", "example_path", "read_path_csv"]


@dataclass(frozen=True)
class PathPoints:
    """Timed Cartesian path points.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Strictly increasing times in s.
    poses : ndarray, shape (n, 4)
        ``(x, y, z, φ)`` per point, in m, m, m, rad.
    """

    t: np.ndarray
    poses: np.ndarray

    def __post_init__(self) -> None:
        t = as_times("t", self.t)
        p = as_finite_array("poses", self.poses, ndim=2)
        if p.shape != (t.size, 4):
            raise ValueError(
                f"`poses` must have shape (len(t), 4) = ({t.size}, 4) with columns x, y, z, φ, "
                f"got {p.shape}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "poses", p)


def joint_path(
    t: np.ndarray, poses: np.ndarray, robot: Scara | None = None, elbow: Elbow = "right"
) -> np.ndarray:
    """Joint positions of timed Cartesian path points, on one elbow branch.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the points (checked: strictly increasing).
    poses : array_like, shape (n, 4)
        ``(x, y, z, φ)`` per point.
    robot : Scara, optional
        Defaults to ``Scara()``.
    elbow : {"right", "left"}
        The branch kept for every point.

    Returns
    -------
    q : ndarray, shape (n, 4)
        θ1, θ2, θ4 unwrapped along the path (no jump larger than π).

    Raises
    ------
    UnreachableError
        Naming the first point that is out of reach, or whose unwrapped
        angle leaves the joint limits.
    """
    robot = Scara() if robot is None else robot
    pts = PathPoints(t, poses)
    q = robot.ik(pts.poses, elbow=elbow, check_limits=False)
    # Unwrap θ1 and θ4 (θ2 never wraps on one branch): consecutive values
    # then differ by less than π, the short way round.
    for j in (0, 3):
        q[:, j] = np.unwrap(q[:, j])
        # Shift the whole path by whole turns if that brings it inside the limits.
        lo, hi = robot.joint_limits[j]
        mid = 0.5 * (q[:, j].min() + q[:, j].max())
        k = np.round((0.5 * (lo + hi) - mid) / (2 * np.pi))
        q[:, j] += 2 * np.pi * k
    try:
        robot.check_joint_limits(q, what="point")
    except UnreachableError as exc:
        raise UnreachableError(f"{exc} (elbow={elbow!r}, after unwrapping along the path)",
                               point=exc.point) from None
    return q


def example_path() -> PathPoints:
    """The course's built-in example: a pick-and-place arc over the table.

    Six points in 3 s: down to pick, lift, sweep across the workspace while
    turning the tool, and down to place.
    """
    t = np.array([0.0, 0.6, 1.2, 1.8, 2.4, 3.0])
    poses = np.array(
        [
            [0.45, -0.20, 0.02, 0.0],
            [0.42, -0.05, 0.12, 0.3],
            [0.35, 0.12, 0.16, 0.7],
            [0.22, 0.30, 0.15, 1.1],
            [0.05, 0.42, 0.10, 1.4],
            [-0.10, 0.45, 0.03, 1.6],
        ]
    )
    return PathPoints(t, poses)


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
            if not _is_number(text):
                raise ValueError(f"{path}, line {line}: {name} = {text!r} is not a number "
                                 f"(plain decimal digits, e.g. 0.35 or -2e-3)")
            value = float(text)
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


#: A plain decimal number: what a path file means by one (``float`` takes more).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
                     r"|[+-]?(?:nan|inf|infinity)", re.IGNORECASE | re.ASCII)


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None
