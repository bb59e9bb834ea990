r"""Checker for the tuning exercise: PD gains that keep the following error within a bound.

The paper's controller (section 4, step c) runs independent-joint PD,
``τ = Kp (q_ref - q) + Kd (q̇_ref - q̇)``.  The student writes
``tune_gains(path, bound)`` that returns per-joint gains ``(kp, kd)`` for the
reference file ``path``; the checker runs the file with those gains on a
fresh simulated SCARA (:func:`scara_lab.robot_side.controller.execute`) and asks that

* the run completes (the supervisor found no fault);
* the largest following error of each joint over the trajectory stays within ``bound``;
* no drive saturates (beyond that the PD law no longer acts as designed);
* each joint is well damped: ``0.5 ≤ ζ ≤ 2`` with ``ζ = Kd / (2 sqrt(Kp J))``
  for the joint's largest inertia ``J``
  (:meth:`scara_lab.robot_side.dynamics.ScaraDynamics.nominal_inertias`).

There is no single right answer; any gains that meet all four pass.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..robot.path import example_path, joint_path
from ..trajectories.point_to_point import trapezoidal
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from ..trajectories import virtual_point_spline
from ..trajectories.timing import scale_to_limits
from ._framework import Case, CheckResult, Mismatch, Part, _finish, case_rng, fmt, run_check

__all__ = ["check_tune_gains", "DAMPING_RANGE"]

SEED_GAINS = 6401
#: The damping ratios the checker accepts, per joint.
DAMPING_RANGE = (0.5, 2.0)


class _Goal:
    """What a case expects, in words (there is no single right pair of gains)."""

    def __init__(self, bound: np.ndarray) -> None:
        self.bound = bound

    def __repr__(self) -> str:
        return (f"gains (kp, kd) that keep every joint's following error within "
                f"({_vec(self.bound)}), well damped and unsaturated")


def _joints(names: list[str]) -> str:
    """"θ1", "θ1 and θ2", "θ1, θ2 and d3"."""
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _vec(v: np.ndarray, digits: int = 4) -> str:
    return ", ".join(f"{x:.{digits}g}" for x in v)


def _trajectories(folder: Path) -> dict[str, Path]:
    """The reference files the cases run: the course's path twice, and a trapezoidal move."""
    from ..controller_files.files import write_reference_file

    robot = Scara()
    path = example_path()
    q = joint_path(path.t, path.poses, robot)
    trapezoid = trapezoidal([0.3, 1.2, 0.05, 0.0], [-0.6, 0.4, 0.15, 1.0],
                            vmax=0.8 * robot.velocity_limits,
                            amax=0.8 * robot.acceleration_limits)
    # The path backwards, its virtual points placed otherwise.  (Not a natural spline: it
    # starts moving at once, a step from rest that no gains can follow.)
    back = joint_path(path.t, path.poses[::-1], robot)
    t_virtual = [path.t[0] + 0.3 * (path.t[1] - path.t[0]),
                 path.t[-2] + 0.7 * (path.t[-1] - path.t[-2])]
    out = {}
    for name, traj in (("virtual", scale_to_limits(virtual_point_spline(path.t, q), robot)),
                       ("backwards", scale_to_limits(
                           virtual_point_spline(path.t, back, t_virtual=t_virtual), robot)),
                       ("trapezoid", trapezoid)):
        out[name] = write_reference_file(folder / f"{name}_reference.txt", traj, robot=robot)
    return out


def _parts(rng: np.random.Generator, files: dict[str, Path]) -> list[Part]:
    def case(name: str, scale: np.ndarray, about: str) -> Case:
        bound = np.round(scale * rng.uniform(0.85, 1.15, 4), 6)
        return Case({"path": str(files[name]), "bound": bound}, _Goal(bound), {"about": about})

    loose = np.array([2e-3, 5e-3, 5e-3, 5e-3])
    tight = np.array([3e-4, 8e-4, 8e-4, 8e-4])
    medium = np.array([5e-4, 1.2e-3, 1.2e-3, 1.2e-3])
    return [
        Part("a loose bound on the course's path (virtual points)", 1,
             [case("virtual", loose, "the course's path, virtual-point spline")],
             "start from gains that place each joint's closed loop at a bandwidth ω with "
             "damping ζ (treat the joint as an inertia J): then raise ω where the error is too "
             "large."),
        Part("tight bounds on the same path", 2,
             [case("virtual", tight, "the course's path, virtual-point spline")
              for _ in range(3)],
             "the following error falls as the bandwidth ω rises (roughly as 1/ω²): raise ω on "
             "the joints whose error is too large, run again, repeat."),
        Part("other trajectories: the path backwards and a trapezoidal move", 2,
             [case("backwards", medium, "the course's path backwards, other virtual times"),
              case("trapezoid", medium, "a trapezoidal point-to-point move"),
              case("trapezoid", tight, "a trapezoidal point-to-point move")],
             "tune on the file you are given: each trajectory asks for its own gains."),
    ]


def build_parts(rng: np.random.Generator, folder: Path) -> list[Part]:
    """The cases, their reference files written into ``folder`` (the grader's way)."""
    return _parts(rng, _trajectories(Path(folder)))


