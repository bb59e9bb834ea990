"""Grade a folder of submitted exercise notebooks, each in a kernel of its own.

For every ``*.ipynb`` under the folder (checkpoints skipped):

1. Work out which exercises it should hold: from its file name (a released
   sheet's name, e.g. ``alice_ex01_kinematics_and_timing.ipynb``), else from
   ``metadata.scara_lab.exercises`` (written by ``release``), else from its
   check cells, else every exercise of the course.
2. Start a fresh kernel of the current Python environment (cwd: an empty
   temporary folder) and run the notebook's cells one by one, errors
   allowed, so that a cell that raises does not stop the ones after it.  A
   cell that runs longer than ``cell_timeout`` is interrupted and the next
   one runs; the notebook's cells and checks together get ``timeout``
   seconds, after which whatever is left scores zero.
3. Then, in the same kernel, run each exercise's checker on the student's
   function of that name (:func:`scara_lab.exercises._kernel.report`), which
   writes the result to a file: a missing function, a function that raises
   or returns nonsense all give a result with a message; a check that does
   not finish is interrupted and scores zero.

A file that is not a notebook, a kernel that dies or stops answering, all
end in zero rows with a message saying so, and grading goes on with the next
file.  One progress line per notebook; a summary at the end; a CSV with the
columns ``notebook, exercise, points, max_points, message``.

The time limits keep a grading run finite; they are not a sandbox.  A
submission runs with the grader's rights, so grade untrusted submissions in
a container or a throw-away account.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .._validate import as_scalar
from ._registry import EXERCISES, exercises_in

__all__ = ["COLUMNS", "NotebookGrade", "grade", "grade_notebook", "expected_exercises",
           "write_csv"]

COLUMNS = ("notebook", "exercise", "points", "max_points", "message")
TIMEOUT_ENAME = "GraderTimeout"
_CHECK_CALL = re.compile(r"\bcheck_(\w+)\s*\(")
# Errors a student's notebook raises by design while an exercise is not done;
# the checker's own message says all there is to say about them.
_EXPECTED_ERRORS = {"ExerciseFailed", "NotImplementedError", TIMEOUT_ENAME}
# Statuses from harmless to worst; a notebook keeps the worst that happened to it.
_SEVERITY = ("ok", "cell stopped", "time limit", "kernel stopped answering", "kernel died",
             "kernel did not start", "grader error")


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
    """

    notebook: str
    rows: list[dict[str, Any]]
    seconds: float
    status: str = "ok"
    notes: list[str] = field(default_factory=list)

    @property
    def points(self) -> int:
        """Points scored, over all its exercises."""
        return sum(int(r["points"]) for r in self.rows)

    @property
    def max_points(self) -> int:
        """Points there were to score."""
        return sum(int(r["max_points"]) for r in self.rows)


def expected_exercises(path: Path, nb: Any | None) -> tuple[str, ...]:
    """Which exercises a submission should contain (see the module docstring)."""
    names = exercises_in(path.stem)
    if names:
        return names
    if nb is not None:
        meta = nb.get("metadata", {}).get("scara_lab", {}).get("exercises")
        if isinstance(meta, list):
            known = tuple(n for n in meta if n in EXERCISES)
            if known:
                return known
        found: list[str] = []
        for cell in nb.get("cells", []):
            if cell.get("cell_type") == "code":
                for n in _CHECK_CALL.findall(str(cell.get("source", ""))):
                    if n in EXERCISES and n not in found:
                        found.append(n)
        if found:
            return tuple(found)
    return tuple(EXERCISES)


def _zero_rows(notebook: str, names: tuple[str, ...], message: str) -> list[dict[str, Any]]:
    return [{"notebook": notebook, "exercise": n, "points": 0,
             "max_points": EXERCISES[n].max_points, "message": message} for n in names]


def _kernel_manager_class():
    """An async kernel manager that always starts this Python environment's own kernel."""
    import ipykernel.kernelspec
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager
    from traitlets import default

    class _CurrentEnvSpecs(KernelSpecManager):
        def get_kernel_spec(self, kernel_name):  # noqa: ARG002 - always this environment
            return self.kernel_spec_class(resource_dir=ipykernel.kernelspec.RESOURCES,
                                          **ipykernel.kernelspec.get_kernel_dict())

    class _CurrentEnvKernelManager(AsyncKernelManager):
        @default("kernel_spec_manager")
        def _default_ksm(self):
            return _CurrentEnvSpecs(parent=self)

    return _CurrentEnvKernelManager


def _cell_errors(cell: Any) -> list[tuple[str, str]]:
    return [(o.get("ename", ""), o.get("evalue", "")) for o in cell.get("outputs", [])
            if o.get("output_type") == "error"]


