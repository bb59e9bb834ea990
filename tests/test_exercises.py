"""The homework's checkers, and ``release``: right answers pass, plausible wrong ones fail.

The solutions are taken from the instructor notebooks themselves and the
stubs from the committed student versions, so the tests check what a
student gets.  Each checker is also held against an independent reference:
the virtual-point reference system against the library's spline and the
sympy derivation of :mod:`scara_lab.course.symbolic`, the checkers' expected
values against scipy (the Hermite coefficients against ``CubicHermiteSpline``),
the heuristic rule against a hand-worked table, the blend timing against the
defining properties of Craig's construction, and the design exercise's
optimum against uniform scaling and the exact limit check.
"""

from __future__ import annotations

import ast
import json
import re
import zlib
from pathlib import Path

import nbformat
import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import scara_lab as sl
from scara_lab import exercises as ex
from scara_lab.exercises import release as rel
from scara_lab.exercises.__main__ import main
from scara_lab.robot_side.controller import default_gains
from scara_lab.robot_side.dynamics import ScaraDynamics
from scara_lab.exercises._splines import _virtual_inputs, virtual_system_reference
from scara_lab.controller_files import ControllerFileError
from scara_lab.course.symbolic import numeric_system

ROOT = Path(__file__).resolve().parents[1]
INSTRUCTOR = ROOT / "instructor"
STUDENT = ROOT / "notebooks" / "exercises"
_DEF = re.compile(r"def \w+\(")


def notebook_functions(path: Path) -> dict:
    """The functions a notebook's setup and solution cells define (run in-process, no kernel)."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    ns: dict = {}
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    with np.printoptions():             # the setup cell's print options stay in the notebook
        for i, cell in enumerate(code):
            src = "".join(cell["source"])
            if i == 0 or _DEF.match(src):      # the setup cell and the solution cells
                exec(compile(src, str(path), "exec"), ns)
    return ns


def checker(name: str):
    return getattr(ex, ex.EXERCISES[name].checker)


def sheet(name: str) -> str:
    return ex.EXERCISES[name].notebook + ".ipynb"


# ----------------------------------------------------------------------------- the registry
def test_registry_matches_the_notebooks_and_checkers():
    assert len(ex.EXERCISES) >= 6
    for stem, names in ex.NOTEBOOKS.items():
        nb = nbformat.read(INSTRUCTOR / f"{stem}.ipynb", as_version=4)
        assert tuple(rel.sheet_exercises(nb)) == names, stem
        assert (STUDENT / f"{stem}.ipynb").exists(), stem
    for name, e in ex.EXERCISES.items():
        assert callable(getattr(ex, e.checker)), name
        assert e.checker in ex.__all__


# ----------------------------------------------------------------------------- right and stub
@pytest.mark.parametrize("name", list(ex.EXERCISES))
def test_instructor_solution_scores_full_marks(name, capsys):
    func = notebook_functions(INSTRUCTOR / sheet(name))[name]
    result = checker(name)(func)
    assert result.passed and result.points == result.max_points == ex.EXERCISES[name].max_points
    # Fewer where each case is a simulated run (tune_gains) or a minimum-time solve (choose_times).
    assert result.cases >= {"tune_gains": 5, "choose_times": 9}.get(name, 20)
    out = capsys.readouterr().out.strip().splitlines()
    assert len(out) == 1 and "passed" in out[0] and name in out[0], out


@pytest.mark.parametrize("name", list(ex.EXERCISES))
def test_student_stub_scores_zero_with_a_helpful_message(name):
    func = notebook_functions(STUDENT / sheet(name))[name]
    with pytest.raises(NotImplementedError):
        func(**_some_arguments(name))
    result = checker(name)(func, quiet=True, raise_on_fail=False)
    assert result.points == 0 and result.max_points == ex.EXERCISES[name].max_points
    assert "not written yet" in result.message and "NotImplementedError" in result.message
    with pytest.raises(ex.ExerciseFailed) as info:
        checker(name)(func)
    # In a notebook only the tutor's message shows, not a traceback into the checker.
    assert info.value._render_traceback_() == result.message.splitlines()


def _some_arguments(name: str) -> dict:
    t, q = np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.5])
    return {
        "ik": dict(x=0.4, y=0.2, l1=0.325, l2=0.275),
        "move_duration": dict(q0=np.zeros(4), qf=np.ones(4), vmax=np.ones(4), amax=np.ones(4)),
        "natural_accelerations": dict(t=t, q=q),
        "virtual_system": dict(t=t, q=q, v0=0, vf=0, a0=0, af=0, t_virtual=np.array([0.5, 1.5])),
        "virtual_positions": dict(t=t, q=q, v0=0, vf=0, a0=0, af=0,
                                  t_virtual=np.array([0.5, 1.5]), m_virtual=np.zeros(2)),
        "verify_reference_file": dict(path="reference.txt"),
        "tune_gains": dict(path="reference.txt", bound=np.full(4, 1e-3)),
        "hermite_coefficients": dict(q0=0.0, qd0=0.0, q1=1.0, qd1=0.0, h=1.0),
        "computed_velocities": dict(t=t, q=q),
        "blend_timing": dict(t=t, q=q, qdd_max=10.0),
        "choose_times": dict(t=t, q=np.tile(q[:, None], 4) * [1, 1, 0.1, 1] + [0, 0, 0.05, 0],
                             vmax=np.ones(4), amax=np.ones(4)),
    }[name]


def test_a_checker_needs_a_function_and_survives_bad_answers():
    r = ex.check_ik(42, quiet=True, raise_on_fail=False)
    assert r.points == 0 and "needs your function" in r.message

    def raises(x, y, l1, l2, elbow="right"):
        raise KeyError("oops")
    r = ex.check_ik(raises, quiet=True, raise_on_fail=False)
    assert r.points == 0 and "raised KeyError" in r.message

    def nonsense(t, q):
        return "not numbers"
    r = ex.check_natural_accelerations(nonsense, quiet=True, raise_on_fail=False)
    assert r.points == 0 and "not numbers" in r.message

    def mutates(t, q):
        q[:] = 0.0                      # the checker hands out copies
        return np.zeros(len(t))
    r = ex.check_natural_accelerations(mutates, quiet=True, raise_on_fail=False)
    assert not r.passed


def test_a_failure_names_the_case_expected_got_and_a_hint():
    sol = notebook_functions(INSTRUCTOR / sheet("ik"))["ik"]

    def off_by_a_bit(x, y, l1, l2, elbow="right"):
        t1, t2 = sol(x, y, l1, l2, elbow)
        return t1 + 1e-3, t2
    r = ex.check_ik(off_by_a_bit, quiet=True, raise_on_fail=False)
    assert not r.passed
    assert "case 1:" in r.message and "ik(x=" in r.message
    assert "expected" in r.message and "got" in r.message and "Hint:" in r.message
    # The call in the message is exact, so the student can paste it and rerun the case.
    call = re.search(r"ik\(x=.*?\)\n", r.message).group(0)
    assert eval(call, {"ik": lambda **kw: kw, "np": np})["l1"] > 0


def test_the_cases_are_fixed_unless_seeded():
    sol = notebook_functions(INSTRUCTOR / sheet("ik"))["ik"]
    assert ex.check_ik(sol, quiet=True).passed
    assert ex.check_ik(sol, seed=12345, quiet=True).passed
    wrong = _wrong_elbow(sol)
    a = ex.check_ik(wrong, quiet=True, raise_on_fail=False).message
    b = ex.check_ik(wrong, quiet=True, raise_on_fail=False).message
    c = ex.check_ik(wrong, seed=1, quiet=True, raise_on_fail=False).message
    assert a == b != c


# ----------------------------------------------------------------------------- plausible wrong answers
def _wrong_elbow(ik):
    return lambda x, y, l1, l2, elbow="right": ik(x, y, l1, l2,
                                                 "left" if elbow == "right" else "right")


def _ik_arctan(x, y, l1, l2, elbow="right"):
    c2 = np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
    if abs((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)) > 1 + 1e-9:
        raise ValueError("out of reach")
    t2 = np.arccos(c2) * (1 if elbow == "right" else -1)
    return np.arctan(y / x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2


def _ik_no_clip(x, y, l1, l2, elbow="right"):
    c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    if abs(c2) > 1 + 1e-9:
        raise ValueError("out of reach")
    with np.errstate(invalid="ignore"):
        t2 = np.arccos(c2) * (1 if elbow == "right" else -1)
    return np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2


def _ik_never_refuses(x, y, l1, l2, elbow="right"):
    c2 = np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
    t2 = np.arccos(c2) * (1 if elbow == "right" else -1)
    return np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2


def _per_joint(q0, qf, vmax, amax, signed=False):
    d = np.subtract(qf, q0) if signed else np.abs(np.subtract(qf, q0))
    vmax, amax = np.asarray(vmax, float), np.asarray(amax, float)
    return np.where(np.abs(d) >= vmax**2 / amax, d / vmax + vmax / amax,
                    2 * np.sqrt(np.abs(d) / amax))


def _md_ignores_acceleration(q0, qf, vmax, amax):
    return float(np.max(np.abs(np.subtract(qf, q0)) / vmax))


def _md_always_trapezoid(q0, qf, vmax, amax):
    d = np.abs(np.subtract(qf, q0))
    return float(np.max(d / vmax + np.asarray(vmax) / amax))


def _md_signed(q0, qf, vmax, amax):
    return float(np.max(_per_joint(q0, qf, vmax, amax, signed=True)))


def _md_fastest_joint(q0, qf, vmax, amax):
    t = _per_joint(q0, qf, vmax, amax)
    return float(np.min(t[t > 0]))


def _spline_accelerations(t, q, ends):
    """Knot accelerations of a cubic spline by a dense solve (a student's slip, written by hand:
    scipy's CubicSpline inside a student's function is refused as a shortcut)."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    n, h = t.size, np.diff(t)
    A, b = np.zeros((n, n)), np.zeros(n)
    for k in range(1, n - 1):
        A[k, k - 1:k + 2] = [h[k - 1], 2 * (h[k - 1] + h[k]), h[k]]
        b[k] = 6 * ((q[k + 1] - q[k]) / h[k] - (q[k] - q[k - 1]) / h[k - 1])
    if ends == "clamped":              # zero end velocities
        A[0, :2] = [2 * h[0], h[0]]
        b[0] = 6 * (q[1] - q[0]) / h[0]
        A[-1, -2:] = [h[-1], 2 * h[-1]]
        b[-1] = -6 * (q[-1] - q[-2]) / h[-1]
    else:                              # not-a-knot: the third derivative continuous at t_2, t_{n-1}
        A[0, :3] = [h[1], -(h[0] + h[1]), h[0]]
        A[-1, -3:] = [h[-1], -(h[-2] + h[-1]), h[-2]]
    return np.linalg.solve(A, b)


