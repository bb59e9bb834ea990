"""The symbolic derivation of the virtual-point system and its errata table.

Independent references: the errata expectation and the corrected formulas
are stated here by hand (worked out on paper from section 2), and the
derived system is checked numerically against the library's
virtual_point_spline, which is itself checked against scipy's
make_interp_spline and a dense coefficient solve in test_splines.py.
"""

import re

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import make_interp_spline

from scara_lab import virtual_point_spline
from scara_lab.course.symbolic import (
    ComparisonRow,
    compare_with_paper,
    count_conditions,
    derive_system,
    dominance_margins,
    dt,
    latex,
    markdown_table,
    numeric_system,
    printed_system,
    q,
    qd,
    qdd,
    t_knot,
)
from spline_cases import random_case

NS = range(2, 9)


# ----------------------------------------------------------------- the stated expectation
def expected_disagreements(n, rest_to_rest, superdiagonal="literal"):
    """Entries of the errata table where the paper is wrong, stated by hand.

    * super-diagonal printed as a_{k-1,k} = Δt_{k+1}: read literally every
      A[i,i+1], i = 1..n-2, is wrong or missing (a_{n-1,n} is printed apart);
    * b_1 has q_1 where q̇_1 belongs; b_n has q_{n+2} where q̇_{n+2} belongs:
      wrong even at rest;
    * b_{n-1} and b_n have the wrong sign on q̈_{n+2} Δt_{n+1}²/3: invisible at rest;
    * q_2 and q_{n+1} lack the velocity and acceleration terms: right only at rest;
    * eq. (2) has (t - t_{k+1}) where (t - t_k) belongs;
    * n = 2, 3: every b formula for a row next to a virtual knot uses a
      virtual position as if it were known;
    * the text's "sistema acoplado com infinitas soluções": 4n - 2 conditions for
      4n - 4 unknowns have no solution in general (its 4n + 4 with the virtual
      points is right).
    """
    bad = {"b[1]", f"b[{n}]", "eq(2)", "solutions"}
    if superdiagonal == "literal":
        bad |= {f"A[{i},{i + 1}]" for i in range(1, n - 1)}
    if not rest_to_rest:
        bad |= {f"b[{n - 1}]", "q[2]", f"q[{n + 1}]"}
    if n <= 3:
        bad |= {f"b[{i}]" for i in range(1, n + 1)}
    return bad


def all_entries(n):
    band = [f"A[{i},{j}]" for i in range(1, n + 1) for j in range(i - 1, i + 2) if 1 <= j <= n]
    return band + [f"b[{i}]" for i in range(1, n + 1)] + ["q[2]", f"q[{n + 1}]",
                                                           "eq(2)", "eq(3)", "eq(4)",
                                                           "solutions", "count"]


@pytest.mark.parametrize("rest_to_rest", [False, True])
@pytest.mark.parametrize("n", NS)
def test_errata_table_matches_expectation(n, rest_to_rest):
    rows = compare_with_paper(n, rest_to_rest)
    assert all(isinstance(r, ComparisonRow) for r in rows)
    # Every derived entry appears, in order, none extra.
    assert list(dict.fromkeys(r.entry for r in rows)) == all_entries(n)
    bad = {r.entry for r in rows if not r.agrees}
    good = {r.entry for r in rows if r.agrees}
    assert bad == expected_disagreements(n, rest_to_rest)
    assert not bad & good, "an entry with one agreeing and one disagreeing printed formula"


@pytest.mark.parametrize("rest_to_rest", [False, True])
@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_intended_superdiagonal_agrees(n, rest_to_rest):
    rows = compare_with_paper(n, rest_to_rest, superdiagonal="intended")
    bad = {r.entry for r in rows if not r.agrees}
    assert bad == expected_disagreements(n, rest_to_rest, superdiagonal="intended")
    assert all(r.agrees for r in rows if r.entry.startswith("A["))


