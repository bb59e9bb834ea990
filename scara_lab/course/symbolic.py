r"""The virtual-point system of section 2, derived with sympy and compared with the paper.

Section 2 of the paper prints the n×n tridiagonal system ``A x = b`` of the
Sciavicco & Siciliano "virtual points" solution, the virtual positions and
the segment polynomials (2)–(4).  Some of the printed formulas are wrong.  This
module derives the system symbolically from first principles, transcribes the
printed formulas as they stand, and compares them entry by entry.

Indexing (the paper's footnote 2)
---------------------------------
The n path points ``t_1 … t_n`` get two virtual knots, ``t_a`` in the first
and ``t_b`` in the last interval, and are re-indexed::

    t_1,  t_2 ≡ t_a,  t_3, …, t_n,  t_{n+1} ≡ t_b,  t_{n+2}

so there are n + 2 knots, n + 1 segments and ``Δt_k = t_{k+1} - t_k`` for
k = 1 … n+1.  ``q_k`` is the position at knot k; ``q_2`` and ``q_{n+1}`` are
the (unknown) virtual positions.  ``q̈_k`` is the acceleration at knot k; the
unknowns are ``x = (q̈_2, …, q̈_{n+1})``, and ``q̇_1, q̈_1, q̇_{n+2}, q̈_{n+2}``
are the imposed end conditions.

The derivation (:func:`derive_system`)
--------------------------------------
1. A generic cubic ``P(τ) = c_0 + c_1 τ + c_2 τ² + c_3 τ³`` on a segment of
   length ``Δt_k`` is solved for its four coefficients from its end
   positions ``q_k, q_{k+1}`` and end accelerations ``q̈_k, q̈_{k+1}``
   (:func:`segment_cubic`).  Writing every segment this way builds in
   interpolation, continuity of position and continuity of acceleration at
   every knot, and the imposed end accelerations ``q̈_1`` and ``q̈_{n+2}``.
2. What is left: continuity of velocity at the n interior knots
   ``t_2 … t_{n+1}`` (n equations) and the start and end velocities
   (2 equations), in the n + 2 unknowns ``q̈_2 … q̈_{n+1}``, ``q_2``, ``q_{n+1}``.
3. The two velocity conditions are solved for the virtual positions ``q_2``
   and ``q_{n+1}``, which are substituted into the continuity equations.
4. Row ``i`` of ``A x = b`` is 6 × (velocity jump at knot ``t_{i+1}``):
   ``6 [Ṗ_i(t_{i+1}) - Ṗ_{i+1}(t_{i+1})] = 0``.  That is the paper's row order
   (row i belongs to knot i+1) and its scaling (the interior diagonal is
   ``2(Δt_i + Δt_{i+1})`` and b carries the factor 6).

The derivation uses nothing of :mod:`scara_lab.trajectories.natural` and
:mod:`scara_lab.trajectories.virtual_points` (only
:func:`numeric_system` borrows its input checks and default virtual times);
the tests compare :func:`numeric_system` with
:func:`scara_lab.virtual_point_spline`.

The comparison (:func:`compare_with_paper`)
-------------------------------------------
Each derived quantity (every entry of the tridiagonal band of A, every
b_i, the virtual positions ``q_2`` and ``q_{n+1}``, eqs. (2)–(4)) is matched
with the printed formula(s) that land on it for the given n.  Choices made
in transcribing the paper (:func:`printed_system`):

* The super-diagonal is printed as ``a_{k-1,k} = Δt_{k+1}`` for k = 1 … n-2.
  Read literally (the default, ``superdiagonal="literal"``) that gives
  ``a_{0,1}`` (outside the matrix), shifts every other entry by one column
  and leaves ``a_{n-2,n-1}`` unprinted.  ``superdiagonal="intended"`` reads
  it as ``a_{k,k+1} = Δt_{k+1}``.
* ``P̈_1(t_2)`` and ``P̈_n(t_{n+1})`` in the printed virtual positions are the
  knot accelerations ``q̈_2`` and ``q̈_{n+1}`` (acceleration is continuous).
* ``α_k = P̈_k(t_k)/6Δt_k`` is read as ``P̈_k(t_k)/(6 Δt_k)`` (likewise β, γ,
  δ), and ``P_k(t_k) = q_k``, ``P_k(t_{k+1}) = q_{k+1}``.
* Small n: the printed rows ``b_1, b_2, b_k (k = 3…n-2), b_{n-1}, b_n`` are
  meant for n ≥ 4.  For n = 3, ``b_2`` and ``b_{n-1}`` both claim row 2; for
  n = 2, ``b_1`` and ``b_{n-1}`` claim row 1 and ``b_2`` and ``b_n`` row 2.
  Every printed formula is kept, so such an entry has one comparison row per
  formula (attribute ``formula``).  In these cases the printed formulas
  refer to a virtual position (unknown) as if it were a path point, so none
  of them can be right; the derivation covers them with no special case.
  The A formulas never collide: for n = 2 they are a_11, a_{n-1,n}, a_21, a_nn.
* Rest-to-rest motion (``rest_to_rest=True``) sets
  ``q̇_1 = q̈_1 = q̇_{n+2} = q̈_{n+2} = 0`` in both the printed and the
  derived expressions.

What the comparison finds (n ≥ 4; the tests state it independently):
the super-diagonal index typo; ``b_1`` has ``q_1`` where ``q̇_1`` belongs;
``b_{n-1}`` and ``b_n`` have the wrong sign on ``q̈_{n+2} Δt_{n+1}²/3``;
``b_n`` has ``q_{n+2}`` where ``q̇_{n+2}`` belongs; ``q_2`` and ``q_{n+1}``
lack their velocity and acceleration terms (right only at rest); eq. (2)
has ``(t - t_{k+1})`` where ``(t - t_k)`` belongs; and the text calls the
conditions on plain cubics "um sistema acoplado com infinitas soluções" where
their 4n - 2 equations for 4n - 4 unknowns have none in general (the virtual
points' 4n + 4 for 4n + 4 is right).  At rest the sign error
and the virtual-position terms vanish; at rest from and to position zero
the printed system gives the right numbers
(``numeric_system(..., source="printed")``).

``agrees`` means ``sympy.simplify(printed - derived) == 0``; since every
expression is a rational function of its symbols, it is decided exactly
(and faster) with ``sympy.cancel``, which returns 0 for exactly the zero
rational functions.

References
----------
L. Sciavicco and B. Siciliano, *Modeling and Control of Robot
Manipulators*, McGraw-Hill, 1996, section 5.2 (the paper's section 2).
"""

from __future__ import annotations

import itertools
import re

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Callable, Literal

import numpy as np
import sympy as sp

from .._validate import as_choice, as_int, as_path_values, as_per_joint, as_times

__all__ = [
    "dt",
    "q",
    "qd",
    "qdd",
    "t_knot",
    "T",
    "TAU",
    "segment_cubic",
    "SegmentPolynomial",
    "DerivedSystem",
    "derive_system",
    "dominance_margins",
    "ConditionCount",
    "count_conditions",
    "PrintedFormula",
    "printed_system",
    "ComparisonRow",
    "compare_with_paper",
    "NumericSystem",
    "numeric_system",
    "tidy",
    "latex",
    "markdown_table",
    "latex_lines",
    "signed_terms",
    "split_fraction",
    "TABLE_LINE_WIDTH",
]

