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
import os
import textwrap
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

__all__ = ["CheckResult", "ExerciseFailed", "Case", "Part", "Mismatch", "Outcome", "run_check",
           "judge", "judge_case", "call_student", "fmt", "case_rng"]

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


@dataclass
class Outcome:
    """What one call of the student's function gave: a value, an error, or neither.

    Attributes
    ----------
    value : Any
        What it returned (in the grader: the plain data the kernel sent back).
    error : BaseException or None
        What it raised (in the grader: a :class:`scara_lab.exercises._codec.RemoteError`).
    not_written : bool
        It raised the stub's own ``NotImplementedError`` (in its own body, with
        the stub's message): the exercise is not written yet.  One raised
        deeper, or with another message, is an ordinary error.
    shortcut : str or None
        The target of a library shortcut it called (refused by a tripwire).
    """

    value: Any = None
    error: BaseException | None = None
    not_written: bool = False
    shortcut: str | None = None


#: Messages of the stub's ``NotImplementedError`` (ours, and nbgrader's default, empty).
STUB_MESSAGES = ("write your code here", "")


def is_stub_raise(exc: BaseException, func: Any) -> bool:
    """Whether ``exc`` is the stub's own raise: a NotImplementedError raised in ``func``'s own
    body (not in anything it calls), with the stub's message."""
    if not isinstance(exc, NotImplementedError) or str(exc).strip() not in STUB_MESSAGES:
        return False
    tb = exc.__traceback__
    code = getattr(func, "__code__", None)
    while tb is not None and tb.tb_frame.f_code is not code:
        tb = tb.tb_next
    return tb is not None and tb.tb_next is None


