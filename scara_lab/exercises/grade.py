"""Grade a folder of submitted exercise notebooks, each in a sandboxed kernel of its own.

For every ``*.ipynb`` under the folder (checkpoints skipped):

1. Work out which exercises it should hold: from its file name (a released
   sheet's name, e.g. ``alice_ex01_kinematics_and_timing.ipynb``), else from
   ``metadata.scara_lab.exercises`` (written by ``release``), else from its
   check cells, else every exercise of the course; a sheet named any way
   brings in all its exercises.  Their names and points come from the
   grader's registry (:data:`scara_lab.exercises.EXERCISES`).
2. Read each exercise's function in the notebook's source, with the
   top-level definitions it refers to, for the library shortcuts that
   would solve it (:mod:`scara_lab.exercises._shortcuts`): a use scores 0.
3. Start a fresh kernel in a sandbox (:mod:`scara_lab.exercises._sandbox`:
   bubblewrap; no network, only its working copy writable, memory and
   process limits, everything it starts killed at the end), in which the
   shortcuts are tripwires from the start, and run the notebook's cells one
   by one, errors allowed.  A cell that runs longer than ``cell_timeout`` is
   interrupted and the next one runs; the notebook's cells and checks
   together get ``timeout`` seconds.
4. Stop any process the notebook left running; then, for each exercise,
   draw its cases *in the grader's process* from a seed the kernel never
   sees, send the kernel their arguments only, let it call the student's
   function on each (:func:`scara_lab.exercises._kernel.run`), and take back
   plain, size-bounded JSON: what each call returned or raised.  The answers
   are compared with the reference here, by the same code that gives the
   tutor's messages in a student's session (:func:`scara_lab.exercises._framework.judge`).
   Nothing the kernel writes is read as a score.

A file that is not a notebook, a kernel that dies or stops answering, all
end in zero rows with a message saying so, and grading goes on with the next
file.  One progress line per notebook; a summary at the end; a CSV with the
columns ``notebook, exercise, points, max_points, message``.

The instructor's kit also has written questions, graded by hand
(``docs/teaching/written_questions.csv``, :func:`read_questions`): after the
checker rows of each sheet a notebook should hold, the CSV has one row per
written question of that sheet, its ``points`` left blank for the instructor,
its ``max_points`` from the questions' file and the message
``manual: <title> (docs/teaching/questions.md)``.

Without bubblewrap, :func:`grade` refuses to run (and says how to install it)
unless given ``unsafe=True``, which runs the kernels with the grader's own
rights: the scores still cannot be forged, but a submission could read or
write anything the grader can.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import secrets
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._validate import as_scalar
from . import _codec, _sandbox, _shortcuts
from ._framework import FAIL_MARK, CheckResult, Outcome, Part, judge
from ._kernel import MIME
from ._registry import EXERCISES, NOTEBOOKS, exercises_in, shortcuts_of

__all__ = ["COLUMNS", "NotebookGrade", "GradeError", "Cases", "WrittenQuestion", "grade",
           "grade_notebook", "expected_exercises", "read_questions", "default_questions",
           "write_csv"]

COLUMNS = ("notebook", "exercise", "points", "max_points", "message")
TIMEOUT_ENAME = "GraderTimeout"
_CHECK_CALL = re.compile(r"(?<![\w.])check_(\w+)\s*\(")      # not `sl.check_limits(`
_DEF = re.compile(r"^def (\w+)\(", re.M)
# Errors a student's notebook raises by design while an exercise is not done;
# the checker's own message says all there is to say about them.
_EXPECTED_ERRORS = {"ExerciseFailed", "NotImplementedError", TIMEOUT_ENAME, "ShortcutRefused"}
#: Characters of output the notebook's own cells may produce (more is dropped, not stored).
OUTPUT_BUDGET = 2_000_000
#: Characters of one check's answers (a larger one is refused unread).
ANSWER_LIMIT = 16_000_000
# Statuses from harmless to worst; a notebook keeps the worst that happened to it.
_SEVERITY = ("ok", "cell stopped", "time limit", "kernel stopped answering", "kernel died",
             "kernel did not start", "grader error")


class GradeError(ValueError):
    """Grading cannot start (bad arguments, no sandbox); nothing was graded."""


class Cases:
    """Each exercise's cases for one grading run, drawn once from the run's secret seed.

    The grader builds them in its own process (files the cases need go to a
    folder no kernel sees) and shares them between notebooks and threads.
    """

    def __init__(self, seed: int | None = None, folder: Path | None = None) -> None:
        self.seed = secrets.randbits(62) if seed is None else int(seed)
        self._own = folder is None
        self.folder = Path(folder) if folder is not None else \
            Path(tempfile.mkdtemp(prefix="scara_cases_"))
        self._parts: dict[str, list[Part]] = {}
        self._lock = threading.Lock()

    def parts(self, name: str) -> list[Part]:
        from ._specs import grader_parts
        with self._lock:
            if name not in self._parts:
                self._parts[name] = grader_parts(name, self.seed, self.folder / name)
            return self._parts[name]

    def files(self, name: str) -> Path:
        """The folder of exercise ``name``'s case files (maybe empty)."""
        self.parts(name)
        return self.folder / name

    def cleanup(self) -> None:
        if self._own:
            shutil.rmtree(self.folder, ignore_errors=True)


