"""The model behind the comparison app (notebook 05): two or more methods on one path.

Pure logic, no plotting and no widgets: the state the sliders of
:class:`scara_lab.course.widgets.ComparisonApp` edit, the recomputation of
the compared methods (by default the two splines of section 2 of the paper,
any registered ones on request), and the readouts that app shows.  Every
number the app displays comes from :meth:`ComparisonModel.result`, so the
tests check it without a GUI.

The state is a joint path (the course's :func:`~scara_lab.example_path` by
default), one *chosen* joint whose positions and end conditions the sliders
move, and the placement of the two virtual points as fractions of the first
and last intervals.  Each change recomputes, for all four joints, every
compared method of :mod:`scara_lab.methods` (by default

* the natural spline (zero end accelerations, end velocities left to the
  data), and
* the virtual-point spline of Sciavicco & Siciliano (imposed end velocities
  and accelerations, section 2 of the paper)),

each given the conditions it accepts (the end conditions ``v0``, ``vf``,
``a0``, ``af``, as such or as the first and last rows of a per-point
condition: the Hermite cubics' and the quintics' velocities at the ends,
their interior points left to the method; and the virtual times), and
their readouts: the chosen
joint's end velocities and accelerations, the peak ``|q̇|`` and ``|q̈|`` of
every joint (exact, from the coefficients) and the limit violations found by
:func:`scara_lab.check_limits`.

With :meth:`ComparisonModel.set_fastest` each compared method that can be
retimed is shown in its *minimum-time version* instead
(:func:`scara_lab.fastest_timing`: the same points and end conditions, the
times of the points, and of the virtual points, chosen for the least duration
within the robot's limits; the time sliders' values are then only its
starting guess).

Indices are 0-based, as in the core's error messages (``t[0]`` is the
first path point).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import PPoly

from .._validate import (as_bool, as_finite_array, as_index, as_int, as_path_values,
                         as_per_joint, as_scalar, as_times)
from ..robot.path import example_path, joint_path
from ..robot.scara import JOINT_NAMES, Scara, as_robot
from ..trajectories import Trajectory, methods
from ..trajectories.plan import END_CONDITIONS as _ENDS_BY_QUANTITY
from ..trajectories.plan import honoured_points, point_conditions
from ..trajectories.fastest import fastest_timing
from ..trajectories.timing import LimitViolation, check_limits, peak_values

__all__ = ["ComparisonModel", "ComparisonResult", "SplineReadout", "DEFAULT_METHODS",
           "END_CONDITIONS"]

#: The methods compared unless told otherwise, in display order: section 2's two splines.
DEFAULT_METHODS = ("natural", "virtual")

#: The end conditions the sliders impose, on every compared method that takes them.
END_CONDITIONS = ("v0", "vf", "a0", "af")

#: Default number of plotted samples per curve: enough for a smooth cubic on
#: a screen, few enough that a slider update stays far below a redraw.
DEFAULT_SAMPLES = 241


@dataclass(frozen=True)
class SplineReadout:
    """What the app displays for one spline.

    Attributes
    ----------
    method : str
        The method's registry name.
    joint : int
        The chosen joint the end values refer to.
    v_start, v_end : float
        The chosen joint's velocity at the first and last instant.
    a_start, a_end : float
        The chosen joint's acceleration there.
    peak_velocity, peak_acceleration : ndarray, shape (4,)
        Exact peaks of ``|q̇|`` and ``|q̈|`` per joint.
    violations : tuple of LimitViolation
        Every limit exceeded, on any joint (:func:`scara_lab.check_limits`).
    duration : float
        Length of the trajectory in s.
    """

    method: str
    joint: int
    v_start: float
    v_end: float
    a_start: float
    a_end: float
    peak_velocity: np.ndarray
    peak_acceleration: np.ndarray
    violations: tuple[LimitViolation, ...]
    duration: float

    @property
    def feasible(self) -> bool:
        """True when no limit is exceeded."""
        return not self.violations


@dataclass(frozen=True)
class ComparisonResult:
    """Both splines, their plotted samples and their readouts.

    Attributes
    ----------
    joint : int
        The chosen joint.
    t_points, q_points : ndarray, shape (n,)
        Times and chosen-joint positions of the path points.
    methods : tuple of str
        The compared methods, in display order (the keys of the dicts below).
    trajectories : dict of str to Trajectory
        One per method, each with all four joints.
    curves : dict of str to (t, q, qd, qdd)
        Samples of the chosen joint on a uniform grid over each trajectory,
        for plotting.
    readouts : dict of str to SplineReadout
    point_times : dict of str to ndarray, shape (n,)
        Per method, the times at which its trajectory passes the path points:
        ``t_points``, or the times its minimum-time version chose.
    fastest : tuple of str
        The methods shown in their minimum-time version (empty unless the
        model's :attr:`~ComparisonModel.fastest` is on).
    virtual_times : ndarray, shape (2,)
        Where the virtual points sit (those of ``virtual_method``).
    virtual_method : str or None
        The first compared method that has virtual points (the one the
        virtual points are drawn on), or None.
    virtual_positions : ndarray, shape (2,), or None
        The chosen joint's positions at the virtual points of that method.
    revision : int
        Counts the recomputations of the model (starts at 1).
    """

    joint: int
    t_points: np.ndarray
    q_points: np.ndarray
    methods: tuple[str, ...]
    trajectories: dict[str, Trajectory]
    curves: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
    readouts: dict[str, SplineReadout]
    point_times: dict[str, np.ndarray]
    fastest: tuple[str, ...]
    virtual_times: np.ndarray
    virtual_method: str | None
    virtual_positions: np.ndarray | None
    revision: int


class ComparisonModel:
    """State and recomputation of the comparison of two or more methods.

    Parameters
    ----------
    t : array_like, shape (n,), optional
        Times of the path points (default: those of :func:`example_path`).
    q : array_like, shape (n, 4), optional
        Joint positions at the points (default: the example path's joint
        path on the right elbow branch).
    robot : Scara, optional
        The robot whose limits the readouts check.  Default ``Scara()``.
    joint : int
        The chosen joint (0 … 3: θ1, θ2, d3, θ4).
    v0, vf, a0, af : float or array_like, shape (4,)
        End conditions imposed on every compared method that takes them (the
        virtual-point spline; the heuristic Hermite cubics take ``v0``, ``vf``;
        the Hermite cubics and the quintics take them as their first and last
        point's velocity / acceleration); rest-to-rest by default.
    virtual_fractions : (float, float), optional
        Where the virtual points sit: ``t_a = t[0] + f_a (t[1] - t[0])`` and
        ``t_b = t[-2] + f_b (t[-1] - t[-2])``, each fraction in (0, 1).  Kept
        as fractions so that the points follow when their interval changes.
        Default: the midpoints (0.5, 0.5), or the thirds (1/3, 2/3) for two
        points, as :func:`scara_lab.default_virtual_times`.
    samples : int
        Samples per plotted curve.
    methods : sequence of str
        Two or more registered method names (:func:`scara_lab.methods.names`),
        in display order.  Default :data:`DEFAULT_METHODS`.
    fastest : bool
        Show each method that can be retimed in its minimum-time version
        (:meth:`set_fastest`).

    Examples
    --------
    >>> from scara_lab.course.compare import ComparisonModel
    >>> m = ComparisonModel(joint=0)
    >>> r = m.set_end_conditions(v0=0.5)
    >>> round(r.readouts["virtual"].v_start, 12)
    0.5
    """

    def __init__(
        self,
        t: Any = None,
        q: Any = None,
        robot: Scara | None = None,
        joint: int = 0,
        v0: Any = 0.0,
        vf: Any = 0.0,
        a0: Any = 0.0,
        af: Any = 0.0,
        virtual_fractions: tuple[float, float] | None = None,
        samples: int = DEFAULT_SAMPLES,
        methods: Any = DEFAULT_METHODS,
        fastest: bool = False,
    ) -> None:
        self.robot = as_robot(robot)
        self._methods = _check_methods(methods)
        self._fastest = as_bool("fastest", fastest)
        if t is None and q is None:
            path = example_path()
            t, q = path.t, joint_path(path.t, path.poses, self.robot)
        elif t is None or q is None:
            raise ValueError("`t` and `q` must be given together (or neither, for the example path)")
        t = as_times("t", t)
        q = as_path_values("q", q, t.size)
        if q.ndim != 2 or q.shape[1] != 4:
            raise ValueError(f"`q` must have shape (n, 4), one column per joint, got {q.shape}")
        self._t = t.copy()
        self._q = q.copy()
        self._joint = _check_joint(joint)
        self._ends = {name: as_per_joint(name, v, (4,))
                      for name, v in zip(END_CONDITIONS, (v0, vf, a0, af))}
        if virtual_fractions is None:
            virtual_fractions = (0.5, 0.5) if t.size > 2 else (1.0 / 3.0, 2.0 / 3.0)
        self._fractions = _check_fractions(virtual_fractions, t.size)
        self.samples = check_samples(samples)
        self._revision = 0
        self._result = self._compute(self._t, self._q, self._fractions)

    # ------------------------------------------------------------------ state
    @property
    def t(self) -> np.ndarray:
        """Times of the path points (a copy)."""
        return self._t.copy()

    @property
    def q(self) -> np.ndarray:
        """Joint positions at the path points, shape (n, 4) (a copy)."""
        return self._q.copy()

    @property
    def n_points(self) -> int:
        """Number of path points."""
        return int(self._t.size)

    @property
    def joint(self) -> int:
        """The chosen joint."""
        return self._joint

    @property
    def methods(self) -> tuple[str, ...]:
        """The compared methods, in display order."""
        return self._methods

    @property
    def fastest(self) -> bool:
        """Whether the methods that can be retimed are shown in their minimum-time version."""
        return self._fastest

    def takes(self, condition: str) -> tuple[str, ...]:
        """Which of the compared methods take ``condition`` (e.g. ``"v0"``, ``"t_virtual"``).

        An end condition counts for a method that takes it as such or as the
        first / last row of a per-point condition (``qd``, ``qdd``).
        """
        for quantity, ends in _ENDS_BY_QUANTITY.items():
            if condition in ends:
                row = ends.index(condition) * -1               # 0 for v0/a0, -1 for vf/af
                return tuple(m for m in self._methods
                             if honoured_points(m, quantity, self.n_points)[row])
        return tuple(m for m in self._methods if methods.get(m).accepts(condition))

    @property
    def virtual_fractions(self) -> tuple[float, float]:
        """Placement of the virtual points in their intervals."""
        return self._fractions

    @property
    def virtual_times(self) -> np.ndarray:
        """Times ``(t_a, t_b)`` of the virtual points."""
        return _virtual_times(self._t, self._fractions)

    def end_conditions(self, joint: int | None = None) -> dict[str, float]:
        """``v0``, ``vf``, ``a0``, ``af`` imposed on one joint (default: the chosen one)."""
        j = self._joint if joint is None else _check_joint(joint)
        return {k: float(v[j]) for k, v in self._ends.items()}

    @property
    def result(self) -> ComparisonResult:
        """The latest recomputation."""
        return self._result

    # ------------------------------------------------------------------ edits
    def set_methods(self, names: Any) -> ComparisonResult:
        """Compare other methods (two or more registered names, in display order)."""
        return self._recompute(methods=_check_methods(names))

    def set_fastest(self, on: bool = True) -> ComparisonResult:
        """Show (or stop showing) the minimum-time version of every method that can be retimed.

        Each such method gets :func:`scara_lab.fastest_timing` of the path
        with the model's end conditions, the virtual points' fractions as
        its starting guess, and the robot's limits; the others (e.g. the
        trapezoidal moves, which time themselves) stay as they are.

        Raises
        ------
        ValueError
            No timing meets the limits (e.g. an imposed end velocity beyond
            its limit); the model stays as it was.
        """
        return self._recompute(fastest=as_bool("on", on))

    def set_joint(self, joint: int) -> ComparisonResult:
        """Choose the joint the sliders and plots refer to."""
        self._joint = _check_joint(joint)
        return self._recompute()

    def set_time(self, i: int, value: float) -> ComparisonResult:
        """Move path point ``i`` in time.

        Raises
        ------
        ValueError
            If the times would no longer be strictly increasing (the message
            names the neighbours), or ``i`` is out of range.  The state is
            unchanged then.
        """
        i = self._check_index(i)
        t = self._t.copy()
        t[i] = as_scalar(f"t[{i}]", value)
        t = as_times("t", t)
        return self._recompute(t=t)

    def set_times(self, t: Any) -> ComparisonResult:
        """Replace every time at once (same number of points)."""
        t = as_times("t", t)
        if t.size != self.n_points:
            raise ValueError(f"`t` must keep the {self.n_points} path points, got {t.size} times")
        return self._recompute(t=t)

    def set_position(self, i: int, value: float, joint: int | None = None) -> ComparisonResult:
        """Set the position of path point ``i`` of one joint (default: the chosen one)."""
        i = self._check_index(i)
        j = self._joint if joint is None else _check_joint(joint)
        q = self._q.copy()
        q[i, j] = as_scalar(f"q[{i}, {j}]", value)
        return self._recompute(q=q)

    def set_end_conditions(self, v0: float | None = None, vf: float | None = None,
                           a0: float | None = None, af: float | None = None,
                           joint: int | None = None) -> ComparisonResult:
        """Impose end velocities / accelerations on one joint (of the methods that take them).

        Arguments left at ``None`` keep their value.
        """
        j = self._joint if joint is None else _check_joint(joint)
        new = {k: v.copy() for k, v in self._ends.items()}
        for name, value in (("v0", v0), ("vf", vf), ("a0", a0), ("af", af)):
            if value is not None:
                new[name][j] = as_scalar(name, value)
        return self._recompute(ends=new)

    def set_virtual_fractions(self, fa: float | None = None,
                              fb: float | None = None) -> ComparisonResult:
        """Place the virtual points: fractions of the first and last intervals, in (0, 1)."""
        old_a, old_b = self._fractions
        fractions = _check_fractions((old_a if fa is None else fa, old_b if fb is None else fb),
                                     self.n_points)
        return self._recompute(fractions=fractions)

    # ------------------------------------------------------------------ compute
    def _check_index(self, i: int) -> int:
        return as_index("point index", i, self.n_points)

    def _recompute(self, **changes: Any) -> ComparisonResult:
        """Recompute with some of the state changed (``t``, ``q``, ``ends``, ``fractions``,
        ``methods``, ``fastest``): committed when the computation succeeds, else undone, so
        that a refused edit leaves the state as it was."""
        old = {name: getattr(self, f"_{name}") for name in changes}
        for name, value in changes.items():
            setattr(self, f"_{name}", value)
        try:
            self._result = self._compute(self._t, self._q, self._fractions)
        except Exception:
            for name, value in old.items():
                setattr(self, f"_{name}", value)
            raise
        return self._result

    def _compute(self, t: np.ndarray, q: np.ndarray,
                 fractions: tuple[float, float]) -> ComparisonResult:
        j = self._joint
        tv = _virtual_times(t, fractions)
        # The end conditions as the first and last rows of per-point rates (interior free):
        # each method takes them in the form it has (v0/vf/a0/af, or qd/qdd rows).
        rates = {}
        for quantity, (start, end) in _ENDS_BY_QUANTITY.items():
            rows = np.full(q.shape, np.nan)
            rows[0], rows[-1] = self._ends[start], self._ends[end]
            rates[quantity] = rows
        trajs: dict[str, Trajectory] = {}
        point_times: dict[str, np.ndarray] = {}
        fastest = []
        for name in self._methods:
            m = methods.get(name)
            conditions = point_conditions(m, rates["velocity"], rates["acceleration"])
            if m.accepts("t_virtual"):
                conditions["t_virtual"] = tv
            if self._fastest and m.can_retime:
                traj = fastest_timing(t, q, self.robot, name, **conditions)
                tv_fast = traj.virtual_times
                point_times[name] = traj.x if tv_fast is None else traj.x[~np.isin(traj.x, tv_fast)]
                fastest.append(name)
            else:
                traj = m(t, q, robot=self.robot, **conditions)
                point_times[name] = t.copy()
            trajs[name] = traj
        curves, readouts = {}, {}
        virtual_method = virtual_positions = None
        for name, traj in trajs.items():
            # Only the chosen joint is plotted: evaluate its column alone,
            # with scipy's compiled evaluator, over the trajectory's own span
            # (a method may reach the last point later, e.g. trapezoidal moves).
            grid = np.linspace(traj.x[0], traj.x[-1], self.samples)
            one = PPoly(traj.c[:, :, j], traj.x)
            curves[name] = (grid, one(grid), one(grid, 1), one(grid, 2))
            peaks = peak_values(traj)
            span = traj.x[[0, -1]]
            ends = one(span, 1), one(span, 2)
            readouts[name] = SplineReadout(
                method=name,
                joint=j,
                v_start=float(ends[0][0]),
                v_end=float(ends[0][1]),
                a_start=float(ends[1][0]),
                a_end=float(ends[1][1]),
                peak_velocity=peaks["velocity"],
                peak_acceleration=peaks["acceleration"],
                violations=tuple(check_limits(traj, self.robot)),
                duration=traj.duration,
            )
            if virtual_method is None and traj.virtual_positions is not None:
                virtual_method, virtual_positions = name, traj.virtual_positions[:, j].copy()
                tv = traj.virtual_times.copy()
        self._revision += 1
        return ComparisonResult(
            joint=j,
            t_points=t.copy(),
            q_points=q[:, j].copy(),
            methods=self._methods,
            trajectories=trajs,
            curves=curves,
            readouts=readouts,
            point_times=point_times,
            fastest=tuple(fastest),
            virtual_times=tv,
            virtual_method=virtual_method,
            virtual_positions=virtual_positions,
            revision=self._revision,
        )


def _virtual_times(t: np.ndarray, fractions: tuple[float, float]) -> np.ndarray:
    fa, fb = fractions
    return np.array([t[0] + fa * (t[1] - t[0]), t[-2] + fb * (t[-1] - t[-2])])


def check_samples(samples: Any) -> int:
    """Samples per plotted curve: a whole number, at least 2 (shared with the teach-in)."""
    return as_int("samples", samples, minimum=2, what="a whole number of at least 2")


def _check_joint(joint: Any) -> int:
    return as_int("joint", joint, minimum=0, maximum=3,
                  what=f"0, 1, 2 or 3 ({', '.join(JOINT_NAMES)})")


def _check_methods(names: Any) -> tuple[str, ...]:
    if isinstance(names, str):
        raise ValueError(f"`methods` must be two or more method names, e.g. "
                         f"{DEFAULT_METHODS!r}; got the single string {names!r}")
    try:
        out = tuple(names)
    except TypeError:
        raise ValueError(f"`methods` must be a sequence of method names, got "
                         f"{type(names).__name__}") from None
    for name in out:
        methods.get(name)                          # names the registered ones when unknown
    if len(out) < 2 or len(set(out)) != len(out):
        raise ValueError(f"`methods` must be two or more different registered methods "
                         f"({', '.join(methods.names())}), got {out!r}")
    return out


def _check_fractions(fractions: Any, n: int) -> tuple[float, float]:
    f = as_finite_array("virtual_fractions", fractions, ndim=1)
    if f.shape != (2,):
        raise ValueError(f"`virtual_fractions` must be two numbers (f_a, f_b), got shape {f.shape}")
    for k, name in enumerate(("f_a", "f_b")):
        if not 0.0 < f[k] < 1.0:
            raise ValueError(
                f"`virtual_fractions[{k}]` ({name}) = {f[k]:g} must lie strictly between 0 and 1 "
                f"(a virtual point strictly inside its interval)"
            )
    if n == 2 and not f[0] < f[1]:
        raise ValueError(
            f"with two path points both virtual points share one interval: "
            f"`virtual_fractions[0]` = {f[0]:g} must be below `virtual_fractions[1]` = {f[1]:g}"
        )
    return float(f[0]), float(f[1])