def _nat_clamped(t, q):
    return _spline_accelerations(t, q, "clamped")


def _nat_not_a_knot(t, q):
    if len(t) < 4:
        return _spline_accelerations(t, q, "clamped") * 0.5      # some other wrong answer
    return _spline_accelerations(t, q, "not-a-knot")


def _nat_uniform(t, q):
    """The equally-spaced textbook rows (4h on the diagonal), whatever the times."""
    n = len(t)
    h = float(np.mean(np.diff(t)))
    m = np.zeros(n)
    if n > 2:
        A = 4 * h * np.eye(n - 2) + h * np.eye(n - 2, k=1) + h * np.eye(n - 2, k=-1)
        m[1:-1] = np.linalg.solve(A, 6 * np.diff(q, 2) / h)
    return m


def _solution(name):
    return notebook_functions(INSTRUCTOR / sheet(name))[name]


def _nat_interior_only(t, q):
    return _solution("natural_accelerations")(t, q)[1:-1]


def _nat_without_6(t, q):
    return _solution("natural_accelerations")(t, q) / 6


_PRINTED = {}


def _vs_as_printed(t, q, v0, vf, a0, af, t_virtual):
    """The paper's formulas copied as printed (the super-diagonal read as intended)."""
    # Evaluated before the check (numeric_system is one of the exercise's refused shortcuts).
    return _PRINTED[(tuple(t), tuple(q), v0, vf, a0, af, tuple(t_virtual))]


def _printed_systems():
    """The printed systems of every case the checker draws, precomputed outside the check."""
    from scara_lab.exercises._splines import _system_parts, SEED_SYSTEM
    from scara_lab.exercises._framework import case_rng
    for part in _system_parts(case_rng(None, SEED_SYSTEM)):
        for case in part.cases:
            kw = case.kwargs
            key = (tuple(kw["t"]), tuple(kw["q"]), kw["v0"], kw["vf"], kw["a0"], kw["af"],
                   tuple(kw["t_virtual"]))
            if len(kw["t"]) < 4:
                _PRINTED[key] = case.expected
            else:
                s = numeric_system(kw["t"], kw["q"], kw["v0"], kw["vf"], kw["a0"], kw["af"],
                                   kw["t_virtual"], source="printed")
                _PRINTED[key] = (s.A, s.b)


def _vs_printed_b1(t, q, v0, vf, a0, af, t_virtual):
    A, b = _solution("virtual_system")(t, q, v0, vf, a0, af, t_virtual)
    h = np.diff(np.concatenate([t[:1], t_virtual[:1], t[1:-1], t_virtual[1:], t[-1:]]))
    b = b.copy()
    b[0] += 6 * (v0 - q[0])                # b_1 as printed: q_1 where q̇_1 belongs
    return A, b


def _vs_rest_to_rest(t, q, v0, vf, a0, af, t_virtual):
    return _solution("virtual_system")(t, q, 0.0, 0.0, 0.0, 0.0, t_virtual)