@dataclass(frozen=True)
class WrittenQuestion:
    """A written question of the instructor's kit, graded by hand.

    Attributes
    ----------
    id : str
        E.g. ``"w01.1"`` (the grades' ``exercise`` column).
    sheet : str
        The stem of the exercise sheet it belongs to ("" for none yet).
    max_points : int
        What it is worth.
    title : str
        Its title in the questions' document.
    document : str
        Where its model answer and rubric are, for the message.
    """

    id: str
    sheet: str
    max_points: int
    title: str
    document: str = "docs/teaching/questions.md"

    def row(self, notebook: str) -> dict[str, Any]:
        """Its row in the grades of ``notebook``: points blank, marked ``manual``."""
        return {"notebook": notebook, "exercise": self.id, "points": "",
                "max_points": self.max_points, "message": f"manual: {self.title} ({self.document})"}


def default_questions() -> Path:
    """The kit's ``docs/teaching/written_questions.csv``, next to the package."""
    return Path(__file__).resolve().parents[2] / "docs" / "teaching" / "written_questions.csv"


QUESTION_COLUMNS = ("id", "lesson", "sheet", "max_points", "title")


def read_questions(path: str | os.PathLike | None = None) -> list[WrittenQuestion]:
    """The written questions of a CSV with the columns ``id, lesson, sheet, max_points, title``.

    Parameters
    ----------
    path : path, optional
        The CSV (default :func:`default_questions`; when that file is absent,
        as in an installed package without the kit, there are none).

    Returns
    -------
    list of WrittenQuestion
        In the file's order.

    Raises
    ------
    GradeError
        A missing file (given explicitly), other columns, or a row with an
        empty or repeated id, points that are not a positive whole number,
        or a sheet that is not one of the course's (naming the line).
    """
    default = path is None
    source = default_questions() if default else Path(path)
    if not source.is_file():
        if default:
            return []
        raise GradeError(f"`questions` {source} is not a file (a CSV with the columns "
                         f"{', '.join(QUESTION_COLUMNS)})")
    document = ("docs/teaching/questions.md" if default
                else str(source.with_name("questions.md")))
    try:
        with open(source, newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise GradeError(f"`questions` {source} cannot be read: {exc}") from None
    if not rows or tuple(c.strip() for c in rows[0]) != QUESTION_COLUMNS:
        raise GradeError(f"{source} line 1: the columns must be {', '.join(QUESTION_COLUMNS)}, "
                         f"got {', '.join(rows[0]) if rows else 'nothing'}")
    out: list[WrittenQuestion] = []
    seen: set[str] = set()
    for number, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) != len(QUESTION_COLUMNS):
            raise GradeError(f"{source} line {number}: expected {len(QUESTION_COLUMNS)} fields "
                             f"({', '.join(QUESTION_COLUMNS)}), got {len(row)}")
        qid, _lesson, sheet, points, title = (cell.strip() for cell in row)
        if not qid or qid in seen:
            raise GradeError(f"{source} line {number}: the id {qid!r} is "
                             f"{'empty' if not qid else 'given twice'}")
        seen.add(qid)
        if not points.isdigit() or int(points) < 1:
            raise GradeError(f"{source} line {number}: max_points of {qid} must be a positive "
                             f"whole number, got {points!r}")
        if sheet and sheet not in NOTEBOOKS:
            raise GradeError(f"{source} line {number}: {qid}'s sheet {sheet!r} is not a sheet of "
                             f"the course (known: {', '.join(NOTEBOOKS)}; empty for none)")
        out.append(WrittenQuestion(qid, sheet, int(points), title, document))
    return out


