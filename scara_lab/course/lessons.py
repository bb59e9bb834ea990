r"""Small numeric helpers for the course's notebooks (00–03, 05).

Each function makes one step of a lecture computable and testable, so that
the notebooks stay thin: the arm's drawing points and a law-of-cosines
inverse kinematics (notebook 01), a sequence of point-to-point moves that
stops at every path point and the fastest uniform time scaling (notebook 02),
the spline's equations written out as dense matrices (notebook 03), and
where moving a path point in time first breaks a limit (notebook 05).

The matrices here are assembled *independently* of
:mod:`scara_lab.trajectories.natural` and :mod:`scara_lab.trajectories.virtual_points`
(condition by condition, as a textbook writes them), so that a notebook can
solve them densely and compare with the banded solver and with scipy.

Like the rest of the core, this module never imports matplotlib.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from scipy.interpolate import PPoly

from .._validate import (as_choice, as_finite_array, as_index, as_instance, as_int,
                         as_path_values, as_per_joint, as_scalar, as_times)
from ..robot.path import PathPoints
from ..trajectories.point_to_point import trapezoidal
from ..robot.scara import Elbow, Scara, as_robot
from ..trajectories import Trajectory
from ..trajectories.timing import LimitViolation, peak_values, time_scaled
from .compare import ComparisonModel

__all__ = [
    "arm_points",
    "law_of_cosines_ik",
    "arc_path",
    "point_to_point_sequence",
    "path_timing",
    "stops",
    "fastest_scaling",
    "natural_system",
    "continuity_system",
    "condition_count",
    "LimitOnset",
    "limit_onset",
]


# ====================================================================== notebook 01
def arm_points(robot: Scara, q: Any) -> np.ndarray:
    """The xy positions of the base, the elbow and the tool, for drawing the arm.

    Parameters
    ----------
    robot : Scara
        Supplies the link lengths ``l1`` and ``l2``.
    q : array_like, shape (..., 4) or (..., 2)
        Joint vectors; only θ1 and θ2 matter.

    Returns
    -------
    points : ndarray, shape (..., 3, 2)
        ``[base, elbow, tool]``, each ``(x, y)`` in m; the tool point is the
        ``(x, y)`` of :meth:`Scara.fk`.

    Examples
    --------
    >>> from scara_lab import Scara
    >>> from scara_lab.course.lessons import arm_points
    >>> arm_points(Scara(l1=0.3, l2=0.2), [0.0, 0.0, 0.0, 0.0]).tolist()
    [[0.0, 0.0], [0.3, 0.0], [0.5, 0.0]]
    """
    as_instance("robot", robot, Scara, "a scara_lab.Scara")
    q = as_finite_array("q", q)
    if q.shape[-1:] not in ((4,), (2,)):
        raise ValueError(f"`q` must end in 4 joint values (θ1, θ2, d3, θ4) or in (θ1, θ2), "
                         f"got shape {q.shape}")
    t1, t12 = q[..., 0], q[..., 0] + q[..., 1]
    elbow = np.stack([robot.l1 * np.cos(t1), robot.l1 * np.sin(t1)], axis=-1)
    tool = elbow + np.stack([robot.l2 * np.cos(t12), robot.l2 * np.sin(t12)], axis=-1)
    return np.stack([np.zeros_like(elbow), elbow, tool], axis=-2)


def law_of_cosines_ik(
    x: Any, y: Any, l1: float, l2: float, elbow: Elbow = "right"
) -> tuple[np.ndarray, np.ndarray]:
    r"""Shoulder and elbow angles of a planar two-link arm, from two triangles.

    The textbook derivation, step by step, written independently of
    :meth:`Scara.ik` (which uses ``atan2`` on the elbow's offset instead).

    Parameters
    ----------
    x, y : float or array_like
        Target of the tool in the xy plane, in m.
    l1, l2 : float
        Link lengths, in m.
    elbow : {"right", "left"}
        ``"right"``: θ2 ≥ 0, ``"left"``: θ2 ≤ 0 (as in :meth:`Scara.ik`).

    Returns
    -------
    theta1, theta2 : ndarray
        In rad; θ1 in (-π, π] is not wrapped further.

    Raises
    ------
    ValueError
        If a target lies outside the annulus ``|l1 - l2| ≤ r ≤ l1 + l2``.

    Notes
    -----
    In the triangle base–elbow–tool the sides are ``l1``, ``l2`` and
    ``r = sqrt(x² + y²)``, and the angle at the elbow is ``π - θ2``.  The law
    of cosines ``r² = l1² + l2² - 2 l1 l2 cos(π - θ2)`` gives::

        cos θ2 = (r² - l1² - l2²) / (2 l1 l2)

    The same law for the angle ψ at the base, between link 1 and the line to
    the tool, gives ``cos ψ = (r² + l1² - l2²) / (2 l1 r)``; link 1 lies ψ
    clockwise of that line for the right elbow and counter-clockwise for the
    left one, so ``θ1 = atan2(y, x) ∓ ψ``.
    """
    as_choice("elbow", elbow, ("right", "left"))
    x = as_finite_array("x", x)
    y = as_finite_array("y", y)
    l1 = as_scalar("l1", l1, positive=True, unit="m")
    l2 = as_scalar("l2", l2, positive=True, unit="m")
    x, y = np.broadcast_arrays(x, y)
    r = np.hypot(x, y)
    lo, hi = abs(l1 - l2), l1 + l2
    bad = (r < lo * (1 - 1e-12)) | (r > hi * (1 + 1e-12)) | (r == 0)
    if bad.any():
        i = np.argwhere(np.atleast_1d(bad))[0]
        ri = float(np.atleast_1d(r)[tuple(i)])
        where = f"point {int(i[0])}" if x.ndim else "the point"
        raise ValueError(f"{where} lies at r = {ri:.4g} m from the base, outside the annulus "
                         f"{lo:.4g} m ≤ r ≤ {hi:.4g} m that links of {l1:g} m and {l2:g} m "
                         f"reach")
    cos_t2 = np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1.0, 1.0)
    cos_psi = np.clip((r * r + l1 * l1 - l2 * l2) / (2 * l1 * r), -1.0, 1.0)
    sign = 1.0 if elbow == "right" else -1.0
    theta2 = sign * np.arccos(cos_t2)
    theta1 = np.arctan2(y, x) - sign * np.arccos(cos_psi)
    return theta1, theta2


# ====================================================================== notebook 02
def arc_path(
    n_points: int,
    radius: float = 0.45,
    angles: tuple[float, float] = (-0.4, 1.6),
    z: float = 0.1,
    duration: float = 3.0,
) -> PathPoints:
    """Evenly spaced, evenly timed points on a horizontal circular arc about the base.

    A stand-in for a densely taught path (a seam to weld, an edge to follow):
    the tool keeps its height and its angle while the arm sweeps.

    Parameters
    ----------
    n_points : int
        Number of path points, at least 2.
    radius : float
        Distance from the base in m.
    angles : (start, stop)
        Polar angles of the first and last point, in rad.
    z : float
        Height of the tool, in m.
    duration : float
        Time of the last point (the first is at 0), in s.
    """
    n_points = as_int("n_points", n_points, minimum=2, what="an integer ≥ 2", whole_floats=True)
    ang = as_finite_array("angles", angles, ndim=1)
    if ang.shape != (2,):
        raise ValueError(f"`angles` must be two polar angles (start, stop), got shape {ang.shape}")
    a0, a1 = float(ang[0]), float(ang[1])
    radius = as_scalar("radius", radius, positive=True, unit="m")
    duration = as_scalar("duration", duration, positive=True, unit="s")
    s = np.linspace(0.0, 1.0, int(n_points))
    a = a0 + (a1 - a0) * s
    poses = np.stack([radius * np.cos(a), radius * np.sin(a), np.full_like(a, z),
                      np.zeros_like(a)], axis=-1)
    return PathPoints(duration * s, poses)


def point_to_point_sequence(q: Any, vmax: Any, amax: Any) -> Trajectory:
    """Visit path points one move at a time, stopping at each (the robot as shipped).

    The paper's section 1: the robot came with trapezoidal point-to-point
    moves only, one command per move.  Each leg here is the shortest
    synchronised trapezoid (:func:`scara_lab.trapezoidal`) from one point to
    the next; the legs are joined end to end.

    Parameters
    ----------
    q : array_like, shape (n, joints) or (n,)
        Joint positions of the n ≥ 2 path points.
    vmax, amax : float or array_like, shape (joints,)
        Speed and acceleration limits.

    Returns
    -------
    Trajectory
        ``method == "point-to-point"``; ``parameters["arrival_times"]`` holds
        the n times at which the points are reached (the first is 0).  The
        velocity is zero at every one of them.
    """
    q = as_finite_array("q", q, ndim=(1, 2))
    if q.shape[0] < 2:
        raise ValueError(f"`q` needs at least 2 path points (rows), got shape {q.shape}")
    xs, cs, arrivals = [np.zeros(1)], [], [0.0]
    for k in range(q.shape[0] - 1):
        leg = trapezoidal(q[k], q[k + 1], vmax=vmax, amax=amax)
        if leg.duration > 0:              # a repeated point costs no time and no segment
            xs.append(arrivals[-1] + leg.x[1:])
            cs.append(leg.c)
        arrivals.append(arrivals[-1] + leg.duration)
    if not cs:                           # every point the same: stand still at q[0]
        return trapezoidal(q[0], q[-1], vmax=vmax, amax=amax)
    traj = Trajectory.from_coefficients(np.concatenate(cs, axis=1), np.concatenate(xs),
                                        "point-to-point")
    traj.parameters = {"arrival_times": arrivals,
                       "vmax": np.atleast_1d(vmax).tolist(), "amax": np.atleast_1d(amax).tolist()}
    return traj


def path_timing(q: Any, vmax: Any, amax: Any) -> np.ndarray:
    r"""Times for the path points of one continuous move: accelerate once, cruise, brake once.

    A simple time allocation for path motion, the counterpart of
    :func:`point_to_point_sequence`: instead of a trapezoid per leg, one
    trapezoidal speed profile runs along the whole polyline through the
    points, and each point gets the time at which that profile reaches it.

    Parameters
    ----------
    q : array_like, shape (n, joints) or (n,)
        Joint positions of the n ≥ 2 path points.
    vmax, amax : float or array_like, shape (joints,)
        Speed and acceleration limits.

    Returns
    -------
    t : ndarray, shape (n,)
        Strictly increasing times, ``t[0] = 0`` (repeated points are not allowed).

    Notes
    -----
    The length of leg k is measured as the time it needs at full speed,
    ``ℓ_k = max_j |Δq_kj| / vmax_j``; along ``s = Σ ℓ`` the profile has speed
    1 and acceleration ``a = min_j amax_j / vmax_j``, so that a joint moving
    at its full share neither exceeds its speed nor its acceleration limit.
    With ``v = min(1, sqrt(S a))`` (``S`` the total length; ``v < 1`` is the
    triangular case), ``t_a = v/a`` and ``s_a = v²/(2a)``, a point at ``s`` is
    reached at ``sqrt(2 s/a)`` while accelerating, at ``t_a + (s - s_a)/v``
    while cruising and at ``T - sqrt(2 (S - s)/a)`` while braking, with
    ``T = S/v + v/a``.  For one joint, these are exactly the times at which
    its minimum-time :func:`scara_lab.trapezoidal` move from the first to the
    last point passes the points (likewise for points on a straight line in
    joint space whose leading joint has the smallest ``amax_j/vmax_j``);
    otherwise the allocation is a heuristic: check the spline with
    :func:`scara_lab.check_limits` or :func:`fastest_scaling`.
    """
    q = as_finite_array("q", q, ndim=(1, 2))
    if q.shape[0] < 2:
        raise ValueError(f"`q` needs at least 2 path points (rows), got shape {q.shape}")
    q2 = q.reshape(q.shape[0], -1)
    joints = (q2.shape[1],)
    vm = as_per_joint("vmax", vmax, joints, positive=True)
    am = as_per_joint("amax", amax, joints, positive=True)
    legs = np.max(np.abs(np.diff(q2, axis=0)) / vm, axis=1)
    if np.any(legs == 0):
        k = int(np.argmax(legs == 0))
        raise ValueError(f"path points {k} and {k + 1} of `q` are the same; a continuous move "
                         f"passes each point once, so remove the repeated one")
    s = np.concatenate([[0.0], np.cumsum(legs)])
    S = s[-1]
    a = float(np.min(am / vm))
    v = min(1.0, float(np.sqrt(S * a)))
    ta, sa, T = v / a, v * v / (2 * a), S / v + v / a
    t = np.where(s <= sa, np.sqrt(2 * s / a),
                 np.where(s <= S - sa, ta + (s - sa) / v,
                          T - np.sqrt(np.maximum(2 * (S - s) / a, 0.0))))
    t[0], t[-1] = 0.0, T
    return t


def stops(traj: Trajectory, t: Any, atol: float = 1e-9) -> np.ndarray:
    """Indices of the times at which every joint stands still.

    Parameters
    ----------
    traj : Trajectory
        Any piecewise polynomial of this package.
    t : array_like, shape (m,)
        Times to look at (usually the path points' times).
    atol : float
        Speeds up to ``atol`` count as standing still.

    Returns
    -------
    ndarray of int
        The indices ``i`` with ``|q̇_j(t_i)| ≤ atol`` for every joint ``j``.
    """
    if not isinstance(traj, PPoly):
        raise ValueError(f"`traj` must be a trajectory (a scipy PPoly), got {type(traj).__name__}")
    t = as_finite_array("t", t, ndim=1)
    qd = np.asarray(traj(t, 1)).reshape(t.size, -1)
    return np.flatnonzero(np.all(np.abs(qd) <= atol, axis=1))


def fastest_scaling(
    traj: Trajectory, robot: Scara | None = None, *, vmax: Any = None, amax: Any = None
) -> Trajectory:
    """The same path, uniformly sped up or slowed down until a limit is just reached.

    :func:`scara_lab.scale_to_limits` only ever slows a trajectory down; for
    comparing how long different methods need, this helper also speeds it
    up, to the scale ``s = max_j(v_peak/v_max, sqrt(a_peak/a_max))`` at which
    the tightest velocity or acceleration limit is met exactly (velocities
    scale by ``1/s``, accelerations by ``1/s²``).

    Parameters
    ----------
    traj : Trajectory
        The trajectory to rescale.
    robot : Scara, optional
        Supplies the limits of a 4-joint trajectory; defaults to ``Scara()``.
    vmax, amax : float or array_like, shape (joints,), optional
        Limits to use instead of the robot's (both or neither), for
        trajectories with other than 4 joints.

    Raises
    ------
    ValueError
        If only one of ``vmax``, ``amax`` is given, if a limit is not
        positive, or if the trajectory does not move (no scale makes it
        reach a limit).
    """
    joints = tuple(traj.c.shape[2:])
    if (vmax is None) != (amax is None):
        raise ValueError("give both `vmax` and `amax`, or neither to use the robot's limits")
    if vmax is None:
        robot = as_robot(robot)
        vmax, amax = robot.velocity_limits, robot.acceleration_limits
    vm = as_per_joint("vmax", vmax, joints, positive=True)
    am = as_per_joint("amax", amax, joints, positive=True)
    peaks = peak_values(traj)
    s = max(float(np.max(peaks["velocity"].reshape(joints) / vm)),
            float(np.sqrt(np.max(peaks["acceleration"].reshape(joints) / am))))
    if not s > 0:
        raise ValueError("`traj` does not move, so no time scaling brings it to a limit")
    return time_scaled(traj, s)


# ====================================================================== notebook 03
def _end_velocity_rows(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocities at both ends of one segment as linear forms in ``(M_k, M_{k+1})``.

    Integrating the linear acceleration of eq. (2) twice and fixing the end
    positions ``q_k``, ``q_{k+1}`` gives (eq. (3) at ``t_k`` and ``t_{k+1}``)::

        P'(t_k)     = (q_{k+1} - q_k)/Δ - Δ (2 M_k +   M_{k+1})/6
        P'(t_{k+1}) = (q_{k+1} - q_k)/Δ + Δ (  M_k + 2 M_{k+1})/6

    Returned: the coefficients of ``(M_k, M_{k+1})`` in each, without the
    slope term.
    """
    return np.array([-2.0, -1.0]) * dt / 6.0, np.array([1.0, 2.0]) * dt / 6.0


def natural_system(t: Any, q: Any) -> tuple[np.ndarray, np.ndarray]:
    r"""The natural spline's linear system for its interior accelerations, as dense arrays.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 3.
    q : array_like, shape (n,) or (n, joints)
        Positions at the path points.

    Returns
    -------
    A : ndarray, shape (n - 2, n - 2)
        The matrix (tridiagonal, the same for every joint).
    b : ndarray, shape (n - 2,) or (n - 2, joints)
        The right-hand side; ``solve(A, b)`` gives ``M_2 … M_{n-1}``, the
        accelerations at the interior path points (``M_1 = M_n = 0``).

    Notes
    -----
    Assembled condition by condition: at each interior knot ``t_k`` the
    velocity at the end of segment ``k-1`` must equal the velocity at the
    start of segment ``k``; with the end velocities of each segment written
    in terms of its end accelerations (see the paper's eqs. (2)–(3)), six
    times that condition reads::

        Δ_{k-1} M_{k-1} + 2 (Δ_{k-1} + Δ_k) M_k + Δ_k M_{k+1}
            = 6 [(q_{k+1} - q_k)/Δ_k - (q_k - q_{k-1})/Δ_{k-1}]

    Unknowns are first all n accelerations; the natural end conditions
    ``M_1 = M_n = 0`` then drop the first and last columns.
    """
    t = as_times("t", t, min_points=3)
    q = as_path_values("q", q, t.size)
    n = t.size
    dt = np.diff(t)
    slope = np.diff(q, axis=0) / dt.reshape((-1,) + (1,) * (q.ndim - 1))
    A_full = np.zeros((n - 2, n))
    b = np.zeros((n - 2,) + q.shape[1:])
    for row, k in enumerate(range(1, n - 1)):            # interior knots t_2 … t_{n-1}
        _, end_of_left = _end_velocity_rows(dt[k - 1])    # segment k-1, at its end t_k
        start_of_right, _ = _end_velocity_rows(dt[k])     # segment k, at its start t_k
        # 6 [P'_{k-1}(t_k) - P'_k(t_k)] = 0, slopes moved to the right-hand side.
        A_full[row, k - 1:k + 1] += 6.0 * end_of_left
        A_full[row, k:k + 2] -= 6.0 * start_of_right
        b[row] = 6.0 * (slope[k] - slope[k - 1])
    return A_full[:, 1:-1].copy(), b


def _derivative_row(n_unknowns: int, degree: int, segment: int, tau: float,
                    order: int) -> np.ndarray:
    """Row picking derivative ``order`` of one segment's polynomial at local time ``tau``.

    Unknowns are ordered segment by segment, each highest power first
    (``c[0, k] τ^degree + … + c[degree, k]``), as in :class:`scipy.interpolate.PPoly`.
    """
    row = np.zeros(n_unknowns)
    for i, power in enumerate(range(degree, -1, -1)):
        if power >= order:
            factor = float(np.prod(np.arange(power, power - order, -1))) if order else 1.0
            row[segment * (degree + 1) + i] = factor * tau ** (power - order)
    return row


def continuity_system(
    t: Any,
    q: Any,
    degree: int = 3,
    ends: Literal["natural", "clamped", "both"] | None = None,
    v0: float = 0.0,
    vf: float = 0.0,
    a0: float = 0.0,
    af: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    r"""Every condition on a piecewise polynomial through the path points, as one dense system.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times, n ≥ 2.
    q : array_like, shape (n,)
        Positions of one joint.
    degree : int
        Degree of each segment's polynomial (1 … 7).
    ends : {None, "natural", "clamped", "both"}
        ``None``: only interpolation and continuity (an under-determined
        system whose null space has :func:`condition_count` ``["free"]``
        dimensions).  For cubics, ``"natural"`` adds zero accelerations at
        both ends and ``"clamped"`` adds the end velocities ``v0``, ``vf``;
        either makes the system square.  ``"both"`` adds the end velocities
        *and* accelerations (``v0``, ``a0``, ``vf``, ``af``), the conditions
        section 2 lists: 4n - 2 rows for 4n - 4 unknowns, an over-determined
        system with no solution for general data.
    v0, vf : float
        End velocities for ``ends="clamped"`` or ``"both"``.
    a0, af : float
        End accelerations for ``ends="both"``.

    Returns
    -------
    A : ndarray, shape (conditions, (degree + 1)(n - 1))
    b : ndarray, shape (conditions,)
    labels : list of str
        What each row imposes, e.g. ``"P_1(t_1) = q_1"`` or
        ``"P_1'(t_2) = P_2'(t_2)"`` (1-based, the paper's indices).

    Notes
    -----
    Unknowns: the coefficients of the n - 1 segments, each in local time
    ``τ = t - t_k`` and highest power first, so that a solution reshaped to
    ``(n - 1, degree + 1)`` and transposed is the ``c`` of a
    :class:`~scipy.interpolate.PPoly`.  Conditions: each segment meets the
    path point at both its ends, and derivatives 1 … degree - 1 are
    continuous at every interior point (the most a spline of this degree
    can have without being one polynomial).
    """
    degree = as_int("degree", degree, minimum=1, maximum=7, what="an integer from 1 to 7",
                    whole_floats=True)
    as_choice("ends", ends, (None, "natural", "clamped", "both"))
    if ends is not None and degree != 3:
        raise ValueError(f"`ends={ends!r}` is defined for cubics only (degree=3), "
                         f"got degree={degree}")
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    if q.ndim != 1:
        raise ValueError(f"`q` must be the positions of one joint, shape ({t.size},), "
                         f"got {q.shape}")
    n = t.size
    dt = np.diff(t)
    N = (degree + 1) * (n - 1)
    rows: list[np.ndarray] = []
    rhs: list[float] = []
    labels: list[str] = []
    for k in range(n - 1):                       # segment k joins points k and k+1 (0-based)
        rows.append(_derivative_row(N, degree, k, 0.0, 0))
        rhs.append(q[k])
        labels.append(f"P_{k + 1}(t_{k + 1}) = q_{k + 1}")
        rows.append(_derivative_row(N, degree, k, dt[k], 0))
        rhs.append(q[k + 1])
        labels.append(f"P_{k + 1}(t_{k + 2}) = q_{k + 2}")
    for k in range(1, n - 1):                    # interior point k joins segments k-1 and k
        for order in range(1, degree):
            rows.append(_derivative_row(N, degree, k - 1, dt[k - 1], order)
                        - _derivative_row(N, degree, k, 0.0, order))
            rhs.append(0.0)
            mark = "'" * order if order < 4 else f"^({order})"
            labels.append(f"P_{k}{mark}(t_{k + 1}) = P_{k + 1}{mark}(t_{k + 1})")
    imposed = {"natural": [(2, 0.0, 0.0)], "clamped": [(1, v0, vf)],
               "both": [(1, v0, vf), (2, a0, af)], None: []}[ends]
    for order, first, last in imposed:
        first = as_scalar("a0" if order == 2 else "v0", first)
        last = as_scalar("af" if order == 2 else "vf", last)
        mark = "''" if order == 2 else "'"
        rows.append(_derivative_row(N, degree, 0, 0.0, order))
        rhs.append(first)
        labels.append(f"P_1{mark}(t_1) = {first:g}")
        rows.append(_derivative_row(N, degree, n - 2, dt[-1], order))
        rhs.append(last)
        labels.append(f"P_{n - 1}{mark}(t_{n}) = {last:g}")
    return np.array(rows), np.array(rhs), labels


def condition_count(n: int, degree: int = 3, virtual_points: int = 0) -> dict[str, int]:
    r"""Count unknowns and conditions of a spline through n path points.

    Parameters
    ----------
    n : int
        Number of path points, ≥ 2.
    degree : int
        Degree of each segment's polynomial, ≥ 1.
    virtual_points : int
        Extra knots of free position (the paper's section 2 uses 2).

    Returns
    -------
    dict
        ``segments``, ``unknowns`` (``(degree + 1) × segments``),
        ``positions`` (each path point met, each virtual knot continuous),
        ``continuity`` (derivatives 1 … degree - 1 continuous at every
        interior knot) and ``free``: the unknowns no condition fixes, left for
        end conditions.

    Notes
    -----
    For cubics without virtual points ``free = 2``: enough for two end
    conditions (natural: both end accelerations; clamped: both end
    velocities), never for four.  Each virtual point adds a segment (4
    unknowns) but only 3 conditions (position, velocity and acceleration
    continuity), so two of them bring ``free`` to 4 (start and end velocity
    *and* acceleration), and the system has the paper's 4n + 4 equations.
    """
    n, degree, v = (as_int(name, value, minimum=low, what=f"an integer ≥ {low}",
                           whole_floats=True)
                    for name, value, low in (("n", n, 2), ("degree", degree, 1),
                                             ("virtual_points", virtual_points, 0)))
    segments = n - 1 + v
    unknowns = (degree + 1) * segments
    positions = 2 * (n - 1) + v          # 2n - 2 segment ends at path points, 1 per virtual knot
    continuity = (degree - 1) * (n - 2 + v)
    return {"segments": segments, "unknowns": unknowns, "positions": positions,
            "continuity": continuity, "free": unknowns - positions - continuity}


# ====================================================================== notebook 05
@dataclass(frozen=True)
class LimitOnset:
    """Where moving one path point in time first makes a method break a limit.

    Attributes
    ----------
    method : str
        The registered method.
    time : float
        The first time of the moved point at which the method breaks a limit
        (within ``tol``); NaN when it breaks none in the range searched.
    violations : tuple of LimitViolation
        What it breaks there (just past ``time``).
    """

    method: str
    time: float
    violations: tuple[LimitViolation, ...]


def limit_onset(model: ComparisonModel, index: int, stop: float, *, steps: int = 120,
                tol: float = 1e-6) -> dict[str, LimitOnset]:
    """Move path point ``index`` from its time towards ``stop``: where each method first breaks a limit.

    The comparison model's methods are recomputed (all four joints, the
    model's end conditions and virtual points) with point ``index`` at
    ``steps`` times between its own and ``stop``, ``stop`` excluded; for each
    method the first time with a violation (:func:`scara_lab.check_limits`,
    exact) is then narrowed down by bisection to ``tol``.  The model is put
    back as it was.

    Parameters
    ----------
    model : ComparisonModel
        The comparison (notebook 05's app's model).
    index : int
        The path point to move.
    stop : float
        Where to stop, in s (excluded: usually the neighbour's time).
    steps : int
        Grid of the first search.
    tol : float
        Width of the final bracket, in s.

    Returns
    -------
    dict
        ``{method: LimitOnset}`` in the model's order of methods.

    Raises
    ------
    ValueError
        A bad index, a ``stop`` that makes the times cross a neighbour, or a
        bad ``steps`` or ``tol``.
    """
    as_instance("model", model, ComparisonModel, "a scara_lab.course.compare.ComparisonModel")
    index = as_index("`index`", index, model.n_points)
    stop = as_scalar("stop", stop, unit="s")
    steps = as_int("steps", steps, minimum=2, what="an integer ≥ 2")
    tol = as_scalar("tol", tol, positive=True, unit="s")
    start = float(model.t[index])
    t = model.t
    neighbours = t[index - 1] if index > 0 else -np.inf, t[index + 1] if index + 1 < t.size else np.inf
    if not neighbours[0] < stop < neighbours[1] and stop not in neighbours:
        raise ValueError(f"`stop` = {stop:g} s must lie between the neighbours of point {index} "
                         f"({neighbours[0]:g} s and {neighbours[1]:g} s), or be one of them")

    def broken(value: float) -> dict[str, tuple[LimitViolation, ...]]:
        readouts = model.set_time(index, value).readouts
        return {name: tuple(r.violations) for name, r in readouts.items()}

    try:
        at_start = broken(start)
        grid = start + (stop - start) * np.arange(1, steps) / steps
        found: dict[str, tuple[float, float]] = {}
        previous = start
        for value in grid:
            for name, v in broken(value).items():
                if name not in found and v and not at_start[name]:
                    found[name] = (previous, value)
            previous = value
        out = {}
        for name in at_start:
            if at_start[name]:
                out[name] = LimitOnset(name, start, at_start[name])
                continue
            if name not in found:
                out[name] = LimitOnset(name, float("nan"), ())
                continue
            good, bad = found[name]
            while abs(bad - good) > tol:
                middle = 0.5 * (good + bad)
                if broken(middle)[name]:
                    bad = middle
                else:
                    good = middle
            out[name] = LimitOnset(name, float(bad), broken(bad)[name])
        return out
    finally:
        model.set_time(index, start)
