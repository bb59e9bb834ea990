r"""Checkers for sheet 5 (lesson 09): the classic alternatives to the two splines, by hand.

``check_hermite_coefficients`` tests the four coefficients of one cubic
segment from ``(q, q̇)`` at both ends against
:func:`scara_lab.trajectories.hermite.cubic_hermite_coefficients` (and, in the
tests, against scipy's ``CubicHermiteSpline``); ``check_computed_velocities``
tests the heuristic velocity rule against
:func:`scara_lab.heuristic_velocities` (and a hand-worked table);
``check_blend_timing`` tests the blend durations and the starts of the linear
parts of Craig's linear-with-parabolic-blends construction against
:func:`scara_lab.trajectories.blends.parabolic_blend_timing` (and, in the
tests, the trajectory's defining properties).

Each comparison holds a catalogue of plausible wrong answers, computed here
from the case's inputs (the coefficients in normalised time, the sign test
``v_k v_{k+1} < 0`` that lets a zero slope through, a first blend centred on
its point…), so that a wrong answer gets the hint for its own mistake.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from ..trajectories.blends import parabolic_blend_timing
from ..trajectories.hermite import cubic_hermite_coefficients, heuristic_velocities
from ._framework import (Case, CheckResult, Mismatch, Part, as_numbers, case_rng, close, fmt,
                         run_check)

__all__ = ["check_hermite_coefficients", "check_computed_velocities", "check_blend_timing"]

SEED_HERMITE = 6501
SEED_VELOCITIES = 6502
SEED_BLENDS = 6503

_LETTERS = "abcd"


def _times(rng: np.random.Generator, n: int) -> np.ndarray:
    """Unequal intervals (a rule that ignores them shows at once)."""
    return np.round(np.cumsum(np.concatenate([[rng.uniform(0, 1)], rng.uniform(0.2, 2.0, n - 1)])),
                    3)


# ============================================================================ hermite
def _hermite_mistakes(q0: Any, qd0: Any, q1: Any, qd1: Any, h: float) -> list[tuple[Any, str]]:
    q0, qd0, q1, qd1 = (np.asarray(v, dtype=float) for v in (q0, qd0, q1, qd1))
    s = (q1 - q0) / h
    exp = cubic_hermite_coefficients(q0, qd0, q1, qd1, h)
    unit = cubic_hermite_coefficients(q0, qd0, q1, qd1, 1.0)
    normalised = np.stack([2 * (q0 - q1) + h * (qd0 + qd1), 3 * (q1 - q0) - h * (2 * qd0 + qd1),
                           h * qd0, q0])
    out: list[tuple[Any, str]] = [
        (exp[::-1], "those are the right coefficients in the wrong order: return them highest "
         "power first, (a, b, c, d) for a τ³ + b τ² + c τ + d (the layout of a PPoly's `c`)."),
        (normalised, "those are the coefficients of the cubic in normalised time s = τ/h, which "
         "runs from 0 to 1 over the segment. The checker wants them in local time τ = t − t_k, "
         "from 0 to h: substitute s = τ/h, so the coefficient of τ^m is that of s^m divided by "
         "h^m."),
        (np.stack([(2 * (q0 - q1) + qd0 + qd1) / h**3, (3 * (q1 - q0) - 2 * qd0 - qd1) / h**2,
                   qd0, q0]),
         "the velocity terms of a and b miss a factor h: in the conditions P(h) = q1 and "
         "P'(h) = q̇1 a velocity times a time is a position, so q̇0 and q̇1 always come with "
         "h (in a) or with 1 (in P'(h))."),
        (np.stack([(2 * s - qd0 - qd1) / h**2, exp[1], qd0, q0]),
         "the sign of a is reversed: check it on a rest-to-rest segment from 0 to 1, which "
         "must rise as 3τ² − 2τ³ (for h = 1), so a < 0 there."),
        (np.stack([exp[0], (3 * s - qd0 - 2 * qd1) / h, qd0, q0]),
         "b has the two velocities the wrong way round: solve the last two conditions again; "
         "the start velocity is counted twice in b, the end velocity once."),
        (np.stack([exp[0], exp[1], q0, qd0]),
         "c and d are swapped: at τ = 0 the cubic is d (the start position) and its slope is c "
         "(the start velocity)."),
    ]
    if not np.isclose(h, 1.0):
        out.insert(1, (unit, "those are the coefficients for a segment of duration h = 1 (or "
                           "of the cubic in normalised time s = τ/h); this one lasts h = "
                           + fmt(float(h)) + " s. Keep h in the conditions P(h) = q1 and "
                           "P'(h) = q̇1, in local time τ from 0 to h."))
    return out


def _hermite_case(q0: Any, qd0: Any, q1: Any, qd1: Any, h: float) -> Case:
    kw = {"q0": q0, "qd0": qd0, "q1": q1, "qd1": qd1, "h": h}
    exp = cubic_hermite_coefficients(q0, qd0, q1, qd1, h)
    return Case(kw, exp, {"mistakes": _hermite_mistakes(q0, qd0, q1, qd1, h)})


def _hermite_parts(rng: np.random.Generator) -> list[Part]:
    def scalar(rest: bool) -> Case:
        q0, q1 = (float(v) for v in np.round(rng.uniform(-2, 2, 2), 3))
        qd0, qd1 = (0.0, 0.0) if rest else (float(v) for v in np.round(rng.uniform(-3, 3, 2), 3))
        h = float(np.round(rng.choice([rng.uniform(0.1, 0.6), rng.uniform(1.5, 4.0)]), 3))
        return _hermite_case(q0, qd0, q1, qd1, h)

    def joints() -> Case:
        q0, qd0, q1, qd1 = np.round(rng.uniform(-2, 2, (4, 4)), 3)
        return _hermite_case(q0, qd0, q1, qd1, float(np.round(rng.uniform(0.2, 3.0), 3)))

    return [
        Part("rest to rest (q̇0 = q̇1 = 0)", 1, [scalar(True) for _ in range(8)],
             "write the four conditions P(0) = q0, P'(0) = q̇0, P(h) = q1, P'(h) = q̇1 for "
             "P(τ) = a τ³ + b τ² + c τ + d; the first two give d and c at once, the last two "
             "are a 2×2 system for a and b."),
        Part("moving ends, any duration h", 2, [scalar(False) for _ in range(16)],
             "keep q̇0, q̇1 and h in the last two conditions, a h³ + b h² = q1 − q0 − q̇0 h and "
             "3 a h² + 2 b h = q̇1 − q̇0, and check your answer by evaluating P and P' at "
             "τ = 0 and τ = h."),
        Part("four joints at once (arrays of shape (4,))", 1, [joints() for _ in range(6)],
             "with arrays q0, q̇0, q1, q̇1 of one value per joint the same formulas work "
             "element-wise; return an array of shape (4, joints): row 0 holds a for every "
             "joint, row 3 holds d (np.stack or np.array of the four rows)."),
    ]


def _poly(c: np.ndarray, tau: float, order: int = 0) -> np.ndarray:
    a, b, cc, d = c
    if order == 0:
        return ((a * tau + b) * tau + cc) * tau + d
    return (3 * a * tau + 2 * b) * tau + cc


def _compare_hermite(case: Case, got: Any) -> Mismatch | None:
    exp = case.expected
    arr, problem = as_numbers(got, exp.shape, "the coefficients (a, b, c, d)")
    if problem:
        shape = ("4 numbers" if exp.ndim == 1
                 else f"an array of shape {exp.shape} (coefficient, joint)")
        return Mismatch(problem, f"return the four coefficients as {shape}: "
                        f"`return np.array([a, b, c, d])`.")
    scale = max(1.0, float(np.max(np.abs(exp))))
    if close(arr, exp, rtol=1e-9, atol=1e-10 * scale):
        return None
    bad = ~np.isclose(arr, exp, rtol=1e-9, atol=1e-10 * scale) | ~np.isfinite(arr)
    first = int(np.argwhere(bad.reshape(4, -1))[0][0])
    where = f"{_LETTERS[first]}"
    if exp.ndim == 1:
        detail = (f"expected (a, b, c, d) = {fmt(tuple(exp))}\n"
                  f"     got (a, b, c, d) = {fmt(tuple(arr))}\n"
                  f"(first difference in {where})")
    else:
        j = int(np.argwhere(bad)[0][1])
        detail = (f"expected (rows a, b, c, d; a column per joint)\n{_rows(exp)}\n"
                  f"got\n{_rows(arr)}\n(first difference in {where}, joint {j})")
    for wrong, hint in case.data["mistakes"]:
        if close(arr, np.asarray(wrong, dtype=float), rtol=1e-9, atol=1e-10 * scale):
            return Mismatch(detail, hint)
    # Which of the four conditions the student's cubic breaks.
    kw = case.kwargs
    h = kw["h"]
    checks = [(_poly(arr, 0.0), kw["q0"], "its position at τ = 0 is {got}, not q0 = {want}: "
               "P(0) = d"),
              (_poly(arr, 0.0, 1), kw["qd0"], "its velocity at τ = 0 is {got}, not q̇0 = {want}: "
               "P'(0) = c"),
              (_poly(arr, h), kw["q1"], "your cubic does not reach q1 = {want} at τ = h (it is at "
               "{got}): check the condition a h³ + b h² + c h + d = q1"),
              (_poly(arr, h, 1), kw["qd1"], "your cubic's velocity at τ = h is {got}, not "
               "q̇1 = {want}: check the condition 3 a h² + 2 b h + c = q̇1")]
    for value, want, text in checks:
        if not close(value, want, rtol=1e-9, atol=1e-10 * scale):
            return Mismatch(detail, text.format(got=fmt(value), want=fmt(np.asarray(want))) + ".")
    return Mismatch(detail)


def _rows(a: np.ndarray) -> str:
    return "\n".join(f"    {_LETTERS[i]}: " + "  ".join(f"{v:10.5g}" for v in row)
                     for i, row in enumerate(a))


def check_hermite_coefficients(hermite_coefficients: Callable, *, seed: int | None = None,
                               quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's coefficients of one cubic segment from ``(q, q̇)`` at both ends.

    Parameters
    ----------
    hermite_coefficients : callable
        ``hermite_coefficients(q0, qd0, q1, qd1, h) -> (a, b, c, d)``: the
        cubic ``P(τ) = a τ³ + b τ² + c τ + d`` in local time ``τ ∈ [0, h]``
        with ``P(0) = q0``, ``P'(0) = qd0``, ``P(h) = q1``, ``P'(h) = qd1``
        (highest power first); with arrays of one value per joint, an array
        of shape (4, joints).
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        4 points: rest to rest, moving ends, four joints at once.
    """
    rng = case_rng(seed, SEED_HERMITE)
    return run_check("hermite_coefficients", hermite_coefficients, _hermite_parts(rng),
                     _compare_hermite, quiet=quiet, raise_on_fail=raise_on_fail)