@dataclass
class NotebookGrade:
    """The grade of one submitted file.

    Attributes
    ----------
    notebook : str
        The file's path relative to the graded folder.
    rows : list of dict
        One per exercise, with the CSV's columns.
    seconds : float
        Wall time spent on it, kernel start included.
    status : str
        ``"ok"``; ``"cell stopped"`` (a cell or check ran past ``cell_timeout``
        and was interrupted); ``"time limit"`` (the notebook's ``timeout`` ran
        out); ``"not a notebook"``; ``"kernel died"``; ``"kernel stopped
        answering"``; ``"kernel did not start"``; ``"grader error"``.
    notes : list of str
        What went wrong while running the notebook's own cells.
    manual : list of dict
        The rows of the written questions of its sheets (points blank, for
        the instructor), with the CSV's columns and the ``sheet`` they follow.
    """

    notebook: str
    rows: list[dict[str, Any]]
    seconds: float
    status: str = "ok"
    notes: list[str] = field(default_factory=list)
    manual: list[dict[str, Any]] = field(default_factory=list)

    def add_questions(self, questions: list[WrittenQuestion]) -> None:
        """Set :attr:`manual`: a row per written question of the sheets its rows belong to."""
        sheets = dict.fromkeys(EXERCISES[r["exercise"]].notebook for r in self.rows)
        self.manual = [{**q.row(self.notebook), "sheet": q.sheet}
                       for sheet in sheets for q in questions if q.sheet == sheet]

    def csv_rows(self) -> list[dict[str, Any]]:
        """Its rows for the CSV: each sheet's checker rows, then that sheet's written questions."""
        out: list[dict[str, Any]] = []
        for i, row in enumerate(self.rows):
            out.append(row)
            sheet = EXERCISES[row["exercise"]].notebook
            following = self.rows[i + 1]["exercise"] if i + 1 < len(self.rows) else None
            if following is None or EXERCISES[following].notebook != sheet:
                out += [{k: m[k] for k in COLUMNS} for m in self.manual if m["sheet"] == sheet]
        return out

    @property
    def points(self) -> int:
        """Points scored, over all its exercises."""
        return sum(int(r["points"]) for r in self.rows)

    @property
    def max_points(self) -> int:
        """Points there were to score."""
        return sum(int(r["max_points"]) for r in self.rows)


def expected_exercises(path: Path, nb: Any | None) -> tuple[str, ...]:
    """Which exercises a submission should contain (see the module docstring).

    Whatever names a sheet (the file name, the metadata, a check cell) brings in
    every exercise of that sheet: a submission cannot leave one out by editing
    its metadata or deleting its check cell.
    """
    names = exercises_in(path.stem)
    if names:
        return names
    if nb is not None:
        meta = nb.get("metadata", {}).get("scara_lab", {}).get("exercises")
        found: list[str] = [n for n in meta if n in EXERCISES] if isinstance(meta, list) else []
        if not found:
            for cell in nb.get("cells", []):
                if cell.get("cell_type") == "code":
                    for n in _CHECK_CALL.findall(str(cell.get("source", ""))):
                        if n in EXERCISES and n not in found:
                            found.append(n)
        if found:
            sheets = list(dict.fromkeys(EXERCISES[n].notebook for n in found))
            return tuple(n for sheet in sheets for n in NOTEBOOKS[sheet])
    return tuple(EXERCISES)


def _zero_rows(notebook: str, names: tuple[str, ...], message: str) -> list[dict[str, Any]]:
    return [{"notebook": notebook, "exercise": n, "points": 0,
             "max_points": EXERCISES[n].max_points, "message": message} for n in names]


def _kernel_manager_class(command: list[str], ipc: Path, uid: int | None = None):
    """An async kernel manager that starts ``command`` (the graded kernel, maybe sandboxed),
    talking over Unix sockets in ``ipc`` (the sandbox has no network)."""
    from jupyter_client.kernelspec import KernelSpec, KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager
    from traitlets import default

    class _GradedSpecs(KernelSpecManager):
        def get_kernel_spec(self, kernel_name):  # noqa: ARG002 - always the graded kernel
            return KernelSpec(argv=list(command), display_name="graded", language="python",
                              interrupt_mode="message", resource_dir=str(ipc))

    class _GradedKernelManager(AsyncKernelManager):
        @default("kernel_spec_manager")
        def _default_ksm(self):
            return _GradedSpecs(parent=self)

        @default("transport")
        def _default_transport(self):
            return "ipc"

        @default("ip")
        def _default_ip(self):
            return str(ipc / "kernel")

        @default("connection_file")
        def _default_connection_file(self):
            return str(ipc / "connection.json")

        def write_connection_file(self, **kwargs):
            super().write_connection_file(**kwargs)
            _sandbox.hand_over(Path(self.connection_file), uid)

    return _GradedKernelManager


def _bounded_client_class():
    from nbclient import NotebookClient

    class _BoundedClient(NotebookClient):
        """Keeps at most :data:`OUTPUT_BUDGET` characters of output (the answers aside)."""

        budget = OUTPUT_BUDGET
        checks_from = 10**9          # cells from this index on are the grader's checks

        def output(self, outs, msg, display_id, cell_index):
            content = msg.get("content", {})
            data = content.get("data", {})
            if cell_index >= self.checks_from and MIME in data:
                return super().output(outs, msg, display_id, cell_index)   # the answers
            size = len(str(content.get("text", ""))) + sum(
                len(str(v)) for v in data.values()) + sum(
                len(str(v)) for v in content.get("traceback", []))
            self.budget -= size
            if self.budget < 0:
                return None
            return super().output(outs, msg, display_id, cell_index)

    return _BoundedClient


