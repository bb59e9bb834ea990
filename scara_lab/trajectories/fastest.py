r"""How fast can the robot go?  Minimum-time timing of a path under the robot's limits.

:func:`scale_to_limits <scara_lab.scale_to_limits>` stretches all of time by
one factor until every limit holds, so only the worst segment of the worst
joint ends up at a limit and every other segment is slower than it could be.
The classic answer for cubic splines (Lin, Chang & Luh 1983) is to choose the
interval lengths ``h_k = t_{k+1} - t_k`` themselves: the spline through the
same points, in the same order, with the same end conditions, whose total
duration ``T = Σ h_k`` is least while every velocity, acceleration (and,
when given, jerk) limit holds.  For the virtual-point spline the two virtual
points' places in their intervals are chosen too.

Formulation
-----------
Variables
    ``u_k = log(h_k / h⁰_k)``, the log of each interval length relative to the
    uniformly scaled start ``h⁰`` (positive lengths without bounds that bind,
    every variable of order one, and a uniform time scale is a shift of all
    ``u_k``); for a method with virtual points (a condition of shape
    ``"times"``, :mod:`.methods`), the fractions ``f_a, f_b`` of the first and
    last intervals at which they sit, within ``virtual_bounds``.
Objective
    ``T / T⁰ = Σ h⁰_k e^{u_k} / T⁰``, linear in the lengths, gradient exact.
Constraints
    The peak of a derivative over a segment is the largest of its values at
    the segment's ends and at the stationary points inside (the real roots
    of the next derivative): a max, not smooth.  Each of those *candidate*
    instants gives its own smooth constraint, one per segment, joint and
    candidate: ``1 - |q⁽ᵏ⁾(τ)| / L_k ≥ 0`` for the velocity and acceleration
    (and jerk) limits ``L_k``, ``(hi - q(τ))/(hi - lo) ≥ 0`` and
    ``(q(τ) - lo)/(hi - lo) ≥ 0`` for the joint limits (a spline may
    overshoot between points, and a virtual point's position is free).  A
    root that leaves its segment is clipped to the nearer end and a complex
    pair contributes its real part, so every candidate value moves
    continuously with the lengths and every constraint stays a necessary
    condition; together they are exactly the peak.
Solver
    scipy's SLSQP from the uniformly scaled start (feasible unless the guess's
    spline leaves the joint limits, which no scale fixes), with the Jacobian
    of the constraints by forward differences (the method is a black box: any
    registered method works) and the objective's gradient exact; positions
    keep 10⁻⁸ of the half-range inside the joint limits, so that the
    solver's tolerance cannot leave them outside.  When the guess leads to
    no feasible point, SLSQP starts again from intervals in proportion to
    each segment's shortest trapezoidal move, then from equal intervals.
    Deterministic.
Exactness
    The optimiser meets its constraints only to its tolerance.  The result
    is therefore rebuilt once more with all lengths stretched by one factor
    ``s`` found from the exact peaks of :func:`~.timing.peak_values` (for
    rest-to-rest motion velocities scale by ``1/s`` and accelerations by
    ``1/s²``, so ``s = max(v/v_max, sqrt(a/a_max), cbrt(j/j_max))`` up to a
    margin of 10⁻¹², found by a fixed-point and, with non-zero end
    conditions, a bisection), so the binding peak is within 10⁻¹¹ of its
    limit and never above, and :func:`~.timing.check_limits` is empty.  The
    better of this result and the uniformly scaled start is returned, so it is
    never slower than :func:`scale_to_limits <scara_lab.scale_to_limits>`;
    when no timing meets the limits a :class:`FastestTimingError` says why.

The result's ``parameters["fastest"]`` says which limit is active on which
segment (:func:`active_limits`), how the solver ended, and the duration of
uniform scaling it started from.

Without jerk limits the virtual points of the fastest virtual-point spline
slide to the ends of their intervals: the acceleration then leaves its
imposed ``a0 = 0`` within a sliver of time, which is what imposing it was
meant to avoid.  ``virtual_bounds`` keeps them away from the ends (by
default 5 % of the interval), and ``jerk_limits`` makes the trade physical.

Time-optimal path parametrization
---------------------------------
A different problem with the same goal: keep the geometric path ``q(s)``
and choose the speed ``ṡ`` along it (TOPP; toppra, Pham & Pham 2018).
:class:`GeometricPath` hands a trajectory to such a solver as a path, and
:func:`retime_path` turns its answer (path velocities at grid points,
constant path acceleration between them) into the exact trajectory
``q(s(t))``, a piecewise polynomial whose peaks :func:`~.timing.peak_values`
finds exactly: that is how the course measures a TOPP solver's overshoot.

References
----------
C.-S. Lin, P.-R. Chang and J. Y. S. Luh, "Formulation and optimization of
cubic polynomial joint trajectories for industrial robots", IEEE Trans.
Automatic Control 28(12), 1983.  H. Pham and Q.-C. Pham, "A new approach to
time-optimal path parameterization based on reachability analysis", IEEE
Trans. Robotics 34(3), 2018.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import PPoly
from scipy.optimize import minimize

from .._validate import (as_bool, as_choice, as_finite_array, as_path_values, as_scalar,
                         as_times)
from ..robot.scara import JOINT_NAMES, Scara, as_robot
from . import methods
from .methods import Method
from .point_to_point import minimum_time
from .timing import as_jerk_limits, peak_values
from .trajectory import Trajectory, check_trajectory, evaluate_local, local_derivative

__all__ = ["fastest_timing", "best_virtual_points", "FastestTimingError", "active_limits",
           "limit_usage", "retimable_methods", "GeometricPath", "retime_path",
           "VIRTUAL_BOUNDS", "ACTIVE_RTOL"]

#: Default range of the virtual points' fractions of their intervals.
VIRTUAL_BOUNDS = (0.05, 0.95)

#: A limit is *active* on a segment when its peak there is within this
#: fraction of the limit (the solver's accuracy; the binding one is within 1e-11).
ACTIVE_RTOL = 1e-6

#: Relative margin below each rate limit that the final exact step aims for.
_MARGIN = 2e-12
#: Fraction of a joint's half-range that the solver keeps positions inside their limits.
_POSITION_MARGIN = 1e-8
#: Bounds of the log-lengths: each interval from 1/8000 to 8000 times its start.
_LOG_BOUND = 9.0
#: Forward-difference step of the constraint Jacobian (log-lengths and fractions).
_STEP = 1e-7
_RATE_NAMES = {1: "velocity", 2: "acceleration", 3: "jerk"}


class FastestTimingError(ValueError):
    """No timing of the path meets the limits (the message says which limit and where)."""


def retimable_methods() -> tuple[str, ...]:
    """Names of the registered methods whose times :func:`fastest_timing` may choose."""
    return tuple(m.name for m in methods.all_methods() if m.can_retime)


def _retimable(method: Any) -> Method:
    m = methods.get(method)
    if not m.can_retime:
        if m.uses_robot:
            why = "it times itself from the robot's limits"
        elif not m.interpolates:
            why = "it does not pass through the points at their times"
        else:
            why = "its registry entry says so (retimable=False)"
        raise ValueError(f"`method`: minimum-time timing does not apply to the {m.name!r} method "
                         f"({m.label}): {why}; it applies to "
                         f"{', '.join(map(repr, retimable_methods())) or 'no registered method'}")
    return m


def _times_condition(m: Method) -> str | None:
    """The method's virtual-point times condition (shape ``"times"``), if it has one."""
    return next((c.name for c in m.conditions if c.shape == "times"), None)


