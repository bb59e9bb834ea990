r"""Checker for sheet 6 (lesson 10): a design exercise, the times of a path close to the fastest.

The student writes ``choose_times(t, q, vmax, amax, virtual=False)``: for the
path points ``q`` (n × 4, in this order, at rest at both ends) and the robot's
velocity and acceleration limits, new times for the points (and, with
``virtual=True``, the fractions ``(f_a, f_b)`` of the first and last intervals
at which the two virtual points sit).  The checker

* builds the virtual-point spline through ``q`` at those times
  (:func:`scara_lab.virtual_point_spline`, virtual points at the midpoints of
  their intervals unless the student chose them);
* checks every limit exactly, from the coefficients
  (:func:`scara_lab.check_limits` must be empty: the robot's joint limits
  too, those of ``Scara()``);
* compares the duration with the optimum, :func:`scara_lab.fastest_timing`
  of the same path, limits and freedom (virtual points fixed at the
  midpoints, or chosen within :data:`scara_lab.trajectories.fastest.VIRTUAL_BOUNDS`),
  computed where the cases are drawn (in the grader's process when grading)
  and kept per case (:data:`_OPTIMA`), so that grading a class solves each
  case once: within :data:`WITHIN` of it passes.

There is no single right answer.  A failing answer is told which limit it
breaks where, or how far it is from the optimum and which intervals reach
no limit (those can be shortened).
"""

from __future__ import annotations

import threading
import warnings
from typing import Any, Callable

import numpy as np

from ..robot.path import example_path, joint_path
from ..robot.scara import JOINT_NAMES, Scara
from ..trajectories import virtual_point_spline
from ..trajectories.fastest import VIRTUAL_BOUNDS, FastestTimingError, fastest_timing
from ..trajectories.timing import check_limits, peak_values, scale_to_limits
from ._framework import Case, CheckResult, Mismatch, Part, case_rng, fmt, run_check

__all__ = ["check_choose_times", "WITHIN"]

SEED_TIMES = 6601
#: How much longer than the optimum an answer may take (5 %).
WITHIN = 0.05
#: A case is kept only if uniform scaling of its times is at least this much slower than the
#: optimum, so that stretching the given times by one factor does not pass.
_UNIFORM_AT_LEAST = 1.12
_PERCENT = f"{WITHIN * 100:g} %"
#: An interval "reaches a limit" when its largest peak is within this fraction of one.
_ACTIVE = 0.98

#: The optimum of each case, by its inputs: computed once per process.
_OPTIMA: dict[bytes, dict[str, Any]] = {}
_LOCK = threading.Lock()


class _Goal:
    """What a case expects, in words (any times within 5 % of the optimum pass)."""

    def __init__(self, optimum: float, n: int, virtual: bool) -> None:
        self.optimum = optimum
        self.n = n
        self.virtual = virtual

    def __repr__(self) -> str:
        what = f"{self.n} times" + (" and two virtual-point fractions" if self.virtual else "")
        return (f"{what} that keep every limit and take at most {fmt(self.bound)} s "
                f"(the shortest is {fmt(self.optimum)} s; within {_PERCENT})")

    @property
    def bound(self) -> float:
        return self.optimum * (1.0 + WITHIN)


def _robot(vmax: np.ndarray, amax: np.ndarray) -> Scara:
    return Scara(velocity_limits=np.asarray(vmax, dtype=float),
                 acceleration_limits=np.asarray(amax, dtype=float))


def _key(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray, virtual: bool) -> bytes:
    return b"|".join(np.ascontiguousarray(a, dtype=float).tobytes()
                     for a in (t, q, vmax, amax)) + (b"v" if virtual else b"m")


def optimum(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
            virtual: bool) -> dict[str, Any] | None:
    """The fastest timing of a case (cached): duration, fractions, uniform scaling's duration.

    None when the case is unusable (the spline at its times leaves the joint
    limits, or no timing meets the limits).
    """
    key = _key(t, q, vmax, amax, virtual)
    with _LOCK:
        if key in _OPTIMA:
            return _OPTIMA[key]
    robot = _robot(vmax, amax)
    try:
        uniform = scale_to_limits(virtual_point_spline(t, q), robot).duration
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            best = fastest_timing(t, q, robot, fix_virtual=not virtual)
    except (ValueError, FastestTimingError):
        out = None
    else:
        info = best.parameters["fastest"]
        out = {"duration": float(best.duration), "uniform": float(uniform),
               "fractions": info["virtual_fractions"]}
    with _LOCK:
        _OPTIMA[key] = out
    return out