def _cell_errors(cell: Any) -> list[tuple[str, str]]:
    return [(o.get("ename", ""), o.get("evalue", "")) for o in cell.get("outputs", [])
            if o.get("output_type") == "error"]


def _answers(cell: Any) -> dict[str, Any] | None:
    """The last answers output of a check cell, parsed (None if there is none or it is bad)."""
    for out in reversed(cell.get("outputs", [])):
        if out.get("output_type") != "display_data":
            continue
        text = out.get("data", {}).get(MIME)
        if isinstance(text, str) and len(text) <= ANSWER_LIMIT:
            try:
                data = json.loads(text)
            except ValueError:
                return None
            return data if isinstance(data, dict) else None
    return None


def _outcome(data: Any) -> Outcome:
    """One case's answer from the kernel, as the judge reads it (bad data: an unreadable answer)."""
    if not isinstance(data, dict) or len(data) != 1:
        return Outcome(error=_codec.RemoteError(["GraderError"], "the answer was not readable"))
    (kind, body), = data.items()
    try:
        if kind == "value":
            return Outcome(value=_codec.decode(body))
        if kind == "error":
            err = _codec.decode_error(body)
            return Outcome(error=err, not_written=err.not_written and err.is_a(NotImplementedError))
        if kind == "shortcut":
            return Outcome(shortcut=str(body)[:200])
        if kind == "unreadable":
            return Outcome(error=_codec.RemoteError(["UnreadableAnswer"], str(body)[:300]))
    except _codec.TooLarge as exc:
        return Outcome(error=_codec.RemoteError(["UnreadableAnswer"],
                                                f"the answer could not be read: {exc}"))
    return Outcome(error=_codec.RemoteError(["GraderError"], "the answer was not readable"))


def _translate(value: Any, old: str, new: str) -> Any:
    """``value`` with paths under ``old`` moved under ``new`` (case files, as the kernel sees them)."""
    if isinstance(value, str) and value.startswith(old):
        return new + value[len(old):]
    if isinstance(value, dict):
        return {k: _translate(v, old, new) for k, v in value.items()}
    return value


def _payload(parts: list[Part], old: str, new: str) -> str:
    return json.dumps([[_codec.encode(_translate(c.kwargs, old, new)) for c in p.cases]
                       for p in parts], allow_nan=False)


def _stop_strays(km: Any, sandboxed: bool) -> int:
    """Kill every process of the notebook's but its kernel (before the checks run)."""
    import psutil

    process = getattr(getattr(km, "provisioner", None), "process", None)
    if process is None:
        return 0
    try:
        top = psutil.Process(process.pid)
        everything = top.children(recursive=True)
    except psutil.Error:
        return 0
    kernel = None
    if sandboxed:       # bwrap → bwrap (the namespace's first process) → the kernel
        inits = top.children()
        firsts = inits[0].children() if inits else []
        kernel = min(firsts, key=lambda p: p.create_time(), default=None) if firsts else None
        keep = {top.pid, kernel.pid if kernel else -1, inits[0].pid if inits else -1}
    else:
        keep = {top.pid}
    strays = [p for p in everything if p.pid not in keep]
    for p in strays:
        try:
            p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(strays, timeout=3)
    return len(strays)


def _zero_check(name: str, why: str) -> dict[str, Any]:
    ex = EXERCISES[name]
    return {"points": 0, "max_points": ex.max_points,
            "message": f"{FAIL_MARK} {name}: 0/{ex.max_points} points: {why}"}