def _read_gains(got: Any) -> tuple[np.ndarray | None, np.ndarray | None, str | None]:
    kp = getattr(got, "kp", None)
    kd = getattr(got, "kd", None)
    if kp is None and isinstance(got, (tuple, list)) and len(got) == 2:
        kp, kd = got
    if kp is None:
        return None, None, f"expected (kp, kd) or a PDGains, got {fmt(got)}"
    try:
        kp = np.asarray(kp, dtype=float).reshape(-1)
        kd = np.asarray(kd, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        return None, None, f"expected two arrays of 4 gains, got {fmt(got)}"
    if kp.shape != (4,) or kd.shape != (4,):
        return None, None, (f"expected 4 gains in kp and 4 in kd (one per joint), got shapes "
                            f"{kp.shape} and {kd.shape}")
    if not (np.all(np.isfinite(kp)) and np.all(np.isfinite(kd))):
        return None, None, f"the gains must be finite numbers, got kp = {fmt(kp)}, kd = {fmt(kd)}"
    return kp, kd, None


def _compare(case: Case, got: Any) -> Mismatch | None:
    from ..robot_side.controller import PDGains, execute
    from ..robot_side.dynamics import ScaraDynamics

    kp, kd, problem = _read_gains(got)
    if problem:
        return Mismatch(problem, "return `kp, kd`, two arrays with one gain per joint "
                        "(θ1, θ2, d3, θ4), or a scara_lab.robot_side.controller.PDGains.")
    bound = case.kwargs["bound"]
    gains = f"kp = ({_vec(kp)}), kd = ({_vec(kd)})"
    if np.any(kp <= 0) or np.any(kd < 0):
        j = int(np.argmax((kp <= 0) | (kd < 0)))
        return Mismatch(f"{gains}: the gains of {JOINT_NAMES[j]} are not positive",
                        "every joint needs a positive Kp (a stiffness) and Kd ≥ 0 (a damping).")
    J = ScaraDynamics().nominal_inertias()
    zeta = kd / (2.0 * np.sqrt(kp * J))
    lo, hi = DAMPING_RANGE
    bad = (zeta < lo) | (zeta > hi)
    if bad.any():
        j = int(np.argmax(bad))
        table = ", ".join(f"{n} {z:.3g}" for n, z in zip(JOINT_NAMES, zeta))
        return Mismatch(f"{gains}: expected damping ratios ζ = Kd / (2 sqrt(Kp J)) within "
                        f"[{lo:g}, {hi:g}], got {table}; {JOINT_NAMES[j]} is outside "
                        f"[{lo:g}, {hi:g}]",
                        ("that joint is " + ("under-damped: it rings and overshoots. "
                                             if zeta[j] < lo else "over-damped: it lags. ")
                         + "Kd sets the damping together with Kp and the joint's inertia J "
                           "(ScaraDynamics().nominal_inertias()); the inertias differ a lot "
                           "between joints."))
    rec = execute(case.kwargs["path"], gains=PDGains(tuple(kp), tuple(kd)))
    err = rec.max_following_error()
    table = ", ".join(f"{n} {e:.3g} {u} (bound {b:.3g})"
                      for n, e, u, b in zip(JOINT_NAMES, err, JOINT_UNITS, bound))
    if not rec.completed:
        why = rec.fault.message if rec.fault is not None else "the run did not complete"
        return Mismatch(f"{gains}: expected the run to complete, but the supervisor stopped "
                        f"the robot at t = "
                        f"{rec.fault.time if rec.fault is not None else float('nan'):.3f} s: "
                        f"{why}", "the gains are far too soft for this trajectory (or unstable): "
                        "raise the bandwidth of the joint the supervisor names.")
    if rec.saturated.any():
        i, j = (int(v) for v in np.argwhere(rec.saturated)[0])
        return Mismatch(f"{gains}: expected no drive to saturate, but the drive of "
                        f"{JOINT_NAMES[j]} reached its peak torque at t = {rec.time[i]:.3f} s",
                        "the gains are higher than the drives can follow; lower that joint's "
                        "bandwidth: the tightest bound here needs far less.")
    over = ~(err <= bound)
    if over.any():
        which = _joints([JOINT_NAMES[j] for j in np.flatnonzero(over)])
        verb = "is" if over.sum() == 1 else "are"
        return Mismatch(f"{gains}: expected every joint's largest following error within its "
                        f"bound, got {table}; {which} {verb} beyond it",
                        f"raise the bandwidth (Kp, and Kd with it to keep the damping) of "
                        f"{which}, and run again.")
    return None


def check_tune_gains(tune_gains: Callable, *, seed: int | None = None, quiet: bool = False,
                     raise_on_fail: bool = True) -> CheckResult:
    """Check a student's PD tuning against a following-error bound.

    Parameters
    ----------
    tune_gains : callable
        ``tune_gains(path, bound) -> (kp, kd)`` (or a ``PDGains``): per-joint
        gains with which :func:`scara_lab.robot_side.controller.execute` runs the
        reference file ``path`` to completion with each joint's largest
        following error within ``bound`` (4 values, rad, rad, m, rad), no
        drive saturated and damping ratios in :data:`DAMPING_RANGE`.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        5 points: a loose bound, tight bounds, other trajectories.
    """
    folder = Path(tempfile.mkdtemp(prefix="scara_check_gains_"))
    try:
        parts = _parts(case_rng(seed, SEED_GAINS), _trajectories(folder))
        result = run_check("tune_gains", tune_gains, parts, _compare, quiet=True,
                           raise_on_fail=False)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return _finish(result, quiet, raise_on_fail)
