"""The machinery every checker shares: cases, parts, tutor messages, results.

A checker runs the student's function on many cases, grouped in *parts*
worth some points each (say "elbow left", 2 points).  A part is passed when
every one of its cases is; otherwise the message names the first failing
case, what was expected against what came back, and a hint.  Hints come from
a catalogue of known mistakes (a checker compares the answer with the
plausible wrong answers it knows about) and otherwise from the part's
general hint.  Never from the solution.
"""

from __future__ import annotations

import copy
import math
import textwrap
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

__all__ = ["CheckResult", "ExerciseFailed", "Case", "Part", "Mismatch", "run_check", "fmt",
           "case_rng"]

PASS_MARK = "✔"
FAIL_MARK = "✘"


@dataclass
class CheckResult:
    """What a checker found: the score and the tutor's message.

    Attributes
    ----------
    exercise : str
        The exercise's name (also the name of the student's function).
    points, max_points : int
        Points scored and the most there are.
    message : str
        One "passed" line, or which cases failed, expected against got, and hints.
    cases : int
        How many cases were run.
    """

    exercise: str
    points: int
    max_points: int
    message: str
    cases: int = 0
    _shown: bool = field(default=False, repr=False, compare=False)

    @property
    def passed(self) -> bool:
        """Full marks."""
        return self.points == self.max_points

    def as_row(self) -> dict[str, Any]:
        """The grader's CSV fields."""
        return {"exercise": self.exercise, "points": self.points,
                "max_points": self.max_points, "message": self.message}

    def _ipython_display_(self) -> None:
        # A check cell ends in ``check_x(x)``: the checker has printed its line
        # already, so showing the result again would say the same thing twice.
        if not self._shown:
            print(self.message)

    def __str__(self) -> str:
        return self.message


class ExerciseFailed(AssertionError):
    """Raised by a checker when the student's function fails a case.

    In a notebook only the tutor's message is shown, not a traceback into
    the checker: the error lies in the student's code, and the message says
    which case and why.
    """

    def __init__(self, result: CheckResult) -> None:
        super().__init__(result.message)
        self.result = result

    def _render_traceback_(self) -> list[str]:  # IPython shows this instead of a traceback
        return self.result.message.splitlines()


@dataclass
class Case:
    """One call of the student's function.

    Attributes
    ----------
    kwargs : dict
        The arguments, by name (shown in the message, in this order).
    expected : Any
        The library's answer, or an exception class the call must raise.
    data : dict
        Anything the comparison needs besides (known wrong answers, scales…);
        ``"check_error"``: a callable that judges an expected exception
        (returns a :class:`Mismatch` or None); ``"error_hint"``,
        ``"no_error_hint"``: hints for an unexpected exception or a missing one.
    """

    kwargs: dict[str, Any]
    expected: Any
    data: dict[str, Any] = field(default_factory=dict)

    @property
    def expects_error(self) -> bool:
        return isinstance(self.expected, type) and issubclass(self.expected, BaseException)


@dataclass
class Part:
    """A group of cases worth ``points``, with the hint shown when one fails."""

    title: str
    points: int
    cases: list[Case]
    hint: str


@dataclass
class Mismatch:
    """A failed comparison: what differs, and (optionally) a specific hint."""

    detail: str
    hint: str | None = None


Compare = Callable[[Case, Any], "Mismatch | None"]


class _NotWritten(Exception):
    pass


