"""The grader's side inside a student's kernel: check one exercise, write its result.

After a submitted notebook's own cells have run, the grader executes, for
each exercise, one line in the same kernel::

    __import__("scara_lab.exercises._kernel", fromlist=["report"]).report("ik", "/tmp/.../ik.json")

which looks the student's function up in the notebook's namespace, runs the
checker on it quietly and writes the result as JSON (atomically).  Whatever
the notebook did before (a cell that raised, a function that is missing or
was never defined because its cell failed), this call gives a result; only a
check that never finishes gives none, and the grader then reports the time
limit.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from ._framework import CheckResult, FAIL_MARK
from ._registry import EXERCISES

__all__ = ["report", "check_in_namespace"]


def _user_namespace() -> dict[str, Any]:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - the grader always runs an IPython kernel
        get_ipython = None
    shell = get_ipython() if get_ipython else None
    if shell is not None:
        return shell.user_ns
    return vars(sys.modules["__main__"])


def check_in_namespace(name: str, namespace: dict[str, Any]) -> CheckResult:
    """Run exercise ``name``'s checker on the function of that name in ``namespace``."""
    from .. import exercises as package  # the checkers, never the notebook's own names

    ex = EXERCISES[name]
    func = namespace.get(name)
    if func is None:
        return CheckResult(name, 0, ex.max_points,
                           f"{FAIL_MARK} {name}: 0/{ex.max_points} points: the notebook defines "
                           f"no function `{name}`. Keep the cell that starts with "
                           f"`def {name}(`, and make sure it runs without an error.")
    checker = getattr(package, ex.checker)
    try:
        return checker(func, quiet=True, raise_on_fail=False)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 - SystemExit from student code counts as a failure
        return CheckResult(name, 0, ex.max_points,
                           f"{FAIL_MARK} {name}: 0/{ex.max_points} points: the check could not "
                           f"run ({type(exc).__name__}: {exc}).")


def report(name: str, path: str) -> None:
    """Check exercise ``name`` in this kernel's namespace and write the result to ``path``."""
    result = check_in_namespace(name, _user_namespace())
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        json.dump({**result.as_row(), "cases": result.cases}, f, ensure_ascii=False)
    os.replace(tmp, target)