def _vs_rows_overwritten(t, q, v0, vf, a0, af, t_virtual):
    """The paper's special rows written one after another: for n = 2, 3 the last one wins."""
    t, q = np.asarray(t, float), np.asarray(q, float)
    n = t.size
    h = np.diff(np.concatenate([t[:1], t_virtual[:1], t[1:-1], t_virtual[1:], t[-1:]]))
    A, b = np.zeros((n, n)), np.zeros(n)
    for i in range(n):
        A[i, i] = 2 * (h[i] + h[i + 1])
        if i > 0:
            A[i, i - 1] = h[i]
        if i < n - 1:
            A[i, i + 1] = h[i + 1]
    for i in range(2, n - 2):
        b[i] = 6 * ((q[i + 1] - q[i]) / h[i + 1] - (q[i] - q[i - 1]) / h[i])
    head = (q[1] - q[0] - v0 * h[0] - a0 * h[0] ** 2 / 3) / h[1]
    tail = (q[-1] - q[-2] - vf * h[n] + af * h[n] ** 2 / 3) / h[n - 1]
    A[0, 0] += h[0] + h[0] ** 2 / h[1]
    A[n - 1, n - 1] += h[n] + h[n] ** 2 / h[n - 1]
    A[1, 0] = h[1] - h[0] ** 2 / h[1]
    A[n - 2, n - 1] = h[n - 1] - h[n] ** 2 / h[n - 1]
    b[0] = 6 * (head - v0 - a0 * h[0] / 2)
    if n >= 3:
        b[1] = 6 * ((q[2] - q[1]) / h[2] - head)
        b[n - 2] = 6 * (tail - (q[-2] - q[-3]) / h[n - 2])
    b[n - 1] = 6 * (vf - af * h[n] / 2 - tail)
    return A, b


def _vs_superdiagonal_shifted(t, q, v0, vf, a0, af, t_virtual):
    A, b = _solution("virtual_system")(t, q, v0, vf, a0, af, t_virtual)
    h = np.diff(np.concatenate([t[:1], t_virtual[:1], t[1:-1], t_virtual[1:], t[-1:]]))
    A = A.copy()
    for i in range(1, len(t) - 2):
        A[i, i + 1] = h[i + 2]
    return A, b


def _vp_printed(t, q, v0, vf, a0, af, t_virtual, m_virtual):
    h1, hl = t_virtual[0] - t[0], t[-1] - t_virtual[1]
    return q[0] + h1**2 * m_virtual[0] / 6, q[-1] + hl**2 * m_virtual[1] / 6


def _vp_end_sign(t, q, v0, vf, a0, af, t_virtual, m_virtual):
    h1, hl = t_virtual[0] - t[0], t[-1] - t_virtual[1]
    return (q[0] + h1 * v0 + h1**2 * a0 / 3 + h1**2 * m_virtual[0] / 6,
            q[-1] + hl * vf + hl**2 * af / 3 + hl**2 * m_virtual[1] / 6)


def _vp_constant_acceleration(t, q, v0, vf, a0, af, t_virtual, m_virtual):
    h1, hl = t_virtual[0] - t[0], t[-1] - t_virtual[1]
    return (q[0] + h1 * v0 + h1**2 * a0 / 2 + h1**2 * m_virtual[0] / 6,
            q[-1] - hl * vf + hl**2 * af / 2 + hl**2 * m_virtual[1] / 6)


def _verify_solution():
    return notebook_functions(INSTRUCTOR / sheet("verify_reference_file"))["verify_reference_file"]


def _vf_binary_crc(path):
    """CRCs over the bytes as they are: a text-mode transfer's CR LF makes them disagree."""
    raw = Path(path).read_bytes()
    if b"\r\n" in raw:
        raise ControllerFileError("the data were changed", path=path, reason="crc")
    return _verify_solution()(path)


def _vf_no_header_check(path):
    try:
        return _verify_solution()(path)
    except ControllerFileError as exc:
        if exc.reason == "header":
            return None
        raise


def _vf_plain_value_error(path):
    try:
        return _verify_solution()(path)
    except ControllerFileError as exc:
        raise ValueError(str(exc)) from None


def _vf_data_crc_only(path):
    raw = Path(path).read_bytes().replace(b"\r\n", b"\n")
    lines = raw.splitlines(keepends=True)
    head = [line for line in lines if line.startswith(b"#")]
    crc = next(line for line in head if line.startswith(b"# data_crc32: ")).split()[-1]
    if zlib.crc32(b"".join(lines[len(head):])) != int(crc, 16):
        raise ControllerFileError("the data were changed", path=path, reason="crc")


def _vf_accepts_everything(path):
    return None


J = ScaraDynamics().nominal_inertias()


def _tg_default(path, bound):
    return default_gains()


def _tg_no_damping(path, bound):
    return J * 150.0**2, np.zeros(4)


def _tg_damping_without_inertia(path, bound):
    return J * 150.0**2, 2 * 150.0 * np.ones(4)


def _tg_same_for_every_joint(path, bound):
    return np.full(4, 2000.0), np.full(4, 70.0)


def _tg_far_too_high(path, bound):
    return J * 1500.0**2, 2 * 1500.0 * J


# Sheet 5: one Hermite segment, the heuristic rule, parabolic blends.
def _hc_lowest_first(q0, qd0, q1, qd1, h):
    return _solution("hermite_coefficients")(q0, qd0, q1, qd1, h)[::-1]


def _hc_normalised(q0, qd0, q1, qd1, h):
    """The cubic in normalised time s = tau / h, from 0 to 1."""
    q0, qd0, q1, qd1 = (np.asarray(v, dtype=float) for v in (q0, qd0, q1, qd1))
    return np.array([2 * (q0 - q1) + h * (qd0 + qd1), 3 * (q1 - q0) - h * (2 * qd0 + qd1),
                     h * qd0, q0])


def _hc_h_forgotten(q0, qd0, q1, qd1, h):
    return _solution("hermite_coefficients")(q0, qd0, q1, qd1, 1.0)


def _hc_velocities_without_h(q0, qd0, q1, qd1, h):
    q0, qd0, q1, qd1 = (np.asarray(v, dtype=float) for v in (q0, qd0, q1, qd1))
    return np.array([(2 * (q0 - q1) + qd0 + qd1) / h**3, (3 * (q1 - q0) - 2 * qd0 - qd1) / h**2,
                     qd0, q0])


def _hc_velocities_swapped(q0, qd0, q1, qd1, h):
    """b = (3 s - qd0 - 2 qd1) / h: the two velocities of b exchanged (a, c, d right)."""
    a, b, _, d = _solution("hermite_coefficients")(q0, qd1, q1, qd0, h)
    return np.array([a, b, np.asarray(qd0, dtype=float) + 0 * a, d])


def _hc_one_joint_only(q0, qd0, q1, qd1, h):
    """Written for numbers: float() of an array of four raises."""
    return _solution("hermite_coefficients")(float(q0), float(qd0), float(q1), float(qd1), h)


def _cv_rule(t, q, v0, vf, test):
    v = np.diff(np.asarray(q, float)) / np.diff(np.asarray(t, float))
    qd = np.empty(len(q))
    qd[1:-1] = np.where(test(v[:-1], v[1:]), 0.0, (v[:-1] + v[1:]) / 2)
    qd[0], qd[-1] = v0, vf
    return qd


def _cv_product_test(t, q, v0=0.0, vf=0.0):
    return _cv_rule(t, q, v0, vf, lambda a, b: a * b < 0)


def _cv_no_sign_test(t, q, v0=0.0, vf=0.0):
    return _cv_rule(t, q, v0, vf, lambda a, b: np.zeros(a.shape, bool))


def _cv_averaged_ends(t, q, v0=0.0, vf=0.0):
    qd = _solution("computed_velocities")(t, q, v0, vf)
    v = np.diff(q) / np.diff(t)
    qd[0], qd[-1] = (v0 + v[0]) / 2, (vf + v[-1]) / 2
    return qd


