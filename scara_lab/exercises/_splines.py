r"""Checkers for the spline exercises: the systems of section 2 built by hand.

``check_natural_accelerations`` tests the natural spline's accelerations at
the knots against :func:`scara_lab.natural_spline`;
``check_virtual_system`` tests the matrix ``A`` and vector ``b`` of the
virtual-point system (the paper's section 2, errata corrected) against a
reference assembled here from the continuity conditions (and, in the tests,
against :func:`scara_lab.virtual_point_spline` and :mod:`scara_lab.course.symbolic`);
``check_virtual_positions`` tests the positions of the two virtual points
against :attr:`scara_lab.Trajectory.virtual_positions`.

Indices in messages follow the paper after its re-indexing: knots
``t_1, t_2 ≡ t_a, t_3, …, t_n, t_{n+1} ≡ t_b, t_{n+2}``, unknowns
``x = (q̈_2, …, q̈_{n+1})``, rows and columns of ``A`` numbered from 1.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy.interpolate import CubicSpline

from ..trajectories import natural_spline, virtual_point_spline
from ._framework import (Case, CheckResult, Mismatch, Part, as_numbers, case_rng, close, fmt,
                         run_check)

__all__ = ["check_natural_accelerations", "check_virtual_system", "check_virtual_positions",
           "virtual_system_reference"]

SEED_NATURAL = 6201
SEED_SYSTEM = 6202
SEED_POSITIONS = 6203


def _times(rng: np.random.Generator, n: int, uniform: bool = False) -> np.ndarray:
    if uniform:
        step = float(rng.choice([0.25, 0.5, 1.0, 2.0]))
        return np.round(rng.uniform(0, 1) + step * np.arange(n), 3)
    return np.round(np.cumsum(np.concatenate([[rng.uniform(0, 1)], rng.uniform(0.2, 2.0, n - 1)])),
                    3)


def _positions(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.round(rng.uniform(-1.5, 1.5, n), 3)


# ============================================================================ natural
def _natural_case(t: np.ndarray, q: np.ndarray) -> Case:
    exp = natural_spline(t, q)(t, 2)
    exp[[0, -1]] = 0.0
    h = np.diff(t)
    mistakes: list[tuple[Any, str]] = [
        (CubicSpline(t, q, bc_type="clamped")(t, 2), "those are the accelerations of the "
         "spline that starts and ends at rest (zero end velocities, 'clamped'). The natural "
         "spline fixes the end accelerations instead: M_1 = M_n = 0, and its end velocities "
         "come out as they may."),
        (CubicSpline(t, q)(t, 2), "those are the accelerations of scipy's default spline "
         "('not-a-knot' end conditions). The natural spline has M_1 = M_n = 0."),
        (exp / 6.0, "your accelerations are 6 times too small: the right-hand side of each row "
         "carries a factor 6."),
        (exp * 6.0, "your accelerations are 6 times too large: check the factor 6 on the "
         "right-hand side."),
    ]
    if not np.allclose(h, h[0]):
        mistakes.append((_uniform_natural(t, q), "your rows use one interval length for all "
                         "segments, but these times are not equally spaced: row k uses "
                         "Δ_{k-1} = t_k - t_{k-1} and Δ_k = t_{k+1} - t_k."))
    return Case({"t": t, "q": q}, exp, {"mistakes": mistakes})


def _uniform_natural(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """A plausible slip: the equally-spaced textbook system with h = the mean interval."""
    n = t.size
    h = float(np.mean(np.diff(t)))
    m = np.zeros(n)
    if n > 2:
        A = np.diag(np.full(n - 2, 4 * h)) + np.diag(np.full(n - 3, h), 1) + \
            np.diag(np.full(n - 3, h), -1)
        b = 6 * np.diff(q, 2) / h
        m[1:-1] = np.linalg.solve(A, b)
    return m


def _natural_parts(rng: np.random.Generator) -> list[Part]:
    def case(n: int, uniform: bool = False) -> Case:
        return _natural_case(_times(rng, n, uniform), _positions(rng, n))

    return [
        Part("equally spaced times", 1, [case(int(rng.integers(4, 9)), True) for _ in range(10)],
             "row k says that the velocity is continuous at t_k: the velocity at the end of "
             "segment k-1 equals the velocity at the start of segment k, both written with "
             "the accelerations M_{k-1}, M_k, M_{k+1} at the knots."),
        Part("unequal intervals", 2, [case(int(rng.integers(4, 11))) for _ in range(20)],
             "with unequal intervals each row uses the two intervals that meet at its knot, "
             "Δ_{k-1} and Δ_k. The unknowns are the interior accelerations; M_1 = M_n = 0."),
        Part("the smallest cases: n = 2 and n = 3", 1,
             [case(2) for _ in range(3)] + [case(3) for _ in range(5)],
             "n = 3 leaves one unknown (M_2) and one row; n = 2 leaves none: the natural "
             "spline through two points is a straight line, M = (0, 0)."),
    ]


def _compare_natural(case: Case, got: Any) -> Mismatch | None:
    n = case.kwargs["t"].size
    exp = case.expected
    try:
        raw = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return Mismatch(f"expected {n} accelerations, got {fmt(got)} (not numbers)")
    if raw.shape == (n - 2,) and n > 2:
        return Mismatch(f"expected all {n} accelerations M_1 … M_{n}, got {n - 2} values",
                        "return the accelerations at every knot, the two zero ends included: "
                        "M = (0, M_2, …, M_{n-1}, 0).")
    arr, problem = as_numbers(got, (n,), f"{n} accelerations M_1 … M_{n}")
    if problem:
        return Mismatch(problem, "return one acceleration per knot, as a 1-D array.")
    scale = max(1.0, float(np.max(np.abs(exp))))
    if close(arr, exp, rtol=1e-7, atol=1e-9 * scale):
        return None
    bad = int(np.argmax(~np.isclose(arr, exp, rtol=1e-7, atol=1e-9 * scale) | ~np.isfinite(arr)))
    detail = (f"expected M = {fmt(exp)}\n"
              f"     got M = {fmt(arr)}\n"
              f"(first difference at M_{bad + 1}: expected {fmt(exp[bad])}, got {fmt(arr[bad])})")
    for wrong, hint in case.data["mistakes"]:
        if close(arr, wrong, rtol=1e-7, atol=1e-9 * scale):
            return Mismatch(detail, hint)
    if not (close(arr[0], 0.0) and close(arr[-1], 0.0)):
        return Mismatch(detail, "the natural spline's end accelerations are zero: M_1 = M_n = 0.")
    return Mismatch(detail)


def check_natural_accelerations(natural_accelerations: Callable, *, seed: int | None = None,
                                quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    """Check a student's natural-spline accelerations, from a tridiagonal system built by hand.

    Parameters
    ----------
    natural_accelerations : callable
        ``natural_accelerations(t, q) -> M`` for n path times ``t`` and
        positions ``q`` (1-D arrays); ``M`` holds the accelerations at the n
        knots of the natural spline (``M_1 = M_n = 0``).
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        4 points: equally spaced times, unequal intervals, n = 2 and 3.
    """
    rng = case_rng(seed, SEED_NATURAL)
    return run_check("natural_accelerations", natural_accelerations, _natural_parts(rng),
                     _compare_natural, quiet=quiet, raise_on_fail=raise_on_fail)


# ============================================================================ virtual system
def _knots(t: np.ndarray, t_virtual: np.ndarray) -> np.ndarray:
    return np.concatenate([t[:1], t_virtual[:1], t[1:-1], t_virtual[1:], t[-1:]])


def virtual_system_reference(t: Any, q: Any, v0: float, vf: float, a0: float, af: float,
                             t_virtual: Any) -> tuple[np.ndarray, np.ndarray]:
    r"""The virtual-point system ``A x = b`` of section 2, assembled from its conditions.

    Parameters
    ----------
    t, q : array_like, shape (n,)
        Path times and positions of one joint.
    v0, vf, a0, af : float
        End velocities and accelerations.
    t_virtual : (t_a, t_b)
        The virtual times.

    Returns
    -------
    A : ndarray, shape (n, n)
    b : ndarray, shape (n,)
        For the unknowns ``x = (q̈_2, …, q̈_{n+1})`` in the paper's scaling
        (row i is six times the velocity continuity at knot i + 1).

    Notes
    -----
    Written as linear maps rather than band by band (as
    :func:`scara_lab.virtual_point_spline` does): with all n + 2 knot
    accelerations ``M = m_c + E x`` and knot positions ``q = q_c + F x``
    (the virtual positions depend on ``x``), the continuity rows
    ``T M - S q = 0`` give ``A = T E - S F`` and ``b = S q_c - T m_c``.
    The cases n = 2, 3, where the paper's special rows coincide, need no
    special treatment.
    """
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    n = t.size
    h = np.diff(_knots(t, np.asarray(t_virtual, dtype=float)))     # Δ_1 … Δ_{n+1}
    h1, hl = h[0], h[-1]
    # Knot positions: q_2 = q_1 + Δ_1 q̇_1 + Δ_1² q̈_1/3 + Δ_1² x_1/6, and its mirror at the end.
    q_c = np.concatenate([[q[0], q[0] + h1 * v0 + h1 * h1 * a0 / 3], q[1:-1],
                          [q[-1] - hl * vf + hl * hl * af / 3, q[-1]]])
    F = np.zeros((n + 2, n))
    F[1, 0] = h1 * h1 / 6
    F[n, n - 1] = hl * hl / 6
    m_c = np.zeros(n + 2)
    m_c[0], m_c[-1] = a0, af
    E = np.zeros((n + 2, n))
    E[1:-1] = np.eye(n)
    # Row for knot k (k = 2 … n+1): Δ_{k-1} M_{k-1} + 2(Δ_{k-1} + Δ_k) M_k + Δ_k M_{k+1}
    #   = 6[(q_{k+1} - q_k)/Δ_k - (q_k - q_{k-1})/Δ_{k-1}].
    T = np.zeros((n, n + 2))
    S = np.zeros((n, n + 2))
    for i in range(n):
        k = i + 1                                   # 0-based knot index
        T[i, k - 1:k + 2] = [h[k - 1], 2 * (h[k - 1] + h[k]), h[k]]
        S[i, k - 1:k + 2] = [6 / h[k - 1], -6 / h[k - 1] - 6 / h[k], 6 / h[k]]
    return T @ E - S @ F, S @ q_c - T @ m_c


def _printed_b(t: np.ndarray, q: np.ndarray, v0: float, vf: float, a0: float, af: float,
               t_virtual: np.ndarray) -> dict[str, float]:
    """The paper's b_1, b_{n-1} and b_n exactly as printed (with their errata)."""
    h = np.diff(_knots(t, t_virtual))
    n = t.size
    # Re-indexed positions: q_1 = q[0], q_3 = q[1], q_n = q[-2], q_{n+2} = q[-1].
    q1, q3, qn, qn2 = q[0], q[1], q[-2], q[-1]
    head = (q3 - q1 - v0 * h[0] - a0 * h[0] ** 2 / 3) / h[1]
    tail = (qn2 - qn - vf * h[n] - af * h[n] ** 2 / 3) / h[n - 1]
    out = {"b_1": 6 * (head - q1 - a0 * h[0] / 2),
           "b_n": 6 * (qn2 - af * h[n] / 2 - tail)}
    if n >= 3:
        qn1 = q[-3]
        out["b_{n-1}"] = 6 * (tail - (qn - qn1) / h[n - 2])
    return out


