"""The model behind the teach-in (notebook 06, the paper's section 3, Figures 2 and 3).

Pure logic, no plotting and no widgets.  The user of the paper's Matlab
interface places a sequence of points with the mouse in the robot's
workspace, in the xy plane and along z (Figure 2), and gives each a time and
an orientation; inverse kinematics turns them into joint positions, and the
chosen interpolation ("natural" or "virtual points" in the paper; any method
of :mod:`scara_lab.methods` here) gives the joint
position, velocity and acceleration profiles and the end effector's path
(Figure 3).  Section 3 also lets the user give "velocidade e/ou aceleração
em cada ponto do caminho, conforme a técnica de interpolação escolhida"
(velocity and/or acceleration at each path point, depending on the technique
chosen): the model holds a tool velocity and acceleration per point, free
(computed by the method) unless imposed, and gives them to the method where
it takes them (every point for the Hermite cubics and the quintics, the first
and the last point for the methods with end conditions).
:class:`TeachInModel` is that pipeline as an editable state:
every edit builds the candidate path, runs :func:`scara_lab.joint_path` and
the spline, and commits only when all of it succeeds, so that an unreachable
point is refused with a clear :class:`~scara_lab.UnreachableError` and the
previous path stays as it was.

:class:`scara_lab.course.widgets.TeachInApp` turns mouse clicks into these calls.
Indices are 0-based, as in the core's error messages.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import as_choice, as_finite_array, as_index, as_instance, as_scalar
from .compare import check_samples
from ..robot.path import PathPoints, example_path, joint_conditions, joint_path
from ..robot.scara import Elbow, Scara, as_robot
from ..trajectories import Trajectory, methods
from ..trajectories.plan import honoured_points, point_conditions
from ..trajectories.timing import LimitViolation, check_limits, peak_values

__all__ = ["TeachInModel", "TeachResult"]

#: Samples of the plotted profiles and Cartesian path.
DEFAULT_SAMPLES = 241


@dataclass(frozen=True)
class TeachResult:
    """One recomputation of the teach-in: path, joint trajectory and readouts.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times of the path points.
    poses : ndarray, shape (n, 4)
        ``(x, y, z, φ)`` of the path points.
    q : ndarray, shape (n, 4)
        Their joint positions (one elbow branch, unwrapped).
    trajectory : Trajectory
        The joint trajectory (by the chosen method).
    samples : (t, q, qd, qdd)
        The trajectory on a uniform grid: ``(N,)`` and three ``(N, 4)``.
    cartesian : ndarray, shape (N, 4)
        The end effector's reference path ``(x, y, z, φ)`` at those samples
        (forward kinematics of ``samples[1]``): Figure 3, right.
    peak_velocity, peak_acceleration : ndarray, shape (4,)
        Exact peaks of ``|q̇|`` and ``|q̈|`` per joint.
    violations : tuple of LimitViolation
        :func:`scara_lab.check_limits` of the trajectory.
    method, elbow : str
    revision : int
        Counts the recomputations (1 for the starting path).
    velocities, accelerations : ndarray, shape (n, 4)
        The tool velocity ``(ẋ, ẏ, ż, φ̇)`` and acceleration imposed at each
        point, NaN rows where free (as held, whether the method takes them or not).
    conditions : dict
        What the method was given from them (e.g. ``{"qd": …}`` in joint space,
        or ``{"v0": …}``); empty when nothing imposed is taken.
    """

    t: np.ndarray
    poses: np.ndarray
    q: np.ndarray
    trajectory: Trajectory
    samples: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    cartesian: np.ndarray
    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    violations: tuple[LimitViolation, ...]
    method: str
    elbow: str
    revision: int
    velocities: np.ndarray | None = None
    accelerations: np.ndarray | None = None
    conditions: dict | None = None

    @property
    def n_points(self) -> int:
        """Number of path points."""
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """Length of the trajectory in s."""
        return float(self.t[-1] - self.t[0])

    @property
    def feasible(self) -> bool:
        """True when no limit is exceeded."""
        return not self.violations


class TeachInModel:
    """Editable path points and the trajectory through them.

    Parameters
    ----------
    points : PathPoints, optional
        The starting points (default: :func:`scara_lab.example_path`), with
        their imposed tool velocities / accelerations, if any.
    robot : Scara, optional
        Default ``Scara()``.
    elbow : {"right", "left"}
        The elbow branch kept for the whole path.
    method : str
        The interpolation, a registered method (:func:`scara_lab.methods.names`)
        with its default conditions.  The virtual-point spline is then
        rest-to-rest (zero end velocities and accelerations), as in the
        paper's Figure 3.
    samples : int
        Samples of the plotted profiles.

    Raises
    ------
    UnreachableError
        If the starting points are out of reach.

    Examples
    --------
    >>> from scara_lab.course.teach import TeachInModel
    >>> m = TeachInModel()
    >>> m.n_points
    6
    >>> m.add_point(-0.2, 0.4)
    6
    >>> m.n_points, float(m.t[-1])
    (7, 3.6)
    """

    def __init__(self, points: PathPoints | None = None, robot: Scara | None = None,
                 elbow: Elbow = "right", method: str = "virtual",
                 samples: int = DEFAULT_SAMPLES) -> None:
        self.robot = as_robot(robot)
        points = example_path() if points is None else as_instance(
            "points", points, PathPoints, "a scara_lab.PathPoints")
        self._initial = (points.t.copy(), points.poses.copy())
        self._method = _check_method(method)
        self._elbow = _check_elbow(elbow)
        self.samples = check_samples(samples)
        self._revision = 0
        self._selected: int | None = None
        free = np.full(points.poses.shape, np.nan)
        self._initial_rates = tuple(free.copy() if v is None else v.copy()
                                    for v in (points.velocities, points.accelerations))
        self._t, self._poses = self._initial[0].copy(), self._initial[1].copy()
        self._vel, self._acc = (v.copy() for v in self._initial_rates)
        self._result = self._compute(self._t, self._poses, self._method, self._elbow,
                                     self._vel, self._acc)

    # ------------------------------------------------------------------ state
    @property
    def t(self) -> np.ndarray:
        """Times of the points (a copy)."""
        return self._t.copy()

    @property
    def poses(self) -> np.ndarray:
        """``(x, y, z, φ)`` of the points, shape (n, 4) (a copy)."""
        return self._poses.copy()

    @property
    def n_points(self) -> int:
        """Number of points."""
        return int(self._t.size)

    @property
    def method(self) -> str:
        """The registry name of the chosen method."""
        return self._method

    @property
    def elbow(self) -> str:
        """``"right"`` or ``"left"``."""
        return self._elbow

    @property
    def selected(self) -> int | None:
        """The selected point (the one the time/orientation widgets edit), or None."""
        return self._selected

    @property
    def result(self) -> TeachResult:
        """The latest recomputation."""
        return self._result

    def points(self) -> PathPoints:
        """The current points as :class:`~scara_lab.PathPoints` (with the imposed rates)."""
        return PathPoints(self._t.copy(), self._poses.copy(), self._vel.copy(), self._acc.copy())

    def takes(self, quantity: str, i: int | None = None) -> Any:
        """Whether the method takes a ``"velocity"`` / ``"acceleration"`` at point ``i``.

        Without ``i``: a boolean mask over the points.
        """
        quantity = str(as_choice("quantity", quantity, ("velocity", "acceleration")))
        mask = honoured_points(self._method, quantity, self.n_points)
        return mask if i is None else bool(mask[self._check_index(i)])

    def velocity(self, i: int) -> np.ndarray | None:
        """The tool velocity ``(ẋ, ẏ, ż, φ̇)`` imposed at point ``i`` (m/s, rad/s), or None (free)."""
        v = self._vel[self._check_index(i)]
        return None if np.isnan(v).all() else v.copy()

    def acceleration(self, i: int) -> np.ndarray | None:
        """The tool acceleration imposed at point ``i`` (m/s², rad/s²), or None (free)."""
        a = self._acc[self._check_index(i)]
        return None if np.isnan(a).all() else a.copy()

    def tool_rates(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """The trajectory's tool velocity and acceleration at point ``i`` (imposed or computed).

        ``ẋ = J q̇`` and ``ẍ = J q̈ + J̇ q̇`` at the point's time (from the
        segment that starts there; the last point from the last segment).
        """
        i = self._check_index(i)
        r = self._result
        q = r.trajectory(r.t[i])
        qd, qdd = r.trajectory(r.t[i], 1), r.trajectory(r.t[i], 2)
        J = self.robot.jacobian(q)
        return J @ qd, J @ qdd + self.robot.jacobian_rate(q, qd) @ qd

    # ------------------------------------------------------------------ edits
    def select(self, i: int | None) -> None:
        """Select point ``i`` (or nothing with None)."""
        self._selected = None if i is None else self._check_index(i)

    def add_point(self, x: float, y: float, z: float | None = None, phi: float | None = None,
                  t: float | None = None) -> int:
        """Add a point and select it; return its index.

        Parameters
        ----------
        x, y : float
            Position in the xy plane, in m (a click in Figure 2, left).
        z, phi : float, optional
            Height and tool angle; default: those of the point before it in time.
        t : float, optional
            Its time.  Default: after the last point, one last interval later
            (the path grows at its end, as points are placed in sequence).
            A given time inserts the point in time order.

        Raises
        ------
        UnreachableError
            If the point (or the path through it) is out of reach; nothing changes.
        ValueError
            If ``t`` equals the time of an existing point.
        """
        x = _scalar("x", x)
        y = _scalar("y", y)
        if t is None:
            step = self._t[-1] - self._t[-2] if self.n_points > 1 else 0.6
            t_new, k = float(self._t[-1] + step), self.n_points
        else:
            t_new = _scalar("t", t)
            k = int(np.searchsorted(self._t, t_new))
            if k < self.n_points and self._t[k] == t_new:
                raise ValueError(f"`t` = {t_new:g} s is already the time of point {k}; "
                                 "two points need distinct times")
        ref = self._poses[max(k - 1, 0)]
        pose = np.array([x, y, ref[2] if z is None else _scalar("z", z),
                         ref[3] if phi is None else _scalar("phi", phi)])
        self._commit(np.insert(self._t, k, t_new), np.insert(self._poses, k, pose, axis=0),
                     vel=np.insert(self._vel, k, np.nan, axis=0),
                     acc=np.insert(self._acc, k, np.nan, axis=0))
        self._selected = k
        return k

    def insert_at_time(self, t: float, z: float) -> int:
        """Add a point at time ``t`` and height ``z`` (a click in Figure 2, right).

        Its xy position and tool angle are those of the current path at ``t``
        (so the path keeps its shape in the plane and only its height
        changes), or of the first / last point when ``t`` lies before / after
        the path.
        """
        t = _scalar("t", t)
        z = _scalar("z", z)
        if t <= self._t[0]:
            ref = self._poses[0]
        elif t >= self._t[-1]:
            ref = self._poses[-1]
        else:
            ref = self.robot.fk(self._result.trajectory(t))
        return self.add_point(ref[0], ref[1], z=z, phi=ref[3], t=t)

    def move_point(self, i: int, x: float, y: float) -> None:
        """Move point ``i`` in the xy plane (a drag in Figure 2, left)."""
        self.set_pose(i, x=_scalar("x", x), y=_scalar("y", y))

    def set_z(self, i: int, z: float) -> None:
        """Set the height of point ``i``, in m."""
        self.set_pose(i, z=_scalar("z", z))

    def set_orientation(self, i: int, phi: float) -> None:
        """Set the tool angle φ of point ``i``, in rad."""
        self.set_pose(i, phi=_scalar("phi", phi))

    def set_pose(self, i: int, x: float | None = None, y: float | None = None,
                 z: float | None = None, phi: float | None = None) -> None:
        """Change any coordinates of point ``i``; None keeps a coordinate."""
        i = self._check_index(i)
        poses = self._poses.copy()
        for k, (name, v) in enumerate((("x", x), ("y", y), ("z", z), ("phi", phi))):
            if v is not None:
                poses[i, k] = _scalar(name, v)
        self._commit(self._t, poses)

    def set_time(self, i: int, t: float) -> None:
        """Set the time of point ``i``; it must stay between its neighbours.

        Raises
        ------
        ValueError
            Naming the neighbours' times, when the order would change.
        """
        i = self._check_index(i)
        t = _scalar("t", t)
        self._check_time_order(i, t)
        times = self._t.copy()
        times[i] = t
        self._commit(times, self._poses)

    def move_point_tz(self, i: int, t: float, z: float) -> None:
        """Set time and height of point ``i`` at once (a drag in Figure 2, right)."""
        i = self._check_index(i)
        t = _scalar("t", t)
        z = _scalar("z", z)
        self._check_time_order(i, t)
        times, poses = self._t.copy(), self._poses.copy()
        times[i], poses[i, 2] = t, z
        self._commit(times, poses)

    def delete_point(self, i: int) -> None:
        """Remove point ``i`` (a spline needs at least two points)."""
        i = self._check_index(i)
        if self.n_points <= 2:
            raise ValueError("cannot delete: a trajectory needs at least 2 points")
        self._commit(np.delete(self._t, i), np.delete(self._poses, i, axis=0),
                     vel=np.delete(self._vel, i, axis=0), acc=np.delete(self._acc, i, axis=0))
        if self._selected is not None:
            if self._selected == i:
                self._selected = min(i, self.n_points - 1)
            elif self._selected > i:
                self._selected -= 1

    def set_velocity(self, i: int, velocity: Any) -> None:
        """Impose the tool velocity ``(ẋ, ẏ, ż, φ̇)`` at point ``i`` (m/s, rad/s); None frees it.

        Raises
        ------
        ValueError
            The method takes no velocity at this point (naming the methods
            that do), four numbers are not given, or the point is (near) a
            singular configuration; nothing changes.
        """
        self._set_rate("velocity", i, velocity)

    def set_acceleration(self, i: int, acceleration: Any) -> None:
        """Impose the tool acceleration at point ``i`` (m/s², rad/s²); None frees it.

        Converted with the joint velocity the trajectory has there (imposed,
        or computed): ``q̈ = J⁻¹ (ẍ − J̇ q̇)``.
        """
        self._set_rate("acceleration", i, acceleration)

    def _set_rate(self, quantity: str, i: int, value: Any) -> None:
        i = self._check_index(i)
        name = "velocity" if quantity == "velocity" else "acceleration"
        rates = (self._vel if quantity == "velocity" else self._acc).copy()
        if value is None:
            rates[i] = np.nan
        else:
            v = as_finite_array(name, value, ndim=1)
            if v.shape != (4,):
                raise ValueError(f"`{name}` must be four numbers (x, y, z, φ), got shape "
                                 f"{v.shape}")
            if not self.takes(quantity, i):
                raise ValueError(_not_taken(self._method, quantity, i, self.n_points))
            rates[i] = v
        if quantity == "velocity":
            self._commit(self._t, self._poses, vel=rates)
        else:
            self._commit(self._t, self._poses, acc=rates)

    def set_method(self, method: str) -> None:
        """Choose a registered method (refused, with nothing changed, if it fails on this path)."""
        method = _check_method(method)
        self._commit(self._t, self._poses, method=method)

    def set_elbow(self, elbow: Elbow) -> None:
        """Choose the elbow branch (refused when the path is out of reach on it)."""
        elbow = _check_elbow(elbow)
        self._commit(self._t, self._poses, elbow=elbow)

    def fit_times_to_limits(self) -> float:
        """Stretch all times uniformly until no velocity or acceleration limit is exceeded.

        Velocities scale with ``1/s`` and accelerations with ``1/s²`` when
        time is stretched by ``s``; both splines scale exactly this way
        (rest-to-rest ends, virtual points at fixed fractions of their
        intervals), so ``s = max(1, v_peak/v_max, sqrt(a_peak/a_max))`` makes
        the worst joint touch its limit.  Positions, and so joint-limit
        violations, do not change.  Returns ``s``.
        """
        r = self._result
        s = max(1.0, float(np.max(r.peak_velocity / self.robot.velocity_limits)),
                float(np.sqrt(np.max(r.peak_acceleration / self.robot.acceleration_limits))))
        if s > 1.0:
            # A hair more than s, so that rounding cannot leave a peak a few ulps over.
            s *= 1.0 + 1e-12
            t0 = self._t[0]
            # Imposed rates slow down with the clock, so the path keeps its shape.
            self._commit(t0 + s * (self._t - t0), self._poses, vel=self._vel / s,
                         acc=self._acc / (s * s))
        return s

    def reset(self) -> None:
        """Back to the starting points (method and elbow kept)."""
        self._commit(self._initial[0].copy(), self._initial[1].copy(),
                     vel=self._initial_rates[0].copy(), acc=self._initial_rates[1].copy())
        self._selected = None

    # ------------------------------------------------------------------ hit tests
    def nearest_point(self, x: float, y: float, radius: float) -> int | None:
        """The point nearest to ``(x, y)`` in the plane within ``radius`` m, or None."""
        x, y = _scalar("x", x), _scalar("y", y)
        radius = as_scalar("radius", radius, nonnegative=True, unit="m")
        d = np.hypot(self._poses[:, 0] - x, self._poses[:, 1] - y)
        i = int(np.argmin(d))
        return i if d[i] <= radius else None

    def nearest_point_tz(self, t: float, z: float, t_radius: float,
                         z_radius: float) -> int | None:
        """The point nearest to ``(t, z)`` in the z panel, within an ellipse of the given radii."""
        t, z = _scalar("t", t), _scalar("z", z)
        t_radius = as_scalar("t_radius", t_radius, positive=True, unit="s")
        z_radius = as_scalar("z_radius", z_radius, positive=True, unit="m")
        d = np.hypot((self._t - t) / t_radius, (self._poses[:, 2] - z) / z_radius)
        i = int(np.argmin(d))
        return i if d[i] <= 1.0 else None

    # ------------------------------------------------------------------ compute
    def _check_index(self, i: Any) -> int:
        return as_index("point index", i, self.n_points)

    def _check_time_order(self, i: int, t: float) -> None:
        """Raise unless time ``t`` for point ``i`` keeps the points in time order."""
        lo = self._t[i - 1] if i > 0 else -np.inf
        hi = self._t[i + 1] if i + 1 < self.n_points else np.inf
        if lo < t < hi:
            return
        if i > 0 and i + 1 < self.n_points:
            where = f"strictly between {lo:g} s (point {i - 1}) and {hi:g} s (point {i + 1})"
        elif i > 0:
            where = f"after {lo:g} s (point {i - 1})"
        else:
            where = f"before {hi:g} s (point {i + 1})"
        raise ValueError(f"time of point {i} must stay in order, {where}; got {t:g} s")

    def _commit(self, t: np.ndarray, poses: np.ndarray, method: str | None = None,
                elbow: str | None = None, vel: np.ndarray | None = None,
                acc: np.ndarray | None = None) -> None:
        method = self._method if method is None else method
        elbow = self._elbow if elbow is None else elbow
        vel = self._vel if vel is None else vel
        acc = self._acc if acc is None else acc
        result = self._compute(t, poses, method, elbow, vel, acc)   # raises before any change
        self._t, self._poses = result.t, result.poses
        self._vel, self._acc = vel.copy(), acc.copy()
        self._method, self._elbow = method, elbow
        self._result = result

    def _compute(self, t: np.ndarray, poses: np.ndarray, method: str, elbow: str,
                 vel: np.ndarray, acc: np.ndarray) -> TeachResult:
        # Section 3: Cartesian points -> inverse kinematics -> joint path ...
        q = joint_path(t, poses, self.robot, elbow)
        # ... the imposed tool rates the method takes, in joint space (J⁻¹) ...
        n = t.size
        used = [np.where(honoured_points(method, k, n)[:, None], v, np.nan)
                for k, v in (("velocity", vel), ("acceleration", acc))]
        pts = PathPoints(t, poses, *used)
        qd, qdd = joint_conditions(pts, q, self.robot)
        conditions = point_conditions(method, qd, qdd)
        # ... -> the chosen interpolation (section 2 and its alternatives).
        traj = methods.get(method)(pts.t, q, robot=self.robot, **conditions)
        grid = np.linspace(traj.x[0], traj.x[-1], self.samples)
        qs, qds, qdds = traj(grid), traj(grid, 1), traj(grid, 2)
        peaks = peak_values(traj)
        self._revision += 1
        return TeachResult(
            t=pts.t.copy(),
            poses=pts.poses.copy(),
            q=q,
            trajectory=traj,
            samples=(grid, qs, qds, qdds),
            cartesian=self.robot.fk(qs),
            peak_velocity=peaks["velocity"],
            peak_acceleration=peaks["acceleration"],
            violations=tuple(check_limits(traj, self.robot)),
            method=method,
            elbow=elbow,
            revision=self._revision,
            velocities=vel.copy(),
            accelerations=acc.copy(),
            conditions=conditions,
        )


def _not_taken(method: str, quantity: str, i: int, n: int) -> str:
    """Why ``method`` cannot be given a ``quantity`` at point ``i``, and which methods can."""
    m = methods.get(method)
    mask = honoured_points(m, quantity, n)
    where = "at the first and the last point only" if mask.any() else "at no point"
    takers = [o.name for o in methods.all_methods() if honoured_points(o, quantity, max(n, 3))[1]]
    article = "an" if quantity[0] in "aeiou" else "a"
    return (f"point {i}: the {m.name!r} method ({m.label}) takes {article} {quantity} {where}; "
            f"choose "
            f"{' or '.join(map(repr, takers)) or 'another method'} to impose one here")


def _scalar(name: str, value: Any) -> float:
    return as_scalar(name, value)


def _check_method(method: Any) -> str:
    return methods.get(method).name


def _check_elbow(elbow: Any) -> str:
    return str(as_choice("elbow", elbow, ("right", "left")))