def grade_notebook(path: str | os.PathLike, root: str | os.PathLike | None = None, *,
                   timeout: float = 120.0, cell_timeout: float = 60.0,
                   startup_timeout: float = 60.0, cases: Cases | None = None,
                   unsafe: bool = False, memory: int = _sandbox.DEFAULT_MEMORY,
                   processes: int = _sandbox.DEFAULT_PROCESSES,
                   hidden: tuple[Path, ...] = ()) -> NotebookGrade:
    """Grade one submitted file; never raises for anything the file does.

    Parameters
    ----------
    path : path
        The submission.
    root : path, optional
        The graded folder (the ``notebook`` column is relative to it).
    timeout : float
        Seconds for the notebook's cells and its checks together.
    cell_timeout : float
        Seconds for any one cell or check; a longer one is interrupted.
    startup_timeout : float
        Seconds for the kernel to start (not counted in ``timeout``).
    cases : Cases, optional
        The run's cases (default: fresh ones from a random seed).
    unsafe : bool
        Run the kernel without the sandbox (with the grader's rights).
    memory, processes : int
        The sandbox's limits: bytes of address space, processes.
    hidden : tuple of Path
        Folders the kernel must not see even where they lie inside what it
        can read (the grader's output folder, the submissions).

    Returns
    -------
    NotebookGrade
    """
    import nbformat

    start = time.monotonic()
    path = Path(path)
    rel = path.relative_to(root).as_posix() if root is not None else path.name

    try:
        nb = nbformat.read(path, as_version=4)
        if not isinstance(nb, dict) or not isinstance(nb.get("cells"), list):
            raise ValueError("no list of cells")
        for cell in nb.cells:
            if not isinstance(cell, dict) or "cell_type" not in cell:
                raise ValueError("a cell without a cell_type")
            cell.setdefault("metadata", nbformat.NotebookNode())
            if cell.cell_type == "code":
                cell.setdefault("outputs", [])
                if not isinstance(cell.get("source"), str):
                    raise ValueError("a code cell whose source is not text")
    except Exception as exc:  # any unreadable file: JSON errors, wrong structure, bad bytes
        names = expected_exercises(path, None)
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return NotebookGrade(rel, _zero_rows(rel, names, f"not a notebook: {reason[:200]}"),
                             time.monotonic() - start, "not a notebook")

    names = expected_exercises(path, nb)
    own_cases = cases is None
    cases = cases or Cases()
    work = Path(tempfile.mkdtemp(prefix="scara_grade_"))
    ipc = Path(tempfile.mkdtemp(prefix="scara_ipc_"))
    try:
        with (contextlib.nullcontext(None) if unsafe else _sandbox.sandbox_user()) as uid:
            _sandbox.hand_over(work, uid)
            _sandbox.hand_over(ipc, uid)
            return _run(nb, rel, names, work, ipc, start, timeout, cell_timeout,
                        startup_timeout, cases, unsafe, memory, processes, tuple(hidden), uid)
    finally:
        shutil.rmtree(work, ignore_errors=True)
        shutil.rmtree(ipc, ignore_errors=True)
        if own_cases:
            cases.cleanup()


def _command(names: tuple[str, ...], work: Path, ipc: Path, unsafe: bool, memory: int,
             processes: int, hidden: tuple[Path, ...], uid: int | None) -> list[str]:
    inner = [sys.executable, "-m", "scara_lab.exercises._graded_kernel"]
    for exercise, shortcut in shortcuts_of(names):
        inner += ["--block", f"{exercise}={shortcut.target}"]
    if unsafe:     # no sandbox; the memory limit still holds (the process limit would count
        # every process of the grader's user)
        return inner + ["--memory", str(int(memory)), "-f", "{connection_file}"]
    inner += ["--memory", str(int(memory)), "--processes", str(int(processes)),
              "-f", "{connection_file}"]
    return _sandbox.kernel_command(inner, work=work, ipc=ipc, hidden=list(hidden), uid=uid)


