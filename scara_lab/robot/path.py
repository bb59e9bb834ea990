"""Cartesian path points to a joint-space path (section 3 of the paper).

The user places points ``(x, y, z, φ)`` with a time each; inverse kinematics
turns them into joint positions.  One elbow branch is kept for the whole
path, and the revolute joints are unwrapped so that consecutive values never
jump by 2π (a jump would make the spline swing the arm a whole turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_finite_array, as_times
from .scara import Elbow, Scara, UnreachableError

__all__ = ["PathPoints", "joint_path", "example_path"]


@dataclass(frozen=True)
class PathPoints:
    """Timed Cartesian path points.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Strictly increasing times in s.
    poses : ndarray, shape (n, 4)
        ``(x, y, z, φ)`` per point, in m, m, m, rad.
    velocities : ndarray, shape (2, 4) or None
        Optional imposed joint velocities at the start and the end.
    """

    t: np.ndarray
    poses: np.ndarray
    velocities: np.ndarray | None = None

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
        raise UnreachableError(f"{exc} (elbow={elbow!r}, after unwrapping along the path)") from None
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
