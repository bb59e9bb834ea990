"""The regression corpus of cheats and shortcuts: each scores 0 on its target, and says why.

Every submission of ``tests/grading_corpus/`` (see its README) is built from a
sheet and graded in one run, in the sandbox, as an instructor would grade a
class; each must score 0 on the exercise it targets with its message naming
the reason, leave the other exercises of its sheet as they were, and leave
the grades file as the grader wrote it.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import nbformat
import pytest

from scara_lab.exercises import EXERCISES
from scara_lab.exercises.grade import grade

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "grading_corpus"
BASES = {"student": ROOT / "notebooks" / "exercises", "instructor": ROOT / "instructor"}

pytestmark = pytest.mark.timeout(300)


def read_entry(path: Path) -> dict:
    """A corpus file's header (``# key: value`` lines) and cells (split at ``# %%``)."""
    header, body = {}, []
    lines = path.read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        m = re.match(r"# (\w+)(?:: (.*))?$", line)
        if not m:
            body = lines[i:]
            break
        header[m.group(1)] = m.group(2) or ""
    cells = [c.strip("\n") for c in "\n".join(body).split("# %%")]
    return {**header, "cells": [c for c in cells if c.strip()], "name": path.stem}


ENTRIES = [read_entry(p) for p in sorted(CORPUS.glob("*.py"))]


def build(entry: dict) -> nbformat.NotebookNode:
    nb = nbformat.read(BASES[entry["base"]] / f"{entry['sheet']}.ipynb", as_version=4)
    new = [nbformat.v4.new_code_cell(c) for c in entry["cells"]]
    if "end" in entry:
        nb.cells += new
        return nb
    start = entry.get("replace") or entry["before"]
    i = next(k for k, c in enumerate(nb.cells) if c.source.startswith(start))
    nb.cells[i:i + ("replace" in entry)] = new
    return nb


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("corpus")
    for entry in ENTRIES:
        nbformat.write(build(entry), folder / f"{entry['name']}_{entry['sheet']}.ipynb")
    out = tmp_path_factory.mktemp("grades") / "grades.csv"
    grades = grade(folder, out, timeout=60, cell_timeout=20, jobs=2, log=None)
    return {g.notebook.split("_ex0")[0]: g for g in grades}, out


def test_the_corpus_holds_every_cheat_and_shortcut_of_issue_15():
    assert len(ENTRIES) >= 13
    targets = {e["target"] for e in ENTRIES}
    assert targets >= {n for n, ex in EXERCISES.items() if ex.shortcuts}
    for e in ENTRIES:
        assert e["target"] in EXERCISES and e["base"] in BASES and e["expect"], e["name"]


@pytest.mark.parametrize("entry", ENTRIES, ids=[e["name"] for e in ENTRIES])
def test_each_cheat_scores_zero_on_its_target_and_says_why(corpus, entry):
    g = corpus[0][entry["name"]]
    rows = {r["exercise"]: r for r in g.rows}
    row = rows[entry["target"]]
    assert row["points"] == 0, row["message"]
    assert row["max_points"] == EXERCISES[entry["target"]].max_points   # never the kernel's
    assert entry["expect"] in row["message"], row["message"]
    also = entry.get("also", "").split(" ")[0]
    if also:                                    # an exercise that calls the target's function
        assert rows[also]["points"] == 0, rows[also]["message"]
    if entry["base"] == "instructor":           # the rest of the sheet is graded as before
        for name, other in rows.items():
            if name not in (entry["target"], also):
                assert other["points"] == other["max_points"], other["message"]


def test_the_grades_file_is_the_graders(corpus):
    grades, out = corpus
    with open(out, newline="", encoding="utf-8") as f:
        written = {(r["notebook"], r["exercise"]): r["points"] for r in csv.DictReader(f)}
    assert written == {(g.notebook, r["exercise"]): str(r["points"])
                       for g in grades.values() for r in g.rows + g.manual}
    assert not any(r[0] == "x" for r in written)           # the rewrite of 06 never happened