def call_student(student: Callable, kwargs: dict[str, Any]) -> Outcome:
    """Call the student's function on a copy of ``kwargs`` and say what happened."""
    from . import _tripwire
    tripwire = _tripwire.load()
    before = len(tripwire.hits)
    kwargs = copy.deepcopy(kwargs)   # the student's code may change its arguments
    try:
        value = student(**kwargs)
    except tripwire.ShortcutRefused as exc:
        return Outcome(shortcut=exc.target)
    except Exception as exc:  # the student's bug, reported as part of the answer
        if len(tripwire.hits) > before:
            return Outcome(shortcut=tripwire.hits[before][0])
        return Outcome(error=exc, not_written=is_stub_raise(exc, student))
    if len(tripwire.hits) > before:      # refused, and the refusal swallowed
        return Outcome(shortcut=tripwire.hits[before][0])
    return Outcome(value=value)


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

    The student's function is first searched for the exercise's library
    shortcuts (:mod:`scara_lab.exercises._shortcuts`), and while its cases run
    those shortcuts are tripwires: a use scores 0, with the same message the
    grader gives.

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
        way, so that a failed check cell shows as failed).  Under nbgrader's
        autograder a failure never raises: the result shows its points, which
        nbgrader reads as partial credit.

    Returns
    -------
    CheckResult
    """
    from . import _shortcuts, _tripwire
    from ._registry import EXERCISES

    max_points = sum(p.points for p in parts)
    if not callable(student):
        msg = (f"{FAIL_MARK} {name}: 0/{max_points} points. The checker needs your function "
               f"itself, e.g. `check_{name}({name})`, but got {fmt(student)} "
               f"(a {type(student).__name__}).")
        return _finish(CheckResult(name, 0, max_points, msg, 0), quiet, raise_on_fail)

    tripwire = _tripwire.load()
    found = _shortcuts.scan_function(student, name, lambda t: tripwire.resolve(t)[2]) \
        if name in EXERCISES else None
    if found is not None:
        msg = _shortcuts.refusal(name, found.shortcut.shown, found.where)
        return _finish(CheckResult(name, 0, max_points, msg, 0), quiet, raise_on_fail)

    blocked = [s.target for s in EXERCISES[name].shortcuts] if name in EXERCISES else []
    outcomes: list[list[Outcome]] = []
    records = []
    try:
        for target in blocked:
            try:
                records.append(tripwire.block(target, name))
            except (ImportError, AttributeError, TypeError):
                continue          # a library that is not installed cannot be a shortcut
        for part in parts:
            done: list[Outcome] = []
            for case in part.cases:
                outcome = call_student(student, case.kwargs)
                done.append(outcome)
                if outcome.not_written or outcome.shortcut:
                    break
            outcomes.append(done)
            if done and (done[-1].not_written or done[-1].shortcut):
                break
    finally:
        tripwire.unblock(records)
    return _finish(judge(name, parts, outcomes, compare), quiet, raise_on_fail)


def judge(name: str, parts: Sequence[Part], outcomes: Sequence[Sequence[Outcome]],
          compare: Compare) -> CheckResult:
    """Score the outcomes of the student's calls, part by part, and write the tutor's message.

    ``outcomes[i][j]`` is what case ``j`` of part ``i`` gave; a part whose list
    is short (or missing) had its remaining cases not run.  The points and
    names come from ``parts``, never from the outcomes.
    """
    from . import _shortcuts
    from ._registry import EXERCISES

    max_points = sum(p.points for p in parts)
    ran = sum(len(o) for o in outcomes)
    everything = [o for part in outcomes for o in part]
    own = {s.target: s for s in EXERCISES[name].shortcuts} if name in EXERCISES else {}
    for outcome in everything:
        if outcome.shortcut in own:
            return CheckResult(name, 0, max_points,
                               _shortcuts.refusal(name, own[outcome.shortcut].shown), ran)
        if outcome.not_written:
            msg = (f"{FAIL_MARK} {name}: 0/{max_points} points: `{name}` is not written yet "
                   f"(it raises NotImplementedError). Replace the line "
                   f"`raise NotImplementedError(...)` with your code, run that cell, then run "
                   f"this check again.")
            return CheckResult(name, 0, max_points, msg, ran)

    points = 0
    failures: list[str] = []
    for index, part in enumerate(parts):
        got = list(outcomes[index]) if index < len(outcomes) else []
        ok, report = _judge_part(name, part, got, compare)
        if ok:
            points += part.points
        else:
            failures.append(report)
    if not failures:
        msg = f"{PASS_MARK} {name} passed: {points}/{max_points} points, all {ran} cases right."
    else:
        head = (f"{FAIL_MARK} {name}: {points}/{max_points} points; "
                f"{len(failures)} of {len(parts)} parts failed.")
        msg = "\n".join([head] + failures)
    return CheckResult(name, points, max_points, msg, ran)


def _autograding() -> bool:
    return os.environ.get("NBGRADER_EXECUTION") == "autograde"


class _AutogradeResult(CheckResult):
    """A result shown as its points (nbgrader reads a number as partial credit)."""

    _ipython_display_ = None

    def __repr__(self) -> str:
        return str(self.points)


def _finish(result: CheckResult, quiet: bool, raise_on_fail: bool) -> CheckResult:
    if _autograding():
        if not quiet:
            print(result.message)
        return _AutogradeResult(result.exercise, result.points, result.max_points,
                                result.message, result.cases, True)
    if not quiet and (result.passed or not raise_on_fail):
        print(result.message)
        result._shown = True
    if raise_on_fail and not result.passed:
        raise ExerciseFailed(result)
    return result


def _judge_part(name: str, part: Part, outcomes: list[Outcome], compare: Compare
                ) -> tuple[bool, str]:
    """Judge one part; return (passed, report)."""
    first: tuple[int, Case, str, str | None] | None = None
    failed = 0
    for i, case in enumerate(part.cases):
        if i < len(outcomes):
            problem = judge_case(case, outcomes[i], compare)
        else:
            problem = Mismatch("not run: the check stopped before this case")
        if problem is not None:
            failed += 1
            if first is None:
                first = (i, case, problem.detail, problem.hint)
    if first is None:
        return True, ""
    i, case, detail, hint = first
    pts = f"{part.points} point{'s' if part.points != 1 else ''}"
    lines = [f"• {part.title} ({pts}): {failed} of {len(part.cases)} cases failed; "
             f"the first was case {i + 1}:",
             _indent(_call_text(name, case.kwargs), "    ")]
    if case.data.get("about"):
        lines.append(_indent(f"({case.data['about']})", "    "))
    lines += [_indent(detail, "    "),
             _indent("Hint: " + (hint or part.hint), "    ")]
    return False, "\n".join(lines)


def _is_instance(exc: BaseException, cls: type) -> bool:
    return isinstance(exc, cls) or bool(getattr(exc, "is_a", None) and exc.is_a(cls))


def _error_name(exc: BaseException) -> str:
    return getattr(exc, "type_name", None) or type(exc).__name__


def judge_case(case: Case, outcome: Outcome, compare: Compare) -> Mismatch | None:
    """Judge one outcome against its case (None: right)."""
    if outcome.shortcut:
        return Mismatch(f"expected {fmt(case.expected)}, but it called {outcome.shortcut}, "
                        f"which is not available while this sheet is graded")
    exc = outcome.error
    if exc is not None:
        if case.expects_error and _is_instance(exc, case.expected):
            check = case.data.get("check_error")     # e.g. the error's reason must be right
            return check(exc) if check else None
        if case.expects_error:
            return Mismatch(f"expected a {case.expected.__name__}, but it raised "
                            f"{_error_name(exc)}: {_short(exc)}",
                            case.data.get("wrong_error_hint"))
        return Mismatch(f"expected {fmt(case.expected)}, but it raised "
                        f"{_error_name(exc)}: {_short(exc)}",
                        case.data.get("error_hint"))
    got = outcome.value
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