Superdiagonal = Literal["literal", "intended"]

# ----------------------------------------------------------------------------- symbols
# One function per kind of symbol, 1-based like the paper.  sympy symbols with
# the same name and assumptions are equal, so every call returns "the same" symbol.
# The index may also be a string ("k", "k+1") for the generic segment of eqs. (2)-(4).


def dt(k: int | str) -> sp.Symbol:
    """The interval ``Δt_k = t_{k+1} - t_k`` (positive)."""
    return sp.Symbol(f"Δt_{k}", positive=True)


def q(k: int | str) -> sp.Symbol:
    """The position ``q_k`` at knot k (after the paper's re-indexing)."""
    return sp.Symbol(f"q_{k}", real=True)


def qd(k: int | str) -> sp.Symbol:
    """The velocity ``q̇_k`` at knot k (only ``q̇_1`` and ``q̇_{n+2}`` are used)."""
    return sp.Symbol(f"qdot_{k}", real=True)


def qdd(k: int | str) -> sp.Symbol:
    """The acceleration ``q̈_k`` at knot k (``P̈_k(t_k)`` in the paper)."""
    return sp.Symbol(f"qddot_{k}", real=True)


def t_knot(k: int | str) -> sp.Symbol:
    """The knot time ``t_k``."""
    return sp.Symbol(f"t_{k}", real=True)


T = sp.Symbol("t", real=True)          # time
TAU = sp.Symbol("τ", real=True)        # local time on a segment, τ = t - t_k


def _check_n(n: Any) -> int:
    return as_int("n", n, minimum=2, what="an integer ≥ 2 (the number of path points)")


def _rest_substitution(n: int) -> dict[sp.Symbol, int]:
    """Rest-to-rest motion: zero velocity and acceleration at both ends."""
    return {qd(1): 0, qdd(1): 0, qd(n + 2): 0, qdd(n + 2): 0}


# ----------------------------------------------------------------------------- derivation
@lru_cache(maxsize=None)
def segment_cubic() -> sp.Expr:
    """The cubic on a generic segment k in local time ``τ = t - t_k``.

    Solved for its four coefficients from ``P(0) = q_k``, ``P(Δt_k) = q_{k+1}``,
    ``P''(0) = q̈_k`` and ``P''(Δt_k) = q̈_{k+1}`` (step 1 of the derivation).

    Returns
    -------
    sympy.Expr
        A polynomial in ``τ`` with the symbols ``q_k, q_{k+1}, q̈_k, q̈_{k+1}, Δt_k``.
    """
    c = sp.symbols("c0:4")
    P = sum(ci * TAU**i for i, ci in enumerate(c))
    h = dt("k")
    conditions = [
        sp.Eq(P.subs(TAU, 0), q("k")),
        sp.Eq(P.subs(TAU, h), q("k+1")),
        sp.Eq(P.diff(TAU, 2).subs(TAU, 0), qdd("k")),
        sp.Eq(P.diff(TAU, 2).subs(TAU, h), qdd("k+1")),
    ]
    (sol,) = sp.solve(conditions, c, dict=True)
    return sp.expand(P.subs(sol))


@lru_cache(maxsize=None)
def _form4_coefficients() -> dict[str, sp.Expr]:
    """α, β, γ, δ of eq. (4) for the generic segment, by matching :func:`segment_cubic`.

    Eq. (4) writes the cubic in the basis ``(t_{k+1}-t)³, (t-t_k)³, (t_{k+1}-t),
    (t-t_k)``; with ``τ = t - t_k`` and ``t_{k+1} - t = Δt_k - τ`` the four
    coefficients follow from equating powers of τ.
    """
    a, b, g, d = sp.symbols("alpha beta gamma delta")
    h = dt("k")
    form = a * (h - TAU) ** 3 + b * TAU**3 + g * (h - TAU) + d * TAU
    eqs = sp.Poly(sp.expand(form - segment_cubic()), TAU).all_coeffs()
    (sol,) = sp.solve(eqs, [a, b, g, d], dict=True)
    return {"alpha": sp.factor(sol[a]), "beta": sp.factor(sol[b]),
            "gamma": sp.simplify(sol[g]), "delta": sp.simplify(sol[d])}


def _segment(k: int) -> sp.Expr:
    """The cubic of segment k (local time τ) with its knots' symbols."""
    return segment_cubic().subs(
        {q("k"): q(k), q("k+1"): q(k + 1), qdd("k"): qdd(k), qdd("k+1"): qdd(k + 1),
         dt("k"): dt(k)},
        simultaneous=True,
    )


@dataclass(frozen=True)
class SegmentPolynomial:
    """Segment k's polynomials (eqs. (3)–(4)) in absolute time ``t``.

    Attributes
    ----------
    k : int
        Segment index, 1 … n+1 (from knot k to knot k+1).
    position, velocity, acceleration : sympy.Expr
        ``P_k(t)``, ``Ṗ_k(t)``, ``P̈_k(t)`` in ``t``, ``t_k`` and ``Δt_k``
        (with ``t_{k+1} = t_k + Δt_k``).  The virtual positions appear as the
        symbols ``q_2``, ``q_{n+1}`` (see :attr:`DerivedSystem.virtual`).
    alpha, beta, gamma, delta : sympy.Expr
        The coefficients of eq. (4), derived by matching the cubic to its basis.
    """

    k: int
    position: sp.Expr
    velocity: sp.Expr
    acceleration: sp.Expr
    alpha: sp.Expr
    beta: sp.Expr
    gamma: sp.Expr
    delta: sp.Expr


@dataclass(frozen=True)
class DerivedSystem:
    """The derived virtual-point system for n path points.

    Attributes
    ----------
    n : int
        Number of path points (the system is n × n).
    rest_to_rest : bool
        Whether the end velocities and accelerations were set to zero.
    unknowns : tuple of sympy.Symbol
        ``x = (q̈_2, …, q̈_{n+1})``.
    A : sympy.ImmutableMatrix, shape (n, n)
        Tridiagonal; depends on ``Δt_1 … Δt_{n+1}`` only.
    b : sympy.ImmutableMatrix, shape (n, 1)
        In the path positions (virtual ones excluded), the ``Δt`` and the end conditions.
    virtual : dict
        ``{2: q_2, n+1: q_{n+1}}``: the virtual positions as affine functions
        of the accelerations ``q̈_2`` and ``q̈_{n+1}`` (step 3).
    continuity : tuple of sympy.Eq
        The n velocity-continuity equations before elimination (step 2),
        row i at knot ``t_{i+1}``, scaled by 6.
    end_conditions : tuple of sympy.Eq
        ``Ṗ_1(t_1) = q̇_1`` and ``Ṗ_{n+1}(t_{n+2}) = q̇_{n+2}``.
    segments : tuple of SegmentPolynomial
        The n + 1 segment polynomials.
    """

    n: int
    rest_to_rest: bool
    unknowns: tuple[sp.Symbol, ...]
    A: sp.ImmutableMatrix
    b: sp.ImmutableMatrix
    virtual: dict[int, sp.Expr]
    continuity: tuple[sp.Eq, ...]
    end_conditions: tuple[sp.Eq, ...]
    segments: tuple[SegmentPolynomial, ...] = field(repr=False)

    @property
    def knowns(self) -> tuple[sp.Symbol, ...]:
        """The data symbols b depends on, in a fixed order (see :func:`numeric_system`)."""
        n = self.n
        out = [dt(k) for k in range(1, n + 2)]
        out += [q(k) for k in range(1, n + 3) if k not in (2, n + 1)]
        if not self.rest_to_rest:
            out += [qd(1), qdd(1), qd(n + 2), qdd(n + 2)]
        return tuple(out)


