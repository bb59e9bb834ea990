"""Cartesian path points to a joint-space path (section 3 of the paper).

The user places points ``(x, y, z, φ)`` with a time each (with the mouse, or
in a CSV file read by :func:`read_path_csv`); inverse kinematics turns them
into joint positions.  One elbow branch is kept for the whole path, and the
revolute joints are unwrapped so that consecutive values never jump by 2π (a
jump would make the spline swing the arm a whole turn).

Section 3 also lets the user give "tempo, orientação, velocidade e/ou
aceleração em cada ponto do caminho" (time, orientation, velocity and/or
acceleration at each path point), depending on the interpolation chosen.
:class:`PathPoints` carries the tool's velocity and acceleration per point
(NaN where free), and :func:`joint_conditions` turns them into joint rates
with the robot's Jacobian, ``q̇ = J⁻¹ ẋ`` and ``q̈ = J⁻¹ (ẍ − J̇ q̇)``.

CSV layout (one header row, then one row per point)::

    t,x,y,z,phi[,vx,vy,vz,vphi][,ax,ay,az,aphi]

in s, m, m, m, rad (and m/s, rad/s; m/s², rad/s²).  The optional velocity
and acceleration columns give the tool's velocity and acceleration at any
point; a row leaves them all four empty (free: the method computes them, or
uses its default) or gives all four.  Which points a method honours is the
method's business: the virtual-point spline takes the first and the last
row (its end conditions), the Hermite cubics and the quintics every row
(see ``python -m scara_lab plan --help``).  Numbers are plain decimal ASCII
(``1.5``, ``-2e-3``); Python's ``float`` also takes ``1_5`` or other
scripts' digits, which a path file never means.
"""

from __future__ import annotations

import csv
import math
import os
import re
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._validate import (as_finite_array, as_int, as_path_values, as_scalar, as_shaped_like,
                         as_times)
from .scara import Elbow, Scara, UnreachableError, as_robot

__all__ = ["PathPoints", "joint_path", "example_path", "random_path", "read_path_csv",
           "joint_conditions"]


@dataclass(frozen=True)
class PathPoints:
    """Timed Cartesian path points, with the tool's velocity and acceleration where given.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Strictly increasing times in s.
    poses : ndarray, shape (n, 4)
        ``(x, y, z, φ)`` per point, in m, m, m, rad.
    velocities : ndarray, shape (n, 4), or None
        The tool's velocity ``(ẋ, ẏ, ż, φ̇)`` per point in m/s and rad/s; a
        row of NaN leaves that point's velocity free.  None: free everywhere.
    accelerations : ndarray, shape (n, 4), or None
        The tool's acceleration ``(ẍ, ÿ, z̈, φ̈)`` in m/s² and rad/s², the same way.

    Raises
    ------
    ValueError
        Bad shapes or values; a row that gives only some of the four
        components (joint rates need the whole tool velocity).
    """

    t: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None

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
        for name in ("velocities", "accelerations"):
            value = getattr(self, name)
            if value is None:
                continue
            v = as_shaped_like(name, value, (t.size, 4), "poses", allow_nan=True)
            free = np.isnan(v)
            partial = free.any(axis=1) & ~free.all(axis=1)
            if partial.any():
                i = int(np.argmax(partial))
                raise ValueError(f"`{name}[{i}]` = {v[i].tolist()} gives some of the four "
                                 f"components but not all: give all four (x, y, z, φ) or none "
                                 f"(NaN: free)")
            object.__setattr__(self, name, v)

    def given(self, name: str) -> np.ndarray:
        """Boolean mask, shape (n,): the points whose ``"velocities"`` or ``"accelerations"`` are given."""
        value = getattr(self, name)
        return np.zeros(self.t.size, bool) if value is None else ~np.isnan(value[:, 0])