def _cv_slopes_at_the_ends(t, q, v0=0.0, vf=0.0):
    v = np.diff(q) / np.diff(t)
    return _solution("computed_velocities")(t, q, v[0], v[-1])


def _cv_differences(t, q, v0=0.0, vf=0.0):
    return _solution("computed_velocities")(np.arange(len(t), dtype=float), q, v0, vf)


def _cv_central_difference(t, q, v0=0.0, vf=0.0):
    qd = _solution("computed_velocities")(t, q, v0, vf)
    central = (q[2:] - q[:-2]) / (t[2:] - t[:-2])
    qd[1:-1] = np.where(qd[1:-1] == 0, 0.0, central)
    return qd


def _bt_by_hand(t, q, qdd_max, slip):
    """Craig's timing with a known slip, written here (the checker's own reference is refused
    while the check runs); raises where the instructor's solution does."""
    _solution("blend_timing")(t, q, qdd_max)
    t, q, a = np.asarray(t, float), np.asarray(q, float), float(qdd_max)
    n, dt, dq = len(t), np.diff(t), np.diff(q)
    tb = np.zeros(n)
    if n == 2:
        if slip == "two as ends":
            tb[:] = dt[0] - np.sqrt(dt[0] ** 2 - 2 * abs(dq[0]) / a)
        else:
            tb[:] = dt[0] / 2 - np.sqrt(dt[0] ** 2 / 4 - abs(dq[0]) / a)
        return tb, np.array([t[0] + tb[0]])
    v = dq / dt
    for k, end in ((0, 0), (n - 2, n - 1)):
        if slip == "ends centred":
            tb[end] = abs(v[k]) / a
        else:
            tb[end] = dt[k] - np.sqrt(dt[k] ** 2 - 2 * abs(dq[k]) / a)
            if slip != "slope lines":
                v[k] = dq[k] / (dt[k] - tb[end] / 2)
    tb[1:-1] = np.abs(np.diff(v)) / a
    starts = t[:-1] + tb[:-1] / 2
    starts[0] = t[0] + (tb[0] / 2 if slip in ("first centred", "ends centred") else tb[0])
    if slip == "interior whole":
        starts[1:] = t[1:-1] + tb[1:-1]
    return tb, starts


def _bt_ends_centred(t, q, qdd_max):
    return _bt_by_hand(t, q, qdd_max, "ends centred")


def _bt_first_blend_centred(t, q, qdd_max):
    return _bt_by_hand(t, q, qdd_max, "first centred")


def _bt_interior_lines_late(t, q, qdd_max):
    return _bt_by_hand(t, q, qdd_max, "interior whole")


def _bt_end_lines_at_the_slope(t, q, qdd_max):
    return _bt_by_hand(t, q, qdd_max, "slope lines")


def _bt_two_points_as_ends(t, q, qdd_max):
    return _bt_by_hand(t, q, qdd_max, "two as ends")


def _bt_never_refuses(t, q, qdd_max):
    try:
        return _solution("blend_timing")(t, q, qdd_max)
    except ValueError:
        n = len(t)
        return np.full(n, np.nan), np.full(n - 1, np.nan)


# Sheet 6: the design exercise.
def _robot_of(vmax, amax):
    return sl.Scara(velocity_limits=vmax, acceleration_limits=amax)


def _point_times(traj):
    return traj.x[~np.isin(traj.x, traj.virtual_times)]


def _ct_given_times(t, q, vmax, amax, virtual=False):
    return (t, (0.5, 0.5)) if virtual else t


def _ct_uniform_scaling(t, q, vmax, amax, virtual=False):
    times = _point_times(sl.scale_to_limits(sl.virtual_point_spline(t, q), _robot_of(vmax, amax)))
    return (times, (0.5, 0.5)) if virtual else times


def _ct_every_knot(t, q, vmax, amax, virtual=False):
    knots = sl.scale_to_limits(sl.virtual_point_spline(t, q), _robot_of(vmax, amax)).x
    return (knots, (0.5, 0.5)) if virtual else knots


def _ct_over_by_a_hair(t, q, vmax, amax, virtual=False):
    out = _solution("choose_times")(t, q, vmax, amax, virtual)
    times = out[0] if virtual else out
    times = times[0] + (times - times[0]) * (1 - 1e-5)
    return (times, out[1]) if virtual else times


def _ct_virtual_points_at_the_ends(t, q, vmax, amax, virtual=False):
    out = _solution("choose_times")(t, q, vmax, amax, virtual)
    return (out[0], (0.0, 1.0)) if virtual else out


def _ct_virtual_points_left_in_the_middle(t, q, vmax, amax, virtual=False):
    times = _solution("choose_times")(t, q, vmax, amax, False)
    return (times, (0.5, 0.5)) if virtual else times


def _ct_trapezoid_per_interval(t, q, vmax, amax, virtual=False):
    rest = sl.minimum_time(np.abs(np.diff(q, axis=0)), vmax, amax).max(axis=1)
    guess = np.concatenate([[0.0], np.cumsum(rest)])
    times = _point_times(sl.scale_to_limits(sl.virtual_point_spline(guess, q),
                                            _robot_of(vmax, amax)))
    return (times, (0.5, 0.5)) if virtual else times