def _virtual_inputs(rng: np.random.Generator, n: int, rest: bool,
                    accelerations: bool = True) -> dict[str, Any]:
    t = _times(rng, n)
    q = _positions(rng, n)
    if rest:
        v0 = vf = a0 = af = 0.0
    else:
        v0, vf = (float(v) for v in np.round(rng.uniform(-2, 2, 2), 2))
        a0, af = (float(v) for v in np.round(rng.uniform(-3, 3, 2), 2)) if accelerations \
            else (0.0, 0.0)
    if n == 2:
        fr = np.sort(rng.uniform(0.15, 0.85, 2))
        if fr[1] - fr[0] < 0.1:
            fr = np.array([1 / 3, 2 / 3])
        tv = np.round(t[0] + fr * (t[1] - t[0]), 4)
    else:
        fa, fb = rng.uniform(0.2, 0.8, 2)
        tv = np.round([t[0] + fa * (t[1] - t[0]), t[-2] + fb * (t[-1] - t[-2])], 4)
    return {"t": t, "q": q, "v0": v0, "vf": vf, "a0": a0, "af": af, "t_virtual": tv}


def _system_case(kw: dict[str, Any]) -> Case:
    A, b = virtual_system_reference(**kw)
    rest = dict(kw, v0=0.0, vf=0.0, a0=0.0, af=0.0)
    _, b_rest = virtual_system_reference(**rest)
    return Case(kw, (A, b), {"printed": _printed_b(**kw), "b_rest": b_rest})