def _check_bounds(bounds: Any) -> tuple[float, float]:
    b = as_finite_array("virtual_bounds", bounds, ndim=1)
    if b.shape != (2,) or not 0.0 < b[0] < b[1] < 1.0:
        raise ValueError(f"`virtual_bounds` must be two fractions 0 < low < high < 1 of an "
                         f"interval, got {np.ravel(b).tolist()}")
    return float(b[0]), float(b[1])


# ----------------------------------------------------------------------------- the problem
@dataclass
class _Outcome:
    scale: float
    trajectory: Trajectory | None


class _Problem:
    """One path, one method, one robot: builds, candidate constraints and exact checks."""

    def __init__(self, t: np.ndarray, q: np.ndarray, robot: Scara, m: Method,
                 jerk_limits: np.ndarray | None, conditions: dict[str, Any],
                 free_virtual: bool, bounds: tuple[float, float]) -> None:
        self.t0, self.q, self.robot, self.method = float(t[0]), q, robot, m
        self.n = t.size
        self.rates = {1: robot.velocity_limits, 2: robot.acceleration_limits}
        if jerk_limits is not None:
            self.rates[3] = jerk_limits
        self.lo, self.hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
        self.span = self.hi - self.lo
        self.pos_tol = 1e-12 * np.maximum(np.abs(robot.joint_limits).max(axis=1), 1.0)
        self.tv = _times_condition(m)
        self.conditions = {k: v for k, v in conditions.items() if k != self.tv}
        self.h_guess = np.diff(t)
        self.bounds = bounds
        # The first build checks the conditions and gives the virtual points' start.
        first = self._call(t, {**self.conditions, **({self.tv: conditions[self.tv]}
                                                   if self.tv in conditions else {})})
        self._plan_constraints(first)
        self.fractions = None
        if self.tv is not None:
            tv = first.parameters.get(self.tv)
            if tv is None:
                raise ValueError(f"the {m.name!r} method did not report its `{self.tv}`")
            self.fractions = self._fractions_of(np.asarray(tv, dtype=float), t)
        #: The fractions of the method's default virtual points (a neutral restart).
        self.default_fractions = None if self.tv is None else (
            (1 / 3, 2 / 3) if self.n == 2 else (0.5, 0.5))
        self.free_virtual = free_virtual and self.tv is not None
        #: For two points both virtual points share the interval: the least gap between them.
        self.gap = min(bounds[0], 0.5 * (bounds[1] - bounds[0]))
        if self.free_virtual:
            self.fractions = np.clip(self.fractions, *bounds)
            if self.n == 2 and self.fractions[1] - self.fractions[0] < self.gap:
                self.fractions = np.array(bounds, dtype=float)

    # -- building
    def _call(self, t: np.ndarray, conditions: dict[str, Any]) -> Trajectory:
        return self.method(t, self.q, robot=self.robot, **conditions)

    def _raw(self, h: np.ndarray, f: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """Coefficients and knots from the method's own build (checked once, at the start)."""
        t = self.times(h)
        kwargs = dict(self.conditions)
        if self.tv is not None:
            kwargs[self.tv] = np.array([t[0] + f[0] * h[0], t[-2] + f[1] * h[-1]])
        if self.method.uses_robot:
            kwargs["robot"] = self.robot
        pp = self.method.build(t, self.q, **kwargs)
        return np.asarray(pp.c, dtype=float).reshape(pp.c.shape[:2] + (-1,)), np.asarray(pp.x)

    def _plan_constraints(self, traj: Trajectory) -> None:
        """Which knot values each constraint family needs (fixed for the whole solve).

        A derivative that is continuous at every knot (the splines' velocity
        and acceleration) has one value per knot, not one per side; the
        positions at the path points are fixed (no timing moves them), so only
        those at virtual knots and inside the segments count.
        """
        c = np.asarray(traj.c, dtype=float).reshape(traj.c.shape[:2] + (-1,))
        x = np.asarray(traj.x, dtype=float)
        h = np.diff(x)
        tv = traj.virtual_times
        free_knots = np.zeros(x.size, dtype=bool) if tv is None else np.isin(x, tv)
        mid, half = 0.5 * (self.lo + self.hi), 0.5 * self.span
        self.plan = [(0, mid, half, free_knots, False)]
        for order, limit in self.rates.items():
            p = local_derivative(c, order)
            start, end = p[-1], evaluate_local(p, h[:, None])
            scale = max(float(np.abs(p).max()), 1e-300)
            continuous = bool(np.all(np.abs(end[:-1] - start[1:]) <= 1e-9 * scale))
            self.plan.append((order, 0.0, limit, np.ones(x.size, dtype=bool), continuous))

    def _fractions_of(self, tv: np.ndarray, t: np.ndarray) -> np.ndarray:
        first, last = (0, 0) if self.n == 2 else (0, self.n - 2)
        return np.array([(tv[0] - t[first]) / (t[first + 1] - t[first]),
                         (tv[1] - t[last]) / (t[last + 1] - t[last])])

    def times(self, h: np.ndarray) -> np.ndarray:
        return self.t0 + np.concatenate([[0.0], np.cumsum(h)])

    def build(self, h: np.ndarray, f: np.ndarray | None) -> Trajectory:
        t = self.times(h)
        conditions = dict(self.conditions)
        if self.tv is not None:
            conditions[self.tv] = [t[0] + f[0] * h[0], t[-2] + f[1] * h[-1]]
        return self._call(t, conditions)

    # -- the optimiser's constraints: one per knot or segment, joint and candidate instant
    def constraints(self, h: np.ndarray, f: np.ndarray | None) -> np.ndarray:
        """``1 - |value - centre| / half-width ≥ 0`` at every candidate instant.

        For the rates the centre is 0 and the half-width the limit; for the
        positions they are the middle and half of the joint's range (the kink
        of the absolute value sits mid-range, far from where it could bind).
        """
        c, x = self._raw(h, f)
        dx = np.diff(x)
        out = []
        for order, centre, half, knots, continuous in self.plan:
            vals = _candidate_values(c, dx, order, knots, continuous)
            # Positions keep a sliver inside the joint range: no time scale fixes them
            # afterwards, so the solver's tolerance must not put them outside.
            margin = _POSITION_MARGIN if order == 0 else 0.0
            out.append((1.0 - margin - np.abs(vals - centre) / half).ravel())
        return np.concatenate(out)

    # -- exact checks
    def ratio(self, traj: Trajectory) -> float:
        """The uniform time scale that would bring the peaks to the limits (rest to rest)."""
        peaks = peak_values(traj)
        return max(float(np.max(peaks[_RATE_NAMES[k]] / lim)) ** (1.0 / k)
                   for k, lim in self.rates.items())

    def feasible(self, traj: Trajectory) -> bool:
        """Exact peaks within the limits: rates at most ``1 - _MARGIN/2`` of theirs."""
        peaks = peak_values(traj)
        if np.any(peaks["position_min"] < self.lo - self.pos_tol) or np.any(
                peaks["position_max"] > self.hi + self.pos_tol):
            return False
        return all(np.all(peaks[_RATE_NAMES[k]] <= lim * (1.0 - 0.5 * _MARGIN))
                   for k, lim in self.rates.items())

    def fit(self, h: np.ndarray, f: np.ndarray | None) -> _Outcome:
        """Stretch the lengths ``h`` by one factor until the exact peaks meet the limits.

        A fixed-point on the exact ratio (one step for rest-to-rest motion,
        where it is exact), then, if that is not feasible (non-zero end
        conditions, joint limits), doubling and bisection on the factor.
        """
        s, traj = 1.0, self.build(h, f)
        for _ in range(8):
            r = self.ratio(traj)
            if not r > 0:
                return _Outcome(s, None)
            s_new = s * r / (1.0 - _MARGIN)
            done = abs(s_new / s - 1.0) < 1e-14
            s, traj = s_new, self.build(s_new * h, f)
            if done:
                break
        if self.feasible(traj):
            return _Outcome(s, traj)
        low = high = s
        for _ in range(40):
            high *= 2.0
            traj = self.build(high * h, f)
            if self.feasible(traj):
                break
        else:
            return _Outcome(s, None)
        for _ in range(80):
            if high / low - 1.0 < 1e-13:
                break
            mid = np.sqrt(low * high)
            candidate = self.build(mid * h, f)
            if self.feasible(candidate):
                high, traj = mid, candidate
            else:
                low = mid
        return _Outcome(high, traj)


def _candidate_values(c: np.ndarray, h: np.ndarray, order: int, knots: np.ndarray,
                      continuous: bool) -> np.ndarray:
    """Values of the ``order``-th derivative at the candidate instants, shape ``(-1, joints)``.

    ``c`` has shape ``(degree + 1, segments, joints)``.  The candidates are
    the knots selected by ``knots`` (one value per knot when the derivative
    is ``continuous`` there, else one per side) and, inside each segment,
    the real parts of the roots of the next derivative clipped to the
    segment.  Unlike :func:`~.timing.peak_values` (which keeps the real roots
    inside only), every candidate then moves continuously with the
    coefficients: what a gradient-based optimiser needs.
    """
    p = local_derivative(c, order)
    segments, joints = c.shape[1], c.shape[2]
    start = p[-1]                                     # at τ = 0: knot k of segment k
    end = evaluate_local(p, h[:, None])               # at τ = h: knot k + 1 of segment k
    parts = []
    if continuous:
        at_knots = np.concatenate([start, end[-1:]])
        parts.append(at_knots[knots])
    else:
        parts += [start[knots[:-1]], end[knots[1:]]]
    dp = local_derivative(p, 1)
    d = dp.shape[0] - 1
    if p.shape[0] > 1 and d >= 1:
        hh = np.broadcast_to(h[:, None], (segments, joints))
        with np.errstate(divide="ignore", invalid="ignore"):
            if d == 1:
                roots = [-dp[1] / dp[0]]
            elif d == 2:
                a, b, cc = dp
                vertex = -b / (2.0 * a)
                half = np.sqrt(np.maximum(b * b - 4.0 * a * cc, 0.0)) / (2.0 * np.abs(a))
                roots = [vertex - half, vertex + half]
            else:
                lead = dp[0]
                comp = np.zeros((segments * joints, d, d))
                comp[:, 0, :] = (-dp[1:] / np.where(lead == 0, 1.0, lead)).reshape(d, -1).T
                comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
                ev = np.linalg.eigvals(comp).real.reshape(segments, joints, d)
                ev = np.where((lead == 0)[..., None], 0.0, ev)
                roots = [ev[..., k] for k in range(d)]
        for r in roots:
            tau = np.clip(np.where(np.isfinite(r), r, 0.0), 0.0, hh)
            parts.append(evaluate_local(p, tau))
    return np.concatenate(parts) if parts else np.zeros((0, joints))


# ----------------------------------------------------------------------------- public API
def fastest_timing(t: Any, q: Any, robot: Scara | None = None, method: str = "virtual",
                   jerk_limits: Any = None, *, fix_virtual: bool = False,
                   virtual_bounds: Any = VIRTUAL_BOUNDS, **conditions: Any) -> Trajectory:
    r"""The trajectory through the same points that takes the least time within the limits.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the path points: the starting guess and the order; only the
        differences matter (the result starts at ``t[0]``).
    q : array_like, shape (n, 4)
        Joint positions at the points (e.g. from :func:`scara_lab.joint_path`).
    robot : Scara, optional
        Its velocity, acceleration and joint limits (default ``Scara()``).
    method : str
        A registered method that can be retimed (:func:`retimable_methods`:
        ``"natural"``, ``"virtual"`` and any interpolating method that does not
        time itself from the robot); others are refused by name.
    jerk_limits : float or array_like, shape (4,), optional
        Largest ``|q⃛|`` per joint (rad/s³, rad/s³, m/s³, rad/s³).
    fix_virtual : bool
        Keep the virtual points at the fractions of their intervals they have
        at the start (the midpoints by default, or those of a given
        ``t_virtual``) instead of choosing them too.
    virtual_bounds : (low, high)
        Range of the virtual points' fractions of their intervals (module
        docstring: without jerk limits the fastest virtual points sit at the
        ends of this range).
    **conditions
        The method's conditions (``v0``, ``vf``, ``a0``, ``af``…), kept as
        given: the result has the same end conditions.  A ``t_virtual`` is the
        virtual points' starting guess (their place with ``fix_virtual``).

    Returns
    -------
    Trajectory
        The method's trajectory through ``q`` at the optimal times, exactly
        within the limits (:func:`scara_lab.check_limits` is empty; the binding
        peak is within 1e-11 of its limit, never above).  ``parameters`` holds
        the method's conditions and ``"fastest"``: ``active`` (a list of
        ``{"segment", "joint", "limit"}``, :func:`active_limits`),
        ``uniform_duration`` (the guess ``t`` stretched or squeezed by one
        factor onto the limits; None when no such factor meets them, e.g. a
        spline that leaves the joint limits at those times), ``converged``,
        ``message``, ``iterations``, ``jerk_limits`` and, for a method with
        virtual points, ``virtual_fractions``.

    Raises
    ------
    ValueError
        Bad input (naming the argument), or a method to which minimum-time
        timing does not apply.
    FastestTimingError
        No timing meets the limits (e.g. an end velocity beyond its limit, or
        a path that leaves the joint limits however it is timed).

    Warns
    -----
    RuntimeWarning
        The solver stopped before converging; the result is still exactly
        feasible and no slower than uniform scaling.

    Notes
    -----
    See the module docstring for the formulation (log-lengths, one
    constraint per segment, joint and candidate instant, SLSQP, the final
    exact time scale).

    Examples
    --------
    >>> import scara_lab as sl
    >>> path = sl.example_path()
    >>> q = sl.joint_path(path.t, path.poses)
    >>> fast = sl.fastest_timing(path.t, q)
    >>> slow = sl.scale_to_limits(sl.virtual_point_spline(path.t, q))
    >>> sl.check_limits(fast), bool(fast.duration < 0.7 * slow.duration)
    ([], True)
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    if q.ndim != 2 or q.shape[1] != 4:
        raise ValueError(f"`q` must have shape (n, 4), one column per joint, got {q.shape}")
    robot = as_robot(robot)
    m = _retimable(method)
    jerk = None if jerk_limits is None else as_jerk_limits(jerk_limits)
    bounds = _check_bounds(virtual_bounds)
    fix_virtual = as_bool("fix_virtual", fix_virtual)
    if not np.any(q != q[0]):
        raise ValueError("`q` does not move: every point is the same, so there is no "
                         "shortest time")
    robot.check_joint_limits(q, what="point")
    given = {k: v for k, v in conditions.items() if v is not None}
    prob = _Problem(t, q, robot, m, jerk, given, not fix_virtual, bounds)
    _check_imposed(m, given, t.size, prob.rates)
    return _solve(prob)


def _check_imposed(m: Method, given: dict[str, Any], n: int,
                   rates: dict[int, np.ndarray]) -> None:
    """An imposed velocity or acceleration beyond its limit: no timing can help (say so now)."""
    orders = {"velocity": 1, "acceleration": 2, "jerk": 3}
    for c in m.conditions:
        k = orders.get(c.quantity)
        if c.name not in given or k not in rates or c.shape not in ("end", "per_point"):
            continue
        value = c.check(given[c.name], n, (4,))           # (4,) or (n, 4), NaN where free
        # The result keeps every peak a hair below its limit (_MARGIN), so at the limit is out.
        over = np.abs(np.nan_to_num(value)) >= rates[k] * (1.0 - 0.5 * _MARGIN)
        if over.any():
            idx = tuple(int(i) for i in np.argwhere(over)[0])
            j = idx[-1]
            where = f"{c.name}[{', '.join(map(str, idx))}]"
            raise FastestTimingError(f"`{where}` = {value[idx]:g} is not below {JOINT_NAMES[j]}'s "
                                     f"{c.quantity} limit {rates[k][j]:g}: no timing can meet it")


def _solve(prob: _Problem) -> Trajectory:
    """SLSQP from the guess; from two neutral guesses too when the guess leads nowhere feasible."""
    start = prob.fit(prob.h_guess, prob.fractions)
    res, h, f, best = _optimise(prob, start.scale * prob.h_guess, prob.fractions)
    if best.trajectory is None and start.trajectory is None:
        # The guess's spline leaves the joint limits (no uniform scale helps) and the solver
        # did not find its way back: start again from intervals in proportion to each
        # segment's own shortest move (synchronised trapezoids), then from equal intervals.
        rest = minimum_time(np.diff(prob.q, axis=0), prob.robot.velocity_limits,
                            prob.robot.acceleration_limits).max(axis=1)
        for guess in (np.maximum(rest, 1e-3 * max(rest.max(), 1e-9)),
                      np.full(prob.n - 1, prob.h_guess.mean())):
            fractions = None if prob.fractions is None else np.array(prob.default_fractions)
            scale = prob.fit(guess, fractions).scale
            res, h, f, best = _optimise(prob, scale * guess, fractions)
            if best.trajectory is not None:
                break
    chosen, fractions = best, f
    if best.trajectory is None or (start.trajectory is not None
                                   and start.trajectory.duration <= best.trajectory.duration):
        chosen, fractions = start, prob.fractions
    if chosen.trajectory is None:
        raise FastestTimingError(_no_timing_message(prob, h, f))
    if not res.success:
        warnings.warn(f"fastest_timing: the solver stopped early ({res.message}); the result "
                      f"is within the limits but may not be the shortest", RuntimeWarning,
                      stacklevel=3)
    traj = chosen.trajectory
    info = {
        "solver": "SLSQP",
        "converged": bool(res.success),
        "message": str(res.message),
        "iterations": int(res.nit),
        "uniform_duration": (None if start.trajectory is None
                             else float(start.trajectory.duration)),
        "jerk_limits": None if 3 not in prob.rates else prob.rates[3].tolist(),
        "virtual_fractions": None if fractions is None else [float(v) for v in fractions],
        "active": [{"segment": s, "joint": JOINT_NAMES[j], "limit": k}
                   for s, j, k in active_limits(traj, prob.robot, prob.rates.get(3))],
    }
    return Trajectory(traj.c, traj.x, traj.method, {**traj.parameters, "fastest": info})


def _optimise(prob: _Problem, h0: np.ndarray, f0: np.ndarray | None):
    """SLSQP from lengths ``h0`` (and fractions ``f0``), then the exact stretch of its answer.

    Returns the solver's result, its lengths and fractions, and the exact
    outcome (``trajectory`` None when no stretch of them meets the limits).
    """
    n = prob.n
    free = prob.free_virtual
    nv = n - 1 + (2 if free else 0)

    def split(x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        h = h0 * np.exp(x[:n - 1])
        return h, (x[n - 1:] if free else f0)

    memo: dict[bytes, np.ndarray] = {}

    def g(x: np.ndarray) -> np.ndarray:
        key = x.tobytes()
        if key not in memo:
            memo.clear()
            memo[key] = prob.constraints(*split(x))
        return memo[key]

    def g_jac(x: np.ndarray) -> np.ndarray:
        g0 = g(x)
        jac = np.empty((g0.size, x.size))
        for i in range(x.size):
            xi = x.copy()
            xi[i] += _STEP
            jac[:, i] = (prob.constraints(*split(xi)) - g0) / _STEP
        return jac

    total0 = float(h0.sum())

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        h = h0 * np.exp(x[:n - 1])
        grad = np.zeros_like(x)
        grad[:n - 1] = h / total0
        return float(h.sum() / total0), grad

    x0 = np.zeros(nv)
    bounds = [(-_LOG_BOUND, _LOG_BOUND)] * (n - 1)
    cons = [{"type": "ineq", "fun": g, "jac": g_jac}]
    if free:
        x0[n - 1:] = f0
        bounds += [prob.bounds] * 2
        if n == 2:        # both virtual points in the one interval, in order
            gap = prob.gap
            row = np.zeros(nv)
            row[-2:] = (-1.0, 1.0)
            cons.append({"type": "ineq", "fun": lambda x: np.array([x[-1] - x[-2] - gap]),
                         "jac": lambda x: row[None, :]})
    res = minimize(objective, x0, jac=True, method="SLSQP", bounds=bounds, constraints=cons,
                   options={"maxiter": 300, "ftol": 1e-10})
    x = np.asarray(res.x, dtype=float)
    h, f = split(x if np.all(np.isfinite(x)) else x0)
    try:
        best = prob.fit(h, f)
    except (ValueError, np.linalg.LinAlgError):     # a degenerate end point: keep the start
        best = _Outcome(np.nan, None)
    return res, h, f, best


def _no_timing_message(prob: _Problem, h: np.ndarray, f: np.ndarray | None) -> str:
    from .timing import check_limits
    # Stretched far beyond need the rates are tiny: what is still broken cannot be fixed.
    for scale in (1e4, 1.0):
        bad = check_limits(prob.build(scale * h, f), prob.robot, jerk_limits=prob.rates.get(3))
        if bad:
            break
    what = f": {bad[0]}" if bad else ""
    return (f"no timing of the {prob.method.name!r} method's trajectory through these points "
            f"meets the robot's limits{what} (however long it takes; check the end conditions "
            f"and that the path stays inside the joint limits)")


def limit_usage(traj: PPoly, robot: Scara | None = None,
                jerk_limits: Any = None) -> dict[str, np.ndarray]:
    """How much of each limit every segment uses: exact peak over limit.

    Returns
    -------
    dict
        ``"velocity"``, ``"acceleration"`` (and ``"jerk"`` when
        ``jerk_limits`` are given): arrays of shape ``(segments, 4)`` of
        ``peak / limit`` per segment and joint, from the coefficients.  1 is
        at the limit; above 1 breaks it.
    """
    check_trajectory(traj, max_degree=None, joints=4)
    robot = as_robot(robot)
    peaks = peak_values(traj, per_segment=True)
    out = {"velocity": peaks["velocity"] / robot.velocity_limits,
           "acceleration": peaks["acceleration"] / robot.acceleration_limits}
    if jerk_limits is not None:
        out["jerk"] = peaks["jerk"] / as_jerk_limits(jerk_limits)
    return out


def active_limits(traj: PPoly, robot: Scara | None = None, jerk_limits: Any = None,
                  rtol: float = ACTIVE_RTOL) -> list[tuple[int, int, str]]:
    """The limits a trajectory reaches: ``(segment, joint, quantity)``, sorted by segment and joint.

    ``quantity`` is ``"velocity"``, ``"acceleration"`` or ``"jerk"`` when the
    segment's exact peak is within ``rtol`` of the limit (or beyond), and
    ``"position"`` when the motion between two knots reaches a joint limit
    (within ``rtol`` of the joint's range; a path point that sits on a limit
    is not counted: no timing moves it).
    """
    rtol = as_scalar("rtol", rtol, nonnegative=True)
    robot = as_robot(robot)
    usage = limit_usage(traj, robot, jerk_limits)
    order = ["position", *usage]
    out = [(int(s), int(j), name) for name, u in usage.items()
           for s, j in zip(*np.nonzero(u >= 1.0 - rtol))]
    # Joint limits: a segment's extreme near a limit that is not a path point's value.
    peaks = peak_values(traj, per_segment=True)
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    span = hi - lo
    x = np.asarray(traj.x, dtype=float)
    ends = np.asarray(PPoly.__call__(traj, x)).reshape(x.size, -1)
    virtual = getattr(traj, "virtual_times", None)
    is_point = np.ones(x.size, dtype=bool) if virtual is None else ~np.isin(x, virtual)
    for extreme, limit in ((peaks["position_max"], hi), (peaks["position_min"], lo)):
        near = np.abs(extreme - limit) <= rtol * span
        for s, j in zip(*np.nonzero(near)):
            at_point = any(is_point[k] and abs(ends[k, j] - extreme[s, j]) <= 1e-12 * span[j]
                           for k in (s, s + 1))
            if not at_point:
                out.append((int(s), int(j), "position"))
    return sorted(set(out), key=lambda a: (a[0], a[1], order.index(a[2])))


# ----------------------------------------------------------------------------- virtual points
def best_virtual_points(t: Any, q: Any, objective: str = "peak_acceleration",
                        robot: Scara | None = None, *, method: str = "virtual",
                        virtual_bounds: Any = VIRTUAL_BOUNDS, **conditions: Any) -> Trajectory:
    r"""For fixed times, the virtual points that minimise the peak acceleration or the duration.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the path points (kept).
    q : array_like, shape (n,) or (n, joints)
        Joint positions; for ``objective="duration"`` shape (n, 4).
    objective : {"peak_acceleration", "duration"}
        ``"peak_acceleration"``: the largest ``|q̈|`` over all joints and the
        whole trajectory.  ``"duration"``: the duration after stretching time
        uniformly until the robot's limits hold (as :func:`fastest_timing`'s
        exact step does, end conditions kept).
    robot : Scara, optional
        The limits for ``objective="duration"`` (default ``Scara()``).
    method : str
        A registered method with virtual points (a ``"times"`` condition).
    virtual_bounds : (low, high)
        Range of the fractions of the first and last intervals searched.
    **conditions
        The method's other conditions (``v0``…), kept.

    Returns
    -------
    Trajectory
        The method's trajectory at the given times with the best virtual
        points; ``parameters["best_virtual_points"]`` holds the objective,
        its value and the fractions.

    Notes
    -----
    Two variables and a non-smooth objective (a max over joints and
    segments): a grid over the fractions, 19 by 19, then scipy's bounded
    Nelder-Mead from the best grid point.  Deterministic.

    Examples
    --------
    The textbook case (Sciavicco & Siciliano): midpoints give a peak of
    20.1 rad/s², virtual points at 0.5 s and 4.5 s 15.7 rad/s².

    >>> import numpy as np
    >>> from scara_lab import best_virtual_points, peak_values
    >>> best = best_virtual_points([0, 2, 3, 5], [0, 2 * np.pi, np.pi / 2, np.pi])
    >>> bool(peak_values(best)["acceleration"] <= 15.7)
    True
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    objective = as_choice("objective", objective, ("peak_acceleration", "duration"))
    m = methods.get(method)
    tv = _times_condition(m)
    if tv is None:
        with_points = [x.name for x in methods.all_methods() if _times_condition(x)]
        raise ValueError(f"`method`: the {m.name!r} method ({m.label}) has no virtual points; "
                         f"methods with them: {', '.join(map(repr, with_points)) or 'none'}")
    lo, hi = _check_bounds(virtual_bounds)
    given = {k: v for k, v in conditions.items() if v is not None and k != tv}
    h = np.diff(t)
    if objective == "duration":
        if q.ndim != 2 or q.shape[1] != 4:
            raise ValueError(f"`q` must have shape (n, 4) for objective=\"duration\" (the "
                             f"robot's limits), got {q.shape}")
        robot = as_robot(robot)
        prob = _Problem(t, q, robot, m, None, given, True, (lo, hi))

        def value(f: np.ndarray) -> float:
            out = prob.fit(h, f)
            return np.inf if out.trajectory is None else out.trajectory.duration
    else:
        robot = None if robot is None else as_robot(robot)

        def build(f: np.ndarray) -> Trajectory:
            a, b = (0, 0) if t.size == 2 else (0, t.size - 2)
            times = [t[a] + f[0] * h[a], t[b] + f[1] * h[b]]
            return m(t, q, robot=robot, **given, **{tv: times})

        def value(f: np.ndarray) -> float:
            return float(np.max(peak_values(build(f))["acceleration"]))

    def penalised(f: np.ndarray) -> float:
        gap = min(lo, 0.5 * (hi - lo))
        if not (lo <= f[0] <= hi and lo <= f[1] <= hi) or (t.size == 2 and f[1] - f[0] < gap):
            return np.inf
        return value(f)

    grid = np.linspace(lo, hi, 19)
    pairs = [(a, b) for a in grid for b in grid]
    values = [penalised(np.array(p)) for p in pairs]
    k = int(np.argmin(values))
    if not np.isfinite(values[k]):
        raise FastestTimingError(f"no virtual points of the {m.name!r} method in "
                                 f"{virtual_bounds} meet the robot's limits at any duration")
    res = minimize(penalised, np.array(pairs[k]), method="Nelder-Mead",
                   bounds=[(lo, hi), (lo, hi)],
                   options={"xatol": 1e-7, "fatol": 1e-12, "maxiter": 400})
    f = np.asarray(res.x, dtype=float) if res.fun <= values[k] else np.array(pairs[k])
    best = float(min(res.fun, values[k]))
    if objective == "duration":
        out = prob.build(h, f)
    else:
        out = build(f)
    info = {"objective": objective, "value": best, "fractions": [float(v) for v in f]}
    return Trajectory(out.c, out.x, out.method, {**out.parameters, "best_virtual_points": info})