def _case(t: np.ndarray, q: np.ndarray, vmax: np.ndarray, amax: np.ndarray, virtual: bool,
          about: str) -> Case | None:
    best = optimum(t, q, vmax, amax, virtual)
    if best is None or best["uniform"] < _UNIFORM_AT_LEAST * best["duration"]:
        return None
    kw = {"t": t, "q": q, "vmax": vmax, "amax": amax, "virtual": virtual}
    return Case(kw, _Goal(best["duration"], t.size, virtual),
                {"about": about, "best": best,
                 "error_hint": "an error on a path of this size: check your function on the "
                               "course's example path first (the cell above the check)."})


def _parts(rng: np.random.Generator) -> list[Part]:
    robot = Scara()
    v_lim, a_lim = robot.velocity_limits, robot.acceleration_limits
    path = example_path()
    q_example = joint_path(path.t, path.poses, robot)

    def limits() -> tuple[np.ndarray, np.ndarray]:
        return (np.round(v_lim * rng.uniform(0.5, 1.0, 4), 2),
                np.round(a_lim * rng.uniform(0.5, 1.0, 4), 1))

    def random_path(virtual: bool) -> Case:
        while True:
            n = int(rng.integers(4, 8))
            q = np.column_stack([rng.uniform(-1.4, 1.4, n), rng.uniform(-1.4, 1.4, n),
                                 rng.uniform(0.05, 0.15, n), rng.uniform(-2.0, 2.0, n)])
            q = np.round(q, 3)
            if np.any(np.all(np.abs(np.diff(q, axis=0)) < 0.05, axis=1)):
                continue                          # two points almost on top of each other
            t = np.round(np.cumsum(np.concatenate([[0.0], rng.uniform(0.2, 1.0, n - 1)])), 3)
            vmax, amax = limits()
            case = _case(t, q, vmax, amax, virtual, f"a random path of {n} points")
            if case is not None:
                return case

    def example(scale: float, vmax: np.ndarray, amax: np.ndarray, virtual: bool, about: str
                ) -> Case:
        case = _case(np.round(path.t * scale, 4), np.round(q_example, 6), vmax, amax, virtual,
                     about)
        assert case is not None, "the course's path must make a usable case"
        return case

    return [
        Part("the course's example path, virtual points at their midpoints", 2,
             [example(0.25, v_lim, a_lim, False,
                      "the course's path at a quarter of its times, the robot's limits"),
              example(1.0, np.round(0.6 * v_lim, 2), np.round(0.5 * a_lim, 1), False,
                      "the course's path at its own times, lower limits")],
             "start from the given times stretched onto the limits (sl.scale_to_limits), then "
             "look at each interval: the segments where no limit is active can be shortened."),
        Part("random paths of 4 to 7 points, virtual points at their midpoints", 2,
             [random_path(False) for _ in range(4)],
             "every interval of a minimum-time trajectory reaches a limit somewhere (otherwise it "
             "could be shorter): shorten the slack intervals, stretch back onto the limits, "
             "repeat."),
        Part("the virtual points yours to choose too (virtual=True)", 2,
             [example(0.25, v_lim, a_lim, True,
                      "the course's path at a quarter of its times, the robot's limits")]
             + [random_path(True) for _ in range(2)],
             "with virtual=True return `times, (f_a, f_b)`: where the virtual points sit in the "
             "first and last intervals changes how hard the spline must accelerate near the "
             "ends (notebook 10, 'Choosing the virtual points too')."),
    ]


# ----------------------------------------------------------------------------- comparing
def _interval_usage(traj: Any, robot: Scara, n: int) -> np.ndarray:
    """Per path interval, the largest of |q̇|/q̇_max and |q̈|/q̈_max over joints (exact peaks).

    The virtual-point spline has n + 1 segments: the first two lie in the
    first interval, the last two in the last one.
    """
    p = peak_values(traj, per_segment=True)
    seg = np.maximum(p["velocity"] / robot.velocity_limits,
                     p["acceleration"] / robot.acceleration_limits).max(axis=1)
    return np.concatenate([[max(seg[0], seg[1])], seg[2:-2], [max(seg[-2], seg[-1])]]) \
        if seg.size == n + 1 else seg[:n - 1]


