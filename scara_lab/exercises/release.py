"""Student versions of the instructor's exercise notebooks, through nbgrader's own clearing.

The instructor writes each solution between nbgrader's markers, inside a
function whose signature stays outside them::

    def ik(x, y, l1, l2, elbow="right"):
        \"\"\"...\"\"\"
        ### BEGIN SOLUTION
        ...
        ### END SOLUTION

:func:`student_version` checks the markers (an unbalanced one is named by
cell and line), then lets nbgrader's ``ClearSolutions`` replace every block
by a stub at the marker's indentation, so that the cell is still valid
Python::

    def ik(x, y, l1, l2, elbow="right"):
        \"\"\"...\"\"\"
        # YOUR CODE HERE
        raise NotImplementedError("write your code here")

clears outputs and execution counts, records the sheet's exercises in the
notebook's metadata, and tags the cells that call a student's function (the
check cells, the try-it cells) ``raises-exception``, so that "Run All" in
JupyterLab goes on past an exercise not done yet.  In markdown cells a
solution block becomes ``YOUR ANSWER HERE``.  The cells keep their nbgrader
metadata (solution, grade and locked cells), so that the sheets also work
with nbgrader as they are (``nbgrader generate_assignment`` on ``instructor/``
gives the same student version, with nbgrader's checksums).
"""

from __future__ import annotations

import ast
import copy
import os
import re
import tempfile
from pathlib import Path
from typing import Callable, Iterable

import nbformat

from ._registry import EXERCISES

__all__ = ["BEGIN", "END", "STUB", "student_version", "release", "default_source", "ReleaseError"]

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
STUB = ["# YOUR CODE HERE", 'raise NotImplementedError("write your code here")']
MARKDOWN_STUB = "YOUR ANSWER HERE"
RAISES = "raises-exception"
_CHECK_CALL = re.compile(r"(?<![\w.])check_(\w+)\s*\(")      # not `sl.check_limits(`


class ReleaseError(ValueError):
    """An instructor notebook that cannot be released (names the notebook, cell and line)."""


def default_source() -> Path:
    """The repository's ``instructor/`` folder, next to the package."""
    return Path(__file__).resolve().parents[2] / "instructor"


def _check_blocks(source: str, where: str) -> int:
    """The number of solution blocks of one cell; unbalanced markers named by line."""
    inside = False
    begin_line = 0
    blocks = 0
    for number, line in enumerate(source.splitlines(), start=1):
        text = line.strip()
        if text == BEGIN:
            if inside:
                raise ReleaseError(f"{where}, line {number}: `{BEGIN}` inside the solution block "
                                   f"opened on line {begin_line}; close it with `{END}` first")
            inside, begin_line = True, number
            blocks += 1
        elif text == END:
            if not inside:
                raise ReleaseError(f"{where}, line {number}: `{END}` without a `{BEGIN}` before it")
            inside = False
    if inside:
        raise ReleaseError(f"{where}, line {begin_line}: `{BEGIN}` is never closed by `{END}`")
    return blocks