def joint_conditions(points: PathPoints, q: Any, robot: Scara | None = None,
                     where: Callable[[int], str] | None = None
                     ) -> tuple[np.ndarray | None, np.ndarray | None]:
    r"""The tool velocities and accelerations of the path points as joint rates.

    Parameters
    ----------
    points : PathPoints
        With ``velocities`` and/or ``accelerations`` (NaN rows: free).
    q : array_like, shape (n, 4)
        The joint positions of the points (:func:`joint_path`).
    robot : Scara, optional
        Whose Jacobian converts (default ``Scara()``).
    where : callable, optional
        ``where(i)`` names point ``i`` in messages (default ``"point i"``;
        the command line gives the file and line).

    Returns
    -------
    qd, qdd : ndarray, shape (n, 4), or None
        ``q̇ = J⁻¹ ẋ`` and ``q̈ = J⁻¹ (ẍ − J̇ q̇)`` at the points that give
        them, NaN rows where free; None when the points carry none.

    Raises
    ------
    ValueError
        Naming the point (``where(i)``) when it is at or near a singular
        configuration (arm stretched or folded) and a planar tool velocity
        or acceleration is asked there.

    Notes
    -----
    ``q̈`` needs the joint velocity at the point: the given one, or, where
    the velocity is free, the one the methods give a free point, the
    heuristic rule of :func:`scara_lab.heuristic_velocities` (0 at the first
    and last point).
    """
    robot = as_robot(robot)
    if not isinstance(points, PathPoints):
        raise ValueError(f"`points` must be a scara_lab.PathPoints, got {type(points).__name__}")
    q = as_path_values("q", q, points.t.size)
    if q.shape[1:] != (4,):
        raise ValueError(f"`q` must have 4 joint columns, got shape {q.shape}")
    where = (lambda i: f"point {i}") if where is None else where
    qd = qdd = None
    if points.velocities is not None:
        qd = np.full_like(q, np.nan)
        for i in np.flatnonzero(points.given("velocities")):
            qd[i] = robot.joint_velocity(q[i], points.velocities[i], what=where(int(i)))
    if points.accelerations is not None:
        from ..trajectories.hermite import heuristic_velocities   # the methods' rule
        moving = heuristic_velocities(points.t, q)
        if qd is not None:
            moving = np.where(np.isnan(qd), moving, qd)
        qdd = np.full_like(q, np.nan)
        for i in np.flatnonzero(points.given("accelerations")):
            qdd[i] = robot.joint_acceleration(q[i], moving[i], points.accelerations[i],
                                              what=where(int(i)))
    return qd, qdd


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
    # The annulus the elbow's limit allows (θ2 is never shifted by whole turns below),
    # named as Scara.ik names it; the other limits are checked after unwrapping.
    robot.check_reach(pts.poses, elbow)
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


def random_path(n: int, seed: int = 0, robot: Scara | None = None, spacing: float = 1.0,
                elbow: Elbow = "right") -> tuple[np.ndarray, np.ndarray]:
    """A reproducible random path of ``n`` reachable points, in joint space.

    Points lie at 0.25-0.55 m from the base within ±1.2 rad of the x axis,
    inside the quill's stroke, with tool angles within ±1.5 rad, ``spacing``
    seconds apart; draws that leave the joint limits are drawn again.  For
    tests, benchmarks and exercises that need paths other than the example.

    Returns
    -------
    t : ndarray, shape (n,)
    q : ndarray, shape (n, 4)
        :func:`joint_path` of the points on the ``elbow`` branch.
    """
    n = as_int("n", n, minimum=2)
    spacing = as_scalar("spacing", spacing, positive=True, unit="s")
    robot = as_robot(robot)
    rng = np.random.default_rng(as_int("seed", seed, minimum=0))
    while True:
        r, a = rng.uniform(0.25, 0.55, n), rng.uniform(-1.2, 1.2, n)
        poses = np.c_[r * np.cos(a), r * np.sin(a), rng.uniform(0.02, 0.18, n),
                      rng.uniform(-1.5, 1.5, n)]
        t = spacing * np.arange(n, dtype=float)
        try:
            return t, joint_path(t, poses, robot, elbow)
        except UnreachableError:
            continue


_POSE_COLUMNS = ("t", "x", "y", "z", "phi")
_VELOCITY_COLUMNS = ("vx", "vy", "vz", "vphi")
_ACCELERATION_COLUMNS = ("ax", "ay", "az", "aphi")
_OPTIONAL = {"velocity": _VELOCITY_COLUMNS, "acceleration": _ACCELERATION_COLUMNS}