def _system_parts(rng: np.random.Generator) -> list[Part]:
    def cases(ns: list[int], rest: bool) -> list[Case]:
        return [_system_case(_virtual_inputs(rng, n, rest)) for n in ns]

    return [
        Part("n ≥ 5 path points, rest to rest", 1, cases(list(rng.integers(5, 10, 8)), True),
             "row i is the velocity continuity at knot i + 1, times 6, with the virtual "
             "positions q_2 and q_{n+1} replaced by their expressions in x_1 = q̈_2 and "
             "x_n = q̈_{n+1}: those terms move into A."),
        Part("n ≥ 4 path points, non-zero end velocities and accelerations", 2,
             cases(list(rng.integers(4, 10, 16)), False),
             "the end velocities and accelerations enter through the virtual positions q_2 and "
             "q_{n+1}, and through the known accelerations q̈_1 and q̈_{n+2}, which go to the "
             "right-hand side."),
        Part("n = 3: the first and last corrections meet in the middle row", 1,
             cases([3] * 8, False),
             "for n = 3 the middle row is both the paper's second row and its (n-1)-th row: it "
             "needs the correction for q_2 and the one for q_{n+1}."),
        Part("n = 2: both virtual points in one interval", 1, cases([2] * 8, False),
             "for n = 2 each row is a first and a last row at once: both virtual positions "
             "appear in both rows."),
    ]