def test_entry_names_use_paper_indices():
    entries = {r.entry for r in compare_with_paper(6)}
    assert {"q[2]", "q[7]", "A[6,6]", "A[5,6]", "A[6,5]", "b[6]"} <= entries
    assert not {"A[0,1]", "q[1]", "b[0]", "b[7]"} & entries


@pytest.mark.parametrize("rest_to_rest", [False, True])
def test_agrees_is_the_simplify_criterion(rest_to_rest):
    for r in compare_with_paper(4, rest_to_rest):
        if r.entry in ("solutions", "count"):          # counts, not formulas: see below
            continue
        if r.printed is None:
            assert r.agrees is False and r.difference is None
            continue
        diff = r.printed - r.derived
        if r.entry.startswith("eq"):
            diff = diff.subs(dt("k"), t_knot("k+1") - t_knot("k"))
        assert r.agrees == (sp.simplify(diff) == 0), r.entry
        assert isinstance(r.agrees, bool)


# ----------------------------------------------------------------- the errata in detail
def row(rows, entry, formula=None):
    (r,) = [r for r in rows if r.entry == entry and (formula is None or r.formula == formula)]
    return r


def is_zero(e):
    return sp.simplify(e) == 0


@pytest.mark.parametrize("n", [4, 5, 8])
def test_errata_differences(n):
    rows = compare_with_paper(n)
    h, hn, hl = dt(1), dt(n), dt(n + 1)
    v0, a0, vf, af = qd(1), qdd(1), qd(n + 2), qdd(n + 2)
    # b_1: q_1 printed where q̇_1 belongs.
    assert is_zero(row(rows, "b[1]").difference - 6 * (v0 - q(1)))
    # b_{n-1}: sign of q̈_{n+2} Δt_{n+1}²/3 (times 6/Δt_n).
    assert is_zero(row(rows, f"b[{n - 1}]").difference + 4 * af * hl**2 / hn)
    # b_n: q_{n+2} for q̇_{n+2}, and the same sign error.
    assert is_zero(row(rows, f"b[{n}]").difference - (6 * (q(n + 2) - vf) + 4 * af * hl**2 / hn))
    # Virtual positions: the printed ones lack the end-condition terms.
    assert is_zero(row(rows, "q[2]").difference + h * v0 + h**2 * a0 / 3)
    assert is_zero(row(rows, f"q[{n + 1}]").difference - hl * vf + hl**2 * af / 3)
    # Eq. (2): (t - t_{k+1}) for (t - t_k) costs exactly q̈_{k+1}.
    assert is_zero(row(rows, "eq(2)").difference + qdd("k+1"))
    # Literal super-diagonal: A[i,i+1] printed as Δt_{i+2}; A[n-2,n-1] not printed.
    for i in range(1, n - 2):
        r = row(rows, f"A[{i},{i + 1}]")
        assert r.printed == dt(i + 2) and r.derived == dt(i + 1)
    r = row(rows, f"A[{n - 2},{n - 1}]")
    assert r.printed is None and r.derived == dt(n - 1)


def test_rest_to_rest_leaves_two_b_errata():
    n = 5
    rows = compare_with_paper(n, rest_to_rest=True)
    assert is_zero(row(rows, "b[1]").difference + 6 * q(1))
    assert is_zero(row(rows, "b[5]").difference - 6 * q(7))
    assert row(rows, "b[4]").agrees and row(rows, "q[2]").agrees and row(rows, "q[6]").agrees


def test_equations_3_and_4_agree():
    rows = compare_with_paper(4)
    assert row(rows, "eq(3)").agrees and row(rows, "eq(4)").agrees


