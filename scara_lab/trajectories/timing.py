"""Sampling on the controller's clock, limit checks and time scaling.

The controller runs at 1 kHz (section 4): :func:`sample` gives position,
velocity and acceleration every ``dt``.  :func:`check_limits` finds every
violation of the robot's joint, velocity and acceleration limits (and of
jerk limits, when given) exactly, from the polynomial coefficients (no
sampling), and :func:`scale_to_limits` stretches time uniformly until the
trajectory is feasible.  :mod:`.fastest` chooses the interval lengths
instead.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_per_joint, as_scalar
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from . import methods
from .trajectory import (UNKNOWN_METHOD, Trajectory, check_trajectory, evaluate_local,
                         local_derivative)

__all__ = ["sample", "sample_times", "check_limits", "scale_to_limits", "LimitViolation",
           "peak_values", "as_jerk_limits"]


def sample_times(traj: PPoly, dt: float = 1e-3) -> np.ndarray:
    """Controller ticks ``x0, x0 + dt, …`` up to and including the final instant.

    When the duration is not a whole number of ticks, the last tick is the
    final instant itself (a shorter last step).
    """
    dt = as_scalar("dt", dt)
    if dt <= 0:
        raise ValueError(f"`dt` must be a positive period in s, got {dt:g}")
    t0, t1 = float(traj.x[0]), float(traj.x[-1])
    steps = int(np.ceil((t1 - t0) / dt - 1e-9))
    t = t0 + dt * np.arange(steps + 1)
    t[-1] = t1
    return t


def sample(traj: PPoly, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample a trajectory on the controller's clock.

    Parameters
    ----------
    traj : PPoly
        A trajectory from this package.
    dt : float
        Sample period in s (the controller's 1 ms by default).

    Returns
    -------
    t, q, qd, qdd : ndarray
        Times ``(N,)`` and position, velocity, acceleration ``(N, joints)``
        (or ``(N,)`` for a 1-D trajectory); the final instant included.

    Examples
    --------
    >>> from scara_lab import natural_spline, sample
    >>> t, q, qd, qdd = sample(natural_spline([0, 1], [0.0, 2.0]))
    >>> t.size, float(q[-1]), float(qd[500])
    (1001, 2.0, 2.0)
    """
    check_trajectory(traj)
    t = sample_times(traj, dt)
    # scipy's compiled evaluator is as fast as it gets: three passes over t.
    return t, traj(t), traj(t, 1), traj(t, 2)


@dataclass(frozen=True)
class LimitViolation:
    """One limit exceeded: on which joint, of what, when, by how much."""

    joint: int
    quantity: str          # "position", "velocity", "acceleration" or "jerk"
    time: float
    value: float
    limit: float

    def __str__(self) -> str:
        unit = JOINT_UNITS[self.joint] if self.joint < 4 else ""
        suffix = {"position": "", "velocity": "/s", "acceleration": "/s²",
                  "jerk": "/s³"}[self.quantity]
        name = JOINT_NAMES[self.joint] if self.joint < 4 else f"joint {self.joint}"
        return (f"{name} {self.quantity} {self.value:.4g} {unit}{suffix} at t = {self.time:.4f} s "
                f"beyond the limit {self.limit:.4g} {unit}{suffix}")


def _real_roots(p: np.ndarray, h: np.ndarray) -> np.ndarray:
    """Real roots in ``[0, h]`` of the polynomials ``p`` (highest power first on axis 0).

    ``p`` has shape ``(m + 1, N)`` and ``h`` shape ``(N,)``; the result has
    shape ``(N, m)`` with NaN where there are fewer roots.  A polynomial whose
    leading coefficients vanish is solved at its true degree: linear and
    quadratic ones in closed form (the numerically stable quadratic
    formula), higher ones as the eigenvalues of their companion matrices,
    batched, each polished by two Newton steps.
    """
    m, n = p.shape[0] - 1, p.shape[1]
    out = np.full((n, max(m, 1)), np.nan)
    if m < 1:
        return out
    # Leading index: the first coefficient that matters on [0, h].
    powers = np.arange(m, -1, -1)[:, None]
    size = np.abs(p) * np.maximum(h, 1e-300) ** powers
    scale = size.max(axis=0)
    significant = size > 1e-14 * scale
    lead = np.where(significant.any(axis=0), np.argmax(significant, axis=0), m)
    for d in range(1, m + 1):                     # true degree d: p[m - d] leads
        sel = np.flatnonzero(lead == m - d)
        if sel.size == 0:
            continue
        c = p[m - d:, sel] / p[m - d, sel]        # monic, shape (d + 1, k)
        if d == 1:
            r = -c[1][:, None]
        elif d == 2:
            b, cc = c[1], c[2]
            disc = b * b - 4.0 * cc
            sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
            qq = -0.5 * (b + np.copysign(sq, b))
            with np.errstate(divide="ignore", invalid="ignore"):
                r = np.stack([qq, np.where(qq != 0, cc / qq, 0.0)], axis=1)
        else:
            comp = np.zeros((sel.size, d, d))
            comp[:, 0, :] = -c[1:].T
            comp[:, np.arange(1, d), np.arange(d - 1)] = 1.0
            ev = np.linalg.eigvals(comp)
            real = np.abs(ev.imag) <= 1e-9 * np.maximum(1.0, np.abs(ev.real))
            r = np.where(real, ev.real, np.nan)
            for _ in range(2):                    # Newton: p(r) / p'(r), monic coefficients
                val = np.zeros_like(r)
                der = np.zeros_like(r)
                for k in range(d + 1):
                    der = der * r + val
                    val = val * r + c[k][:, None]
                with np.errstate(divide="ignore", invalid="ignore"):
                    step = np.where(der != 0, val / der, 0.0)
                r = r - np.where(np.isfinite(step), step, 0.0)
        inside = (r >= 0) & (r <= h[sel, None])
        out[sel, :r.shape[1]] = np.where(inside, r, np.nan)
    return out