def _entry(i: int, j: int | None = None) -> str:
    return f"a_{{{i + 1},{j + 1}}}" if j is not None else f"b_{i + 1}"


def _compare_system(case: Case, got: Any) -> Mismatch | None:
    A_exp, b_exp = case.expected
    n = b_exp.size
    if not (isinstance(got, (tuple, list)) and len(got) == 2):
        return Mismatch(f"expected a pair (A, b), got {fmt(got)}",
                        "end with `return A, b`.")
    A, problem = as_numbers(got[0], (n, n), f"A, an {n}×{n} matrix")
    if problem:
        return Mismatch(problem, f"there is one unknown per knot between t_1 and t_{{n+2}}: "
                        f"q̈_2 … q̈_{{n+1}}, so A is n×n = {n}×{n} for n = {n} path points.")
    b, problem = as_numbers(got[1], (n,), f"b, a vector of {n}")
    if problem:
        return Mismatch(problem, f"b has one entry per row of A ({n}).")
    sa = float(np.max(np.abs(A_exp)))
    sb = max(1.0, float(np.max(np.abs(b_exp))))
    bad_A = ~np.isclose(A, A_exp, rtol=1e-8, atol=1e-10 * sa) | ~np.isfinite(A)
    bad_b = ~np.isclose(b, b_exp, rtol=1e-8, atol=1e-10 * sb) | ~np.isfinite(b)
    if not bad_A.any() and not bad_b.any():
        return None

    kw = case.kwargs
    h = np.diff(_knots(kw["t"], kw["t_virtual"]))
    with np.errstate(all="ignore"):
        try:
            same_solution = bool(close(np.linalg.solve(A, b), np.linalg.solve(A_exp, b_exp),
                                       rtol=1e-7, atol=1e-9 * sb))
        except np.linalg.LinAlgError:
            same_solution = False
    if same_solution:
        ratio = np.divide(b, b_exp, out=np.ones_like(b), where=np.abs(b_exp) > 1e-12)
        return Mismatch(f"your system has the right solution x, but not the paper's rows: "
                        f"e.g. b = {fmt(b)}, expected {fmt(b_exp)}",
                        f"your rows are scaled differently (b/b_expected ≈ {fmt(ratio, 3)}); use "
                        f"the paper's scaling, with the factor 6 in b.")

    if bad_A.any():
        i, j = (int(v) for v in np.argwhere(bad_A)[0])
        detail = (f"A is wrong at {_entry(i, j)} (row {i + 1}, column {j + 1}): expected "
                  f"{fmt(A_exp[i, j])}, got {fmt(A[i, j])}\n"
                  f"expected A =\n{_matrix(A_exp)}\ngot A =\n{_matrix(A)}")
        return Mismatch(detail, _hint_A(i, j, A, A_exp, h, n))
    i = int(np.argwhere(bad_b)[0][0])
    detail = (f"b is wrong at {_entry(i)}: expected {fmt(b_exp[i])}, got {fmt(b[i])}\n"
              f"expected b = {fmt(b_exp)}\n     got b = {fmt(b)}")
    return Mismatch(detail, _hint_b(i, b, b_exp, case, n))