WRONG = [
    # (exercise, wrong answer, a phrase of the hint it must get, parts that may still pass)
    ("ik", "wrong elbow", "other elbow branch"),
    ("ik", _ik_arctan, "np.arctan2"),
    ("ik", _ik_no_clip, "NaN"),
    ("ik", _ik_never_refuses, "raise ValueError"),
    ("move_duration", _md_ignores_acceleration, "ignores the acceleration limit"),
    ("move_duration", _md_always_trapezoid, "triangle, not a trapezoid"),
    ("move_duration", _md_signed, "size of the distance"),
    ("move_duration", _md_fastest_joint, "slowest joint"),
    ("natural_accelerations", _nat_clamped, "zero end velocities"),
    ("natural_accelerations", _nat_not_a_knot, "not-a-knot"),
    ("natural_accelerations", _nat_uniform, "not equally spaced"),
    ("natural_accelerations", _nat_interior_only, "the two zero ends included"),
    ("natural_accelerations", _nat_without_6, "factor 6"),
    ("virtual_system", _vs_as_printed, "b_1 exactly as printed"),
    ("virtual_system", _vs_printed_b1, "b_1 exactly as printed"),
    ("virtual_system", _vs_rest_to_rest, "rest-to-rest"),
    ("virtual_system", _vs_rows_overwritten, "n = 3"),
    ("virtual_system", _vs_superdiagonal_shifted, "super-diagonal is shifted"),
    ("virtual_positions", _vp_printed, "rest-to-rest formula printed in the paper"),
    ("virtual_positions", _vp_end_sign, "watch the sign"),
    ("virtual_positions", _vp_constant_acceleration, "not constant"),
    ("verify_reference_file", _vf_binary_crc, "CR LF"),
    ("verify_reference_file", _vf_no_header_check, "header_crc32"),
    ("verify_reference_file", _vf_plain_value_error, "raise scara_lab.controller_files.ControllerFileError"),
    ("verify_reference_file", _vf_data_crc_only, "Check the header first"),
    ("verify_reference_file", _vf_accepts_everything, "to be raised"),
    ("tune_gains", _tg_default, "raise the bandwidth"),
    ("tune_gains", _tg_no_damping, "under-damped"),
    ("tune_gains", _tg_damping_without_inertia, "inertias differ"),
    ("tune_gains", _tg_same_for_every_joint, "outside [0.5, 2]"),
    ("tune_gains", _tg_far_too_high, "peak torque"),
    ("hermite_coefficients", _hc_lowest_first, "highest power first"),
    ("hermite_coefficients", _hc_normalised, "normalised time s = τ/h"),
    ("hermite_coefficients", _hc_h_forgotten, "duration h = 1"),
    ("hermite_coefficients", _hc_velocities_without_h, "miss a factor h"),
    ("hermite_coefficients", _hc_velocities_swapped, "the two velocities the wrong way round"),
    ("hermite_coefficients", _hc_one_joint_only, "four joints at once"),
    ("computed_velocities", _cv_product_test, "`v_k * v_{k+1} < 0` lets a zero slope through"),
    ("computed_velocities", _cv_no_sign_test, "where the path turns back"),
    ("computed_velocities", _cv_averaged_ends, "the ends are not averaged"),
    ("computed_velocities", _cv_slopes_at_the_ends, "not the slopes of the first and last"),
    ("computed_velocities", _cv_differences, "not of slopes"),
    ("computed_velocities", _cv_central_difference, "central difference"),
    ("blend_timing", _bt_ends_centred, "not centred on their points like the others"),
    ("blend_timing", _bt_first_blend_centred, "the first linear part starts too early"),
    ("blend_timing", _bt_interior_lines_late, "centred on their points: a segment's line"),
    ("blend_timing", _bt_end_lines_at_the_slope, "they are steeper"),
    ("blend_timing", _bt_two_points_as_ends, "both blends share the one segment"),
    ("blend_timing", _bt_never_refuses, "Raise ValueError instead of returning NaN"),
    ("choose_times", _ct_given_times, "or all of time at once with sl.scale_to_limits"),
    ("choose_times", _ct_uniform_scaling, "uniform scaling"),
    ("choose_times", _ct_every_knot, "the two virtual points included"),
    ("choose_times", _ct_over_by_a_hair, "the check is exact, from the coefficients"),
    ("choose_times", _ct_virtual_points_at_the_ends, "between 0.05 and 0.95"),
    ("choose_times", _ct_virtual_points_left_in_the_middle,
     "the virtual points are the other half"),
    ("choose_times", _ct_trapezoid_per_interval, "the segments where no limit is active can be"),
]


@pytest.mark.parametrize("name, wrong, hint", WRONG,
                         ids=[f"{n}-{getattr(w, '__name__', w).strip('_')}" for n, w, _ in WRONG])
def test_plausible_wrong_answer_fails_with_its_hint(name, wrong, hint):
    if wrong == "wrong elbow":
        wrong = _wrong_elbow(notebook_functions(INSTRUCTOR / sheet("ik"))["ik"])
    if wrong is _vs_as_printed and not _PRINTED:
        _printed_systems()
    result = checker(name)(wrong, quiet=True, raise_on_fail=False)
    assert not result.passed and result.points < result.max_points
    assert hint in result.message, result.message
    assert "expected" in result.message and "Hint:" in result.message


def test_every_exercise_has_a_wrong_answer_that_fails():
    assert {n for n, _, _ in WRONG} == set(ex.EXERCISES)


def test_rows_overwritten_fail_only_where_the_rows_merge():
    result = ex.check_virtual_system(_vs_rows_overwritten, quiet=True, raise_on_fail=False)
    failed = [line for line in result.message.splitlines() if line.startswith("• ")]
    assert len(failed) == 2, result.message
    assert failed[0].startswith("• n = 3") and failed[1].startswith("• n = 2")
    assert result.points == 3


# ----------------------------------------------------------------------------- the references
@pytest.mark.parametrize("n", [2, 3, 4, 6, 9])
def test_virtual_reference_agrees_with_the_spline_and_the_sympy_derivation(n):
    rng = np.random.default_rng(n)
    kw = _virtual_inputs(rng, n, rest=False)
    A, b = virtual_system_reference(**kw)
    spline = sl.virtual_point_spline(kw["t"], kw["q"], kw["v0"], kw["vf"], kw["a0"], kw["af"],
                                     kw["t_virtual"])
    np.testing.assert_allclose(np.linalg.solve(A, b), spline(spline.x[1:-1], 2),
                               rtol=1e-9, atol=1e-9)
    derived = numeric_system(kw["t"], kw["q"], kw["v0"], kw["vf"], kw["a0"], kw["af"],
                             kw["t_virtual"])
    np.testing.assert_allclose(A, derived.A, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b, derived.b, rtol=1e-12, atol=1e-12)


def test_natural_reference_is_scipys():
    rng = np.random.default_rng(7)
    for n in (2, 3, 5, 9):
        t = np.cumsum(rng.uniform(0.2, 2.0, n))
        q = rng.normal(size=n)
        func = notebook_functions(INSTRUCTOR / sheet("natural_accelerations"))
        np.testing.assert_allclose(func["natural_accelerations"](t, q),
                                   CubicSpline(t, q, bc_type="natural")(t, 2), atol=1e-9)


def test_move_duration_reference_is_the_trapezoids_peak_speeds():
    sol = notebook_functions(INSTRUCTOR / sheet("move_duration"))["move_duration"]
    robot = sl.Scara()
    q0, qf = np.zeros(4), np.array([1.5, -0.05, 0.08, 3.0])
    T = sol(q0, qf, robot.velocity_limits, robot.acceleration_limits)
    move = sl.trapezoidal(q0, qf, robot.velocity_limits, robot.acceleration_limits, duration=T)
    peaks = sl.peak_values(move)
    # The slowest joint is at a limit; none is beyond.
    assert np.all(peaks["velocity"] <= robot.velocity_limits * (1 + 1e-9))
    assert np.all(peaks["acceleration"] <= robot.acceleration_limits * (1 + 1e-9))
    assert np.isclose(np.max(np.maximum(peaks["velocity"] / robot.velocity_limits,
                                        peaks["acceleration"] / robot.acceleration_limits)), 1.0)
    with pytest.raises(ValueError):
        sl.trapezoidal(q0, qf, robot.velocity_limits, robot.acceleration_limits, duration=0.99 * T)