# ============================================================================ velocities
def _slopes(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    return np.diff(q) / np.diff(t)


def _velocity_mistakes(t: np.ndarray, q: np.ndarray, v0: float, vf: float
                       ) -> list[tuple[Any, str]]:
    """Wrong rules, written out here independently of the library's."""
    v = _slopes(t, q)
    before, after = v[:-1], v[1:]
    mean = 0.5 * (before + after)

    def with_ends(inner: np.ndarray, first: float = v0, last: float = vf) -> np.ndarray:
        return np.concatenate([[first], inner, [last]])

    right = with_ends(np.where((np.sign(before) != np.sign(after)) | (before == 0), 0.0, mean))
    with np.errstate(divide="ignore", invalid="ignore"):
        harmonic = np.where(before * after > 0, 2 * before * after / (before + after), 0.0)
    dq = np.diff(q)
    out: list[tuple[Any, str]] = [
        (with_ends(np.where(before * after < 0, 0.0, mean)),
         "where one of the two slopes is zero you returned their mean, half the other slope. "
         "The rule gives 0 there too: the joint stands still on a flat stretch, and the mean "
         "would make it overshoot. A test `v_k * v_{k+1} < 0` lets a zero slope through; "
         "compare the signs (np.sign) instead, zero included."),
        (with_ends(mean), "where the path turns back (the slopes before and after a point differ "
         "in sign) the rule gives 0, not the mean: the joint stops there, so it does not "
         "overshoot the point."),
        (with_ends(right[1:-1], v[0], v[-1]),
         "the ends get the imposed velocities v0 and vf, not the slopes of the first and last "
         "segments."),
        (with_ends(right[1:-1], 0.5 * (v0 + v[0]), 0.5 * (vf + v[-1])),
         "the ends are not averaged: the first point gets v0 and the last vf exactly, the "
         "velocities the trajectory must start and end with."),
        (with_ends(right[1:-1], vf, v0), "v0 and vf are swapped: v0 belongs to the first point, "
         "vf to the last."),
        (with_ends(np.where((np.sign(dq[:-1]) != np.sign(dq[1:])) | (dq[:-1] == 0), 0.0,
                            0.5 * (dq[:-1] + dq[1:]))),
         "those are means of position differences q_k − q_{k−1}, not of slopes: divide each by "
         "its interval t_k − t_{k−1} (these intervals differ)."),
        (with_ends(np.where((np.sign(before) != np.sign(after)) | (before == 0), 0.0,
                            (q[2:] - q[:-2]) / (t[2:] - t[:-2]))),
         "that is the slope from q_{k−1} to q_{k+1} (a central difference), which weights the "
         "two slopes by their intervals. The rule takes the plain mean (v_k + v_{k+1}) / 2."),
        (with_ends(harmonic), "that is the harmonic mean of the slopes (scipy's "
         "PchipInterpolator uses it); the rule takes the arithmetic mean (v_k + v_{k+1}) / 2."),
    ]
    return out


def _velocity_case(t: np.ndarray, q: np.ndarray, v0: float = 0.0, vf: float = 0.0) -> Case:
    exp = heuristic_velocities(t, q, v0, vf)
    return Case({"t": t, "q": q, "v0": v0, "vf": vf}, exp,
                {"mistakes": _velocity_mistakes(t, q, v0, vf)})


def _velocity_parts(rng: np.random.Generator) -> list[Part]:
    def monotonic() -> Case:
        n = int(rng.integers(3, 9))
        q = np.round(np.cumsum(rng.uniform(0.05, 1.0, n)) * rng.choice([-1, 1]), 3)
        return _velocity_case(_times(rng, n), q)

    def turning() -> Case:
        while True:
            n = int(rng.integers(4, 10))
            q = np.round(rng.uniform(-2, 2, n), 2)
            s = np.diff(q)
            if np.all(s != 0) and np.any(np.sign(s[:-1]) != np.sign(s[1:])):
                return _velocity_case(_times(rng, n), q)

    def flat() -> Case:
        while True:
            n = int(rng.integers(4, 10))
            q = np.round(rng.uniform(-2, 2, n), 2)
            k = int(rng.integers(1, n - 1))
            q[k] = q[k - 1] if rng.random() < 0.5 else q[k + 1]     # a zero slope beside a point
            s = np.diff(q)
            if np.count_nonzero(s == 0) == 1 and np.count_nonzero(s) >= 2:
                return _velocity_case(_times(rng, n), q)

    def ends(n: int) -> Case:
        while True:                 # no zero slope: those are the part "flat stretches"
            q = np.round(rng.uniform(-2, 2, n), 2)
            if np.all(np.diff(q) != 0):
                break
        v0, vf = (float(v) for v in np.round(rng.uniform(-1.5, 1.5, 2), 2))
        return _velocity_case(_times(rng, n), q, v0, vf)

    return [
        Part("paths that never turn back (every slope of one sign)", 1,
             [monotonic() for _ in range(8)],
             "compute the slopes v_k = (q_k − q_{k−1}) / (t_k − t_{k−1}) of the n − 1 segments; "
             "an interior point between two slopes of the same sign gets their mean."),
        Part("paths that turn back (slopes of opposite signs)", 1, [turning() for _ in range(10)],
             "where the slopes before and after an interior point differ in sign, the path turns "
             "back there, and the rule gives that point the velocity 0."),
        Part("flat stretches (a slope of zero)", 1, [flat() for _ in range(10)],
             "a zero slope counts as a change of sign: a point next to a flat stretch gets the "
             "velocity 0."),
        Part("imposed end velocities, and n = 2", 1,
             [ends(int(rng.integers(3, 8))) for _ in range(6)] + [ends(2) for _ in range(3)],
             "the first point gets v0 and the last vf, whatever the slopes; with n = 2 there is "
             "no interior point at all."),
    ]


def _compare_velocities(case: Case, got: Any) -> Mismatch | None:
    exp = case.expected
    n = exp.size
    try:
        raw = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return Mismatch(f"expected {n} velocities, got {fmt(got)} (not numbers)")
    if raw.shape == (n - 2,) and n > 2:
        return Mismatch(f"expected all {n} velocities q̇_1 … q̇_{n}, got {n - 2} values",
                        "return a velocity for every point, the two ends (v0 and vf) included.")
    arr, problem = as_numbers(got, (n,), f"{n} velocities, one per point")
    if problem:
        return Mismatch(problem, "return one velocity per path point, as a 1-D array.")
    scale = max(1.0, float(np.max(np.abs(exp))))
    if close(arr, exp, rtol=1e-9, atol=1e-10 * scale):
        return None
    bad = ~np.isclose(arr, exp, rtol=1e-9, atol=1e-10 * scale) | ~np.isfinite(arr)
    k = int(np.argmax(bad))
    slopes = _slopes(case.kwargs["t"], case.kwargs["q"])
    around = ("" if k in (0, n - 1) else
              f"; the slopes beside point {k} are {fmt(slopes[k - 1])} and {fmt(slopes[k])}")
    detail = (f"expected q̇ = {fmt(exp)}\n"
              f"     got q̇ = {fmt(arr)}\n"
              f"(first difference at index {k}: expected {fmt(exp[k])}, got {fmt(arr[k])}"
              f"{around})")
    for wrong, hint in case.data["mistakes"]:
        if close(arr, np.asarray(wrong, dtype=float), rtol=1e-9, atol=1e-10 * scale):
            return Mismatch(detail, hint)
    if k in (0, n - 1):
        return Mismatch(detail, "the first point gets v0 and the last one vf.")
    return Mismatch(detail)


def check_computed_velocities(computed_velocities: Callable, *, seed: int | None = None,
                              quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's velocities at the path points by the heuristic rule.

    Parameters
    ----------
    computed_velocities : callable
        ``computed_velocities(t, q, v0=0.0, vf=0.0) -> qd`` for n times and
        positions of one joint (1-D arrays): with the slopes
        ``v_k = (q_k - q_{k-1}) / (t_k - t_{k-1})``, an interior point gets 0
        where ``v_k`` and ``v_{k+1}`` differ in sign or either is zero, and
        ``(v_k + v_{k+1}) / 2`` otherwise; the ends get ``v0`` and ``vf``.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        4 points: monotonic paths, turning points, flat stretches, the ends and n = 2.
    """
    rng = case_rng(seed, SEED_VELOCITIES)
    return run_check("computed_velocities", computed_velocities, _velocity_parts(rng),
                     _compare_velocities, quiet=quiet, raise_on_fail=raise_on_fail)


# ============================================================================ blends
def _craig(t: np.ndarray, q: np.ndarray, a: float, slip: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Blend durations and linear starts of Craig's construction, with a known ``slip`` or none.

    Written out here, one joint, independently of :mod:`scara_lab.trajectories.blends`,
    for the catalogue of mistakes (the exact answer is the library's).
    """
    n = t.size
    dt, dq = np.diff(t), np.diff(q)
    tb = np.zeros(n)
    with np.errstate(invalid="ignore"):
        if n == 2:
            if slip == "two as ends":
                tb[:] = dt[0] - np.sqrt(dt[0] ** 2 - 2 * abs(dq[0]) / a)
            else:
                tb[:] = 0.5 * dt[0] - np.sqrt(0.25 * dt[0] ** 2 - abs(dq[0]) / a)
            return tb, np.array([t[0] + tb[0]])
        v = dq / dt
        root = -1.0 if slip == "other root" else 1.0
        for k, end in ((0, 0), (n - 2, n - 1)):
            size = dq[k] if slip == "signed" else abs(dq[k])
            if slip == "ends centred":
                tb[end] = abs(dq[k] / dt[k]) / a
            else:
                tb[end] = dt[k] - root * np.sqrt(dt[k] ** 2 - 2 * size / a)
            if slip not in ("slope lines", "ends centred"):   # those keep the segment's slope
                v[k] = dq[k] / (dt[k] - 0.5 * tb[end])
        change = v[1:] - v[:-1]
        tb[1:-1] = change / a if slip == "signed" else np.abs(change) / a
    starts = t[:-1] + 0.5 * tb[:-1]
    starts[0] = t[0] + (0.5 * tb[0] if slip in ("first centred", "ends centred") else tb[0])
    if slip == "interior whole":
        starts[1:] = t[1:-1] + tb[1:-1]
    if slip == "durations":
        half = 0.5 * tb
        linear = dt - half[:-1] - half[1:]
        linear[0] -= half[0]
        linear[-1] -= half[-1]
        starts = linear
    return tb, starts


_BLEND_SLIPS = {
    "ends centred": "the first and last blends are not centred on their points like the others: "
                    "the motion starts at rest at t[0], so the first blend starts there and lies "
                    "wholly inside the first segment, and the line after it must still pass "
                    "through q[1] at t[1]. That gives a quadratic for its duration (and the "
                    "last blend is the mirror image).",
    "first centred": "the blend durations are right, but the first linear part starts too early: "
                     "the first blend starts at t[0] (not half a blend before it), so its line "
                     "starts after the whole blend, at t[0] + blend_durations[0].",
    "interior whole": "the blends at the via points are centred on their points: a segment's "
                      "line starts half a blend after its first point, at "
                      "t[k] + blend_durations[k] / 2 (only the first segment waits for a "
                      "whole blend).",
    "slope lines": "the first and last lines do not have the slope (q[1] − q[0]) / (t[1] − t[0]) "
                   "of their segments: they pass through q[1] at t[1] (and q[-2] at t[-2]), but "
                   "they start only after the blend from rest, so they are steeper. Write the "
                   "first line's velocity from that condition; it changes the blend at the next "
                   "point too.",
    "other root": "you took the other root of the quadratic for the first (and last) blend: "
                  "that blend would last longer than its segment. Take the root that is "
                  "shorter than the segment.",
    "signed": "a blend duration is never negative: use the size of the change |Δq| or |Δv| "
              "(the sign only says which way the blend accelerates).",
    "two as ends": "with two points both blends share the one segment, and by symmetry they last "
                   "equally long: there is no line through a via point to aim at, only the "
                   "trapezoid (a t_b (Δt − t_b) = |Δq|).",
    "durations": "those are how long the linear parts last; the exercise asks when each starts "
                 "(a time on the clock of t).",
}


def _blend_case(t: np.ndarray, q: np.ndarray, a: float) -> Case:
    timing = parabolic_blend_timing(t, q, a)
    exp = (timing.blend_durations, timing.linear_starts)
    mistakes = []
    for slip, hint in _BLEND_SLIPS.items():
        try:
            wrong = _craig(t, q, a, slip)
        except (ValueError, FloatingPointError):
            continue
        if all(np.all(np.isfinite(w)) for w in wrong):
            mistakes.append((wrong, hint))
    return Case({"t": t, "q": q, "qdd_max": a}, exp, {"mistakes": mistakes,
                "error_hint": "these segments are long enough for qdd_max: raise ValueError "
                              "only when a blend from rest has no real duration or two blends "
                              "overlap (a negative linear part)."})


def _blend_parts(rng: np.random.Generator) -> list[Part]:
    def feasible(n: int) -> Case:
        t = _times(rng, n)
        q = np.round(rng.uniform(-2, 2, n), 2)
        a = float(np.round(rng.uniform(4.0, 20.0), 1))
        for _ in range(60):
            try:
                parabolic_blend_timing(t, q, a)
                break
            except ValueError:
                a = float(np.round(a * 1.5, 1))
        return _blend_case(t, q, a)

    def too_short(kind: str) -> Case:
        while True:
            n = int(rng.integers(3, 7))
            t = _times(rng, n)
            q = np.round(rng.uniform(-2, 2, n), 2)
            dt, dq = np.diff(t), np.abs(np.diff(q))
            if kind == "from rest":
                # Below what the first segment needs to move from rest: 2 |Δq| / Δt².
                a = float(np.round(2 * dq[0] / dt[0] ** 2 * rng.uniform(0.4, 0.9), 3))
            else:
                a = float(np.round(2 * max(dq[0] / dt[0] ** 2, dq[-1] / dt[-1] ** 2) *
                                   rng.uniform(1.05, 1.5), 3))
            if a <= 0:
                continue
            try:
                parabolic_blend_timing(t, q, a)
            except ValueError as exc:
                overlap = "its blends need" in str(exc)
                if (kind == "overlap") == overlap:
                    about = ("the first segment cannot be covered from rest at this qdd_max"
                             if kind == "from rest" else
                             "two neighbouring blends overlap at this qdd_max")
                    return Case({"t": t, "q": q, "qdd_max": a}, ValueError,
                                {"about": about,
                                 "no_error_hint": _SHORT_HINT[kind]})

    return [
        Part("two points: the trapezoid", 1, [feasible(2) for _ in range(6)],
             "with two points both blends lie in the one segment; the velocity reached, "
             "a t_b, times the time between the blends' centres, Δt − t_b, is the distance."),
        Part("three points: one via point", 1, [feasible(3) for _ in range(8)],
             "the first and last blends start and end at rest; the blend at the via point "
             "turns the first line's velocity into the last one's at |q̈| = qdd_max."),
        Part("four to eight points", 2, [feasible(int(rng.integers(4, 9))) for _ in range(14)],
             "between two via points the line passes through both at their times, so its "
             "velocity is the segment's slope; each via point's blend lasts |Δv| / qdd_max and "
             "is centred on the point."),
        Part("segments too short for qdd_max raise ValueError", 1,
             [too_short("from rest") for _ in range(3)] + [too_short("overlap") for _ in range(3)],
             "a segment is too short when the first (or last) blend has no real duration (a "
             "negative number under the square root), or when a segment's blends overlap "
             "(its linear part would last less than 0): `raise ValueError(...)` and say "
             "which segment."),
    ]


_SHORT_HINT = {
    "from rest": "the first segment is too short to be covered from rest at this qdd_max: the "
                 "quadratic for the first blend's duration has no real root (Δt² < 2 |Δq| / a). "
                 "Raise ValueError instead of returning NaN.",
    "overlap": "each blend on its own fits, but two neighbouring blends overlap: some segment's "
               "linear part would last less than 0. Compute the linear durations and raise "
               "ValueError when one is negative.",
}


def _compare_blends(case: Case, got: Any) -> Mismatch | None:
    tb_exp, start_exp = case.expected
    n = tb_exp.size
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        return Mismatch(f"expected a pair (blend_durations, linear_starts), got {fmt(got)}",
                        "end with `return blend_durations, linear_starts`.")
    tb, problem = as_numbers(got[0], (n,), f"blend_durations, one per point ({n})")
    if problem:
        return Mismatch(problem, "one blend per path point: the first and last at rest, one "
                        "around each via point.")
    start, problem = as_numbers(got[1], (n - 1,), f"linear_starts, one per segment ({n - 1})")
    if problem:
        return Mismatch(problem, "one linear part per segment: return when each starts.")
    scale = max(1.0, float(np.max(np.abs(case.kwargs["t"]))))
    ok_tb = np.isclose(tb, tb_exp, rtol=1e-8, atol=1e-10 * scale) & np.isfinite(tb)
    ok_st = np.isclose(start, start_exp, rtol=1e-8, atol=1e-10 * scale) & np.isfinite(start)
    if ok_tb.all() and ok_st.all():
        return None
    detail = (f"expected blend_durations = {fmt(tb_exp)}\n"
              f"     got blend_durations = {fmt(tb)}\n"
              f"expected linear_starts   = {fmt(start_exp)}\n"
              f"     got linear_starts   = {fmt(start)}\n")
    if not ok_tb.all():
        k = int(np.argmin(ok_tb))
        which = ("the first blend, from rest" if k == 0 else "the last blend, to rest"
                 if k == n - 1 else f"the blend at via point {k}")
        detail += f"(first difference: blend_durations[{k}], {which})"
    else:
        k = int(np.argmin(ok_st))
        detail += f"(the blends are right; first difference: linear_starts[{k}], segment {k})"
    for wrong, hint in case.data["mistakes"]:
        if close(tb, wrong[0], rtol=1e-8, atol=1e-10 * scale) and \
                close(start, wrong[1], rtol=1e-8, atol=1e-10 * scale):
            return Mismatch(detail, hint)
    if not np.all(np.isfinite(tb)):
        return Mismatch(detail, "your durations contain NaN: these segments are long enough, so "
                        "check the expression under the square root.")
    if ok_tb.all():
        return Mismatch(detail, "the blend durations are right: each segment's line starts when "
                        "the blend before it ends.")
    return Mismatch(detail)


def check_blend_timing(blend_timing: Callable, *, seed: int | None = None, quiet: bool = False,
                       raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's timing of linear segments with parabolic blends (Craig's construction).

    Parameters
    ----------
    blend_timing : callable
        ``blend_timing(t, q, qdd_max) -> (blend_durations, linear_starts)``
        for n times and positions of one joint and the blends' acceleration
        ``qdd_max > 0``: the duration of the blend at each point (the first
        starts at ``t[0]`` from rest, the last ends at ``t[-1]`` at rest, the
        others are centred on their point), and when each segment's linear
        part starts.  A segment too short for ``qdd_max`` raises ValueError.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        5 points: two points, one via point, four to eight points, too-short segments.
    """
    rng = case_rng(seed, SEED_BLENDS)
    return run_check("blend_timing", blend_timing, _blend_parts(rng), _compare_blends,
                     quiet=quiet, raise_on_fail=raise_on_fail)