def _matrix(A: np.ndarray) -> str:
    return "\n".join("    " + "  ".join(f"{v:10.5g}" for v in row) for row in A)


def _hint_A(i: int, j: int, A: np.ndarray, A_exp: np.ndarray, h: np.ndarray, n: int) -> str | None:
    general = {i: 2 * (h[i] + h[i + 1])} if i == j else {}
    if abs(i - j) > 1:
        return "A is tridiagonal: each row couples only the accelerations at three neighbouring knots."
    if i == j and np.isclose(A[i, j], general[i]) and (i == 0 or i == n - 1):
        return ("this is the diagonal of a general row. In the first and last rows the virtual "
                "positions q_2 and q_{n+1} are unknown too: they depend on q̈_2 and q̈_{n+1}, "
                "and substituting them adds terms to the diagonal.")
    if j == i + 1 and 0 < i < n - 2 and np.isclose(A[i, j], h[i + 2]):
        return ("the super-diagonal is shifted by one interval (the paper's printed "
                "a_{k-1,k} = Δt_{k+1} has its indices off). In the interior rows A is "
                "symmetric: a_{k,k+1} = a_{k+1,k}.")
    if (j == i - 1 and i == 1) or (j == i + 1 and i == n - 2):
        if np.isclose(A[i, j], h[i] if j < i else h[i + 1]):
            return ("this off-diagonal entry is that of a general row. The second row holds "
                    "q_2 (through its slope term), and the (n-1)-th row holds q_{n+1}: "
                    "substituting the virtual positions changes these entries too."
                    + (" For n = 2 and n = 3 one row needs both." if n <= 3 else ""))
    if n <= 3:
        return (f"for n = {n} the paper's special rows coincide: each entry gets every "
                "correction that applies to it (from q_2 and from q_{n+1}).")
    return None


