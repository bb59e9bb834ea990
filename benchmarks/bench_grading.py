"""Grading a class (issue 15): notebooks graded per minute at ``--jobs 2``, and the sandbox's cost.

A class is simulated by copies of the course's exercise sheets, half with the
solutions (``instructor/``), half as released (the stubs), graded by
:func:`scara_lab.exercises.grade.grade` exactly as ``python -m
scara_lab.exercises grade FOLDER --jobs 2`` does: a sandboxed kernel per
notebook, every exercise's cases judged in the grader.

1. Throughput against a class's time budget (issue 15's): 200 students with four sheets,
   800 notebooks, within an hour on a 2-core machine, is 4.5 s per notebook
   (14 notebooks per minute at least).  Ratio: the budget over our seconds
   per notebook (how many times faster than needed).  Goal: >= 1.0x.
2. The sandbox's cost: the same class graded with ``unsafe=True`` (no
   bubblewrap), the two runs interleaved.  Ratio: sandboxed / unsafe.
   Goal: <= 1.5x.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

from _common import Row
from scara_lab.exercises import NOTEBOOKS
from scara_lab.exercises.grade import grade

ROOT = Path(__file__).resolve().parents[1]
BUDGET_S = 3600.0 / 800          # seconds per notebook for 800 notebooks in an hour
JOBS = 2


def _class(folder: Path, copies: int) -> int:
    n = 0
    for k in range(copies):
        for stem in NOTEBOOKS:
            for version, where in (("solution", ROOT / "instructor"),
                                   ("stub", ROOT / "notebooks" / "exercises")):
                shutil.copy(where / f"{stem}.ipynb", folder / f"s{k:03d}_{version}_{stem}.ipynb")
                n += 1
    return n


def _timed(folder: Path, unsafe: bool) -> float:
    t0 = time.perf_counter()
    grades = grade(folder, None, jobs=JOBS, log=None, unsafe=unsafe, seed=15)
    elapsed = time.perf_counter() - t0
    bad = [g.notebook for g in grades if g.status != "ok"]
    if bad:
        raise RuntimeError(f"grading went wrong for {bad}")
    return elapsed


def run(quick: bool = False) -> list[Row]:
    copies, repeat = (1, 1) if quick else (3, 3)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        n = _class(folder, copies)
        sandboxed, unsafe = [], []
        for i in range(repeat):                  # interleaved: a busy machine slows both alike
            for safe in ((True, False) if i % 2 == 0 else (False, True)):
                (sandboxed if safe else unsafe).append(_timed(folder, unsafe=not safe))
    ours, base = statistics.median(sandboxed), statistics.median(unsafe)
    per_notebook = ours / n
    per_minute = 60.0 / per_notebook
    ratio = BUDGET_S / per_notebook
    return [
        Row(f"grade a class, --jobs {JOBS}, sandboxed ({n} notebooks)",
            "800 notebooks in an hour (4.5 s each)", ratio, ">= 1.0x", ratio >= 1.0,
            per_notebook, BUDGET_S, f"{per_minute:.1f} notebooks per minute"),
        Row(f"grade a class, --jobs {JOBS}: sandbox's cost ({n} notebooks)",
            "the same, --unsafe (no bubblewrap)", ours / base, "<= 1.5x", ours / base <= 1.5,
            ours, base),
    ]