# ----------------------------------------------------------------- derived vs hand-written
def corrected(n):
    """The corrected system, written out by hand (for n >= 4)."""
    D, Q = dt, q
    v0, a0, vf, af = qd(1), qdd(1), qd(n + 2), qdd(n + 2)
    A = sp.zeros(n, n)
    for i in range(1, n + 1):
        A[i - 1, i - 1] = 2 * (D(i) + D(i + 1))
        if i > 1:
            A[i - 1, i - 2] = D(i)
        if i < n:
            A[i - 1, i] = D(i + 1)
    A[0, 0] += D(1) + D(1) ** 2 / D(2)
    A[1, 0] -= D(1) ** 2 / D(2)
    A[n - 1, n - 1] += D(n + 1) + D(n + 1) ** 2 / D(n)
    A[n - 2, n - 1] -= D(n + 1) ** 2 / D(n)
    start = Q(1) + D(1) * v0 + D(1) ** 2 * a0 / 3          # q_2 without its q̈_2 term
    end = Q(n + 2) - D(n + 1) * vf + D(n + 1) ** 2 * af / 3
    slope = {k: (Q(k + 1) - Q(k)) / D(k) for k in range(2, n)}
    b = [6 * ((Q(3) - start) / D(2) - v0 - a0 * D(1) / 2),
         6 * (slope[3] - (Q(3) - start) / D(2))]
    b += [6 * (slope[k + 1] - slope[k]) for k in range(3, n - 1)]
    b += [6 * ((end - Q(n)) / D(n) - slope[n - 1]),
          6 * (vf - af * D(n + 1) / 2 - (end - Q(n)) / D(n))]
    return A, sp.Matrix(b), start + D(1) ** 2 * qdd(2) / 6, end + D(n + 1) ** 2 * qdd(n + 1) / 6


@pytest.mark.parametrize("n", [4, 5, 6])
def test_derived_system_equals_hand_derivation(n):
    s = derive_system(n)
    A, b, q2, qn1 = corrected(n)
    assert (s.A - A).applyfunc(sp.simplify) == sp.zeros(n, n)
    assert (s.b - b).applyfunc(sp.simplify) == sp.zeros(n, 1)
    assert is_zero(s.virtual[2] - q2) and is_zero(s.virtual[n + 1] - qn1)
    assert s.unknowns == tuple(qdd(k) for k in range(2, n + 2))
    # Rest to rest is the same system with the end conditions zeroed.
    r = derive_system(n, rest_to_rest=True)
    zero = {qd(1): 0, qdd(1): 0, qd(n + 2): 0, qdd(n + 2): 0}
    assert (r.b - b.subs(zero)).applyfunc(sp.simplify) == sp.zeros(n, 1)
    assert not r.b.free_symbols & set(zero)


def test_small_case_n2():
    s = derive_system(2)
    D = dt
    C2 = q(1) + D(1) * qd(1) + D(1) ** 2 * qdd(1) / 3
    C3 = q(4) - D(3) * qd(4) + D(3) ** 2 * qdd(4) / 3
    A = sp.Matrix([[3 * D(1) + 2 * D(2) + D(1) ** 2 / D(2), D(2) - D(3) ** 2 / D(2)],
                   [D(2) - D(1) ** 2 / D(2), 2 * D(2) + 3 * D(3) + D(3) ** 2 / D(2)]])
    b = sp.Matrix([6 * ((C3 - C2) / D(2) - qd(1) - D(1) * qdd(1) / 2),
                   6 * (qd(4) - D(3) * qdd(4) / 2 - (C3 - C2) / D(2))])
    assert (s.A - A).applyfunc(sp.simplify) == sp.zeros(2, 2)
    assert (s.b - b).applyfunc(sp.simplify) == sp.zeros(2, 1)
    # Both virtual positions are eliminated from b.
    assert not s.b.free_symbols & {q(2), q(3)}
    # The colliding printed rows: two formulas per b entry, all wrong.
    rows = compare_with_paper(2)
    assert {r.formula for r in rows if r.entry == "b[1]"} == {"b_1", "b_{n-1}"}
    assert {r.formula for r in rows if r.entry == "b[2]"} == {"b_2", "b_n"}
    assert all("virtual position" in r.note for r in rows if r.entry.startswith("b"))
    # The A formulas do not collide and are right.
    assert [r.formula for r in rows if r.entry.startswith("A")] == \
        ["a_{11}", "a_{n-1,n}", "a_{21}", "a_{nn}"]


