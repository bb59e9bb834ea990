r"""What a trajectory method gives and what it asks for (notebook 09).

Pure logic for comparing the registered methods on one path: the
continuity class of a trajectory (read from its coefficients at the
breakpoints), its exact peaks of velocity, acceleration and jerk, the
largest jump of the acceleration (where the jerk is an impulse), how far it
stays from the path points, and what the method needs from the user beyond
the points' times and positions (its conditions, from the registry).
:func:`method_summaries` puts it all in one row per method; the notebook
shows them as a table and asserts the few facts a student should see.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_path_values, as_scalar, as_times
from ..robot.scara import as_robot
from ..trajectories import Trajectory, methods
from ..trajectories.timing import check_limits, peak_values
from ..trajectories.trajectory import check_trajectory, evaluate_local, local_derivative

__all__ = ["continuity_class", "derivative_jumps", "peak_jerk", "MethodSummary",
           "method_summaries"]


def derivative_jumps(traj: PPoly, order: int) -> np.ndarray:
    """The jump of the ``order``-th derivative at every interior breakpoint.

    Returns
    -------
    ndarray, shape (segments - 1, ...)
        Value at the start of segment ``i + 1`` minus the value at the end of
        segment ``i``, from the coefficients (no sampling).
    """
    check_trajectory(traj)
    c = np.asarray(traj.c, dtype=float)
    d = local_derivative(c, order)
    h = np.diff(traj.x).reshape((-1,) + (1,) * (c.ndim - 2))
    end = evaluate_local(d[:, :-1], h[:-1])
    start = d[-1, 1:]
    return start - end


def continuity_class(traj: PPoly, rtol: float = 1e-8) -> int:
    """The largest ``k`` such that the trajectory is Cᵏ: derivatives 0 … k join at every breakpoint.

    Parameters
    ----------
    traj : PPoly
    rtol : float
        A jump counts when it exceeds ``rtol`` times the size of that
        derivative over the trajectory (rounding stays below it).

    Returns
    -------
    int
        -1 when even the positions jump; the degree when every derivative
        joins (one polynomial throughout).
    """
    check_trajectory(traj)
    rtol = as_scalar("rtol", rtol, positive=True)
    c = np.asarray(traj.c, dtype=float)
    degree = c.shape[0] - 1
    for k in range(degree + 1):
        jumps = derivative_jumps(traj, k)
        if jumps.size == 0:
            return degree
        d = local_derivative(c, k)
        scale = max(float(np.abs(d[-1]).max()),
                    float(np.abs(evaluate_local(d, np.diff(traj.x).reshape(
                        (-1,) + (1,) * (c.ndim - 2)))).max()), 1e-300)
        if np.abs(jumps).max() > rtol * scale:
            return k - 1
    return degree


def peak_jerk(traj: PPoly) -> np.ndarray:
    """The largest ``|d³q/dt³|`` per joint inside the segments (exact, from the coefficients).

    A trajectory whose acceleration jumps at a breakpoint has, there, an
    impulse of jerk that no finite number describes: see
    :func:`derivative_jumps` with ``order=2``.  Degree ≤ 2 gives zeros.
    """
    check_trajectory(traj)
    # The jerk is the rate of the acceleration: its exact peak is the "velocity" peak of q̈.
    return peak_values(traj.derivative(2))["velocity"]


@dataclass(frozen=True)
class MethodSummary:
    """One method on one path: what it gives, and what it needs.

    Attributes
    ----------
    name, label : str
        The method's registry name and label.
    trajectory : Trajectory
    continuity : int
        Its continuity class (:func:`continuity_class`): 1 for C¹, 2 for C².
    peak_velocity, peak_acceleration, peak_jerk : ndarray, shape (joints,)
        Exact peaks of ``|q̇|``, ``|q̈|`` and ``|d³q/dt³|`` (inside the segments).
    acceleration_jump : ndarray, shape (joints,)
        The largest jump of ``q̈`` at a breakpoint (0 for a C² trajectory).
    distance_from_points : float
        The largest ``|q(t_k) - q_k|`` over the path points and joints (0 for
        a method that interpolates).
    degree : int
        Polynomial degree of its segments.
    segments : int
    violations : int
        Number of limit violations (:func:`scara_lab.check_limits`).
    needs : tuple of str
        What it asks for beyond times and positions: one line per condition
        (its name and what it is), from the registry.
    """

    name: str
    label: str
    trajectory: Trajectory
    continuity: int
    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    peak_jerk: np.ndarray
    acceleration_jump: np.ndarray
    distance_from_points: float
    degree: int
    segments: int
    violations: int
    needs: tuple[str, ...]

    @property
    def continuity_name(self) -> str:
        """``"C²"`` and the like."""
        sup = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
        return "C" + str(self.continuity).translate(sup)


def method_summaries(t: Any, q: Any, names: Sequence[str] | None = None, robot: Any = None,
                     conditions: dict[str, dict[str, Any]] | None = None) -> list[MethodSummary]:
    """Every method of ``names`` on the path ``(t, q)``, summarised.

    Parameters
    ----------
    t : array_like, shape (n,)
    q : array_like, shape (n, 4)
    names : sequence of str, optional
        Registered methods (default: all, in registration order).
    robot : Scara, optional
        For the methods that use it and the limit check.
    conditions : dict, optional
        Per method name, the conditions to give it (default: none, each
        method's defaults).

    Returns
    -------
    list of MethodSummary
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    robot = as_robot(robot)
    names = methods.names() if names is None else tuple(methods.get(n).name for n in names)
    conditions = {} if conditions is None else dict(conditions)
    for key in conditions:
        if key not in names:
            raise ValueError(f"`conditions` names {key!r}, which is not among the summarised "
                             f"methods {', '.join(names)}")
    out = []
    for name in names:
        m = methods.get(name)
        traj = m(t, q, robot=robot, **conditions.get(name, {}))
        peaks = peak_values(traj)
        jumps = derivative_jumps(traj, 2)
        joints = traj.c.shape[2:]
        jump = (np.abs(jumps).max(axis=0) if jumps.shape[0] else np.zeros(joints))
        out.append(MethodSummary(
            name=name,
            label=m.label,
            trajectory=traj,
            continuity=continuity_class(traj),
            peak_velocity=peaks["velocity"],
            peak_acceleration=peaks["acceleration"],
            peak_jerk=peak_jerk(traj),
            acceleration_jump=jump,
            distance_from_points=float(np.abs(PPoly.__call__(traj, t) - q).max()),
            degree=traj.degree,
            segments=int(traj.c.shape[1]),
            violations=len(check_limits(traj, robot)) if joints == (4,) else 0,
            needs=tuple(f"{c.name}: {c.doc}" for c in m.conditions),
        ))
    return out