def _read(case: Case, got: Any) -> tuple[np.ndarray | None, np.ndarray | None, Mismatch | None]:
    """The answer's times (and fractions), or what is wrong with its form."""
    n = case.kwargs["t"].size
    virtual = case.kwargs["virtual"]
    fractions = None
    times = got
    if virtual:
        if not (isinstance(got, (tuple, list)) and len(got) == 2):
            return None, None, Mismatch(
                f"expected a pair (times, (f_a, f_b)), got {fmt(got)}",
                "with virtual=True the virtual points are yours to place: return "
                "`times, (f_a, f_b)`, the fractions of the first and last intervals.")
        times, fractions = got
        try:
            fractions = np.asarray(fractions, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            fractions = None
        if fractions is None or fractions.shape != (2,) or not np.all(np.isfinite(fractions)):
            return None, None, Mismatch(f"expected two fractions (f_a, f_b), got {fmt(got[1])}",
                                        "the second item is (f_a, f_b): where the virtual "
                                        "points sit, as fractions of the first and last "
                                        "intervals.")
        lo, hi = VIRTUAL_BOUNDS
        if np.any(fractions < lo - 1e-9) or np.any(fractions > hi + 1e-9):
            return None, None, Mismatch(
                f"expected fractions between {lo:g} and {hi:g}, got (f_a, f_b) = "
                f"{fmt(tuple(fractions))}",
                f"keep the virtual points between {lo:g} and {hi:g} of their intervals: "
                f"closer to a path point the acceleration leaves its imposed zero within a "
                f"sliver of time, a jerk no drive can follow (the optimum is searched in the "
                f"same range).")
    elif isinstance(got, (tuple, list)) and len(got) == 2 and np.ndim(got[0]) == 1:
        return None, None, Mismatch(f"expected {n} times, got a pair {fmt(got)}",
                                    "with virtual=False the virtual points stay at the midpoints "
                                    "of their intervals: return the times only.")
    try:
        arr = np.asarray(times, dtype=float)
    except (TypeError, ValueError):
        return None, None, Mismatch(f"expected {n} times, got {fmt(times)} (not numbers)",
                                    "return one time per path point, as a 1-D array.")
    if arr.shape == (n + 2,):
        return None, None, Mismatch(
            f"expected {n} times (one per path point), got {n + 2}",
            "those look like all the knots of the spline, the two virtual points included "
            "(a trajectory's `.x`); return the times of the path points only: drop the second "
            "and the second-to-last knot.")
    if arr.shape != (n,):
        return None, None, Mismatch(f"expected {n} times, got shape {arr.shape}: {fmt(arr)}",
                                    "return one time per path point, as a 1-D array.")
    if not np.all(np.isfinite(arr)):
        return None, None, Mismatch(f"expected {n} finite times, got {fmt(arr)}",
                                    "every time must be a finite number.")
    steps = np.diff(arr)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        return None, None, Mismatch(
            f"expected strictly increasing times, but t[{k + 1}] = {fmt(arr[k + 1])} is not "
            f"after t[{k}] = {fmt(arr[k])}", "the points keep their order: each time after the "
            "one before it.")
    return arr, fractions, None


def _compare(case: Case, got: Any) -> Mismatch | None:
    times, fractions, problem = _read(case, got)
    if problem:
        return problem
    kw = case.kwargs
    goal: _Goal = case.expected
    robot = _robot(kw["vmax"], kw["amax"])
    q = kw["q"]
    n = q.shape[0]
    t_virtual = None
    if fractions is not None:
        t_virtual = [times[0] + fractions[0] * (times[1] - times[0]),
                     times[-2] + fractions[1] * (times[-1] - times[-2])]
    traj = virtual_point_spline(times, q, t_virtual=t_virtual)
    duration = float(times[-1] - times[0])
    against = f"your times take {fmt(duration, 5)} s (the shortest is {fmt(goal.optimum, 5)} s)"
    broken = check_limits(traj, robot)
    if broken:
        v = broken[0]
        k = int(np.clip(np.searchsorted(times, v.time, side="right") - 1, 0, n - 2))
        more = f" and {len(broken) - 1} more" if len(broken) > 1 else ""
        share = abs(v.value) / abs(v.limit) if v.limit else np.inf
        times_limit = f" ({share:.6g} times the limit)" if v.quantity != "position" else ""
        detail = (f"expected no limit broken, but the spline through q at your times breaks "
                  f"{v}{times_limit}{more} (in the interval from t[{k}] to t[{k + 1}]); "
                  f"{against}")
        if v.quantity == "position":
            hint = ("the spline leaves a joint limit between two points, which no time scale "
                    "can fix: a cubic spline overshoots where neighbouring intervals are very "
                    "unequal; make them less unequal.")
        elif share <= 1 + 1e-3:
            hint = (f"it is over by only {(share - 1) * 100:.2g} % of the limit: the "
                    f"check is exact, from the coefficients, not on a sample. Stretch your times "
                    f"by the factor that brings the worst peak exactly to its limit "
                    f"(sl.scale_to_limits does that).")
        else:
            hint = (f"stretch the interval where {JOINT_NAMES[v.joint]}'s {v.quantity} breaks "
                    f"its limit (a velocity falls as 1/s, an acceleration as 1/s² when time is "
                    f"stretched by s), or all of time at once with sl.scale_to_limits.")
        return Mismatch(detail, hint)
    if duration <= goal.bound * (1 + 1e-12):
        return None
    over = duration / goal.optimum - 1.0
    detail = (f"expected at most {fmt(goal.bound, 5)} s (within {_PERCENT} of the shortest, "
              f"{fmt(goal.optimum, 5)} s); your times keep every limit but take "
              f"{fmt(duration, 5)} s, {over * 100:.1f} % longer than the shortest")
    usage = _interval_usage(traj, robot, n)
    given = np.diff(kw["t"])
    ratio = np.diff(times) / given
    if np.allclose(ratio, ratio[0], rtol=1e-6) and fractions is None:
        return Mismatch(detail, "those are the given times stretched (or squeezed) by one "
                        "factor: uniform scaling. Only the worst interval reaches a limit that "
                        "way; every other is slack and can be shortened.")
    slack = np.flatnonzero(usage < _ACTIVE)
    if slack.size:
        shown = slack[:6]
        which = _listed([str(k) for k in shown])
        shares = _listed([f"{usage[k] * 100:.0f} %" for k in shown])
        plural = slack.size > 1
        return Mismatch(detail + f"\n(the largest share of a velocity or acceleration limit per "
                        f"interval: {fmt(np.round(usage, 3))})",
                        f"the segments where no limit is active can be shortened: here "
                        f"interval{'s' if plural else ''} {which} (from t[k] to t[k+1]) "
                        f"reach{'' if plural else 'es'} at most {shares} of a limit. Shorten "
                        f"{'them' if plural else 'it'}, stretch back onto the limits, repeat.")
    if fractions is not None and case.data["best"]["fractions"] is not None:
        best = np.asarray(case.data["best"]["fractions"])
        if np.max(np.abs(fractions - best)) > 0.1:
            return Mismatch(detail, f"every interval reaches a limit; the virtual points are the "
                            f"other half of the design: yours sit at {fmt(tuple(fractions), 3)} "
                            f"of their intervals. Moving them changes how hard the spline "
                            f"must accelerate near the ends: try other places.")
    return Mismatch(detail, "every interval reaches a limit, but the total is still too long: the "
                    "spline couples neighbouring intervals, so lengthening one can let its "
                    "neighbours shrink more. Search over the lengths with the duration after "
                    "stretching onto the limits as the objective (e.g. scipy.optimize.minimize "
                    "with Nelder-Mead), starting from your times.")


def _listed(items: list[str]) -> str:
    """"1", "1 and 2", "1, 2 and 3"."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def build_parts(rng: np.random.Generator, folder: Any = None) -> list[Part]:  # noqa: ARG001
    """The cases (the grader's way; no files)."""
    return _parts(rng)


def check_choose_times(choose_times: Callable, *, seed: int | None = None, quiet: bool = False,
                       raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's times for a path: within 5 % of the fastest, no limit broken.

    Parameters
    ----------
    choose_times : callable
        ``choose_times(t, q, vmax, amax, virtual=False)``: for the path
        points ``q`` (n × 4, in order, rest to rest), their wished-for times
        ``t`` (only the order and a first guess) and the limits ``vmax``,
        ``amax`` (4 each), new times for the points; with ``virtual=True``
        the pair ``(times, (f_a, f_b))``, the virtual points' fractions of the
        first and last intervals (between 0.05 and 0.95).  The virtual-point
        spline through ``q`` at those times must keep every limit
        (:func:`scara_lab.check_limits` empty, the joint limits of
        ``Scara()``) and take at most 5 % longer than
        :func:`scara_lab.fastest_timing` of the same path.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        6 points: the course's path, random paths, the virtual points chosen too.
    """
    rng = case_rng(seed, SEED_TIMES)
    return run_check("choose_times", choose_times, _parts(rng), _compare, quiet=quiet,
                     raise_on_fail=raise_on_fail)