def _extrema(traj: PPoly, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate extreme points of the ``order``-th derivative, per segment.

    Returns times and values of shape ``(segments, candidates, joints)``: the
    two segment ends and the real roots of the next derivative inside the
    segment (where a candidate does not exist it repeats the segment start).
    Exact for every degree: the stationary points come from the
    coefficients, never from a sample.
    """
    x = traj.x
    c = np.asarray(traj.c, dtype=float)
    c = c.reshape(c.shape[:2] + (-1,))                     # (k + 1, segments, joints)
    segments, joints = c.shape[1], c.shape[2]
    h = np.diff(x)
    p = local_derivative(c, order)                         # the quantity
    dp = local_derivative(p, 1)                            # its rate: stationary points
    roots = _real_roots(dp.reshape(dp.shape[0], -1), np.repeat(h, joints))
    roots = roots.reshape(segments, joints, -1).transpose(0, 2, 1)
    taus = np.concatenate([np.zeros((segments, 1, joints)),
                           np.broadcast_to(h[:, None, None], (segments, 1, joints)),
                           np.where(np.isnan(roots), 0.0, roots)], axis=1)
    vals = evaluate_local(p[:, :, None, :], taus)
    return x[:-1, None, None] + taus, vals


def peak_values(traj: PPoly, per_segment: bool = False) -> dict[str, np.ndarray]:
    """Exact peaks per joint: ``min``/``max`` position, ``|velocity|``, ``|acceleration|``, ``|jerk|``.

    Parameters
    ----------
    traj : PPoly
        A trajectory of any polynomial degree (the extrema come from the
        coefficients: the segment ends and the real roots of the next
        derivative).
    per_segment : bool
        Give the peaks of every segment, shape ``(segments, joints)``,
        instead of over the whole trajectory, shape ``(joints,)``.

    Returns
    -------
    dict
        ``"position_min"``, ``"position_max"``, ``"velocity"``,
        ``"acceleration"``, ``"jerk"``.  Where a derivative jumps at a knot
        (the jerk of a cubic spline), each side counts for its own segment.
    """
    check_trajectory(traj, max_degree=None)
    axis = 1 if per_segment else (0, 1)
    _, p = _extrema(traj, 0)
    out = {"position_min": p.min(axis=axis), "position_max": p.max(axis=axis)}
    for name, order in (("velocity", 1), ("acceleration", 2), ("jerk", 3)):
        out[name] = np.abs(_extrema(traj, order)[1]).max(axis=axis)
    return out


def as_jerk_limits(jerk_limits: Any, name: str = "jerk_limits") -> np.ndarray:
    """Jerk limits as 4 positive floats, rad/s³, rad/s³, m/s³, rad/s³ (a scalar applies to all)."""
    return as_per_joint(name, jerk_limits, (4,), positive=True)


def check_limits(traj: PPoly, robot: Scara | None = None, rtol: float = 1e-9,
                 jerk_limits: Any = None) -> list[LimitViolation]:
    """Every violation of the robot's joint, velocity and acceleration limits.

    Parameters
    ----------
    traj : PPoly
        A 4-joint trajectory.
    robot : Scara, optional
        Defaults to ``Scara()``.
    rtol : float
        Relative tolerance on each limit (so that a trajectory scaled exactly
        to a limit passes).
    jerk_limits : float or array_like, shape (4,), optional
        Largest ``|q⃛|`` per joint (rad/s³, rad/s³, m/s³, rad/s³), positive;
        checked too when given (the robot itself has no jerk limits).

    Returns
    -------
    list of LimitViolation
        One entry per joint, quantity and stretch of consecutive segments
        beyond the limit, at the stretch's worst point (found exactly from
        the coefficients), sorted by time.  Empty when the trajectory is
        feasible.
    """
    check_trajectory(traj)
    robot = Scara() if robot is None else robot
    if traj.c.shape[2:] != (4,):
        raise ValueError(f"`traj` must have 4 joints to be checked against a Scara, "
                         f"got coefficients of shape {traj.c.shape}")
    out: list[LimitViolation] = []
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    rate_limits = {1: robot.velocity_limits, 2: robot.acceleration_limits}
    pos_scale = np.maximum(np.abs(robot.joint_limits).max(axis=1), 1.0)
    checks = [("position", 0, rtol * pos_scale), ("velocity", 1, rtol * rate_limits[1]),
              ("acceleration", 2, rtol * rate_limits[2])]
    if jerk_limits is not None:
        rate_limits[3] = as_jerk_limits(jerk_limits)
        checks.append(("jerk", 3, rtol * rate_limits[3]))
    for quantity, order, tol in checks:
        times, vals = _extrema(traj, order)            # (segments, candidates, joints)
        if order == 0:
            excess = np.maximum(lo - vals, vals - hi)
        else:
            excess = np.abs(vals) - rate_limits[order]
        worst = np.argmax(excess, axis=1)               # (segments, joints)
        seg_excess = np.take_along_axis(excess, worst[:, None], 1)[:, 0]
        bad = seg_excess > tol
        for j in np.flatnonzero(bad.any(axis=0)).tolist():
            # One report per run of consecutive violating segments: a peak
            # on a shared knot belongs to both neighbours but is one event.
            segs = np.flatnonzero(bad[:, j])
            for run in np.split(segs, np.flatnonzero(np.diff(segs) > 1) + 1):
                s = int(run[np.argmax(seg_excess[run, j])])
                value = float(vals[s, worst[s, j], j])
                if order == 0:
                    limit = float(lo[j] if value < lo[j] else hi[j])
                else:
                    limit = float(np.copysign(rate_limits[order][j], value))
                out.append(LimitViolation(j, quantity, float(times[s, worst[s, j], j]), value,
                                          limit))
    out.sort(key=lambda v: (v.time, v.joint))
    return out


def scale_to_limits(traj: PPoly, robot: Scara | None = None) -> Trajectory:
    """Stretch time uniformly until velocities and accelerations are within limits.

    With ``t' = t0 + s (t - t0)`` velocities scale by ``1/s`` and accelerations
    by ``1/s²``, so ``s = max(1, v_peak/v_max, sqrt(a_peak/a_max))`` over the
    joints.  A feasible trajectory is returned unchanged (``s = 1``); the
    positions, and so the joint limits, do not change with time scaling.

    Raises
    ------
    ValueError
        If the path itself leaves the joint limits (time cannot fix that).
    """
    check_trajectory(traj)
    robot = Scara() if robot is None else robot
    bad = [v for v in check_limits(traj, robot) if v.quantity == "position"]
    if bad:
        raise ValueError(f"the path leaves the joint limits, which no time scaling can fix: "
                         f"{bad[0]}")
    peaks = peak_values(traj)
    s = max(1.0, float(np.max(peaks["velocity"] / robot.velocity_limits)),
            float(np.sqrt(np.max(peaks["acceleration"] / robot.acceleration_limits))))
    return time_scaled(traj, s)


def time_scaled(traj: PPoly, s: float) -> Trajectory:
    """The same path traversed ``s`` times slower (``s > 1``) or faster (``s < 1``).

    With ``t' = t0 + s (t - t0)`` the k-th derivative shrinks by ``s**k``; the
    method's parameters change as the registry says (:meth:`Method.scale_parameters`:
    end velocities by ``1/s``, virtual times move with the clock, durations
    grow…).  A trajectory whose method is not registered keeps its
    parameters as they were.  ``parameters["time_scale"]`` accumulates ``s``.

    Raises
    ------
    ValueError
        ``s`` not a positive finite number (0 would collapse every segment).
    """
    check_trajectory(traj)
    s = as_scalar("s", s, positive=True)
    x0 = float(traj.x[0])
    k = traj.c.shape[0]
    powers = np.arange(k - 1, -1, -1).reshape((k,) + (1,) * (traj.c.ndim - 1))
    c = traj.c / s**powers
    x = x0 + s * (traj.x - x0)
    method = getattr(traj, "method", UNKNOWN_METHOD)
    params = dict(getattr(traj, "parameters", None) or {})
    if method in methods.names():
        params = methods.get(method).scale_parameters(params, s, x0)
    params["time_scale"] = s * params.get("time_scale", 1.0)
    return Trajectory(c, x, method, params)
