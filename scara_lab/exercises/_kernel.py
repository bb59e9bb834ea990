"""The grader's side inside a student's kernel: call the student's function, send back data.

After a submitted notebook's own cells have run, the grader executes, for
each exercise, one line in the same kernel::

    __import__("scara_lab.exercises._kernel", fromlist=["run"]).run("ik", '<cases as JSON>')

which looks the student's function up in the notebook's namespace, calls it
on each case's arguments (a copy each time) and publishes what came back,
value or error, as plain JSON (:mod:`scara_lab.exercises._codec`) in one
output of type :data:`MIME`.  The cases hold arguments only: the expected
answers, the seed they were drawn from, the points and the verdict stay in
the grader's process, so whatever this module (or a notebook that replaces
it) sends back is only ever the student's answer.
"""

from __future__ import annotations

import json
import sys
from typing import Any

from . import _codec
from ._framework import Outcome, call_student

__all__ = ["run", "MIME", "encode_outcome"]

MIME = "application/x-scara-lab-outcomes"


def _user_namespace() -> dict[str, Any]:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - the grader always runs an IPython kernel
        get_ipython = None
    shell = get_ipython() if get_ipython else None
    if shell is not None:
        return shell.user_ns
    return vars(sys.modules["__main__"])


def encode_outcome(outcome: Outcome) -> dict[str, Any]:
    """One outcome as plain data."""
    if outcome.shortcut:
        return {"shortcut": str(outcome.shortcut)}
    if outcome.error is not None:
        return {"error": _codec.encode_error(outcome.error, outcome.not_written)}
    try:
        return {"value": _codec.encode(outcome.value)}
    except _codec.TooLarge as exc:
        return {"unreadable": f"the answer is too large to check: {exc}"}
    except Exception as exc:  # noqa: BLE001 - an answer whose own methods raise
        return {"unreadable": f"the answer could not be read ({type(exc).__name__}: {exc})"[:500]}


def _publish(data: dict[str, Any]) -> None:
    from IPython.display import publish_display_data
    publish_display_data({MIME: json.dumps(data, allow_nan=False)})


def run(name: str, payload: str) -> None:
    """Call the notebook's ``name`` on every case of ``payload`` and publish the outcomes.

    ``payload`` is a JSON list of parts, each a list of encoded keyword
    arguments.  Calling stops at the first case that shows the exercise is
    not written or uses a refused shortcut.
    """
    func = _user_namespace().get(name)
    if func is None:
        _publish({"exercise": name, "missing": True})
        return
    if not callable(func):
        _publish({"exercise": name, "not_callable": type(func).__name__})
        return
    parts = json.loads(payload)
    out: list[list[dict[str, Any]]] = []
    stop = False
    for part in parts:
        done = []
        for encoded in part:
            outcome = call_student(func, _codec.decode(encoded))
            done.append(encode_outcome(outcome))
            if outcome.not_written or outcome.shortcut:
                stop = True
                break
        out.append(done)
        if stop:
            break
    _publish({"exercise": name, "outcomes": out})