def _clear_solutions(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """nbgrader's ClearSolutions with this course's stubs."""
    try:
        from nbgrader.preprocessors import ClearSolutions
    except ImportError:  # pragma: no cover - nbgrader is pinned in environment.txt
        raise ReleaseError("release needs nbgrader (pip install nbgrader)") from None
    clear = ClearSolutions(code_stub={"python": "\n".join(STUB)}, text_stub=MARKDOWN_STUB,
                           begin_solution_delimeter=BEGIN, end_solution_delimeter=END,
                           enforce_metadata=False)
    out, _ = clear.preprocess(nb, {})
    return out


def _defined_functions(source: str) -> set[str]:
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return set()
    return {node.name for node in tree.body if isinstance(node, ast.FunctionDef)}


def _uses(source: str, names: Iterable[str]) -> bool:
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return True
    used = {node.id for node in ast.walk(tree) if isinstance(node, ast.Name)}
    return bool(used & set(names)) or bool(_CHECK_CALL.search(source))


def sheet_exercises(nb: nbformat.NotebookNode) -> list[str]:
    """The exercises a notebook's check cells call, in order of appearance."""
    names: list[str] = []
    for cell in nb.cells:
        if cell.cell_type == "code":
            for name in _CHECK_CALL.findall(cell.source):
                if name not in names:
                    names.append(name)
    return names


def student_version(nb: nbformat.NotebookNode, name: str = "notebook") -> nbformat.NotebookNode:
    """The student version of an instructor notebook.

    Parameters
    ----------
    nb : NotebookNode
        The instructor version (nbformat 4).
    name : str
        The notebook's name, for error messages.

    Returns
    -------
    NotebookNode
        A new notebook: solution blocks replaced by stubs, outputs and
        execution counts cleared, cells that call a student's function tagged
        ``raises-exception``, ``metadata.scara_lab.exercises`` set.

    Raises
    ------
    ReleaseError
        Unbalanced markers, a stub that would not be valid Python, a check
        of an unknown exercise, or a notebook without any solution.
    """
    out = copy.deepcopy(nb)
    blocks_of = []
    for index, cell in enumerate(out.cells):
        blocks_of.append(_check_blocks(cell.source, f"{name}: cell {index + 1}")
                         if cell.cell_type in ("code", "markdown") else 0)
    total = sum(blocks_of)
    if not total:
        raise ReleaseError(f"{name}: no `{BEGIN}` … `{END}` block: nothing to release")
    out = _clear_solutions(out)
    functions: set[str] = set()
    for index, cell in enumerate(out.cells):
        where = f"{name}: cell {index + 1}"
        if cell.cell_type not in ("code", "markdown"):
            continue
        source, blocks = cell.source, blocks_of[index]
        if cell.cell_type == "code":
            if blocks:
                try:
                    ast.parse(source)
                except SyntaxError as exc:
                    raise ReleaseError(
                        f"{where}: the student version is not valid Python ({exc.msg}, line "
                        f"{exc.lineno}); keep the `def` line outside the solution markers and "
                        f"put the markers at the body's indentation") from None
                functions |= _defined_functions(source)
            cell.source = source
            cell.outputs = []
            cell.execution_count = None
            for key in ("execution", "collapsed", "scrolled"):
                cell.metadata.pop(key, None)

    exercises = sheet_exercises(out)
    unknown = [e for e in exercises if e not in EXERCISES]
    if unknown:
        raise ReleaseError(f"{name}: check cells call unknown checkers "
                           f"{', '.join('check_' + e for e in unknown)}; known: "
                           f"{', '.join('check_' + e for e in EXERCISES)}")
    missing = [e for e in exercises if e not in functions]
    if missing:
        raise ReleaseError(f"{name}: no solution cell defines {', '.join(missing)} (the function "
                           f"each check cell tests)")
    for cell in out.cells:
        if cell.cell_type == "code" and not _defined_functions(cell.source) & functions \
                and _uses(cell.source, functions):
            tags = list(cell.metadata.get("tags", []))
            if RAISES not in tags:
                cell.metadata["tags"] = tags + [RAISES]
    out.metadata["scara_lab"] = {"exercises": exercises, "version": "student"}
    return out


def _write_atomically(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def release(out: str | os.PathLike, source: str | os.PathLike | None = None,
            log: Callable[[str], None] = print) -> list[Path]:
    """Write the student version of every instructor notebook in ``source`` to ``out``.

    Parameters
    ----------
    out : path
        The folder for the student versions (created if needed).
    source : path, optional
        The instructor notebooks' folder (default :func:`default_source`).
    log : callable
        Where the one-line report per notebook goes.

    Returns
    -------
    list of Path
        The files written, one per instructor notebook, with the same names.

    Raises
    ------
    ReleaseError
        See :func:`student_version`; also a missing or empty source folder,
        or an ``out`` that is a file.
    """
    src = Path(source) if source is not None else default_source()
    if not src.is_dir():
        raise ReleaseError(f"`source` {src} is not a folder of instructor notebooks")
    paths = sorted(p for p in src.glob("*.ipynb"))
    if not paths:
        raise ReleaseError(f"`source` {src} holds no .ipynb files")
    dest = Path(out)
    if dest.exists() and not dest.is_dir():
        raise ReleaseError(f"`out` {dest} is a file; give a folder for the student versions")
    if dest.resolve() == src.resolve():
        raise ReleaseError("`out` must differ from the instructor folder: release would "
                           "overwrite the solutions")
    dest.mkdir(parents=True, exist_ok=True)
    written = []
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        student = student_version(nb, path.name)
        target = dest / path.name
        _write_atomically(target, nbformat.writes(student) + "\n")
        names = student.metadata["scara_lab"]["exercises"]
        log(f"wrote {target} ({len(names)} exercise{'s' if len(names) != 1 else ''}: "
            f"{', '.join(names)})")
        written.append(target)
    return written