def test_small_case_n3():
    rows = compare_with_paper(3)
    assert {r.formula for r in rows if r.entry == "b[2]"} == {"b_2", "b_{n-1}"}
    # Each colliding formula uses one virtual position as a path point.
    b2 = {r.formula: r for r in rows if r.entry == "b[2]"}
    assert q(4) in b2["b_2"].printed.free_symbols
    assert q(2) in b2["b_{n-1}"].printed.free_symbols
    # The literal super-diagonal gives nothing inside a 3x3 matrix but a_{0,1}.
    literal = [f for f in printed_system(3) if f.formula == "a_{k-1,k}"]
    assert [f.entry for f in literal] == ["A[0,1]"]
    assert row(rows, "A[1,2]").printed is None
    s = derive_system(3)
    assert s.A[1, 0] == sp.expand(dt(2) - dt(1) ** 2 / dt(2))
    assert s.A[1, 2] == sp.expand(dt(3) - dt(4) ** 2 / dt(3))


def test_segment_polynomials_in_form_4():
    s = derive_system(3)
    for g in s.segments:
        k = g.k
        form = (g.alpha * (t_knot(k) + dt(k) - sp.Symbol("t", real=True)) ** 3
                + g.beta * (sp.Symbol("t", real=True) - t_knot(k)) ** 3
                + g.gamma * (t_knot(k) + dt(k) - sp.Symbol("t", real=True))
                + g.delta * (sp.Symbol("t", real=True) - t_knot(k)))
        assert is_zero(form - g.position)
        assert is_zero(g.alpha - qdd(k) / (6 * dt(k)))
        assert is_zero(g.gamma - (q(k) / dt(k) - qdd(k) * dt(k) / 6))


# ----------------------------------------------------------------- numbers vs the library


@pytest.mark.parametrize("joints", [0, 3])
@pytest.mark.parametrize("n", NS)
def test_numeric_system_matches_library(n, joints):
    rng = np.random.default_rng(100 * n + joints)
    for _ in range(3):
        t, qq, (v0, vf, a0, af), tv = random_case(rng, n, joints, start=-0.5)
        ns = numeric_system(t, qq, v0, vf, a0, af, tv)
        traj = virtual_point_spline(t, qq, v0, vf, a0, af, t_virtual=tv)
        np.testing.assert_allclose(ns.knots, traj.x, rtol=0, atol=0)
        acc = traj(traj.x[1:-1], 2)
        scale = max(1.0, np.abs(acc).max())
        np.testing.assert_allclose(ns.x, acc, rtol=1e-9, atol=1e-9 * scale)
        np.testing.assert_allclose(ns.virtual_positions, traj.virtual_positions,
                                   rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ns.A @ ns.x, ns.b, rtol=1e-9, atol=1e-9 * scale)
        # Tridiagonal.
        assert np.all(np.triu(ns.A, 2) == 0) and np.all(np.tril(ns.A, -2) == 0)


def test_numeric_default_virtual_times_and_rest():
    t = [0.0, 1.0, 2.5, 3.0]
    qq = [0.0, 1.0, -0.5, 0.2]
    ns = numeric_system(t, qq)
    traj = virtual_point_spline(t, qq)
    np.testing.assert_allclose(ns.x, traj(traj.x[1:-1], 2), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ns.virtual_positions, traj.virtual_positions, rtol=1e-9)