# ----------------------------------------------------------------------------- TOPP bridge
class GeometricPath:
    """A trajectory seen as a geometric path ``q(s)``, its time being the path parameter ``s``.

    It has the interface of toppra's geometric paths (``path(s, order)``,
    ``path_interval``, ``dof``, ``waypoints``) without importing toppra, so
    that a time-optimal path parametrization can retime exactly the path the
    course plans.

    Parameters
    ----------
    trajectory : PPoly
        E.g. the virtual-point spline through the points at their times.
    """

    def __init__(self, trajectory: PPoly) -> None:
        self.trajectory = check_trajectory(trajectory, "trajectory")

    def __call__(self, s: Any, order: int = 0) -> np.ndarray:
        """``q``, ``dq/ds`` or ``d²q/ds²`` (``order`` 0, 1, 2) at path positions ``s``."""
        return self.trajectory(np.asarray(s, dtype=float), order)

    @property
    def path_interval(self) -> np.ndarray:
        """First and last path position."""
        return np.array([self.trajectory.x[0], self.trajectory.x[-1]], dtype=float)

    @property
    def dof(self) -> int:
        """Number of joints."""
        c = self.trajectory.c
        return int(np.prod(c.shape[2:], dtype=int)) if c.ndim > 2 else 1

    @property
    def waypoints(self) -> tuple[np.ndarray, np.ndarray]:
        """The knots and the positions there."""
        x = np.asarray(self.trajectory.x, dtype=float)
        return x, self.trajectory(x)