def tidy(expr: sp.Expr) -> sp.Expr:
    """A readable form: the expanded terms grouped by their denominators.

    ``b_1`` then reads ``(6 q_3 - 6 q_1 - 6 Δt_1 q̇_1 - 2 Δt_1² q̈_1)/Δt_2 - 6 q̇_1 - 3 Δt_1 q̈_1``.
    """
    groups: dict[sp.Expr, sp.Expr] = {}
    for term in sp.Add.make_args(sp.expand(expr)):
        num, den = sp.fraction(term)
        groups[den] = groups.get(den, sp.S.Zero) + num
    return sp.Add(*(num / den for den, num in
                    sorted(groups.items(), key=lambda item: sp.default_sort_key(item[0]))))


@lru_cache(maxsize=None)
def derive_system(n: int, rest_to_rest: bool = False) -> DerivedSystem:
    r"""Derive the n×n virtual-point system ``A x = b`` symbolically.

    Parameters
    ----------
    n : int
        Number of path points, n ≥ 2 (so n + 2 knots and n + 1 segments).
    rest_to_rest : bool
        Set the end velocities and accelerations to zero.

    Returns
    -------
    DerivedSystem
        A, b, the virtual positions, the equations before elimination and
        the segment polynomials.

    Raises
    ------
    ValueError
        If n is not an integer ≥ 2.

    Notes
    -----
    The steps are those of the module docstring: generic cubic from end
    positions and accelerations, velocity continuity at the knots
    ``t_2 … t_{n+1}`` (row i at ``t_{i+1}``, times 6), the start and end
    velocities solved for the virtual positions, substitution, and
    ``sympy.linear_eq_to_matrix``.  Results are cached.

    Examples
    --------
    >>> from scara_lab.course.symbolic import derive_system, dt
    >>> s = derive_system(4)
    >>> s.A.shape, s.A[1, 1] == 2 * dt(2) + 2 * dt(3)
    ((4, 4), True)
    """
    n = _check_n(n)
    if rest_to_rest:
        return _at_rest(derive_system(n, False))
    segs = [_segment(k) for k in range(1, n + 2)]          # segment k is segs[k-1]
    vel = [sp.diff(P, TAU) for P in segs]

    # Step 2: velocity continuity at knot i+1 (row i, times 6), and the end velocities.
    continuity = tuple(
        sp.Eq(sp.expand(6 * (vel[i - 1].subs(TAU, dt(i)) - vel[i].subs(TAU, 0))), 0)
        for i in range(1, n + 1)
    )
    end_conditions = (
        sp.Eq(vel[0].subs(TAU, 0), qd(1)),
        sp.Eq(vel[n].subs(TAU, dt(n + 1)), qd(n + 2)),
    )
    # Step 3: the virtual positions from the end velocities.
    (sol,) = sp.solve(end_conditions, [q(2), q(n + 1)], dict=True)
    virtual = {2: sp.expand(sol[q(2)]), n + 1: sp.expand(sol[q(n + 1)])}

    # Step 4: substitute them and read off A and b (row i: A[i,:] x - b[i] = 0).
    unknowns = tuple(qdd(k) for k in range(2, n + 2))
    rows = [sp.expand(eq.lhs.subs(sol)) for eq in continuity]
    A, b = sp.linear_eq_to_matrix(rows, unknowns)
    A = sp.ImmutableMatrix(n, n, lambda i, j: sp.expand(A[i, j]))
    b = sp.ImmutableMatrix(n, 1, lambda i, j: tidy(b[i, 0]))

    # Eqs. (3)-(4): each segment in absolute time, and its α, β, γ, δ.
    form4 = _form4_coefficients()
    segments = []
    for k, P in enumerate(segs, start=1):
        P_t = P.subs(TAU, T - t_knot(k))
        generic = {q("k"): q(k), q("k+1"): q(k + 1), qdd("k"): qdd(k),
                   qdd("k+1"): qdd(k + 1), dt("k"): dt(k)}
        coeffs = {name: c.subs(generic, simultaneous=True) for name, c in form4.items()}
        segments.append(SegmentPolynomial(
            k, P_t, sp.diff(P_t, T), sp.diff(P_t, T, 2), **coeffs))

    return DerivedSystem(n=n, rest_to_rest=False, unknowns=unknowns, A=A, b=b,
                         virtual=virtual, continuity=continuity,
                         end_conditions=end_conditions, segments=tuple(segments))


def _at_rest(s: DerivedSystem) -> DerivedSystem:
    """The general system with zero end velocities and accelerations substituted."""
    rest = _rest_substitution(s.n)

    def sub(e: sp.Expr) -> sp.Expr:
        return e.subs(rest)

    return DerivedSystem(
        n=s.n,
        rest_to_rest=True,
        unknowns=s.unknowns,
        A=s.A,
        b=sp.ImmutableMatrix(s.n, 1, lambda i, j: tidy(sub(s.b[i, 0]))),
        virtual={k: sub(v) for k, v in s.virtual.items()},
        continuity=tuple(sp.Eq(sub(eq.lhs), 0) for eq in s.continuity),
        end_conditions=tuple(sp.Eq(eq.lhs, sub(eq.rhs)) for eq in s.end_conditions),
        segments=tuple(SegmentPolynomial(
            g.k, sub(g.position), sub(g.velocity), sub(g.acceleration),
            sub(g.alpha), sub(g.beta), sub(g.gamma), sub(g.delta)) for g in s.segments),
    )


def dominance_margins(n: int, along: Literal["columns", "rows"] = "columns"
                      ) -> tuple[tuple[sp.Expr, ...], ...]:
    r"""How far each diagonal entry of the derived A exceeds the rest of its column (or row).

    For column ``j`` the margins are ``a_jj - Σ_{i≠j} s_i a_ij`` for every choice
    of signs ``s_i = ±1`` of the off-diagonal entries of the column: their
    minimum is ``a_jj - Σ_{i≠j} |a_ij|``, which sympy cannot write without
    knowing the entries' signs (``a_21 = Δt_2 - Δt_1²/Δt_2`` has either).  The
    column is strictly dominant exactly when every margin is positive.

    Parameters
    ----------
    n : int
        Number of path points, n ≥ 2.
    along : {"columns", "rows"}
        Compare each diagonal entry with its column or with its row.

    Returns
    -------
    tuple of tuple of sympy.Expr
        One tuple of margins per column (row), 1 … n.

    Notes
    -----
    Along the columns every margin is a sum of positive terms for every
    n (``is_positive`` is True): A is strictly diagonally dominant by columns
    for any virtual times strictly inside their intervals, so ``Aᵀ`` is
    strictly dominant by rows and A is invertible.  Along the rows it is not:
    row 2's margin ``2Δt_2 + 2Δt_3 - |Δt_2 - Δt_1²/Δt_2| - Δt_3`` is negative
    when ``Δt_1² > 3Δt_2² + Δt_2Δt_3`` (the virtual point close to ``t_3``).

    Examples
    --------
    >>> from scara_lab.course.symbolic import dominance_margins
    >>> all(m.is_positive for column in dominance_margins(5) for m in column)
    True
    """
    n = _check_n(n)
    as_choice("along", along, ("columns", "rows"))
    A = derive_system(n).A
    if along == "rows":
        A = A.T
    out = []
    for j in range(n):
        others = [A[i, j] for i in range(n) if i != j and A[i, j] != 0]
        margins = []
        for signs in itertools.product((1, -1), repeat=len(others)):
            margins.append(sp.expand(A[j, j] - sum(s * a for s, a in zip(signs, others))))
        out.append(tuple(margins))
    return tuple(out)