def fmt(value: Any, digits: int = 6) -> str:
    """Numbers and arrays the way a tutor writes them: a few significant digits."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v) or math.isinf(v):
            return str(v)
        return f"{v:.{digits}g}"
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "biuf":
            return np.array2string(value, precision=digits, separator=", ",
                                   max_line_width=100, threshold=60, suppress_small=False,
                                   floatmode="maxprec")
        return repr(value)
    if isinstance(value, tuple):
        inner = ", ".join(fmt(v, digits) for v in value)
        return f"({inner}{',' if len(value) == 1 else ''})"
    if isinstance(value, list):
        return "[" + ", ".join(fmt(v, digits) for v in value) + "]"
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."


def _exact(value: Any) -> str:
    """An argument exactly (shortest round-trip repr), so the case can be pasted and re-run."""
    if isinstance(value, np.ndarray):
        return f"np.array({value.tolist()!r})"
    if isinstance(value, (np.floating, np.integer)):
        return repr(value.item())
    if isinstance(value, tuple):
        return "(" + ", ".join(_exact(v) for v in value) + ("," if len(value) == 1 else "") + ")"
    return repr(value)


def _call_text(name: str, kwargs: dict[str, Any]) -> str:
    args = ", ".join(f"{k}={_exact(v)}" for k, v in kwargs.items())
    return f"{name}({args})"


def _indent(text: str, prefix: str) -> str:
    return textwrap.indent(text, prefix)


def case_rng(seed: Any, default: int) -> np.random.Generator:
    """The generator of a checker's random cases: ``default`` unless ``seed`` is given.

    Raises
    ------
    ValueError
        ``seed`` is not None nor a non-negative integer.
    """
    if seed is None:
        seed = default
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"`seed` must be a non-negative integer (or None for the usual cases), "
                         f"got {seed!r}")
    return np.random.default_rng(int(seed))


def run_check(
    name: str,
    student: Any,
    parts: Sequence[Part],
    compare: Compare,
    *,
    quiet: bool = False,
    raise_on_fail: bool = True,
) -> CheckResult:
    """Run ``student`` on every case of every part and build the tutor's answer.

    Parameters
    ----------
    name : str
        The exercise (and function) name, e.g. ``"ik"``.
    student : callable
        The student's function.
    parts : sequence of Part
        The cases, grouped, with their points and hints.
    compare : callable
        ``compare(case, got)`` returns None when ``got`` is right, else a
        :class:`Mismatch` (it is not called for cases that expect an error).
    quiet : bool
        Print nothing (the grader's way).
    raise_on_fail : bool
        Raise :class:`ExerciseFailed` unless every part passes (the notebook's
        way, so that a failed check cell shows as failed).

    Returns
    -------
    CheckResult
    """
    max_points = sum(p.points for p in parts)
    total_cases = sum(len(p.cases) for p in parts)
    if not callable(student):
        msg = (f"{FAIL_MARK} {name}: 0/{max_points} points. The checker needs your function "
               f"itself, e.g. `check_{name}({name})`, but got {fmt(student)} "
               f"(a {type(student).__name__}).")
        return _finish(CheckResult(name, 0, max_points, msg, 0), quiet, raise_on_fail)

    points = 0
    failures: list[str] = []
    ran = 0
    try:
        for part in parts:
            ok, report, n = _run_part(name, student, part, compare)
            ran += n
            if ok:
                points += part.points
            else:
                failures.append(report)
    except _NotWritten:
        msg = (f"{FAIL_MARK} {name}: 0/{max_points} points: `{name}` is not written yet "
               f"(it raises NotImplementedError). Replace the line "
               f"`raise NotImplementedError(...)` with your code, run that cell, then run this "
               f"check again.")
        return _finish(CheckResult(name, 0, max_points, msg, ran), quiet, raise_on_fail)

    if not failures:
        msg = f"{PASS_MARK} {name} passed: {points}/{max_points} points, all {ran} cases right."
    else:
        head = (f"{FAIL_MARK} {name}: {points}/{max_points} points; "
                f"{len(failures)} of {len(parts)} parts failed.")
        msg = "\n".join([head] + failures)
    return _finish(CheckResult(name, points, max_points, msg, ran), quiet, raise_on_fail)


def _finish(result: CheckResult, quiet: bool, raise_on_fail: bool) -> CheckResult:
    if not quiet and (result.passed or not raise_on_fail):
        print(result.message)
        result._shown = True
    if raise_on_fail and not result.passed:
        raise ExerciseFailed(result)
    return result


def _run_part(name: str, student: Callable, part: Part, compare: Compare) -> tuple[bool, str, int]:
    """Run one part; return (passed, report, cases run)."""
    first: tuple[int, Case, str, str | None] | None = None
    failed = 0
    for i, case in enumerate(part.cases):
        problem = _run_case(student, case, compare)
        if problem is not None:
            failed += 1
            if first is None:
                first = (i, case, problem.detail, problem.hint)
    if first is None:
        return True, "", len(part.cases)
    i, case, detail, hint = first
    pts = f"{part.points} point{'s' if part.points != 1 else ''}"
    lines = [f"• {part.title} ({pts}): {failed} of {len(part.cases)} cases failed; "
             f"the first was case {i + 1}:",
             _indent(_call_text(name, case.kwargs), "    ")]
    if case.data.get("about"):
        lines.append(_indent(f"({case.data['about']})", "    "))
    lines += [_indent(detail, "    "),
             _indent("Hint: " + (hint or part.hint), "    ")]
    return False, "\n".join(lines), len(part.cases)


def _run_case(student: Callable, case: Case, compare: Compare) -> Mismatch | None:
    kwargs = copy.deepcopy(case.kwargs)   # the student's code may change its arguments
    try:
        got = student(**kwargs)
    except NotImplementedError:
        raise _NotWritten from None
    except Exception as exc:  # the student's bug, reported as part of the answer
        if case.expects_error and isinstance(exc, case.expected):
            check = case.data.get("check_error")     # e.g. the error's reason must be right
            return check(exc) if check else None
        if case.expects_error:
            return Mismatch(f"expected a {case.expected.__name__}, but it raised "
                            f"{type(exc).__name__}: {_short(exc)}",
                            case.data.get("wrong_error_hint"))
        return Mismatch(f"expected {fmt(case.expected)}, but it raised "
                        f"{type(exc).__name__}: {_short(exc)}",
                        case.data.get("error_hint"))
    if case.expects_error:
        return Mismatch(f"expected a {case.expected.__name__} to be raised, but it returned "
                        f"{fmt(got)}", case.data.get("no_error_hint"))
    try:
        return compare(case, got)
    except Exception as exc:  # an answer of the wrong kind the comparison could not read
        return Mismatch(f"expected {fmt(case.expected)}, got {fmt(got)}, which could not be "
                        f"compared ({type(exc).__name__}: {_short(exc)})")


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    line = text[0] if text else ""
    return line if len(line) <= 160 else line[:157] + "..."


# ----------------------------------------------------------------------------- helpers
def as_numbers(got: Any, shape: tuple[int, ...], what: str) -> tuple[np.ndarray | None, str | None]:
    """Read an answer as a float array of ``shape``; or explain why it is not one."""
    try:
        arr = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return None, f"expected {what}, got {fmt(got)} (not numbers)"
    if arr.shape != shape:
        if arr.size == int(np.prod(shape)) and arr.squeeze().shape == tuple(s for s in shape if s != 1):
            arr = arr.reshape(shape)
        else:
            return None, f"expected {what} of shape {shape}, got shape {arr.shape}: {fmt(arr)}"
    return arr, None


def close(a: Any, b: Any, rtol: float = 1e-7, atol: float = 1e-9) -> bool:
    """Equal within tolerance, NaN never equal (a wrong answer, not a match)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        return False
    return bool(np.all(np.isfinite(a)) and np.allclose(a, b, rtol=rtol, atol=atol))


def first_known_mistake(got: np.ndarray, mistakes: Iterable[tuple[Any, str]],
                        rtol: float = 1e-7, atol: float = 1e-9) -> str | None:
    """The hint of the first known wrong answer that ``got`` matches."""
    for wrong, hint in mistakes:
        try:
            if wrong is not None and close(got, wrong, rtol, atol):
                return hint
        except (TypeError, ValueError):
            continue
    return None