def read_path_csv(path: str | os.PathLike) -> tuple[PathPoints, np.ndarray | None]:
    """Timed Cartesian path points from a CSV file, with per-point velocities and accelerations.

    Parameters
    ----------
    path : path-like
        A CSV file with the header ``t,x,y,z,phi`` (any order, any case),
        optionally ``vx,vy,vz,vphi`` and ``ax,ay,az,aphi`` (all four of a
        group or none); one row per point, at least two.  On any row the
        four velocity (acceleration) cells are all empty, the point's
        velocity (acceleration) left free, or all four given.

    Returns
    -------
    points : PathPoints
        Times (s), poses ``(x, y, z, φ)`` (m, m, m, rad) and, when the file
        has those columns, ``velocities`` (m/s, rad/s) and ``accelerations``
        (m/s², rad/s²) with NaN rows where free.
    end_velocities : ndarray, shape (2, 4), or None
        The tool's velocity at the first and the last point, empty cells as
        0 (the virtual-point method's end conditions), when the file has
        velocity columns.

    Raises
    ------
    ValueError
        Naming the file and line: a missing or unknown column, a value that
        is not a finite number, a row that gives some of a group's four
        values but not all, fewer than two points, times that do not
        increase.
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
    known = _POSE_COLUMNS + _VELOCITY_COLUMNS + _ACCELERATION_COLUMNS
    for name in names:
        if name not in known:
            hint = " (is the header row missing?)" if _is_number(name) else ""
            raise ValueError(f"{path}, line {line0}: unknown column {name!r}{hint}; the columns "
                             f"are {','.join(_POSE_COLUMNS)} and optionally "
                             f"{','.join(_VELOCITY_COLUMNS)} and {','.join(_ACCELERATION_COLUMNS)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{path}, line {line0}: a column appears twice in {header}")
    missing = [n for n in _POSE_COLUMNS if n not in names]
    if missing:
        raise ValueError(f"{path}, line {line0}: missing column(s) {','.join(missing)}; the "
                         f"header must name {','.join(_POSE_COLUMNS)}")
    groups = {}
    for kind, columns in _OPTIONAL.items():
        present = [n in names for n in columns]
        if any(present) and not all(present):
            raise ValueError(f"{path}, line {line0}: give all four {kind} columns "
                             f"{','.join(columns)} or none")
        groups[kind] = all(present)
    data = rows[1:]
    if len(data) < 2:
        raise ValueError(f"{path}: {len(data)} point(s); a path needs at least two")
    values = np.full((len(data), len(known)), np.nan)
    for r, (line, row) in enumerate(data):
        if len(row) != len(names):
            raise ValueError(f"{path}, line {line}: {len(row)} values, but the header names "
                             f"{len(names)} columns")
        for name, cell in zip(names, row):
            text = cell.strip()
            if text == "" and name not in _POSE_COLUMNS:
                continue                                # free: NaN
            if not _is_number(text):
                raise ValueError(f"{path}, line {line}: {name} = {text!r} is not a number "
                                 f"(plain decimal digits, e.g. 0.35 or -2e-3)")
            value = float(text)
            if not math.isfinite(value):
                raise ValueError(f"{path}, line {line}: {name} = {text!r} is not a finite number")
            values[r, known.index(name)] = value
        for kind, columns in _OPTIONAL.items():
            cells = values[r, [known.index(n) for n in columns]]
            free = np.isnan(cells)
            if groups[kind] and free.any() and not free.all():
                empty = ",".join(n for n, f in zip(columns, free) if f)
                raise ValueError(f"{path}, line {line}: {empty} empty but not the other "
                                 f"{kind} columns; give all four of {','.join(columns)} or leave "
                                 f"all four empty (free)")
    t = values[:, 0]
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        i = int(bad[0]) + 1
        raise ValueError(f"{path}, line {data[i][0]}: t = {t[i]:g} s does not come after the "
                         f"previous point's t = {t[i - 1]:g} s; times must increase")
    vel = values[:, 5:9].copy() if groups["velocity"] else None
    acc = values[:, 9:13].copy() if groups["acceleration"] else None
    end_velocities = None if vel is None else np.nan_to_num(vel[[0, -1]], nan=0.0)
    return PathPoints(t, values[:, 1:5].copy(), vel, acc), end_velocities


#: A plain decimal number: what a path file means by one (``float`` takes more).
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
                     r"|[+-]?(?:nan|inf|infinity)", re.IGNORECASE | re.ASCII)


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None