# ----------------------------------------------------------------------------- counting
@dataclass(frozen=True)
class ConditionCount:
    """The conditions section 2 lists for n path points, counted and ranked.

    Attributes
    ----------
    n, virtual_points : int
        Path points, and extra knots of free position (0 or 2).
    ends : bool
        Whether the start and end velocity and acceleration are imposed.
    unknowns : int
        Four coefficients per segment.
    equations : dict
        ``{"positions": …, "continuity": …, "ends": …}``: each segment meets
        its path points (a virtual knot only joins its two segments), velocity
        and acceleration are continuous at every interior knot, and the four
        end conditions.
    rank, augmented_rank : int
        Exact ranks of the coefficient matrix and of the matrix with the
        right-hand side, for sample data (rational, generic).
    """

    n: int
    virtual_points: int
    ends: bool
    unknowns: int
    equations: dict[str, int]
    rank: int
    augmented_rank: int

    @property
    def total(self) -> int:
        """The number of equations."""
        return sum(self.equations.values())

    @property
    def solutions(self) -> str:
        """``"none"`` (for general data), ``"one"`` or ``"infinitely many"``."""
        if self.augmented_rank > self.rank:
            return "none"
        return "one" if self.rank == self.unknowns else "infinitely many"


@lru_cache(maxsize=None)
def count_conditions(n: int, virtual_points: int = 0, ends: bool = True) -> ConditionCount:
    r"""Count the paper's conditions on cubics through n points, and solve for their rank.

    Section 2: "são estabelecidas as condições de continuidade de posição,
    velocidade e aceleração entre segmentos vizinhos [...] e condições
    iniciais de posição (q_i e q_f), velocidade e aceleração", which "vão
    resultar num sistema acoplado com infinitas soluções" (a coupled system
    with infinitely many solutions).  This writes those conditions out as
    equations in the coefficients of every segment, counts them and computes
    the ranks exactly (sympy, rational sample data).

    Parameters
    ----------
    n : int
        Number of path points, n ≥ 2.
    virtual_points : {0, 2}
        Two knots of free position in the first and last intervals (the
        virtual points), or none.
    ends : bool
        Impose the start and end velocity and acceleration (the paper's
        initial conditions); without them only interpolation and continuity.

    Returns
    -------
    ConditionCount

    Notes
    -----
    Without virtual points, n points and n - 1 cubics: 4n - 4 coefficients
    against ``2(n - 1) + 2(n - 2) + 4 = 4n - 2`` conditions, of full column
    rank: over-determined, no solution for general data, not infinitely many
    (those belong to the conditions without the four end values: 4n - 6
    equations, two free).  Two virtual points add two segments (8
    coefficients) and 6 conditions (continuity of position, velocity and
    acceleration at each): the paper's 4n + 4 equations for 4n + 4 unknowns,
    with one solution.

    Examples
    --------
    >>> from scara_lab.course.symbolic import count_conditions
    >>> c = count_conditions(5)
    >>> c.total, c.unknowns, c.solutions
    (18, 16, 'none')
    >>> count_conditions(5, virtual_points=2).solutions
    'one'
    """
    n = _check_n(n)
    v = as_int("virtual_points", virtual_points, minimum=0, maximum=2, what="0 or 2")
    if v == 1:
        raise ValueError("`virtual_points` must be 0 or 2 (one in the first and one in the last "
                         "interval), got 1")
    m = n + v                                        # knots
    virtual = {2, m - 1} if v else set()
    coef = [sp.symbols(f"c_{k}_0:4") for k in range(1, m)]       # segment k, local time

    def at(k: int, tau: sp.Expr, order: int) -> sp.Expr:
        P = sum(c * TAU**i for i, c in enumerate(coef[k - 1]))
        return sp.diff(P, TAU, order).subs(TAU, tau)

    positions, continuity, end = [], [], []
    for k in range(1, m):                            # segment k joins knots k and k+1
        if k not in virtual:
            positions.append(at(k, 0, 0) - q(k))
        if k + 1 not in virtual:
            positions.append(at(k, dt(k), 0) - q(k + 1))
    for j in sorted(virtual):                        # a virtual knot: its two segments meet
        positions.append(at(j - 1, dt(j - 1), 0) - at(j, 0, 0))
    for j in range(2, m):                            # interior knots
        for order in (1, 2):
            continuity.append(at(j - 1, dt(j - 1), order) - at(j, 0, order))
    if ends:
        end = [at(1, 0, 1) - qd(1), at(1, 0, 2) - qdd(1),
               at(m - 1, dt(m - 1), 1) - qd(m), at(m - 1, dt(m - 1), 2) - qdd(m)]
    unknowns = [c for cs in coef for c in cs]
    A, b = sp.linear_eq_to_matrix(positions + continuity + end, unknowns)
    # Generic rational sample data: unequal intervals, positions and end values.
    sample = {dt(k): sp.Rational(k + 2, k + 1) for k in range(1, m)}
    sample.update({q(k): sp.Integer(k * k - 3 * k) for k in range(1, m + 1)})
    sample.update({qd(1): 1, qdd(1): -2, qd(m): 3, qdd(m): 5})
    A_s, b_s = A.subs(sample), b.subs(sample)
    return ConditionCount(
        n=n, virtual_points=v, ends=bool(ends), unknowns=len(unknowns),
        equations={"positions": len(positions), "continuity": len(continuity), "ends": len(end)},
        rank=A_s.rank(), augmented_rank=A_s.row_join(b_s).rank())


# ----------------------------------------------------------------------------- the paper
@dataclass(frozen=True)
class PrintedFormula:
    """One formula of section 2 as printed, applied to one entry.

    Attributes
    ----------
    formula : str
        The printed formula's name, e.g. ``"a_{k,k-1}"`` or ``"b_{n-1}"`` (LaTeX).
    entry : str
        Where it lands for this n: ``"A[i,j]"``, ``"b[i]"``, ``"q[i]"`` or
        ``"eq(2)"`` … ``"eq(4)"`` (1-based, after re-indexing).
    expr : sympy.Expr
        The printed expression.
    """

    formula: str
    entry: str
    expr: sp.Expr