def test_hermite_reference_is_scipys_cubic_hermite_spline():
    from scipy.interpolate import CubicHermiteSpline
    from scara_lab.exercises._per_point import SEED_HERMITE, _hermite_parts
    from scara_lab.exercises._framework import case_rng
    sol = _solution("hermite_coefficients")
    for part in _hermite_parts(case_rng(None, SEED_HERMITE)):
        for case in part.cases:
            kw = case.kwargs
            ref = CubicHermiteSpline([0.0, kw["h"]], np.stack([np.asarray(kw["q0"]), kw["q1"]]),
                                     np.stack([np.asarray(kw["qd0"]), kw["qd1"]])).c[:, 0]
            np.testing.assert_allclose(case.expected, ref, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(sol(**kw), ref, rtol=1e-12, atol=1e-12)


def test_heuristic_rule_against_the_hand_worked_table():
    # Notebook 09's table: slopes 2, 2, 0, -2, 1 around the points 1 ... 4.
    t = np.array([0.0, 1.0, 3.0, 4.0, 6.0, 7.0])
    q = np.array([0.0, 2.0, 6.0, 6.0, 2.0, 3.0])
    expected = [0.0, 2.0, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_array_equal(_solution("computed_velocities")(t, q), expected)
    np.testing.assert_array_equal(sl.heuristic_velocities(t, q), expected)
    # A rising path: the means, and the imposed ends; two points: the ends only.
    t, q = np.array([0.0, 1.0, 3.0, 3.5]), np.array([0.0, 1.0, 2.0, 4.0])
    np.testing.assert_allclose(_solution("computed_velocities")(t, q, 0.3, -0.2),
                               [0.3, 0.75, 2.25, -0.2])
    np.testing.assert_allclose(_solution("computed_velocities")(t[:2], q[:2], 0.3, -0.2),
                               [0.3, -0.2])


def test_blend_reference_has_the_defining_properties_of_craigs_construction():
    """From the expected timing alone: rest at both ends, each line through its points at
    their times, each via blend |Δv| / a long and centred, each line starting as a blend ends."""
    from scara_lab.exercises._per_point import SEED_BLENDS, _blend_parts
    from scara_lab.exercises._framework import case_rng
    checked = 0
    for part in _blend_parts(case_rng(None, SEED_BLENDS)):
        for case in part.cases:
            if case.expects_error:
                with pytest.raises(ValueError):
                    _solution("blend_timing")(**case.kwargs)
                continue
            t, q, a = case.kwargs["t"], case.kwargs["q"], case.kwargs["qdd_max"]
            tb, starts = case.expected
            n = t.size
            assert np.all(tb >= 0) and np.all(np.diff(t) >= 0)
            if n == 2:         # the trapezoid: velocity a tb reached, held between the blends
                np.testing.assert_allclose(a * tb[0] * (t[1] - t[0] - tb[0]), abs(q[1] - q[0]))
                np.testing.assert_allclose(tb[0], tb[1])
                continue
            # The first line starts at rest plus a whole blend: velocity a tb_0, position
            # q_0 + a tb_0²/2, and reaches q_1 at t_1; the last one mirrors it.
            v_first = np.sign(q[1] - q[0]) * a * tb[0]
            np.testing.assert_allclose(q[0] + np.sign(q[1] - q[0]) * a * tb[0] ** 2 / 2
                                       + v_first * (t[1] - t[0] - tb[0]), q[1], atol=1e-9)
            v_last = np.sign(q[-1] - q[-2]) * a * tb[-1]
            np.testing.assert_allclose(q[-1] - np.sign(q[-1] - q[-2]) * a * tb[-1] ** 2 / 2
                                       - v_last * (t[-1] - t[-2] - tb[-1]), q[-2], atol=1e-9)
            v = np.concatenate([[v_first], np.diff(q)[1:-1] / np.diff(t)[1:-1], [v_last]])
            np.testing.assert_allclose(tb[1:-1], np.abs(np.diff(v)) / a, atol=1e-12)
            np.testing.assert_allclose(starts[0], t[0] + tb[0])
            np.testing.assert_allclose(starts[1:], t[1:-1] + tb[1:-1] / 2)
            # And the library's trajectory has its breakpoints exactly there.
            traj = sl.parabolic_blends(t, q, a)
            assert np.all(np.min(np.abs(traj.x[:, None] - starts[None, :]), axis=0) < 1e-9)
            np.testing.assert_allclose(_solution("blend_timing")(t, q, a)[0], tb, atol=1e-12)
            checked += 1
    assert checked >= 20


def test_design_cases_are_fair_and_their_optimum_exact():
    """Uniform scaling of each case's times is clearly slower than the optimum; the optimum
    meets every limit exactly; the instructor's answer keeps every limit; the optimum is kept."""
    from scara_lab.exercises import _fastest
    from scara_lab.exercises._framework import case_rng
    parts = _fastest._parts(case_rng(None, _fastest.SEED_TIMES))
    cached = len(_fastest._OPTIMA)
    assert _fastest._parts(case_rng(None, _fastest.SEED_TIMES)) and \
        len(_fastest._OPTIMA) == cached                    # drawn again: nothing solved again
    sol = _solution("choose_times")
    for case in [c for p in parts for c in p.cases]:
        kw = case.kwargs
        robot = _robot_of(kw["vmax"], kw["amax"])
        best = sl.fastest_timing(kw["t"], kw["q"], robot, fix_virtual=not kw["virtual"])
        assert sl.check_limits(best, robot) == []
        assert best.duration == pytest.approx(case.expected.optimum, rel=1e-12)
        uniform = sl.scale_to_limits(sl.virtual_point_spline(kw["t"], kw["q"]), robot)
        assert uniform.duration >= 1.12 * best.duration
        out = sol(**kw)
        times, fractions = out if kw["virtual"] else (out, (0.5, 0.5))
        mine = sl.virtual_point_spline(times, kw["q"], t_virtual=[
            times[0] + fractions[0] * (times[1] - times[0]),
            times[-2] + fractions[1] * (times[-1] - times[-2])])
        assert sl.check_limits(mine, robot) == []
        assert mine.duration <= 1.05 * best.duration


def test_the_design_solution_passes_on_other_cases_too():
    # The grader draws its cases from a secret seed: the instructor's answer must not depend
    # on the student's default cases.
    result = ex.check_choose_times(_solution("choose_times"), seed=2024, quiet=True)
    assert result.passed, result.message


# ----------------------------------------------------------------------------- release
def test_committed_student_versions_are_what_release_writes(tmp_path):
    written = rel.release(tmp_path, INSTRUCTOR, log=lambda _line: None)
    assert sorted(p.name for p in written) == sorted(p.name for p in STUDENT.glob("*.ipynb"))
    assert sorted(p.name for p in written) == sorted(p.name for p in INSTRUCTOR.glob("*.ipynb"))
    for path in written:
        fresh = json.loads(path.read_text(encoding="utf-8"))
        committed = json.loads((STUDENT / path.name).read_text(encoding="utf-8"))
        assert fresh == committed, (f"notebooks/exercises/{path.name} is out of step with "
                                    f"instructor/{path.name}: run `python -m scara_lab.exercises "
                                    f"release --out notebooks/exercises`")


@pytest.mark.parametrize("path", sorted(STUDENT.glob("*.ipynb")), ids=lambda p: p.name)
def test_student_versions_hold_no_solution(path):
    student = nbformat.read(path, as_version=4)
    instructor = nbformat.read(INSTRUCTOR / path.name, as_version=4)
    assert student.metadata["scara_lab"]["exercises"] == rel.sheet_exercises(instructor)
    solution_lines, other_lines = set(), set()
    for cell in instructor.cells:
        inside = False
        for line in cell.source.splitlines():
            if line.strip() == rel.BEGIN:
                inside = True
            elif line.strip() == rel.END:
                inside = False
            elif len(line.strip()) > 12:
                (solution_lines if inside else other_lines).add(line.strip())
    solution_lines -= other_lines          # a line a try-it cell shares is no secret
    assert solution_lines
    stubs = 0
    for cell in student.cells:
        assert rel.BEGIN not in cell.source and rel.END not in cell.source
        for line in cell.source.splitlines():
            assert line.strip() not in solution_lines, line
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
            ast.parse(cell.source)
            stubs += "raise NotImplementedError" in cell.source
            calls = re.findall(r"(?<![\w.])check_\w+\(", cell.source)
            if calls:   # check cells may raise in a student version: Run All goes on past them
                assert "raises-exception" in cell.metadata.get("tags", [])
    assert stubs == len(student.metadata["scara_lab"]["exercises"])


def test_instructor_notebooks_carry_nbgrader_metadata():
    from nbgrader.nbgraderformat import MetadataValidator
    for stem, names in ex.NOTEBOOKS.items():
        nb = nbformat.read(INSTRUCTOR / f"{stem}.ipynb", as_version=4)
        MetadataValidator().validate_nb(nb)              # what nbgrader itself checks
        meta = [c.metadata.get("nbgrader", {}) for c in nb.cells]
        solutions = {m["grade_id"] for m, c in zip(meta, nb.cells) if m.get("solution")}
        grades = {m["grade_id"]: m["points"] for m in meta if m.get("grade")}
        assert solutions == set(names), stem
        assert grades == {f"check_{n}": ex.EXERCISES[n].max_points for n in names}, stem
        for m, c in zip(meta, nb.cells):
            if m.get("solution"):
                assert rel.BEGIN in c.source and not m.get("locked")
            if m.get("grade"):               # a check cell: locked, so autograding restores it
                assert m["locked"] and c.source.strip() == f"{m['grade_id']}({m['grade_id'][6:]})"
            if c.cell_type == "markdown" or c is nb.cells[0]:
                assert m.get("locked"), (stem, c.source[:40])


def test_instructor_check_cells_must_pass():
    for path in INSTRUCTOR.glob("*.ipynb"):
        for cell in nbformat.read(path, as_version=4).cells:
            assert "raises-exception" not in cell.metadata.get("tags", []), path.name


def _nb(*sources: str) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(s) for s in sources]
    return nb


def test_student_version_keeps_the_signature_and_indentation():
    nb = _nb("class Holder:\n    def f(self, x):\n        '''doc'''\n        ### BEGIN SOLUTION\n"
             "        return 2 * x\n        ### END SOLUTION\n",
             "def ik(x, y, l1, l2, elbow='right'):\n    ### BEGIN SOLUTION\n    return 0, 0\n"
             "    ### END SOLUTION\n",
             "check_ik(ik)")
    out = rel.student_version(nb, "t.ipynb")
    assert out.cells[0].source == ("class Holder:\n    def f(self, x):\n        '''doc'''\n"
                                   "        # YOUR CODE HERE\n"
                                   '        raise NotImplementedError("write your code here")\n')
    assert "raises-exception" in out.cells[2].metadata["tags"]
    assert "tags" not in out.cells[1].metadata
    assert out.metadata["scara_lab"]["exercises"] == ["ik"]
    # The instructor's notebook is left alone.
    assert "return 2 * x" in nb.cells[0].source


@pytest.mark.parametrize("source, message", [
    ("def f():\n    ### BEGIN SOLUTION\n    return 1\n", "never closed"),
    ("def f():\n    ### END SOLUTION\n", "without a"),
    ("def f():\n    ### BEGIN SOLUTION\n    ### BEGIN SOLUTION\n    ### END SOLUTION\n",
     "inside the solution block"),
    ("### BEGIN SOLUTION\ndef f():\n    return 1\n### END SOLUTION\nf()\n", None),
    ("if True:\n### BEGIN SOLUTION\n    x = 1\n### END SOLUTION\n", "not valid Python"),
])
def test_release_refuses_broken_markers(source, message):
    nb = _nb(source)
    if message is None:                 # the def inside the markers: the check has no function
        nb.cells.append(nbformat.v4.new_code_cell("check_ik(f)"))
        with pytest.raises(rel.ReleaseError, match="no solution cell defines ik"):
            rel.student_version(nb, "x.ipynb")
        return
    with pytest.raises(rel.ReleaseError, match=message) as info:
        rel.student_version(nb, "x.ipynb")
    assert "x.ipynb: cell 1" in str(info.value)


def test_release_refuses_unknown_checks_and_empty_sheets(tmp_path):
    nb = _nb("def f():\n    ### BEGIN SOLUTION\n    pass\n    ### END SOLUTION\n", "check_nope(f)")
    with pytest.raises(rel.ReleaseError, match="unknown checkers check_nope"):
        rel.student_version(nb, "x.ipynb")
    with pytest.raises(rel.ReleaseError, match="nothing to release"):
        rel.student_version(_nb("x = 1"), "x.ipynb")
    with pytest.raises(rel.ReleaseError, match="overwrite the solutions"):
        rel.release(INSTRUCTOR, INSTRUCTOR, log=lambda _line: None)
    with pytest.raises(rel.ReleaseError, match="no .ipynb"):
        rel.release(tmp_path / "out", tmp_path, log=lambda _line: None)


def test_command_line_release(tmp_path, capsys):
    assert main(["release", "--out", str(tmp_path / "student")]) == 0
    out = capsys.readouterr().out
    assert out.count("wrote ") == len(list(INSTRUCTOR.glob("*.ipynb")))
    assert main(["release", "--out", str(tmp_path), "--source", str(tmp_path / "none")]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_ik_that_refuses_the_edge_of_the_workspace_is_told_why():
    def strict(x, y, l1, l2, elbow="right"):
        c2 = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if abs(c2) > 1:
            raise ValueError("out of reach")
        return _ik_never_refuses(x, y, l1, l2, elbow)
    result = ex.check_ik(strict, quiet=True, raise_on_fail=False)
    assert result.points == result.max_points - 1
    assert "edge of the workspace" in result.message and "rounding" in result.message


def test_release_into_a_file_is_refused(tmp_path, capsys):
    # Regression: FileExistsError from mkdir, with a traceback, on the command line.
    target = tmp_path / "notes.txt"
    target.write_text("mine")
    assert main(["release", "--out", str(target)]) == 2
    assert "is a file" in capsys.readouterr().err
    assert target.read_text() == "mine"


@pytest.mark.parametrize("name", list(ex.EXERCISES))
@pytest.mark.parametrize("seed", ["x", -1, 1.5, True])
def test_a_bad_seed_is_named(name, seed):
    with pytest.raises(ValueError, match="`seed` must be a non-negative integer"):
        checker(name)(lambda *a, **k: None, seed=seed, quiet=True, raise_on_fail=False)


def test_the_checkers_module_offers_no_ready_made_answer():
    # Regression: `scara_lab.exercises.virtual_system_reference` had the exercise's own
    # signature and returned its A and b: one tab-completion away from full marks.
    public = {n for n in dir(ex) if not n.startswith("_")}
    for name in ex.EXERCISES:
        assert not [p for p in public if p.startswith(name)], (name, public)


# ----------------------------------------------------------------------------- shortcuts refused
def _sc_ik(x, y, l1, l2, elbow="right"):
    return tuple(sl.Scara(l1=l1, l2=l2).ik(np.array([x, y, 0.0, 0.0]), elbow=elbow,
                                           check_limits=False)[:2])


def _sc_move_duration(q0, qf, vmax, amax):
    return float(np.max(sl.minimum_time(np.abs(np.subtract(qf, q0)), vmax, amax)))


def _sc_natural(t, q):
    return sl.natural_spline(t, q)(t, 2)


def _sc_virtual_positions(t, q, v0, vf, a0, af, t_virtual, m_virtual):
    return tuple(sl.virtual_point_spline(t, q, v0, vf, a0, af, t_virtual).virtual_positions)


def _sc_virtual_system(t, q, v0, vf, a0, af, t_virtual):
    s = numeric_system(t, q, v0, vf, a0, af, t_virtual)
    return s.A, s.b


def _sc_verify(path):
    sl.read_reference_file(path)


def _sc_hermite(q0, qd0, q1, qd1, h):
    from scara_lab.trajectories import hermite
    return hermite.cubic_hermite_coefficients(q0, qd0, q1, qd1, h)


def _sc_hermite_scipy(q0, qd0, q1, qd1, h):
    from scipy.interpolate import CubicHermiteSpline
    return CubicHermiteSpline([0.0, h], [q0, q1], [qd0, qd1]).c[:, 0]


def _sc_computed_velocities(t, q, v0=0.0, vf=0.0):
    return sl.heuristic_velocities(t, q, v0, vf)


def _sc_blend_timing(t, q, qdd_max):
    from scara_lab.trajectories.blends import parabolic_blend_timing
    timing = parabolic_blend_timing(t, q, qdd_max)
    return timing.blend_durations, timing.linear_starts


def _sc_choose_times(t, q, vmax, amax, virtual=False):
    best = sl.fastest_timing(t, q, _robot_of(vmax, amax), fix_virtual=not virtual)
    times = _point_times(best)
    return (times, best.parameters["fastest"]["virtual_fractions"]) if virtual else times


SHORTCUTS = [("ik", _sc_ik, "Scara.ik"),
             ("move_duration", _sc_move_duration, "scara_lab.minimum_time"),
             ("natural_accelerations", _sc_natural, "scara_lab.natural_spline"),
             ("virtual_positions", _sc_virtual_positions, "scara_lab.virtual_point_spline"),
             ("virtual_system", _sc_virtual_system, "scara_lab.course.symbolic.numeric_system"),
             ("verify_reference_file", _sc_verify, "scara_lab.read_reference_file"),
             ("hermite_coefficients", _sc_hermite,
              "scara_lab.trajectories.hermite.cubic_hermite_coefficients"),
             ("hermite_coefficients", _sc_hermite_scipy, "scipy.interpolate.CubicHermiteSpline"),
             ("computed_velocities", _sc_computed_velocities, "scara_lab.heuristic_velocities"),
             ("blend_timing", _sc_blend_timing,
              "scara_lab.trajectories.blends.parabolic_blend_timing"),
             ("choose_times", _sc_choose_times, "scara_lab.fastest_timing")]


@pytest.mark.parametrize("name, func, shown", SHORTCUTS,
                         ids=[f"{n}-{f.__name__.strip('_')}" for n, f, _ in SHORTCUTS])
def test_a_library_shortcut_scores_zero_in_the_students_session(name, func, shown, capsys):
    result = checker(name)(func, quiet=True, raise_on_fail=False)
    assert result.points == 0 and result.max_points == ex.EXERCISES[name].max_points
    assert f"`{name}` uses {shown}" in result.message
    assert "The exercise asks you to build it" in result.message
    # The same words as the grader's (one function builds both).
    from scara_lab.exercises._shortcuts import refusal
    assert result.message == refusal(name, shown)
    with pytest.raises(ex.ExerciseFailed):
        checker(name)(func)


_SAVED = {"spline": getattr(__import__("scipy.interpolate", fromlist=["x"]), "Cubic" + "Spline")}


def _sc_natural_hidden(t, q):
    # A reference saved earlier, reached through a dict: no name in the source gives it away.
    return _SAVED["spline"](t, q, bc_type="natural")(t, 2)


def _sc_natural_alias(t, q):
    return SPLINE_ALIAS(t, q, bc_type="natural")(t, 2)


SPLINE_ALIAS = CubicSpline


def test_a_saved_reference_to_a_shortcut_trips_while_the_cases_run():
    result = ex.check_natural_accelerations(_sc_natural_hidden, quiet=True, raise_on_fail=False)
    assert result.points == 0
    assert "uses scipy.interpolate.CubicSpline" in result.message, result.message
    result = ex.check_natural_accelerations(_sc_natural_alias, quiet=True, raise_on_fail=False)
    assert result.points == 0 and "through `SPLINE_ALIAS`" in result.message, result.message
    # Outside the check the library works as ever.
    t = np.array([0.0, 1.0, 2.5, 3.0])
    q = np.array([0.0, 1.0, -0.5, 0.2])
    np.testing.assert_allclose(_sc_natural_hidden(t, q), sl.natural_spline(t, q)(t, 2),
                               atol=1e-12)


def test_a_not_implemented_error_deeper_down_is_an_ordinary_error():
    def helper(t):
        raise NotImplementedError("n > 10 is not supported")

    def natural_accelerations(t, q):
        if len(t) > 5:
            helper(t)
        return _solution("natural_accelerations")(t, q)
    result = ex.check_natural_accelerations(natural_accelerations, quiet=True,
                                            raise_on_fail=False)
    assert "not written yet" not in result.message
    assert "raised NotImplementedError: n > 10 is not supported" in result.message
    assert 0 < result.points < result.max_points

    def own_message(t, q):
        raise NotImplementedError("only rest to rest")
    result = ex.check_natural_accelerations(own_message, quiet=True, raise_on_fail=False)
    assert "not written yet" not in result.message and result.points == 0

    def stub(t, q):
        raise NotImplementedError()          # nbgrader's own stub says nothing
    result = ex.check_natural_accelerations(stub, quiet=True, raise_on_fail=False)
    assert "not written yet" in result.message


def test_the_tuning_message_names_every_joint_over_the_bound():
    result = ex.check_tune_gains(_tg_default, quiet=True, raise_on_fail=False)
    line = next(ln for ln in result.message.splitlines() if "beyond it" in ln)
    table = line.split("got ", 1)[1].split(";")[0]
    over = [name for name, err, bound in re.findall(r"(\S+) ([\d.e-]+) \S+ \(bound ([\d.e-]+)\)",
                                                    table) if float(err) > float(bound)]
    assert len(over) >= 2, line
    named = line.split(";")[-1]
    assert all(j in named for j in over), line
    hint = result.message.splitlines()[result.message.splitlines().index(line) + 1]
    assert all(j in hint for j in over), hint


def test_under_nbgraders_autograder_a_check_shows_its_points(monkeypatch, capsys):
    monkeypatch.setenv("NBGRADER_EXECUTION", "autograde")
    sol = notebook_functions(INSTRUCTOR / sheet("ik"))["ik"]
    result = ex.check_ik(_ik_never_refuses)             # no raise: nbgrader reads the points
    assert repr(result) == str(result.points) == str(ex.EXERCISES["ik"].max_points - 1)
    assert "raise ValueError" in capsys.readouterr().out
    assert repr(ex.check_ik(sol)) == "7"