def test_segment_polynomials_match_library():
    rng = np.random.default_rng(7)
    n = 4
    t, qq, (v0, vf, a0, af), tv = random_case(rng, n, 0, start=-0.5)
    traj = virtual_point_spline(t, qq, v0, vf, a0, af, t_virtual=tv)
    ns = numeric_system(t, qq, v0, vf, a0, af, tv)
    s = derive_system(n)
    knots = ns.knots
    positions = np.concatenate([qq[:1], ns.virtual_positions[:1], qq[1:-1],
                                ns.virtual_positions[1:], qq[-1:]])
    accel = np.concatenate([[a0], ns.x, [af]])
    values = {}
    for k in range(1, n + 3):
        values[q(k)], values[qdd(k)], values[t_knot(k)] = positions[k - 1], accel[k - 1], knots[k - 1]
    for k in range(1, n + 2):
        values[dt(k)] = knots[k] - knots[k - 1]
    tt = sp.Symbol("t", real=True)
    for g in s.segments:
        f = sp.lambdify(tt, g.position.subs(values), "numpy")
        fd = sp.lambdify(tt, g.velocity.subs(values), "numpy")
        x = np.linspace(knots[g.k - 1], knots[g.k], 5)
        np.testing.assert_allclose(f(x), traj(x), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(fd(x), traj(x, 1), rtol=1e-9, atol=1e-9)


# ----------------------------------------------------------------- display and bad input
def test_markdown_table():
    text = markdown_table(compare_with_paper(4))
    lines = text.splitlines()
    assert lines[0].startswith("| entry |")
    assert len(lines) == 2 + len(compare_with_paper(4))
    # ✓/✗, not emoji (empty boxes where no emoji font is installed), right after the entry.
    assert r"\Delta t_{2}" in text and "✗" in text and "✓" in text
    assert "❌" not in text and "✅" not in text
    assert lines[0].startswith("| entry | agrees? |")
    assert latex(dt(3)) == r"\Delta t_{3}" and latex(None) == r"\text{—}"


@pytest.mark.parametrize("n", [2, 3, 5])
def test_markdown_table_notes_show_their_symbols_as_math(n):
    # A note such as "printed as a_{k-1,k} = Δt_{k+1}" showed its underscores and braces.
    text = markdown_table(compare_with_paper(n))
    assert any(r.note for r in compare_with_paper(n))
    outside_math = re.sub(r"\$[^$]*\$", "", text)
    assert "_{" not in outside_math and "Δt_" not in outside_math and not re.search(
        r"\b[aqb]_\d", outside_math), outside_math
    assert ("$q_2$" if n == 2 else "$a_{k-1,k}$") in text


@pytest.mark.parametrize("n, rest", [(2, False), (3, False), (5, False), (5, True)])
def test_table_formulas_are_broken_into_lines_that_fit(n, rest):
    # Issue 16: the tables were 1300-1465 px wide in a 968 px output area.
    from scara_lab.course.symbolic import (TABLE_LINE_WIDTH, _latex_width, latex_lines,
                                           signed_terms, split_fraction)

    for r in compare_with_paper(n, rest_to_rest=rest):
        for expr in (r.printed, r.derived, r.difference):
            if expr is None:
                continue
            # The pieces printed are the expression: signed terms sum to it, and a split
            # fraction c/d * s is the term.
            terms = signed_terms(expr)
            if len(terms) == 1:
                # One term (also the text's claims "∞ solutions" and "(4n + 4, 4n + 4)"): itself.
                assert terms == [(1, expr)]
            else:
                assert sp.simplify(sum(sg * t for sg, t in terms) - expr) == 0
            for _, t in terms:
                parts = split_fraction(t)
                if parts is not None:
                    c, d, s_ = parts
                    assert sp.simplify(c / d * s_ - t) == 0
            # Broken only when too wide (the browser test checks the rendered widths).
            tex = latex_lines(expr)
            assert (tex == latex(expr)) == (_latex_width(latex(expr)) <= TABLE_LINE_WIDTH)


def test_latex_lines_keep_short_formulas_and_the_terms_order():
    from scara_lab.course.symbolic import latex_lines

    x = sp.Symbol("x")
    assert latex_lines(x + 1) == latex(x + 1)
    long = sum(sp.Symbol(f"a_{k}") * dt(k) for k in range(1, 9))
    tex = latex_lines(long, width=20)
    assert tex.startswith(r"\begin{aligned}&\textstyle ") and tex.count(r"\\&") >= 2
    flat = re.sub(r"\\begin\{aligned\}|\\end\{aligned\}|\\textstyle|\\\\|&|\s", "", tex)
    assert flat == re.sub(r"\s", "", latex(long))


@pytest.mark.parametrize("bad", [1, 0, -3, 2.5, "4", True, None])
def test_bad_n(bad):
    with pytest.raises(ValueError, match="`n`"):
        compare_with_paper(bad)
    with pytest.raises(ValueError, match="`n`"):
        derive_system(bad)


def test_bad_reading_and_numeric_input():
    with pytest.raises(ValueError, match="superdiagonal"):
        compare_with_paper(4, superdiagonal="shifted")
    with pytest.raises(ValueError, match="`t`"):
        numeric_system([0.0, 0.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="q_path"):
        numeric_system([0.0, 1.0, 2.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="t_virtual"):
        numeric_system([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], t_virtual=(1.5, 1.8))
    with pytest.raises(ValueError, match="v0"):
        numeric_system([0.0, 1.0, 2.0], [[0.0, 1.0]] * 3, v0=[1.0, 2.0, 3.0])


# ----------------------------------------------------------------- the printed system in numbers
def test_printed_system_right_only_at_rest_from_and_to_zero():
    """b_1 and b_n carry q_1 and q_{n+2} as stray terms, the other errata vanish
    at rest: the printed system is right exactly when the motion is rest to
    rest and starts and ends at position zero."""
    rng = np.random.default_rng(11)
    for n in (4, 6):
        t, qq, (v0, vf, a0, af), tv = random_case(rng, n, 2, start=-0.5)
        zero_ends = qq.copy()
        zero_ends[[0, -1]] = 0.0
        lib = virtual_point_spline(t, zero_ends, t_virtual=tv)
        p = numeric_system(t, zero_ends, t_virtual=tv, source="printed")
        np.testing.assert_allclose(p.x, lib(lib.x[1:-1], 2), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(p.virtual_positions, lib.virtual_positions, atol=1e-9)
        # From a non-zero position, or with end conditions, it is wrong.
        for args in ((qq,), (zero_ends, v0, vf, a0, af)):
            lib = virtual_point_spline(t, *args, t_virtual=tv)
            p = numeric_system(t, *args, t_virtual=tv, source="printed")
            assert np.abs(p.x - lib(lib.x[1:-1], 2)).max() > 1e-3


def test_printed_source_needs_four_points():
    with pytest.raises(ValueError, match="at least 4 path points"):
        numeric_system([0.0, 1.0, 2.0], [0.0, 1.0, 2.0], source="printed")
    with pytest.raises(ValueError, match="`source`"):
        numeric_system([0.0, 1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 1.0], source="paper")


# ----------------------------------------------------------------- the count: an erratum in the text
@pytest.mark.parametrize("n", NS)
def test_the_papers_conditions_over_determine_plain_cubics(n):
    from scara_lab.course.lessons import condition_count

    plain = count_conditions(n)
    # Section 2's conditions on n - 1 cubics: interpolation, velocity and acceleration continuity,
    # velocity and acceleration at both ends: 4n - 2 of them for 4n - 4 coefficients.
    assert (plain.total, plain.unknowns) == (4 * n - 2, 4 * n - 4)
    assert plain.rank == 4 * n - 4 and plain.augmented_rank == 4 * n - 3
    assert plain.solutions == "none"
    # The same tally as lessons.condition_count (written independently) plus the four end values.
    c = condition_count(n, 3)
    assert plain.equations == {"positions": c["positions"], "continuity": c["continuity"], "ends": 4}
    # Without the end values: 4n - 6 independent equations, two free ("infinitas soluções").
    free = count_conditions(n, ends=False)
    assert free.total == free.rank == 4 * n - 6 and free.solutions == "infinitely many"
    assert free.unknowns - free.rank == c["free"] == 2
    # Two virtual points: the paper's 4n + 4 equations for 4n + 4 unknowns, one solution.
    virtual = count_conditions(n, virtual_points=2)
    assert virtual.total == virtual.unknowns == virtual.rank == 4 * n + 4
    assert virtual.solutions == "one"
    vc = condition_count(n, 3, virtual_points=2)
    assert virtual.equations["positions"] == vc["positions"]
    assert virtual.equations["continuity"] == vc["continuity"]


@pytest.mark.parametrize("n", [2, 3, 5, 9])
def test_over_determined_numerically_no_least_squares_fit(n):
    # numpy on lessons.continuity_system (dense, written condition by condition): the 4n - 2
    # rows have full column rank, the right-hand side is not in their span, and the best
    # least-squares fit misses; dropping the end velocities (the natural spline) makes it square.
    from scara_lab.course.lessons import continuity_system

    rng = np.random.default_rng(n)
    t = np.cumsum(rng.uniform(0.2, 1.5, n))
    y = rng.normal(size=n)
    A, b, labels = continuity_system(t, y, ends="both", v0=0.4, vf=-0.3, a0=1.0, af=0.5)
    assert A.shape == (4 * n - 2, 4 * n - 4) == (len(labels), 4 * n - 4)
    assert np.linalg.matrix_rank(A) == 4 * n - 4
    assert np.linalg.matrix_rank(np.column_stack([A, b])) == 4 * n - 3
    x, residual, *_ = np.linalg.lstsq(A, b, rcond=None)
    assert residual[0] > 1e-6
    A_nat, _, _ = continuity_system(t, y, ends="natural")
    assert A_nat.shape == (4 * n - 4, 4 * n - 4) and np.linalg.matrix_rank(A_nat) == 4 * n - 4


def test_count_conditions_refuses_one_virtual_point():
    with pytest.raises(ValueError, match="`virtual_points` must be 0 or 2"):
        count_conditions(4, virtual_points=1)
    with pytest.raises(ValueError, match="`virtual_points`"):
        count_conditions(4, virtual_points=3)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_the_count_rows_of_the_errata_table(n):
    rows = compare_with_paper(n)
    solutions, count = row(rows, "solutions"), row(rows, "count")
    assert solutions.printed == sp.oo and solutions.derived == 0 and not solutions.agrees
    assert solutions.formula == r"\text{infinitas soluções}"
    assert solutions.note == (f"over-determined: {4 * n - 2} = 4n − 2 conditions, "
                              f"{4 * n - 4} = 4n − 4 unknowns")
    assert count.agrees and count.printed == count.derived == sp.Tuple(4 * n + 4, 4 * n + 4)
    # The table renders both (no difference to show for the count rows).
    table = markdown_table(rows)
    assert r"$\text{infinitas soluções}$" in table and "over-determined" in table


# ----------------------------------------------------------------- the virtual-point matrix is invertible
@pytest.mark.parametrize("n", NS)
def test_the_matrix_is_strictly_dominant_by_columns_for_every_interval(n):
    # Symbolically, with every Δt_k > 0 (virtual points strictly inside their intervals): each
    # margin a_jj - Σ ±a_ij of each column is a sum of positive terms.  By rows it is not.
    columns = dominance_margins(n)
    assert len(columns) == n and all(m.is_positive is True for col in columns for m in col)
    rows_ = dominance_margins(n, along="rows")
    assert not all(m.is_positive is True for r in rows_ for m in r)


def test_rows_lose_dominance_when_a_virtual_point_nears_its_neighbour():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    for fa in (0.5, 0.95):
        A = numeric_system(t, np.zeros(5), t_virtual=[fa, 3.5]).A
        d = np.abs(np.diag(A))
        by_rows = d - (np.abs(A).sum(axis=1) - d)
        by_columns = d - (np.abs(A).sum(axis=0) - d)
        assert np.all(by_columns > 0)
        assert np.all(by_rows > 0) == (fa == 0.5)
    assert not np.allclose(A, A.T)


@settings(max_examples=60, deadline=None)
@given(n=st.integers(2, 9), seed=st.integers(0, 2**31),
       fractions=st.tuples(st.sampled_from([1e-4, 1e-3, 0.05, 0.5, 0.95, 0.999, 1 - 1e-4]),
                           st.floats(1e-4, 1 - 1e-4)))
def test_invertible_for_any_virtual_times_inside_their_intervals(n, seed, fractions):
    rng = np.random.default_rng(seed)
    h = np.exp(rng.uniform(np.log(0.01), np.log(10.0), n - 1))     # intervals 0.01 s to 10 s
    t = np.concatenate([[0.0], np.cumsum(h)])
    y = rng.normal(size=n)
    v0, vf, a0, af = rng.normal(size=4)
    fa, fb = rng.permutation(fractions)
    if n == 2:               # both in the one interval, t_a in its first half and t_b in its second
        fa, fb = 0.5 * fa, 0.5 + 0.5 * fb
    tv = np.array([t[0] + fa * h[0], t[-2] + fb * h[-1]])
    s = numeric_system(t, y, v0=v0, vf=vf, a0=a0, af=af, t_virtual=tv)
    A = s.A
    d = np.abs(np.diag(A))
    margin = d - (np.abs(A).sum(axis=0) - d)
    assert np.all(margin > 0)                                       # strictly dominant by columns
    sign, _ = np.linalg.slogdet(A)
    assert sign == 1                                                # det A > 0
    # Varah's bound for A^T: ||A^-1||_1 <= 1 / min margin, so cond_1(A) <= ||A||_1 / min margin.
    assert np.linalg.cond(A, 1) <= np.abs(A).sum(axis=0).max() / margin.min() * (1 + 1e-9)
    # The same spline as scipy's B-spline interpolant on the knots with the two virtual ones:
    # the Schoenberg-Whitney conditions hold, so make_interp_spline's collocation is regular.
    knots = np.r_[[t[0]] * 4, tv[0], t[1:-1], tv[1], [t[-1]] * 4]
    bspl = make_interp_spline(t, y, k=3, t=knots, bc_type=([(1, v0), (2, a0)], [(1, vf), (2, af)]))
    ours = virtual_point_spline(t, y, v0=v0, vf=vf, a0=a0, af=af, t_virtual=tv)
    tt = np.linspace(t[0], t[-1], 301)
    scale = max(1.0, np.abs(bspl(tt)).max())
    assert np.abs(ours(tt) - bspl(tt)).max() <= 1e-8 * scale
    assert np.allclose(s.x, ours(ours.x[1:-1], 2), rtol=1e-8, atol=1e-8 * max(1.0, np.abs(s.x).max()))


@pytest.mark.parametrize("n", [2, 3, 6])
def test_schoenberg_whitney_sites_interlace_the_knots(n):
    # The i-th condition site lies inside the support of the i-th cubic B-spline
    # (u_i < x_i < u_{i+4}; at a four-fold end knot, x_i = u_i for the three end conditions),
    # for any virtual times strictly inside their intervals: here at the extremes.
    t = np.cumsum(np.linspace(0.5, 1.5, n))
    cases = ((1e-6, 1 - 1e-6), (1 - 1e-6, 1e-6), (0.5, 0.5))
    if n == 2:                                   # both in the one interval, t_a < t_b
        cases = ((1e-6, 1 - 1e-6), (0.5 - 1e-6, 0.5 + 1e-6), (0.25, 0.75))
    for fa, fb in cases:
        ta, tb = t[0] + fa * (t[1] - t[0]), t[-2] + fb * (t[-1] - t[-2])
        u = np.r_[[t[0]] * 4, ta, t[1:-1], tb, [t[-1]] * 4]
        x = np.r_[[t[0]] * 3, t[1:-1], [t[-1]] * 3]
        assert u.size - 4 == x.size == n + 4                    # B-splines = conditions
        for i, xi in enumerate(x):
            inside = u[i] < xi < u[i + 4]
            at_end = (i < 3 and xi == u[i] == t[0]) or (i >= n + 1 and xi == u[i + 4] == t[-1])
            assert inside or at_end, (i, xi, u[i], u[i + 4])