def _printed_eqs() -> list[PrintedFormula]:
    """Eqs. (2)-(4) for the generic segment k, as printed."""
    tk, tk1, h = t_knot("k"), t_knot("k+1"), dt("k")
    Mk, Mk1 = qdd("k"), qdd("k+1")
    # (2): printed with (t - t_{k+1}) in the second term.
    eq2 = Mk / h * (tk1 - T) + Mk1 / h * (T - tk1)
    # α_k = P̈_k(t_k)/6Δt_k etc., with P_k(t_k) = q_k, P_k(t_{k+1}) = q_{k+1}.
    alpha, beta = Mk / (6 * h), Mk1 / (6 * h)
    gamma = q("k") / h - Mk * h / 6
    delta = q("k+1") / h - Mk1 * h / 6
    eq3 = -3 * alpha * (tk1 - T) ** 2 + 3 * beta * (T - tk) ** 2 - gamma + delta
    eq4 = alpha * (tk1 - T) ** 3 + beta * (T - tk) ** 3 + gamma * (tk1 - T) + delta * (T - tk)
    return [PrintedFormula(r"\ddot P_k(t)\ (2)", "eq(2)", eq2),
            PrintedFormula(r"\dot P_k(t)\ (3)", "eq(3)", eq3),
            PrintedFormula(r"P_k(t)\ (4)", "eq(4)", eq4)]


@lru_cache(maxsize=None)
def printed_system(n: int, rest_to_rest: bool = False,
                   superdiagonal: Superdiagonal = "literal") -> tuple[PrintedFormula, ...]:
    r"""The formulas of section 2 exactly as printed, applied to n path points.

    Parameters
    ----------
    n : int
        Number of path points, n ≥ 2.
    rest_to_rest : bool
        Set ``q̇_1 = q̈_1 = q̇_{n+2} = q̈_{n+2} = 0``.
    superdiagonal : {"literal", "intended"}
        How to read the printed ``a_{k-1,k} = Δt_{k+1}, k = 1 … n-2``: as it
        stands (landing on ``A[k-1,k]``, including ``A[0,1]`` outside the
        matrix) or as ``a_{k,k+1} = Δt_{k+1}``.

    Returns
    -------
    tuple of PrintedFormula
        Every printed formula for every index in its printed range, in the
        paper's order; an entry may be claimed by two formulas when n < 4.

    Notes
    -----
    Transcribed from section 2::

        a_11 = 2(Δt_2 + Δt_1) + Δt_1²/Δt_2 + Δt_1
        a_kk = 2(Δt_{k+1} + Δt_k),                      k = 2 … n-1
        a_nn = 2(Δt_{n+1} + Δt_n) + Δt_{n+1}²/Δt_n + Δt_{n+1}
        a_21 = Δt_2 - Δt_1²/Δt_2,   a_{k,k-1} = Δt_k,   k = 3 … n
        a_{k-1,k} = Δt_{k+1},  k = 1 … n-2,   a_{n-1,n} = Δt_n - Δt_{n+1}²/Δt_n
        b_1     = 6[(q_3 - q_1 - q̇_1Δt_1 - q̈_1Δt_1²/3)/Δt_2 - q_1 - q̈_1Δt_1/2]
        b_2     = 6[(q_4 - q_3)/Δt_3 - (q_3 - q_1 - q̇_1Δt_1 - q̈_1Δt_1²/3)/Δt_2]
        b_k     = 6[(q_{k+2} - q_{k+1})/Δt_{k+1} - (q_{k+1} - q_k)/Δt_k],   k = 3 … n-2
        b_{n-1} = 6[(q_{n+2} - q_n - q̇_{n+2}Δt_{n+1} - q̈_{n+2}Δt_{n+1}²/3)/Δt_n
                    - (q_n - q_{n-1})/Δt_{n-1}]
        b_n     = 6[q_{n+2} - q̈_{n+2}Δt_{n+1}/2
                    - (q_{n+2} - q_n - q̇_{n+2}Δt_{n+1} - q̈_{n+2}Δt_{n+1}²/3)/Δt_n]
        q_2     = q_1 + P̈_1(t_2) Δt_1²/6,   q_{n+1} = q_{n+2} + P̈_n(t_{n+1}) Δt_{n+1}²/6

    and eqs. (2)–(4) for a generic segment k.
    """
    n = _check_n(n)
    as_choice("superdiagonal", superdiagonal, ("literal", "intended"))
    D, Q, V, M = dt, q, qd, qdd
    N = n
    out: list[PrintedFormula] = []

    def add(formula: str, entry: str, expr: sp.Expr) -> None:
        out.append(PrintedFormula(formula, entry, expr))

    # Main diagonal.
    add("a_{11}", "A[1,1]", 2 * (D(2) + D(1)) + D(1) ** 2 / D(2) + D(1))
    for k in range(2, N):
        add("a_{kk}", f"A[{k},{k}]", 2 * (D(k + 1) + D(k)))
    add("a_{nn}", f"A[{N},{N}]", 2 * (D(N + 1) + D(N)) + D(N + 1) ** 2 / D(N) + D(N + 1))
    # Lower diagonal.
    add("a_{21}", "A[2,1]", D(2) - D(1) ** 2 / D(2))
    for k in range(3, N + 1):
        add("a_{k,k-1}", f"A[{k},{k - 1}]", D(k))
    # Upper diagonal: printed a_{k-1,k} = Δt_{k+1}, k = 1..n-2.
    for k in range(1, N - 1):
        if superdiagonal == "literal":
            add("a_{k-1,k}", f"A[{k - 1},{k}]", D(k + 1))
        else:
            add("a_{k,k+1}", f"A[{k},{k + 1}]", D(k + 1))
    add("a_{n-1,n}", f"A[{N - 1},{N}]", D(N) - D(N + 1) ** 2 / D(N))
    # b.
    head = (Q(3) - Q(1) - V(1) * D(1) - M(1) * D(1) ** 2 / 3) / D(2)
    tail = (Q(N + 2) - Q(N) - V(N + 2) * D(N + 1) - M(N + 2) * D(N + 1) ** 2 / 3) / D(N)
    add("b_1", "b[1]", 6 * (head - Q(1) - M(1) * D(1) / 2))
    add("b_2", "b[2]", 6 * ((Q(4) - Q(3)) / D(3) - head))
    for k in range(3, N - 1):
        add("b_k", f"b[{k}]", 6 * ((Q(k + 2) - Q(k + 1)) / D(k + 1) - (Q(k + 1) - Q(k)) / D(k)))
    add("b_{n-1}", f"b[{N - 1}]", 6 * (tail - (Q(N) - Q(N - 1)) / D(N - 1)))
    add("b_n", f"b[{N}]", 6 * (Q(N + 2) - M(N + 2) * D(N + 1) / 2 - tail))
    # Virtual positions, P̈_1(t_2) = q̈_2 and P̈_n(t_{n+1}) = q̈_{n+1}.
    add("q_2", "q[2]", Q(1) + M(2) * D(1) ** 2 / 6)
    add("q_{n+1}", f"q[{N + 1}]", Q(N + 2) + M(N + 1) * D(N + 1) ** 2 / 6)
    out.extend(_printed_eqs())

    if rest_to_rest:
        rest = _rest_substitution(n)
        out = [PrintedFormula(f.formula, f.entry, f.expr.subs(rest)) for f in out]
    return tuple(out)


