"""Checkers for the first exercise sheet: inverse kinematics and a synchronised move.

``check_ik`` tests a student's ``ik(x, y, l1, l2, elbow)`` against
:meth:`scara_lab.Scara.ik` (the arm of the paper's Figure 1 in the xy
plane); ``check_move_duration`` tests ``move_duration(q0, qf, vmax, amax)``
against :func:`scara_lab.trapezoidal`, the point-to-point move the robot
shipped with (section 1).
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..trajectories.point_to_point import trapezoidal
from ..robot.scara import Scara, _wrap
from ._framework import (Case, CheckResult, Mismatch, Part, as_numbers, case_rng, close, fmt,
                         run_check)

__all__ = ["check_ik", "check_move_duration"]

SEED_IK = 6101
SEED_MOVE = 6102


# ============================================================================ ik
def _angles_close(a: Any, b: Any, atol: float = 1e-6) -> bool:
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return bool(np.all(np.isfinite(a)) and np.all(np.abs(_wrap(a - b)) < atol))


def _reference_ik(x: float, y: float, l1: float, l2: float, elbow: str) -> np.ndarray:
    pose = np.array([x, y, 0.0, 0.0])
    return Scara(l1=l1, l2=l2).ik(pose, elbow=elbow, check_limits=False)[:2]


def _ik_case(x: float, y: float, l1: float, l2: float, elbow: str) -> Case:
    exp = _reference_ik(x, y, l1, l2, elbow)
    other = _reference_ik(x, y, l1, l2, "left" if elbow == "right" else "right")
    return Case({"x": x, "y": y, "l1": l1, "l2": l2, "elbow": elbow}, exp,
                {"other": other, "error_hint": "this point is within reach, so `ik` must "
                 "return its two angles."})


def _ik_parts(rng: np.random.Generator) -> list[Part]:
    def links() -> tuple[float, float]:
        while True:
            l1, l2 = np.round(rng.uniform(0.15, 0.5, 2), 3)
            if abs(l1 - l2) > 0.03:
                return float(l1), float(l2)

    def inside(l1: float, l2: float, phi: float) -> tuple[float, float]:
        lo, hi = abs(l1 - l2), l1 + l2
        while True:
            r = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
            x, y = np.round([r * np.cos(phi), r * np.sin(phi)], 4)
            if lo * 1.02 < np.hypot(x, y) < hi * 0.98:
                return float(x), float(y)

    def around(elbow: str, count: int) -> list[Case]:
        # Every quadrant, and points just beside the negative x axis, where a
        # lost quadrant (arctan instead of arctan2) shows at once.
        phis = list(np.linspace(-np.pi, np.pi, 8, endpoint=False) + 0.3)
        phis += [np.pi - 0.01, -np.pi + 0.01]
        phis += list(rng.uniform(-np.pi, np.pi, count - len(phis)))
        cases = []
        for phi in phis:
            l1, l2 = links()
            x, y = inside(l1, l2, phi)
            cases.append(_ik_case(x, y, l1, l2, elbow))
        return cases

    # The arm stretched out (r = l1 + l2) or folded back (r = |l1 - l2|): the
    # cosine of θ2 is ±1 in exact arithmetic, and a rounding error may push
    # it just beyond.  Keep cases where the plain formula does overshoot.
    edge: list[Case] = []
    tries = 0
    while len(edge) < 12 and tries < 1000:
        tries += 1
        l1, l2 = links()
        phi = rng.uniform(-np.pi, np.pi)
        r = l1 + l2 if len(edge) % 2 == 0 else abs(l1 - l2)
        x, y = r * np.cos(phi), r * np.sin(phi)
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(c2) > 1 or len(edge) >= 8:
            elbow = "right" if len(edge) % 4 < 2 else "left"
            case = _ik_case(float(x), float(y), l1, l2, elbow)
            case.data["edge"] = True
            case.data["error_hint"] = ("this point lies on the edge of the workspace, within "
                                       "reach: rounding pushed the cosine of θ2 a hair beyond "
                                       "±1. Refuse a point only when it is beyond ±1 by more "
                                       "than rounding (say 1e-9), and clip the cosine before "
                                       "np.arccos.")
            edge.append(case)

    far: list[Case] = []
    for i in range(8):
        l1, l2 = links()
        phi = rng.uniform(-np.pi, np.pi)
        r = (l1 + l2) * rng.uniform(1.02, 1.3) if i % 2 == 0 else abs(l1 - l2) * rng.uniform(0, 0.9)
        x, y = np.round([r * np.cos(phi), r * np.sin(phi)], 4)
        if i % 2 == 1 and np.hypot(x, y) >= abs(l1 - l2) * 0.98:
            x, y = 0.0, 0.0
        far.append(Case({"x": float(x), "y": float(y), "l1": l1, "l2": l2,
                         "elbow": "right" if i < 4 else "left"}, ValueError,
                        {"no_error_hint": "the tool cannot reach this point (it lies outside "
                         "the annulus |l1 - l2| ≤ r ≤ l1 + l2): say so with "
                         "`raise ValueError(...)` instead of returning angles."}))

    return [
        Part('elbow "right", points all around the base', 3, around("right", 24),
             'with elbow="right" the elbow lies to the right of the line from the base to the '
             "tool, seen from above, so θ2 ≥ 0. Draw the triangle base-elbow-tool: θ2 "
             "follows from its three sides, θ1 from the direction to the tool and the angle "
             "between that direction and the first link."),
        Part('elbow "left"', 2, around("left", 16),
             'with elbow="left" the arm is mirrored about the line from the base to the tool: '
             "θ2 ≤ 0, and the first link lies on the other side of that line."),
        Part("the arm stretched out or folded back (rounding at the edge of the workspace)", 1,
             edge,
             "here the cosine of θ2 is exactly ±1 on paper, but rounding can push the computed "
             "value a hair beyond, and np.arccos then returns NaN. Keep the cosine within "
             "[-1, 1] before taking its arccos."),
        Part("points out of reach raise ValueError", 1, far,
             "a point closer than |l1 - l2| or farther than l1 + l2 from the base cannot be "
             "reached; `raise ValueError(...)` with a message that says why."),
    ]


def _compare_ik(case: Case, got: Any) -> Mismatch | None:
    arr, problem = as_numbers(got, (2,), "a pair (theta1, theta2)")
    if problem:
        return Mismatch(problem, "return the two angles as a tuple: `return theta1, theta2`.")
    exp = case.expected
    if _angles_close(arr, exp):
        return None
    kw = case.kwargs
    detail = (f"expected (theta1, theta2) = {fmt(tuple(exp))} rad (or the same angles "
              f"± 2π), got {fmt(tuple(arr))}")
    if not np.all(np.isfinite(arr)):
        hint = ("your answer contains NaN. " + (
            "Rounding pushed the cosine of θ2 just beyond ±1; keep it within [-1, 1] before "
            "np.arccos." if case.data.get("edge") else
            "Check for a square root or arccos of a negative or out-of-range number."))
        return Mismatch(detail, hint)
    x1 = kw["l1"] * np.cos(arr[0]) + kw["l2"] * np.cos(arr[0] + arr[1])
    y1 = kw["l1"] * np.sin(arr[0]) + kw["l2"] * np.sin(arr[0] + arr[1])
    reaches = np.hypot(x1 - kw["x"], y1 - kw["y"]) < 1e-6 * (kw["l1"] + kw["l2"])
    if _angles_close(arr, case.data["other"]) or (reaches and np.sign(arr[1]) != np.sign(exp[1])):
        return Mismatch(detail, f'your angles reach the point, but on the other elbow branch. '
                        f'With elbow="{kw["elbow"]}" θ2 must be '
                        f'{"≥" if kw["elbow"] == "right" else "≤"} 0.')
    if _angles_close(arr[::-1], exp):
        return Mismatch(detail, "you returned (theta2, theta1): return them in the order "
                        "(theta1, theta2).")
    if _angles_close(np.deg2rad(arr), exp):
        return Mismatch(detail, "those look like degrees; the checker wants radians.")
    if _angles_close(arr[1], exp[1]) and _angles_close(arr[0] - exp[0], np.pi, 1e-6):
        return Mismatch(detail, "θ1 is off by π: the point's quadrant got lost. "
                        "np.arctan(y / x) cannot tell (x, y) from (-x, -y); np.arctan2(y, x) can.")
    if _angles_close(arr[1], exp[1]):
        return Mismatch(detail + f"; with your angles the tool is at ({fmt(x1)}, {fmt(y1)})",
                        "θ2 is right; θ1 is not. θ1 is the direction from the base to the tool, "
                        "corrected by the angle between that direction and the first link (which "
                        "depends on the elbow's bend).")
    return Mismatch(detail + f"; with your angles the tool is at ({fmt(x1)}, {fmt(y1)})")


def check_ik(ik: Callable, *, seed: int | None = None, quiet: bool = False,
             raise_on_fail: bool = True) -> CheckResult:
    """Check a student's inverse kinematics of the SCARA's arm in the xy plane.

    Parameters
    ----------
    ik : callable
        ``ik(x, y, l1, l2, elbow="right") -> (theta1, theta2)`` in rad, for a
        point ``(x, y)`` in m and links ``l1``, ``l2``; ``elbow="right"``
        means θ2 ≥ 0 (as :meth:`scara_lab.Scara.ik`).  Points out of reach
        must raise ``ValueError``.
    seed : int, optional
        Another set of random cases (the default set is fixed, so a failing
        case stays the same between runs).
    quiet : bool
        Print nothing.
    raise_on_fail : bool
        Raise :class:`ExerciseFailed` unless every case passes.

    Returns
    -------
    CheckResult
        7 points: 3 for the right elbow, 2 for the left, 1 for the
        workspace's edge, 1 for refusing unreachable points.

    Raises
    ------
    ExerciseFailed
        With ``raise_on_fail``, when a part fails (the message is the tutor's).
    ValueError
        ``seed`` is not a non-negative integer.
    """
    rng = case_rng(seed, SEED_IK)
    return run_check("ik", ik, _ik_parts(rng), _compare_ik, quiet=quiet,
                     raise_on_fail=raise_on_fail)


# ============================================================================ move_duration
def _move_case(q0: np.ndarray, qf: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> Case:
    exp = trapezoidal(q0, qf, vmax, amax).duration
    d = np.abs(qf - q0)
    mistakes = [
        (np.max(d / vmax), "the move ignores the acceleration limit: no joint reaches its top "
         "speed at once, it needs time to speed up and to slow down again."),
        (np.max(d / vmax + vmax / amax), "for at least one joint the move is too short to reach "
         "vmax: its speed profile is a triangle, not a trapezoid. Check each joint: does it "
         "reach vmax before it must brake?"),
        (np.max(2 * np.sqrt(d / amax)), "for at least one joint the move is long enough to "
         "reach vmax, so it cruises: its speed profile is a trapezoid, not a triangle."),
        (np.min(_per_joint_time(d, vmax, amax)), "all joints start and stop together, so the "
         "move lasts as long as its slowest joint needs, not its fastest."),
        (np.sum(_per_joint_time(d, vmax, amax)), "the joints move at the same time, not one "
         "after another."),
        (np.max(_per_joint_time(qf - q0, vmax, amax, signed=True)), "a joint moving backwards "
         "(qf < q0) needs as long as one moving the same distance forwards: use the size of "
         "the distance."),
    ]
    return Case({"q0": q0, "qf": qf, "vmax": vmax, "amax": amax}, exp, {"mistakes": mistakes})


def _per_joint_time(d: np.ndarray, vmax: np.ndarray, amax: np.ndarray,
                    signed: bool = False) -> np.ndarray:
    # Evaluated independently of scara_lab.minimum_time, for the catalogue of mistakes.
    with np.errstate(invalid="ignore"):
        out = np.empty_like(d, dtype=float)
        for j in range(d.size):
            dj = d[j] if signed else abs(d[j])
            v, a = vmax[j], amax[j]
            out[j] = dj / v + v / a if abs(dj) >= v * v / a else 2 * np.sqrt(dj / a) if dj >= 0 \
                else -2 * np.sqrt(-dj / a)
    return out


def _move_parts(rng: np.random.Generator) -> list[Part]:
    robot = Scara()
    v_lim, a_lim = robot.velocity_limits, robot.acceleration_limits

    def limits() -> tuple[np.ndarray, np.ndarray]:
        vmax = np.round(v_lim * rng.uniform(0.3, 1.0, 4), 2)
        amax = np.round(a_lim * rng.uniform(0.3, 1.0, 4), 1)
        return vmax, amax

    def move(kind: str) -> Case:
        vmax, amax = limits()
        knee = vmax**2 / amax                         # distance at which a joint reaches vmax
        if kind == "long":
            d = knee * rng.uniform(1.3, 4.0, 4)
        elif kind == "short":
            d = knee * rng.uniform(0.05, 0.8, 4)
        else:
            d = knee * rng.choice([0.2, 0.5, 1.5, 3.0], 4) * rng.uniform(0.9, 1.1, 4)
            d[rng.integers(4)] = 0.0
        sign = rng.choice([-1.0, 1.0], 4) if kind == "mixed" else np.ones(4)
        q0 = np.round(rng.uniform(-0.5, 0.5, 4) * np.array([1, 1, 0.1, 1]), 3)
        qf = np.round(q0 + sign * d, 4)
        if kind == "mixed":
            qf[d == 0] = q0[d == 0]
        return _move_case(q0, qf, vmax, amax)

    return [
        Part("long moves: every joint reaches its top speed", 2,
             [move("long") for _ in range(15)],
             "draw one joint's speed against time: ramp up at amax, cruise at vmax, ramp down. "
             "The area under it is the distance; the slowest joint sets the move's duration."),
        Part("short moves: no joint reaches its top speed", 2,
             [move("short") for _ in range(15)],
             "a short move never reaches vmax: the joint speeds up at amax for half the move and "
             "brakes for the other half. Which distance is just enough to touch vmax?"),
        Part("mixed: moves in both directions, a joint that stays put", 2,
             [move("mixed") for _ in range(20)],
             "each joint needs a time of its own (long or short move, either direction); all "
             "start and stop together."),
    ]


def _compare_move(case: Case, got: Any) -> Mismatch | None:
    arr, problem = as_numbers(got, (), "one duration in s")
    if problem:
        return Mismatch(problem, "return a single number: the duration of the whole move.")
    exp = case.expected
    if close(arr, exp, rtol=1e-6, atol=1e-9):
        return None
    detail = f"expected a duration of {fmt(exp)} s, got {fmt(float(arr))} s"
    for wrong, hint in case.data["mistakes"]:
        if close(arr, wrong, rtol=1e-6, atol=1e-9):
            return Mismatch(detail, hint)
    if float(arr) < exp:
        return Mismatch(detail + " (too short: some joint would break its vmax or amax)")
    return Mismatch(detail + " (longer than needed)")


def check_move_duration(move_duration: Callable, *, seed: int | None = None,
                        quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    """Check a student's duration of the shortest synchronised trapezoidal move.

    Parameters
    ----------
    move_duration : callable
        ``move_duration(q0, qf, vmax, amax) -> T`` for arrays of one value
        per joint; ``T`` is the shortest duration in which every joint goes
        from ``q0`` to ``qf`` at rest at both ends without exceeding its
        ``vmax`` or ``amax`` (all joints start and stop together).
    seed, quiet, raise_on_fail
        As for :func:`check_ik`.

    Returns
    -------
    CheckResult
        6 points: long moves, short (triangular) moves, mixed moves.
    """
    rng = case_rng(seed, SEED_MOVE)
    return run_check("move_duration", move_duration, _move_parts(rng), _compare_move,
                     quiet=quiet, raise_on_fail=raise_on_fail)