def grade_notebook(path: str | os.PathLike, root: str | os.PathLike | None = None, *,
                   timeout: float = 120.0, cell_timeout: float = 60.0,
                   startup_timeout: float = 60.0) -> NotebookGrade:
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
    except Exception as exc:  # any unreadable file: JSON errors, wrong structure, bad bytes
        names = expected_exercises(path, None)
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return NotebookGrade(rel, _zero_rows(rel, names, f"not a notebook: {reason[:200]}"),
                             time.monotonic() - start, "not a notebook")

    names = expected_exercises(path, nb)
    work = Path(tempfile.mkdtemp(prefix="scara_grade_"))
    try:
        return _run(nb, rel, names, work, start, timeout, cell_timeout, startup_timeout)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run(nb: Any, rel: str, names: tuple[str, ...], work: Path, start: float, timeout: float,
         cell_timeout: float, startup_timeout: float) -> NotebookGrade:
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import DeadKernelError
    from nbclient.util import run_sync

    results_dir = work / ".results"
    results_dir.mkdir()
    timed_out: set[int] = set()

    def on_error(cell=None, cell_index=None, execute_reply=None, **_):
        if execute_reply and execute_reply.get("content", {}).get("ename") == TIMEOUT_ENAME:
            timed_out.add(cell_index)

    client = NotebookClient(
        nb,
        timeout=max(1, int(cell_timeout)),
        allow_errors=True,
        interrupt_on_timeout=True,
        error_on_timeout={"ename": TIMEOUT_ENAME, "evalue": "time limit", "traceback": []},
        startup_timeout=int(startup_timeout),
        iopub_timeout=4,
        record_timing=False,
        shutdown_kernel="immediate",
        kernel_manager_class=_kernel_manager_class(),
        resources={"metadata": {"path": str(work)}},
        on_cell_error=on_error,
    )
    env = dict(os.environ, MPLBACKEND="Agg", SCARA_LAB_GRADING="1")
    notes: list[str] = []
    status = "ok"
    results: dict[str, dict[str, Any]] = {}
    failed_checks: dict[str, str] = {}
    original_cells = len(nb.cells)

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
            # The checks, in the same kernel, on whatever the notebook defined.
            for name in names:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    failed_checks[name] = (f"not checked: the notebook's time limit of "
                                           f"{timeout:g} s was used up")
                    worsen("time limit")
                    continue
                target = results_dir / f"{name}.json"
                code = (f'__import__("scara_lab.exercises._kernel", fromlist=["report"])'
                        f'.report({name!r}, {str(target)!r})')
                check = nbformat.v4.new_code_cell(code)
                nb.cells.append(check)
                limit = min(cell_timeout, remaining)
                if not run_cell(check, len(nb.cells) - 1, limit):
                    failed_checks[name] = (f"the check did not finish within {limit:.0f} s: "
                                           f"`{name}` seems to run forever on some input (it "
                                           f"was interrupted)")
                    after_timeout(limit)
                    continue
                if target.exists():
                    results[name] = json.loads(target.read_text(encoding="utf-8"))
                else:
                    errors = "; ".join(f"{e}: {v}" for e, v in _cell_errors(check))
                    failed_checks[name] = f"the check gave no result ({errors or 'no output'})"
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
        if name in results:
            r = results[name]
            row = {"notebook": rel, "exercise": name, "points": int(r["points"]),
                   "max_points": int(r["max_points"]), "message": r["message"]}
        else:
            why = failed_checks.get(name) or f"not checked: {status}"
            row = {"notebook": rel, "exercise": name, "points": 0, "max_points": ex.max_points,
                   "message": f"✘ {name}: 0/{ex.max_points} points: {why}"}
        if row["points"] < row["max_points"] and note:
            row["message"] += f"\n(while running the notebook: {note})"
        rows.append(row)
    return NotebookGrade(rel, rows, time.monotonic() - start, status, notes)


def write_csv(rows: list[dict[str, Any]], out: str | os.PathLike) -> Path:
    """Write grade rows to ``out`` atomically, with exactly the columns :data:`COLUMNS`."""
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
          log: Callable[[str], None] | None = print) -> list[NotebookGrade]:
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

    Returns
    -------
    list of NotebookGrade
        In file-name order.

    Raises
    ------
    ValueError
        ``folder`` is not a folder, ``out`` is a folder, or a limit is not
        positive (all checked before any notebook runs).
    """
    root = Path(folder)
    if not root.is_dir():
        raise ValueError(f"`folder` {root} is not a folder of notebooks")
    if out is not None and Path(out).is_dir():
        raise ValueError(f"`out` {out} is a folder; give the CSV file to write, e.g. "
                         f"{Path(out) / 'grades.csv'}")
    timeout = as_scalar("timeout", timeout, positive=True, unit="s")
    cell_timeout = as_scalar("cell_timeout", cell_timeout, positive=True, unit="s")
    if isinstance(jobs, bool) or not isinstance(jobs, (int, np.integer)) or jobs < 1:
        raise ValueError(f"`jobs` must be a whole number of at least 1, got {jobs!r}")
    jobs = int(jobs)
    say = log or (lambda _line: None)
    paths = _submissions(root)
    t0 = time.monotonic()
    say(f"grading {len(paths)} notebook{'s' if len(paths) != 1 else ''} in {root} "
        f"(time limit {timeout:g} s per notebook, {cell_timeout:g} s per cell)")
    width = len(str(len(paths)))
    done = 0

    def one(path: Path) -> NotebookGrade:
        return grade_notebook(path, root, timeout=timeout, cell_timeout=cell_timeout)

    def progress(g: NotebookGrade) -> None:
        nonlocal done
        done += 1
        flag = "" if g.status == "ok" else f"  [{g.status}]"
        say(f"[{done:>{width}}/{len(paths)}] {g.notebook}: {g.points}/{g.max_points} points "
            f"in {g.seconds:.1f} s{flag}")

    grades: list[NotebookGrade] = []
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

    rows = [row for g in grades for row in g.rows]
    if out is not None:
        write_csv(rows, out)
    for line in summary(grades, time.monotonic() - t0):
        say(line)
    if out is not None:
        say(f"wrote {out} ({len(rows)} rows)")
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