# ----------------------------------------------------------------------------- comparison
@dataclass(frozen=True)
class ComparisonRow:
    """One row of the errata table.

    Attributes
    ----------
    entry : str
        ``"A[i,j]"``, ``"b[i]"``, ``"q[i]"`` (1-based, after re-indexing) or
        ``"eq(2)"``, ``"eq(3)"``, ``"eq(4)"``.
    printed : sympy.Expr or None
        The printed formula for this entry; None when no printed formula
        lands on it (the literal super-diagonal leaves ``A[n-2,n-1]`` out).
    derived : sympy.Expr
        What :func:`derive_system` gives.
    agrees : bool
        ``simplify(printed - derived) == 0`` (False when nothing is printed).
    formula : str
        The printed formula's name (LaTeX), ``""`` when none.
    difference : sympy.Expr or None
        ``printed - derived``, simplified; None when nothing is printed.
    note : str
        Why a row disagrees when it is not visible from the difference alone.
    """

    entry: str
    printed: sp.Expr | None
    derived: sp.Expr
    agrees: bool
    formula: str = ""
    difference: sp.Expr | None = None
    note: str = ""


def _is_zero(expr: sp.Expr) -> bool:
    """``simplify(expr) == 0``, decided exactly.

    Every expression here is a rational function of its symbols, for which
    ``cancel`` (numerator and denominator as coprime polynomials) returns 0
    exactly when the function is zero; ``simplify`` would give the same
    answer, slower.  The tests check the two agree.
    """
    return sp.cancel(sp.together(expr)) == 0


@lru_cache(maxsize=None)
def _derived_eqs() -> dict[str, sp.Expr]:
    """Eqs. (2)-(4) from the derived generic cubic, written in the paper's bases.

    Eq. (2) in the basis ``(t_{k+1} - t), (t - t_k)`` of linear functions and
    eq. (4) in ``(t_{k+1}-t)³, (t-t_k)³, (t_{k+1}-t), (t-t_k)`` with the
    derived coefficients; eq. (3) is the time derivative of eq. (4).
    """
    h, tk, tk1 = dt("k"), t_knot("k"), t_knot("k+1")
    u, w = sp.symbols("u w")
    acc = sp.diff(segment_cubic(), TAU, 2)
    eqs = sp.Poly(sp.expand(u * (h - TAU) + w * TAU - acc), TAU).all_coeffs()
    (sol,) = sp.solve(eqs, [u, w], dict=True)
    eq2 = sp.factor(sol[u]) * (tk1 - T) + sp.factor(sol[w]) * (T - tk)
    c = _form4_coefficients()
    eq4 = (c["alpha"] * (tk1 - T) ** 3 + c["beta"] * (T - tk) ** 3
           + c["gamma"] * (tk1 - T) + c["delta"] * (T - tk))
    return {"eq(2)": eq2, "eq(3)": sp.diff(eq4, T), "eq(4)": eq4}


@lru_cache(maxsize=None)
def _eq_rows() -> tuple[ComparisonRow, ...]:
    """The rows of eqs. (2)-(4): the same for every n (a generic segment)."""
    derived = _derived_eqs()
    same_t = {dt("k"): t_knot("k+1") - t_knot("k")}   # compare in t, Δt_k = t_{k+1} - t_k
    rows = []
    for f in _printed_eqs():
        d = derived[f.entry]
        diff = (f.expr - d).subs(same_t)
        ok = _is_zero(diff)
        rows.append(ComparisonRow(f.entry, f.expr, d, ok, f.formula,
                                  sp.S.Zero if ok else sp.factor(diff)))
    return tuple(rows)


@lru_cache(maxsize=None)
def _count_rows(n: int) -> tuple[ComparisonRow, ...]:
    """The text's claims about the size of the system, against :func:`count_conditions`."""
    plain, virtual = count_conditions(n), count_conditions(n, virtual_points=2)
    number = {"none": sp.S.Zero, "one": sp.S.One, "infinitely many": sp.oo}
    solutions = number[plain.solutions]
    return (
        # "um sistema acoplado com infinitas soluções": the number of solutions printed is ∞.
        ComparisonRow(
            "solutions", sp.oo, solutions, solutions == sp.oo,
            r"\text{infinitas soluções}", None,
            f"over-determined: {plain.total} = 4n − 2 conditions, {plain.unknowns} = 4n − 4 "
            f"unknowns"),
        # "4n + 4 equações para 4n + 4 incógnitas", with the virtual points.
        ComparisonRow(
            "count", sp.Tuple(4 * n + 4, 4 * n + 4), sp.Tuple(virtual.total, virtual.unknowns),
            (virtual.total, virtual.unknowns) == (4 * n + 4, 4 * n + 4)
            and virtual.solutions == "one",
            r"(4n + 4,\ 4n + 4)", sp.S.Zero),
    )


@lru_cache(maxsize=None)
def _compare(n: int, rest_to_rest: bool, superdiagonal: Superdiagonal) -> tuple[ComparisonRow, ...]:
    s = derive_system(n, rest_to_rest)
    printed = printed_system(n, rest_to_rest, superdiagonal)
    by_entry: dict[str, list[PrintedFormula]] = {}
    for f in printed:
        by_entry.setdefault(f.entry, []).append(f)

    derived: list[tuple[str, sp.Expr]] = []
    for i in range(1, n + 1):
        for j in range(max(1, i - 1), min(n, i + 1) + 1):
            derived.append((f"A[{i},{j}]", s.A[i - 1, j - 1]))
    derived += [(f"b[{i}]", s.b[i - 1, 0]) for i in range(1, n + 1)]
    derived += [("q[2]", s.virtual[2]), (f"q[{n + 1}]", s.virtual[n + 1])]

    virtual_symbols = {q(2), q(n + 1)}
    rows = []
    for entry, d in derived:
        formulas = by_entry.get(entry, [])
        if not formulas:
            rows.append(ComparisonRow(
                entry, None, d, False,
                note="no printed formula gives this entry: read literally, a_{k-1,k} "
                     "(k = 1…n-2) stops at a_{n-3,n-2}"))
            continue
        for f in formulas:
            diff = f.expr - d
            ok = _is_zero(diff)
            notes = []
            refs = sorted(virtual_symbols & f.expr.free_symbols, key=lambda x: x.name)
            if refs and not entry.startswith("q"):
                names = ", ".join(str(r) for r in refs)
                notes.append(f"for n = {n} the printed formula uses the virtual position "
                             f"{names}, which is an unknown")
            if entry.startswith("A[") and f.formula == "a_{k-1,k}" and not ok:
                notes.append("printed as a_{k-1,k} = Δt_{k+1}; read as a_{k,k+1} = Δt_{k+1} it agrees")
            rows.append(ComparisonRow(
                entry, f.expr, d, ok, f.formula,
                sp.S.Zero if ok else sp.factor(diff), "; ".join(notes)))
    return tuple(rows) + _eq_rows() + _count_rows(n)