def _run(nb: Any, rel: str, names: tuple[str, ...], work: Path, ipc: Path, start: float,
         timeout: float, cell_timeout: float, startup_timeout: float, cases: Cases,
         unsafe: bool, memory: int, processes: int, hidden: tuple[Path, ...],
         uid: int | None) -> NotebookGrade:
    import nbformat
    from nbclient.exceptions import DeadKernelError
    from nbclient.util import run_sync

    timed_out: set[int] = set()

    def on_error(cell=None, cell_index=None, execute_reply=None, **_):
        if execute_reply and execute_reply.get("content", {}).get("ename") == TIMEOUT_ENAME:
            timed_out.add(cell_index)

    notes: list[str] = []
    status = "ok"
    rows_by_name: dict[str, dict[str, Any]] = {}

    # The source first: a shortcut found there scores 0 without a case run.
    sources = [c.source for c in nb.cells if c.cell_type == "code"]
    for name in names:
        found = _shortcuts.scan_notebook(sources, name)
        if found is not None:
            rows_by_name[name] = {"points": 0, "max_points": EXERCISES[name].max_points,
                                  "message": _shortcuts.refusal(name, found.shortcut.shown,
                                                                found.where)}

    client = _bounded_client_class()(
        nb,
        timeout=max(1, int(cell_timeout)),
        allow_errors=True,
        interrupt_on_timeout=True,
        error_on_timeout={"ename": TIMEOUT_ENAME, "evalue": "time limit", "traceback": []},
        startup_timeout=int(startup_timeout),
        iopub_timeout=4,
        record_timing=False,
        shutdown_kernel="immediate",
        kernel_manager_class=_kernel_manager_class(
            _command(names, work, ipc, unsafe, memory, processes, hidden, uid), ipc, uid),
        resources={"metadata": {"path": str(work)}},
        on_cell_error=on_error,
    )
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "HOME": str(work),
           "MPLBACKEND": "Agg", "SCARA_LAB_GRADING": "1", "LANG": "C.UTF-8",
           "TMPDIR": str(work), "JUPYTER_PLATFORM_DIRS": "1"}
    original_cells = len(nb.cells)
    client.checks_from = original_cells

    def worsen(new: str) -> None:
        nonlocal status
        if _SEVERITY.index(new) > _SEVERITY.index(status):
            status = new

    def run_cell(cell: Any, index: int, limit: float) -> bool:
        """Run one cell within ``limit`` s; False when it hit the limit (and was interrupted)."""
        client.timeout = max(1, int(limit + 0.999))
        client.execute_cell(cell, index)
        return index not in timed_out

    def after_timeout(limit: float) -> None:
        """An interrupted cell: carry on if the kernel answers, else shut it down."""
        worsen("time limit" if limit < cell_timeout else "cell stopped")
        probe = nbformat.v4.new_code_cell("pass")
        nb.cells.append(probe)
        if not run_cell(probe, len(nb.cells) - 1, 5):
            notes.append("the kernel did not respond to an interrupt, so it was shut down")
            worsen("kernel stopped answering")
            run_sync(client.km.shutdown_kernel)(now=True)
            raise DeadKernelError("the kernel stopped answering")

    try:
        # The kernel's own log (not the notebook's output, which comes over its channels)
        # would interleave with the progress lines.
        setup = client.setup_kernel(env=env, cwd=str(work), stderr=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL)
        try:
            setup.__enter__()
        except Exception as exc:
            msg = f"the kernel did not start: {type(exc).__name__}: {exc}"
            return NotebookGrade(rel, _zero_rows(rel, names, msg), time.monotonic() - start,
                                 "kernel did not start", [msg])
        deadline = time.monotonic() + timeout
        try:
            # The notebook's own cells, errors allowed.
            for index in range(original_cells):
                cell = nb.cells[index]
                if cell.cell_type != "code" or not cell.source.strip():
                    continue
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    notes.append(f"the time limit of {timeout:g} s was reached before cell "
                                 f"{index + 1}; the rest of the notebook did not run")
                    worsen("time limit")
                    break
                limit = min(cell_timeout, remaining)
                if not run_cell(cell, index, limit):
                    notes.append(f"cell {index + 1} was stopped after {limit:.0f} s")
                    after_timeout(limit)
                    continue
                for ename, evalue in _cell_errors(cell):
                    if ename not in _EXPECTED_ERRORS:
                        notes.append(f"cell {index + 1} raised {ename}: {evalue}"[:200])
                    elif ename == "ShortcutRefused" and set(_DEF.findall(cell.source)) & set(names):
                        # A try-it line is welcome to call the library; in a cell that also
                        # defines an exercise's function, the lines after it did not run.
                        notes.append(f"cell {index + 1} stopped at a library function this "
                                     f"sheet's grading refuses ({evalue})"[:300])
            if client.budget < 0:
                notes.append(f"the notebook printed more than {OUTPUT_BUDGET} characters; the "
                             f"rest was not kept")
            # Nothing the notebook started may run while its answers are taken.
            strays = _stop_strays(client.km, not unsafe)
            if strays:
                notes.append(f"{strays} process{'es' if strays != 1 else ''} the notebook "
                             f"started {'were' if strays != 1 else 'was'} stopped before the "
                             f"checks")
            # The checks: arguments go in, plain answers come out, the grader judges.
            for name in names:
                if name in rows_by_name:
                    continue
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    rows_by_name[name] = _zero_check(name, f"not checked: the notebook's time "
                                                     f"limit of {timeout:g} s was used up")
                    worsen("time limit")
                    continue
                parts = cases.parts(name)
                folder = cases.files(name)
                here = work / ".cases" / name
                if any(folder.iterdir()):
                    shutil.copytree(folder, here)
                    for item in [here, *here.rglob("*")]:
                        _sandbox.hand_over(item, uid)
                code = (f'__import__("scara_lab.exercises._kernel", fromlist=["run"])'
                        f'.run({name!r}, {_payload(parts, str(folder), str(here))!r})')
                check = nbformat.v4.new_code_cell(code)
                nb.cells.append(check)
                limit = min(cell_timeout, remaining)
                if not run_cell(check, len(nb.cells) - 1, limit):
                    rows_by_name[name] = _zero_check(
                        name, f"the check did not finish within {limit:.0f} s: `{name}` seems "
                              f"to run forever on some input (it was interrupted)")
                    after_timeout(limit)
                    continue
                rows_by_name[name] = _judged(name, parts, _answers(check), check)
        except DeadKernelError:
            if status != "kernel stopped answering":
                worsen("kernel died")
                notes.append("the kernel died (the notebook crashed or ended Python)")
        finally:
            try:
                setup.__exit__(None, None, None)
            except Exception:  # noqa: BLE001 - a dead kernel may not shut down cleanly
                pass
    except Exception as exc:  # the grader's own trouble with this file: report, go on
        worsen("grader error")
        notes.append(f"grading stopped: {type(exc).__name__}: {exc}")

    rows = []
    note = ("; ".join(notes))
    for name in names:
        ex = EXERCISES[name]
        row = {"notebook": rel, "exercise": name,
               **rows_by_name.get(name, _zero_check(name, f"not checked: {status}"))}
        if row["points"] < row["max_points"] and note:
            row["message"] += f"\n(while running the notebook: {note})"
        assert row["max_points"] == ex.max_points
        rows.append(row)
    return NotebookGrade(rel, rows, time.monotonic() - start, status, notes)