def _hint_b(i: int, b: np.ndarray, b_exp: np.ndarray, case: Case, n: int) -> str | None:
    printed = case.data["printed"]
    if i == 0 and np.isclose(b[0], printed["b_1"], rtol=1e-8):
        return ("that is b_1 exactly as printed in the paper, which has an erratum. Check its "
                "units term by term: everything in the bracket should be a velocity (m/s or "
                "rad/s), but one printed term is a position.")
    if i == n - 1 and np.isclose(b[-1], printed["b_n"], rtol=1e-8):
        return ("that is b_n exactly as printed in the paper, which has errata. Check the units "
                "term by term (one printed term is a position where a velocity belongs), and "
                "derive the sign of the q̈_{n+2} term in q_{n+1} by going backwards in time from "
                "t_{n+2}.")
    if "b_{n-1}" in printed and i == n - 2 and n >= 4 and np.isclose(b[i], printed["b_{n-1}"],
                                                                     rtol=1e-8):
        return ("that is b_{n-1} as printed; the sign of its q̈_{n+2} Δt_{n+1}²/3 term is off. "
                "Write q_{n+1} from the last segment, going backwards in time from t_{n+2}.")
    if close(b, case.data["b_rest"], rtol=1e-8) and not close(b_exp, case.data["b_rest"]):
        return ("your b is the rest-to-rest one: the end velocities and accelerations "
                "(v0, vf, a0, af) are missing.")
    if n <= 3:
        return (f"for n = {n} the paper's first and last rows coincide: "
                + ("the middle row needs both the q_2 and the q_{n+1} terms." if n == 3 else
                   "each row needs both the q_2 and the q_{n+1} terms."))
    if i in (0, n - 1):
        return ("the first and last rows also carry the known end accelerations q̈_1 and "
                "q̈_{n+2} (moved to the right-hand side) and the virtual positions' known parts.")
    return None