def compare_with_paper(n: int, rest_to_rest: bool = False,
                       superdiagonal: Superdiagonal = "literal") -> list[ComparisonRow]:
    r"""The errata table: each printed formula of section 2 against the derivation.

    Parameters
    ----------
    n : int
        Number of path points, n ≥ 2.
    rest_to_rest : bool
        Compare for rest-to-rest motion (zero end velocities and accelerations).
    superdiagonal : {"literal", "intended"}
        How to read the printed super-diagonal (see :func:`printed_system`).

    Returns
    -------
    list of ComparisonRow
        Every entry of the tridiagonal band of A (row by row), b[1] … b[n],
        q[2], q[n+1], then eq(2), eq(3), eq(4) for a generic segment, then
        the text's two claims about the size of the system (see
        :func:`count_conditions`): ``"solutions"``, its "infinitas soluções"
        for the conditions on plain cubics (printed ∞, derived 0: 4n - 2
        conditions for 4n - 4 unknowns), and ``"count"``, its 4n + 4
        equations for 4n + 4 unknowns with the virtual points.  For
        n ≥ 4 each entry appears once; for n = 2, 3 an entry claimed by two
        printed formulas appears once per formula.

    Examples
    --------
    >>> from scara_lab.course.symbolic import compare_with_paper
    >>> sorted({r.entry for r in compare_with_paper(5) if not r.agrees})
    ['A[1,2]', 'A[2,3]', 'A[3,4]', 'b[1]', 'b[4]', 'b[5]', 'eq(2)', 'q[2]', 'q[6]', 'solutions']
    """
    return list(_compare(_check_n(n), bool(rest_to_rest), superdiagonal))


# ----------------------------------------------------------------------------- numbers
@dataclass(frozen=True)
class NumericSystem:
    """The derived system evaluated for numbers.

    Attributes
    ----------
    knots : ndarray, shape (n+2,)
        ``t_1, t_a, t_2, …, t_{n-1}, t_b, t_n``.
    A : ndarray, shape (n, n)
    b : ndarray, shape (n,) or (n, joints)
    x : ndarray, shape (n,) or (n, joints)
        The accelerations at knots 2 … n+1 (dense solve of ``A x = b``).
    virtual_positions : ndarray, shape (2,) or (2, joints)
        ``q_2`` and ``q_{n+1}`` from the derived expressions.
    """

    knots: np.ndarray
    A: np.ndarray
    b: np.ndarray
    x: np.ndarray
    virtual_positions: np.ndarray


def _printed_matrices(n: int) -> tuple[sp.Matrix, sp.Matrix, list[sp.Expr]]:
    """A, b and the virtual positions assembled from the printed formulas (n ≥ 4).

    The super-diagonal is taken in its intended reading (read literally it
    leaves an entry of A unprinted).
    """
    A, b, virtual = sp.zeros(n, n), sp.zeros(n, 1), []
    for f in printed_system(n, False, "intended"):
        kind, _, idx = f.entry.partition("[")
        if kind == "A":
            i, j = (int(v) for v in idx.rstrip("]").split(","))
            A[i - 1, j - 1] = f.expr
        elif kind == "b":
            b[int(idx.rstrip("]")) - 1] = f.expr
        elif kind == "q":
            virtual.append(f.expr)
    return A, b, virtual


@lru_cache(maxsize=None)
def _lambdified(n: int, source: str) -> tuple[Callable, Callable, Callable]:
    s = derive_system(n)
    knowns = s.knowns
    if source == "derived":
        A, b, virtual = s.A, s.b, [s.virtual[2], s.virtual[n + 1]]
    else:
        A, b, virtual = _printed_matrices(n)
    f_A = sp.lambdify([knowns[: n + 1]], A, "numpy")
    f_b = sp.lambdify([knowns], list(b), "numpy")
    f_v = sp.lambdify([knowns, s.unknowns], virtual, "numpy")
    return f_A, f_b, f_v


def numeric_system(t: Any, q_path: Any, v0: Any = 0.0, vf: Any = 0.0, a0: Any = 0.0,
                   af: Any = 0.0, t_virtual: Any = None,
                   source: Literal["derived", "printed"] = "derived") -> NumericSystem:
    r"""Evaluate the derived ``A``, ``b`` and virtual positions for numbers and solve.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the n path points, n ≥ 2.
    q_path : array_like, shape (n,) or (n, joints)
        Positions at the path points.
    v0, vf, a0, af : float or array_like, shape (joints,)
        End velocities and accelerations.
    t_virtual : (t_a, t_b), optional
        Virtual times, inside the first and last intervals (and ``t_a < t_b``
        for n = 2).  Default: :func:`scara_lab.default_virtual_times`.
    source : {"derived", "printed"}
        ``"derived"``: the system of :func:`derive_system`.  ``"printed"``:
        the paper's formulas as printed (super-diagonal in its intended
        reading), to see what the errata do to the numbers; n ≥ 4 only,
        since for n = 2, 3 the printed b rows use the unknown virtual positions.

    Returns
    -------
    NumericSystem

    Raises
    ------
    ValueError
        Bad times, positions, end conditions, virtual times or ``source``.

    Notes
    -----
    The symbolic A and b are turned into numpy functions with
    ``sympy.lambdify`` (cached per n) and the system is solved densely with
    :func:`numpy.linalg.solve`; this is meant for checking, not for speed.

    Examples
    --------
    >>> from scara_lab.course.symbolic import numeric_system
    >>> s = numeric_system([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])
    >>> s.A.shape, s.knots.tolist()
    ((3, 3), [0.0, 0.5, 1.0, 1.5, 2.0])
    """
    from ..trajectories.virtual_points import _check_virtual_times, default_virtual_times

    as_choice("source", source, ("derived", "printed"))
    t = as_times("t", t)
    qp = as_path_values("q_path", q_path, t.size)
    n = t.size
    if source == "printed" and n < 4:
        raise ValueError(
            f"`source='printed'` needs at least 4 path points (got {n}): for n = 2, 3 the "
            "printed rows of b use the unknown virtual positions"
        )
    joints = qp.shape[1:]
    ends = [as_per_joint(name, v, joints) for name, v in
            (("v0", v0), ("a0", a0), ("vf", vf), ("af", af))]
    tv = default_virtual_times(t) if t_virtual is None else _check_virtual_times(t, t_virtual)
    knots = np.concatenate([t[:1], tv[:1], t[1:-1], tv[1:], t[-1:]])
    h = np.diff(knots)
    f_A, f_b, f_v = _lambdified(n, source)
    A = np.asarray(f_A(tuple(h)), dtype=float)
    # Knowns in DerivedSystem.knowns order: Δt_1..Δt_{n+1}, the n path positions
    # (q_1, q_3 … q_n, q_{n+2}), then q̇_1, q̈_1, q̇_{n+2}, q̈_{n+2}.
    data = tuple(h) + tuple(qp) + tuple(ends)
    b = np.stack(np.broadcast_arrays(*[np.asarray(v, dtype=float) + np.zeros(joints)
                                        for v in f_b(data)]))
    x = np.linalg.solve(A, b)
    virtual = np.stack(np.broadcast_arrays(*[np.asarray(v, dtype=float) + np.zeros(joints)
                                              for v in f_v(data, tuple(x))]))
    return NumericSystem(knots, A, b, x, virtual)


