"""Sampling on the controller's clock, limit checks and time scaling.

The controller runs at 1 kHz (section 4): :func:`sample` gives position,
velocity and acceleration every ``dt``.  :func:`check_limits` finds every
violation of the robot's joint, velocity and acceleration limits exactly,
from the cubic coefficients (no sampling), and :func:`scale_to_limits`
stretches time uniformly until the trajectory is feasible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_finite_array
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from .splines import Trajectory

__all__ = ["sample", "sample_times", "check_limits", "scale_to_limits", "LimitViolation",
           "peak_values"]


def _check_traj(traj: PPoly) -> None:
    if not isinstance(traj, PPoly) or traj.c.shape[0] > 4:
        raise ValueError("`traj` must be a cubic scipy.interpolate.PPoly (a scara_lab trajectory)")


def sample_times(traj: PPoly, dt: float = 1e-3) -> np.ndarray:
    """Controller ticks ``x0, x0 + dt, …`` up to and including the final instant.

    When the duration is not a whole number of ticks, the last tick is the
    final instant itself (a shorter last step).
    """
    dt = float(as_finite_array("dt", dt, ndim=0))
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
    _check_traj(traj)
    t = sample_times(traj, dt)
    # scipy's compiled evaluator is as fast as it gets: three passes over t.
    return t, traj(t), traj(t, 1), traj(t, 2)


@dataclass(frozen=True)
class LimitViolation:
    """One limit exceeded: on which joint, of what, when, by how much."""

    joint: int
    quantity: str          # "position", "velocity" or "acceleration"
    time: float
    value: float
    limit: float

    def __str__(self) -> str:
        unit = JOINT_UNITS[self.joint] if self.joint < 4 else ""
        suffix = {"position": "", "velocity": "/s", "acceleration": "/s²"}[self.quantity]
        name = JOINT_NAMES[self.joint] if self.joint < 4 else f"joint {self.joint}"
        return (f"{name} {self.quantity} {self.value:.4g} {unit}{suffix} at t = {self.time:.4f} s "
                f"beyond the limit {self.limit:.4g} {unit}{suffix}")


def _extrema(traj: PPoly, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Candidate extreme points of the ``order``-th derivative, per segment.

    Returns times ``(segments, 3, joints)`` and values there: the segment
    ends and, for position and velocity, the interior stationary points of
    that derivative (roots of the next derivative, in closed form).
    """
    x, c = traj.x, np.asarray(traj.c, dtype=float)
    c = c.reshape(c.shape[:2] + (-1,))
    k = c.shape[0]
    cc = np.zeros((4,) + c.shape[1:])
    cc[4 - k:] = c
    c3, c2, c1, c0 = cc
    h = np.diff(x)[:, None] * np.ones_like(c3)
    # Derivative ``order`` as a polynomial in τ: coefficients p2 τ² + p1 τ + p0.
    if order == 0:
        # Stationary points: 3 c3 τ² + 2 c2 τ + c1 = 0.
        A, B, C = 3 * c3, 2 * c2, c1
        disc = B * B - 4 * A * C
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(A != 0, (-B - sq) / (2 * A), np.where(B != 0, -C / B, 0.0))
            r2 = np.where(A != 0, (-B + sq) / (2 * A), 0.0)
        r1 = np.where(disc >= 0, r1, 0.0)
        r2 = np.where(disc >= 0, r2, 0.0)
        taus = np.stack([np.zeros_like(h), h, np.clip(r1, 0, h), np.clip(r2, 0, h)], axis=1)
        vals = ((c3[:, None] * taus + c2[:, None]) * taus + c1[:, None]) * taus + c0[:, None]
    elif order == 1:
        # Stationary point of the velocity: 6 c3 τ + 2 c2 = 0.
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(c3 != 0, -c2 / (3 * c3), 0.0)
        taus = np.stack([np.zeros_like(h), h, np.clip(r, 0, h)], axis=1)
        vals = (3 * c3[:, None] * taus + 2 * c2[:, None]) * taus + c1[:, None]
    else:
        taus = np.stack([np.zeros_like(h), h], axis=1)
        vals = 6 * c3[:, None] * taus + 2 * c2[:, None]
    return x[:-1, None, None] + taus, vals


def peak_values(traj: PPoly) -> dict[str, np.ndarray]:
    """Exact peaks per joint: ``min``/``max`` position, ``|velocity|``, ``|acceleration|``."""
    _check_traj(traj)
    _, p = _extrema(traj, 0)
    _, v = _extrema(traj, 1)
    _, a = _extrema(traj, 2)
    return {
        "position_min": p.min(axis=(0, 1)),
        "position_max": p.max(axis=(0, 1)),
        "velocity": np.abs(v).max(axis=(0, 1)),
        "acceleration": np.abs(a).max(axis=(0, 1)),
    }


def check_limits(traj: PPoly, robot: Scara | None = None, rtol: float = 1e-9) -> list[LimitViolation]:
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

    Returns
    -------
    list of LimitViolation
        One entry per joint, quantity and stretch of consecutive segments
        beyond the limit, at the stretch's worst point (found exactly from
        the coefficients), sorted by time.  Empty when the trajectory is
        feasible.
    """
    _check_traj(traj)
    robot = Scara() if robot is None else robot
    if traj.c.shape[2:] != (4,):
        raise ValueError(f"`traj` must have 4 joints to be checked against a Scara, "
                         f"got coefficients of shape {traj.c.shape}")
    out: list[LimitViolation] = []
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    vlim, alim = robot.velocity_limits, robot.acceleration_limits
    pos_scale = np.maximum(np.abs(robot.joint_limits).max(axis=1), 1.0)
    for quantity, order, tol in (("position", 0, rtol * pos_scale),
                                 ("velocity", 1, rtol * vlim),
                                 ("acceleration", 2, rtol * alim)):
        times, vals = _extrema(traj, order)            # (segments, candidates, joints)
        if order == 0:
            excess = np.maximum(lo - vals, vals - hi)
        else:
            excess = np.abs(vals) - (vlim if order == 1 else alim)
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
                    limit = float(np.copysign((vlim if order == 1 else alim)[j], value))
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
    _check_traj(traj)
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
    """The same path traversed ``s`` times slower (``s > 1``) or faster."""
    x0 = traj.x[0]
    k = traj.c.shape[0]
    powers = np.arange(k - 1, -1, -1).reshape((k,) + (1,) * (traj.c.ndim - 1))
    c = traj.c / s**powers
    x = x0 + s * (traj.x - x0)
    method = getattr(traj, "method", "piecewise-cubic")
    params = dict(getattr(traj, "parameters", {}) or {})
    params["time_scale"] = s * params.get("time_scale", 1.0)
    for key in ("v0", "vf"):
        if key in params:
            params[key] = (np.asarray(params[key]) / s).tolist()
    for key in ("a0", "af"):
        if key in params:
            params[key] = (np.asarray(params[key]) / s**2).tolist()
    if "t_virtual" in params:
        params["t_virtual"] = (x0 + s * (np.asarray(params["t_virtual"]) - x0)).tolist()
    out = Trajectory.from_coefficients(c, x, method, params)
    if getattr(traj, "virtual_times", None) is not None:
        out.virtual_times = x0 + s * (traj.virtual_times - x0)
        out.virtual_positions = traj.virtual_positions.copy()
    return out