def check_virtual_system(virtual_system: Callable, *, seed: int | None = None,
                         quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's virtual-point system ``A x = b`` (section 2, errata corrected).

    Parameters
    ----------
    virtual_system : callable
        ``virtual_system(t, q, v0, vf, a0, af, t_virtual) -> (A, b)`` for n
        path points of one joint: ``A`` (n, n) and ``b`` (n,) in the paper's
        scaling, for the unknowns ``q̈_2 … q̈_{n+1}`` after re-indexing.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        5 points: rest to rest, general end conditions, n = 3, n = 2.
    """
    rng = case_rng(seed, SEED_SYSTEM)
    return run_check("virtual_system", virtual_system, _system_parts(rng), _compare_system,
                     quiet=quiet, raise_on_fail=raise_on_fail)


# ============================================================================ virtual positions
def _positions_case(kw: dict[str, Any]) -> Case:
    traj = virtual_point_spline(kw["t"], kw["q"], kw["v0"], kw["vf"], kw["a0"], kw["af"],
                                kw["t_virtual"])
    m = traj(kw["t_virtual"], 2)
    case_kw = dict(kw, m_virtual=m)
    t, q, tv = kw["t"], kw["q"], kw["t_virtual"]
    h1, hl = tv[0] - t[0], t[-1] - tv[1]
    v0, vf, a0, af = kw["v0"], kw["vf"], kw["a0"], kw["af"]
    exp = traj.virtual_positions
    mistakes = [
        ((q[0] + h1**2 * m[0] / 6, q[-1] + hl**2 * m[1] / 6),
         "that is the rest-to-rest formula printed in the paper, q_2 = q_1 + q̈_2 Δt_1²/6. "
         "Here the joint starts (and ends) moving: integrate the first segment's acceleration "
         "twice from t_1, starting at q_1 with velocity q̇_1."),
        ((q[0] + h1 * v0 + h1**2 * a0 / 3 + h1**2 * m[0] / 6,
          q[-1] + hl * vf + hl**2 * af / 3 + hl**2 * m[1] / 6),
         "q_2 is right; q_{n+1} is not. Going backwards in time from t_{n+2}, the end velocity "
         "moves the joint the other way: watch the sign of its term."),
        ((q[0] + h1 * v0 + h1**2 * a0 / 2 + h1**2 * m[0] / 6,
          q[-1] - hl * vf + hl**2 * af / 2 + hl**2 * m[1] / 6),
         "the acceleration on the first segment is not constant: it goes linearly from q̈_1 "
         "to q̈_2 = M_a, so the q̈_1 term is not q̈_1 Δt_1²/2."),
        ((q[0] + h1 * v0 + h1**2 * m[0] / 6, q[-1] - hl * vf + hl**2 * m[1] / 6),
         "the end accelerations q̈_1 and q̈_{n+2} (a0, af) are missing."),
        ((exp[1], exp[0]), "you returned (q_b, q_a): return the start's virtual point first."),
    ]
    return Case(case_kw, exp, {"mistakes": mistakes})


def _positions_parts(rng: np.random.Generator) -> list[Part]:
    def cases(count: int, rest: bool, acc: bool) -> list[Case]:
        return [_positions_case(_virtual_inputs(rng, int(rng.integers(2, 8)), rest, acc))
                for _ in range(count)]

    return [
        Part("rest to rest", 1, cases(8, True, False),
             "on the first segment the acceleration goes linearly from q̈_1 at t_1 to the "
             "given M_a at t_a; integrate twice, starting from q_1 and q̇_1."),
        Part("non-zero end velocities", 2, cases(16, False, False),
             "the joint leaves q_1 with velocity q̇_1 = v0, which moves it by v0 Δt_1 by the "
             "time t_a; at the end, work backwards in time from t_n."),
        Part("non-zero end velocities and accelerations", 1, cases(12, False, True),
             "with a0 ≠ 0 the first segment's acceleration goes linearly from a0 to M_a; its "
             "double integral has a part from each end."),
    ]


def _compare_positions(case: Case, got: Any) -> Mismatch | None:
    arr, problem = as_numbers(got, (2,), "a pair (q_a, q_b)")
    if problem:
        return Mismatch(problem, "return the two virtual positions: `return q_a, q_b`.")
    exp = np.asarray(case.expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(exp))))
    if close(arr, exp, rtol=1e-8, atol=1e-10 * scale):
        return None
    detail = f"expected (q_a, q_b) = {fmt(tuple(exp))}, got {fmt(tuple(arr))}"
    for wrong, hint in case.data["mistakes"]:
        if close(arr, np.asarray(wrong, dtype=float), rtol=1e-8, atol=1e-10 * scale):
            return Mismatch(detail, hint)
    if close(arr[0], exp[0], rtol=1e-8, atol=1e-10 * scale):
        return Mismatch(detail, "q_a is right; q_b is not. The last segment mirrors the first: "
                        "start from q_n at t_n and go backwards in time.")
    return Mismatch(detail)


def check_virtual_positions(virtual_positions: Callable, *, seed: int | None = None,
                            quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    r"""Check a student's positions of the two virtual points, for any end conditions.

    Parameters
    ----------
    virtual_positions : callable
        ``virtual_positions(t, q, v0, vf, a0, af, t_virtual, m_virtual) ->
        (q_a, q_b)``: the positions at the virtual times ``t_virtual`` of
        the virtual-point spline through ``(t, q)``, given its accelerations
        there, ``m_virtual = (q̈_2, q̈_{n+1})``.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        4 points: rest to rest, end velocities, end velocities and accelerations.
    """
    rng = case_rng(seed, SEED_POSITIONS)
    return run_check("virtual_positions", virtual_positions, _positions_parts(rng),
                     _compare_positions, quiet=quiet, raise_on_fail=raise_on_fail)