# ----------------------------------------------------------------------------- display
def latex(expr: sp.Expr | None) -> str:
    r"""LaTeX for an expression of this module, with ``Δt_k`` shown as ``\Delta t_{k}``."""
    if expr is None:
        return r"\text{—}"
    names = {}
    for s in expr.free_symbols:
        if s.name.startswith("Δt_"):
            names[s] = r"\Delta t_{%s}" % s.name[3:]
        elif s.name == "τ":
            names[s] = r"\tau"
    return sp.latex(expr, symbol_names=names)


#: Width of a formula line in the errata table, in characters as they appear (a subscript
#: counts for less, a fraction for its wider part): three formula columns of that width fit
#: JupyterLab's output area on a 1366x768 screen with the file browser open (about 930 px).
TABLE_LINE_WIDTH = 26


def _latex_width(tex: str) -> float:
    """Rough width of rendered LaTeX, in characters of the body font."""
    width, i = 0.0, 0
    while i < len(tex):
        c = tex[i]
        if tex.startswith(r"\frac", i):
            num, j = _braced(tex, i + 5)
            den, j = _braced(tex, j)
            width += max(_latex_width(num), _latex_width(den)) + 0.5
            i = j
        elif c in "_^":
            arg, i = _braced(tex, i + 1) if tex[i + 1:i + 2] == "{" else (tex[i + 1], i + 2)
            width += 0.7 * _latex_width(arg)
        elif c == "\\":
            name = re.match(r"\\([A-Za-z]+|.)", tex[i:]).group(1)
            i += 1 + len(name)
            if name in ("left", "right"):
                continue
            if name in ("dot", "ddot"):
                continue                      # the accent sits on the next symbol
            if name == "text":
                arg, i = _braced(tex, i)
                width += len(arg)
                continue
            width += 1.0 if len(name) > 1 or name.isalpha() else 0.3
        elif c in "{} ":
            i += 1
        else:
            width += 1.6 if c in "+-=" else 1.0
            i += 1
    return width


def _braced(tex: str, i: int) -> tuple[str, int]:
    """The ``{...}`` group starting at ``tex[i]`` and the index after it."""
    if tex[i:i + 1] != "{":
        return tex[i:i + 1], i + 1
    depth = 0
    for j in range(i, len(tex)):
        depth += {"{": 1, "}": -1}.get(tex[j], 0)
        if depth == 0:
            return tex[i + 1:j], j + 1
    raise ValueError(f"unbalanced braces in {tex!r}")


def signed_terms(expr: sp.Expr) -> list[tuple[int, sp.Expr]]:
    """The terms of a sum as :func:`latex` prints them: ``(sign, term)`` with ``sum(sign * term) == expr``.

    The first term keeps its own sign (``sign`` 1); a later one that prints with a
    minus is given as ``(-1, -term)``.
    """
    out = []
    for k, term in enumerate(sp.Add.make_args(expr) if not isinstance(expr, sp.Add)
                             else expr.as_ordered_terms()):
        if k and term.could_extract_minus_sign():
            out.append((-1, -term))
        else:
            out.append((1, term))
    return out


def split_fraction(term: sp.Expr) -> tuple[sp.Expr, sp.Expr, sp.Expr] | None:
    """``term`` as ``coefficient / denominator × sum``, or None when it is no such fraction.

    So that a fraction with a long numerator can be printed as
    ``c/d (…)`` with the sum broken into lines: ``c / d * s == term``.
    """
    if not isinstance(term, sp.Expr):
        return None  # a tuple of counts, say
    num, den = sp.fraction(term)
    coeff, rest = num.as_coeff_Mul()
    if not isinstance(rest, sp.Add):
        return None
    return coeff, den, rest


def latex_lines(expr: sp.Expr | None, width: float = TABLE_LINE_WIDTH) -> str:
    r"""LaTeX for ``expr`` (as :func:`latex`), broken between its terms into lines of ``width``.

    A sum wider than ``width`` becomes ``\begin{aligned}&t_1 + t_2\\&- t_3 …\end{aligned}``,
    each line starting with its sign, the terms in the order :func:`latex` prints them
    (:func:`signed_terms`).  A term that is still too wide, a fraction whose numerator is
    a sum, is printed as ``\frac{c}{d}\left(…\right)`` with the sum broken in the same
    way (:func:`split_fraction`).  Anything that fits is :func:`latex` itself.
    """
    whole = latex(expr)
    if expr is None or _latex_width(whole) <= width:
        return whole
    terms = signed_terms(expr)
    if len(terms) == 1:
        return _wide_term(terms[0][1], width)
    lines: list[str] = []
    for k, (sign, term) in enumerate(terms):
        tex = _wide_term(term, width)
        tex = tex if k == 0 else ("- " if sign < 0 else "+ ") + tex
        if lines and _latex_width(lines[-1] + " " + tex) <= width:
            lines[-1] += " " + tex
        else:
            lines.append(tex)
    if len(lines) == 1:
        return lines[0]
    # (text style in every line, as the formulas of one line have it inline)
    return r"\begin{aligned}&\textstyle " + r"\\&\textstyle ".join(lines) + r"\end{aligned}"


def _wide_term(term: sp.Expr, width: float) -> str:
    """One term of a sum: as it prints, or split as ``c/d (sum)`` when too wide."""
    tex = latex(term)
    parts = None if _latex_width(tex) <= width else split_fraction(term)
    if parts is None:
        return tex
    coeff, den, rest = parts
    head = latex(coeff) if den == 1 else rf"\frac{{{latex(coeff)}}}{{{latex(den)}}}"
    inner = latex_lines(rest, max(width - _latex_width(head) - 2, 12))
    return rf"{head}\left({inner}\right)"


_NOTE_SYMBOL = re.compile(r"(Δt|[aqb])_(\{[^{}]*\}|\d+)")


def _note_markdown(note: str) -> str:
    """A row's note for the Markdown table: its symbols (``a_{k-1,k}``, ``Δt_{k+1}``, ``q_2``) as math."""
    def math(m: re.Match) -> str:
        name = r"\Delta t" if m.group(1) == "Δt" else m.group(1)
        return f"${name}_{m.group(2)}$"
    return _NOTE_SYMBOL.sub(math, note)


def markdown_table(rows: list[ComparisonRow], show_difference: bool = True) -> str:
    r"""The errata table as Markdown with inline LaTeX (for ``IPython.display.Markdown``).

    Columns: entry (with the printed formula's name), agrees? (✓ or ✗), printed,
    derived and, if ``show_difference``, printed − derived.  Formulas wider than
    :data:`TABLE_LINE_WIDTH` are broken between their terms (:func:`latex_lines`), so
    that the table fits a laptop's notebook.
    """
    head = ["entry", "agrees?", "printed", "derived"]
    if show_difference:
        head.append("printed − derived")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        derived = tidy(r.derived) if r.entry.startswith("b") else r.derived
        entry = f"`{r.entry}`" + (f" ${r.formula}$" if r.formula else "")
        cells = [entry, "✓" if r.agrees else "✗",
                 f"${latex_lines(r.printed)}$", f"${latex_lines(derived)}$"]
        if show_difference:
            cells.append("" if r.agrees else
                         (f"${latex_lines(r.difference)}$" if r.difference is not None else "")
                         + (f" ({_note_markdown(r.note)})" if r.note else ""))
        lines.append("| " + " | ".join(c.replace("|", r"\|") for c in cells) + " |")
    return "\n".join(lines)