def _judged(name: str, parts: list[Part], answers: dict[str, Any] | None, cell: Any
            ) -> dict[str, Any]:
    """The row of one exercise from the kernel's answers, judged here."""
    from ._specs import SPECS

    ex = EXERCISES[name]
    if answers is None or answers.get("exercise") != name:
        errors = "; ".join(f"{e}: {v}" for e, v in _cell_errors(cell))
        return _zero_check(name, f"the check gave no answers ({errors or 'no output'})"[:400])
    if answers.get("missing"):
        return _zero_check(name, f"the notebook defines no function `{name}`. Keep the cell "
                                 f"that starts with `def {name}(`, and make sure it runs "
                                 f"without an error.")
    if "not_callable" in answers:
        return _zero_check(name, f"`{name}` is a {str(answers['not_callable'])[:60]}, not a "
                                 f"function.")
    raw = answers.get("outcomes")
    if not isinstance(raw, list):
        return _zero_check(name, "the check gave no answers")
    outcomes = [[_outcome(o) for o in part[:len(parts[i].cases)]]
                for i, part in enumerate(raw[:len(parts)]) if isinstance(part, list)]
    result: CheckResult = judge(name, parts, outcomes, SPECS[name].compare)
    return {"points": int(result.points), "max_points": ex.max_points, "message": result.message}


def write_csv(rows: list[dict[str, Any]], out: str | os.PathLike) -> Path:
    """Write grade rows to ``out`` atomically, with exactly the columns :data:`COLUMNS`
    (a written question's blank ``points`` stays blank)."""
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in COLUMNS})
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(buf.getvalue())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _submissions(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*.ipynb")
                  if ".ipynb_checkpoints" not in p.relative_to(folder).parts and p.is_file())