def retime_path(path: Any, s: Any, sd: Any) -> PPoly:
    r"""The trajectory ``q(s(t))`` of a path traversed at path velocities ``sd`` at positions ``s``.

    Between grid points the path acceleration is constant (the output of a
    time-optimal path parametrization such as TOPP-RA's constant-acceleration
    parametrizer), so ``t_{k+1} = t_k + 2 Δs_k / (ṡ_k + ṡ_{k+1})`` and
    ``s(t)`` is quadratic on each grid interval.  Composing the path's
    polynomials with it gives a piecewise polynomial of twice the path's
    degree, split where ``s(t)`` crosses a knot of the path: exact, so that
    :func:`~.timing.peak_values` finds its true peaks.

    Parameters
    ----------
    path : PPoly or GeometricPath
        The geometric path ``q(s)``.
    s : array_like, shape (N,)
        Increasing path positions from the path's start to its end.
    sd : array_like, shape (N,)
        Path velocities there, ``ṡ ≥ 0``, no two consecutive zeros.

    Returns
    -------
    PPoly
        ``q(t)`` from ``t = 0``, of degree ``2 × (path degree)``.
    """
    traj = path.trajectory if isinstance(path, GeometricPath) else check_trajectory(path, "path")
    s = as_times("s", s)
    sd = as_path_values("sd", sd, s.size, "s")
    if sd.ndim != 1:
        raise ValueError(f"`sd` must be one path velocity per path position, got shape {sd.shape}")
    if np.any(sd < 0):
        i = int(np.argmax(sd < 0))
        raise ValueError(f"`sd` must not be negative, but `sd[{i}]` is {sd[i]:g}")
    both = (sd[:-1] + sd[1:]) <= 0
    if both.any():
        i = int(np.argmax(both))
        raise ValueError(f"`sd[{i}]` and `sd[{i + 1}]` are both zero: the path would stop "
                         f"between them forever")
    x = np.asarray(traj.x, dtype=float)
    if not (np.isclose(s[0], x[0], rtol=0, atol=1e-12 * max(1.0, abs(x[0])))
            and np.isclose(s[-1], x[-1], rtol=0, atol=1e-12 * max(1.0, abs(x[-1])))):
        raise ValueError(f"`s` must run from the path's start {x[0]:g} to its end {x[-1]:g}, "
                         f"got {s[0]:g} … {s[-1]:g}")
    c = np.asarray(traj.c, dtype=float)
    c = c.reshape(c.shape[:2] + (-1,))
    ds = np.diff(s)
    dt = 2.0 * ds / (sd[:-1] + sd[1:])
    u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
    t_grid = np.concatenate([[0.0], np.cumsum(dt)])
    pieces_c, pieces_x = [], []
    for k in range(ds.size):
        # Breakpoints of s(t) in this grid interval: its start and each path knot inside.
        inner = x[(x > s[k]) & (x < s[k + 1])]
        d = inner - s[k]
        tau = np.concatenate([[0.0], 2.0 * d / (sd[k] + np.sqrt(sd[k] ** 2 + 2.0 * u[k] * d))])
        starts = np.concatenate([[s[k]], inner])
        for j, (ta, sa) in enumerate(zip(tau, starts)):
            i = int(np.clip(np.searchsorted(x, sa, side="right") - 1, 0, x.size - 2))
            # s(t) - x_i in local time τ' = τ - ta: quadratic, highest power first.
            sigma = np.array([0.5 * u[k], sd[k] + u[k] * ta, sa - x[i]])
            pieces_c.append(_compose(c[:, i, :], sigma))
            pieces_x.append(t_grid[k] + ta)
    pieces_x.append(t_grid[-1])
    cc = np.stack(pieces_c, axis=1)
    shape = np.asarray(traj.c).shape[2:]
    return PPoly(cc.reshape(cc.shape[:2] + shape), np.array(pieces_x))


def _compose(c: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Coefficients of ``P(σ(τ))``: ``c`` (degree + 1, joints) highest first, σ a polynomial."""
    degree = c.shape[0] - 1
    out_degree = degree * (sigma.size - 1)
    out = np.zeros((out_degree + 1, c.shape[1]))
    acc = c[:1].copy()                                  # Horner: acc = acc * σ + c_m
    for m in range(1, degree + 1):
        acc = np.stack([np.convolve(acc[:, j], sigma) for j in range(c.shape[1])], axis=1)
        acc[-1] += c[m]
    out[out_degree + 1 - acc.shape[0]:] = acc
    return out