def grade(folder: str | os.PathLike, out: str | os.PathLike | None = None, *,
          timeout: float = 120.0, cell_timeout: float = 60.0, jobs: int = 1,
          log: Callable[[str], None] | None = print, unsafe: bool = False,
          seed: int | None = None, memory: int = _sandbox.DEFAULT_MEMORY,
          processes: int = _sandbox.DEFAULT_PROCESSES,
          questions: str | os.PathLike | None = None, manual: bool = True
          ) -> list[NotebookGrade]:
    """Grade every notebook under ``folder``; optionally write the CSV ``out``.

    Parameters
    ----------
    folder : path
        The submissions (searched recursively for ``*.ipynb``).
    out : path, optional
        Where to write the CSV (columns :data:`COLUMNS`, one row per
        notebook and exercise).
    timeout : float
        Seconds per notebook, its cells and checks together (kernel start
        not included).
    cell_timeout : float
        Seconds for any one cell or check.
    jobs : int
        Notebooks graded at the same time (each still in its own kernel).
    log : callable or None
        Receives the progress lines and the summary (None: silent).
    unsafe : bool
        Grade without the sandbox (when bubblewrap is not installed): the
        submissions run with the grader's rights.
    seed : int, optional
        The seed of the cases (default: a fresh secret one per run; give one
        to grade again with the same cases).
    memory, processes : int
        Each sandbox's limits: bytes of address space (default 2 GiB),
        processes (default 64).
    questions : path, optional
        The written questions (:func:`read_questions`; default the kit's
        ``docs/teaching/written_questions.csv``): each notebook's CSV rows
        get, after a sheet's checker rows, one ``manual`` row per question
        of that sheet.
    manual : bool
        Add those rows (False: the checkers' rows only).

    Returns
    -------
    list of NotebookGrade
        In file-name order (:attr:`NotebookGrade.manual` holds the written
        questions' rows).

    Raises
    ------
    GradeError
        ``folder`` is not a folder, ``out`` is a folder, a limit is not
        positive, the questions' file is bad, or bubblewrap is missing
        without ``unsafe`` (all checked before any notebook runs).
    """
    root = Path(folder)
    if not root.is_dir():
        raise GradeError(f"`folder` {root} is not a folder of notebooks")
    if out is not None and Path(out).is_dir():
        raise GradeError(f"`out` {out} is a folder; give the CSV file to write, e.g. "
                         f"{Path(out) / 'grades.csv'}")
    try:
        timeout = as_scalar("timeout", timeout, positive=True, unit="s")
        cell_timeout = as_scalar("cell_timeout", cell_timeout, positive=True, unit="s")
        memory = as_scalar("memory", memory, positive=True, unit="bytes")
    except ValueError as exc:
        raise GradeError(str(exc)) from None
    for what, value in (("jobs", jobs), ("processes", processes)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise GradeError(f"`{what}` must be a whole number of at least 1, got {value!r}")
    jobs = int(jobs)
    written = read_questions(questions) if manual else []
    if not unsafe:
        try:
            _sandbox.check()
        except _sandbox.SandboxUnavailable as exc:
            raise GradeError(str(exc)) from None
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise GradeError(f"`seed` must be a non-negative whole number, got {seed!r}")
    hidden = (root.resolve(),) + ((Path(out).resolve().parent,) if out is not None else ())
    say = log or (lambda _line: None)
    paths = _submissions(root)
    t0 = time.monotonic()
    say(f"grading {len(paths)} notebook{'s' if len(paths) != 1 else ''} in {root} "
        f"(time limit {timeout:g} s per notebook, {cell_timeout:g} s per cell; "
        + ("UNSAFE: no sandbox, submissions run with your rights)" if unsafe else
           f"sandboxed: no network, {memory / 2**30:g} GiB, {processes} processes)"))
    width = len(str(len(paths)))
    done = 0
    cases = Cases(seed)

    def one(path: Path) -> NotebookGrade:
        return grade_notebook(path, root, timeout=timeout, cell_timeout=cell_timeout,
                              cases=cases, unsafe=unsafe, memory=int(memory),
                              processes=int(processes), hidden=hidden)

    def progress(g: NotebookGrade) -> None:
        nonlocal done
        done += 1
        g.add_questions(written)
        flag = "" if g.status == "ok" else f"  [{g.status}]"
        say(f"[{done:>{width}}/{len(paths)}] {g.notebook}: {g.points}/{g.max_points} points "
            f"in {g.seconds:.1f} s{flag}")

    grades: list[NotebookGrade] = []
    try:
        if int(jobs) == 1:
            for path in paths:
                g = one(path)
                progress(g)
                grades.append(g)
        else:
            with ThreadPoolExecutor(max_workers=int(jobs)) as pool:
                futures = [pool.submit(one, p) for p in paths]
                for fut in futures:
                    g = fut.result()
                    progress(g)
                    grades.append(g)
    finally:
        cases.cleanup()

    rows = [row for g in grades for row in g.csv_rows()]
    if out is not None:
        write_csv(rows, out)
    for line in summary(grades, time.monotonic() - t0):
        say(line)
    if out is not None:
        by_hand = sum(len(g.manual) for g in grades)
        say(f"wrote {out} ({len(rows)} rows" + (f", {by_hand} of them written questions marked "
                                                f"manual, points left blank" if by_hand else "")
            + ")")
    return grades


def summary(grades: list[NotebookGrade], seconds: float) -> list[str]:
    """The end-of-run summary: totals, troubles, and the mean score per exercise."""
    lines = [f"graded {len(grades)} notebook{'s' if len(grades) != 1 else ''} in "
             f"{seconds:.1f} s: {sum(g.points for g in grades)}/"
             f"{sum(g.max_points for g in grades)} points in all"]
    if not grades:
        return lines
    full = sum(1 for g in grades if g.max_points and g.points == g.max_points)
    troubles: dict[str, list[str]] = {}
    for g in grades:
        if g.status != "ok":
            troubles.setdefault(g.status, []).append(g.notebook)
    lines.append(f"  full marks: {full} of {len(grades)}")
    for status, which in sorted(troubles.items()):
        lines.append(f"  {status}: {', '.join(which)}")
    per: dict[str, list[tuple[int, int]]] = {}
    for g in grades:
        for r in g.rows:
            per.setdefault(r["exercise"], []).append((int(r["points"]), int(r["max_points"])))
    for name, scores in per.items():
        mean = sum(p for p, _ in scores) / len(scores)
        lines.append(f"  {name}: mean {mean:.1f}/{scores[0][1]} over {len(scores)} "
                     f"notebook{'s' if len(scores) != 1 else ''}")
    return lines


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: python -m scara_lab.exercises grade FOLDER --out grades.csv")
