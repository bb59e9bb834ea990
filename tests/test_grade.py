"""The grader on a small folder of submissions, good and broken, each in its own sandboxed kernel.

One folder is graded once (several notebooks at a time) and the tests read
its results: the instructor versions score full marks, the student versions
zero with the checkers' messages, and the broken ones (a cell that raises,
one that never ends, a function that loops forever, a missing function, a
kernel that dies, a kernel that ignores interrupts, files that are not
notebooks) score zero on what they broke while everything else is still
graded.  The limits are short so the folder takes seconds; pytest-timeout
guards that grading always finishes.
"""

from __future__ import annotations

import csv
import json
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest

from scara_lab.exercises import EXERCISES, NOTEBOOKS
from scara_lab.exercises.__main__ import main
from scara_lab.exercises.grade import (COLUMNS, GradeError, NotebookGrade, grade, grade_notebook,
                                       read_questions)

ROOT = Path(__file__).resolve().parents[1]
INSTRUCTOR = ROOT / "instructor"
STUDENT = ROOT / "notebooks" / "exercises"
SHEET1, SHEET2 = "ex01_kinematics_and_timing", "ex02_splines_by_hand"
CELL_TIMEOUT = 6      # seconds: short, but far above what a good cell takes here


def _instructor(stem: str) -> nbformat.NotebookNode:
    return nbformat.read(INSTRUCTOR / f"{stem}.ipynb", as_version=4)


def _cell(nb, start: str) -> int:
    return next(i for i, c in enumerate(nb.cells) if c.source.startswith(start))


def _write(nb, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)


def _drop_uses_of(nb, name: str) -> None:
    """Remove the cells that call ``name`` (the try-it and check cells)."""
    nb.cells = [c for c in nb.cells if c.cell_type != "code" or f"def {name}(" in c.source
                or f"{name}(" not in c.source]


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("submissions")
    # The instructor versions (one in a student's subfolder) and the student versions; the
    # sheets whose checks run the simulated robot go to a folder with a longer cell limit.
    slow = tmp_path_factory.mktemp("submissions_slow")
    _write(_instructor(SHEET1), folder / "alice" / f"{SHEET1}.ipynb")
    for stem in NOTEBOOKS:
        where = folder if stem in (SHEET1, SHEET2) else slow
        if stem != SHEET1:
            _write(_instructor(stem), where / f"instructor_{stem}.ipynb")
        _write(nbformat.read(STUDENT / f"{stem}.ipynb", as_version=4),
               where / f"student_{stem}.ipynb")

    # A cell that raises before it defines ik: ik scores zero, move_duration is still graded.
    nb = _instructor(SHEET1)
    nb.cells[_cell(nb, "def ik(")].source = "1 / 0\n" + nb.cells[_cell(nb, "def ik(")].source
    _write(nb, folder / "raises.ipynb")

    # A cell that never ends: it is interrupted, and the rest of the notebook runs.
    nb = _instructor(SHEET1)
    nb.cells[_cell(nb, "for elbow in")].source = "while True:\n    pass"
    _write(nb, folder / "never_ends.ipynb")

    # A function that loops forever: its check is interrupted, the other exercise is graded.
    nb = _instructor(SHEET1)
    nb.cells[_cell(nb, "def move_duration(")].source = (
        "def move_duration(q0, qf, vmax, amax):\n    while True:\n        pass")
    _drop_uses_of(nb, "move_duration")
    _write(nb, folder / "loops.ipynb")

    # A missing function (its cell deleted).
    nb = _instructor(SHEET2)
    del nb.cells[_cell(nb, "def natural_accelerations(")]
    _write(nb, folder / "missing.ipynb")

    # A kernel that dies half-way, and one that ignores interrupts.
    nb = _instructor(SHEET1)
    nb.cells.insert(_cell(nb, "def move_duration("), nbformat.v4.new_code_cell(
        "import os\nos._exit(1)"))
    _write(nb, folder / "crashes.ipynb")
    nb = _instructor(SHEET1)
    nb.cells.insert(_cell(nb, "def move_duration("), nbformat.v4.new_code_cell(
        "import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\nwhile True:\n    pass"))
    _write(nb, folder / "deaf.ipynb")

    # Files that are not notebooks, a checkpoint and a note that are not graded.
    (folder / "not_json.ipynb").write_text("this is not a notebook\n", encoding="utf-8")
    (folder / f"bob_{SHEET2}.ipynb").write_text(json.dumps({"cells": 5}), encoding="utf-8")
    (folder / ".ipynb_checkpoints").mkdir()
    (folder / ".ipynb_checkpoints" / "old.ipynb").write_text("{}", encoding="utf-8")
    (folder / "notes.txt").write_text("not graded", encoding="utf-8")

    lines: list[str] = []
    out = folder / "grades.csv"
    with ThreadPoolExecutor(1) as pool:      # both folders at once, each in its own kernels
        later = pool.submit(grade, slow, None, timeout=120, cell_timeout=60, jobs=2, log=None)
        grades = grade(folder, out, timeout=60, cell_timeout=CELL_TIMEOUT, jobs=4,
                       log=lines.append)
        more = later.result()
    return {g.notebook: g for g in grades}, out, lines, {g.notebook: g for g in more}


def rows_of(graded, notebook):
    grades = {**graded[0], **graded[3]}
    return {r["exercise"]: r for r in grades[notebook].rows}


def full_marks(rows, name):
    return rows[name]["points"] == rows[name]["max_points"] == EXERCISES[name].max_points


pytestmark = pytest.mark.timeout(300)


def test_every_file_is_graded_once_and_the_others_are_skipped(graded):
    grades, _, _, slow = graded
    assert sorted(slow) == sorted(f"{who}_{s}.ipynb" for s in NOTEBOOKS if s not in (SHEET1, SHEET2)
                                  for who in ("instructor", "student"))
    assert sorted(grades) == sorted(
        [f"alice/{SHEET1}.ipynb", f"instructor_{SHEET2}.ipynb", f"student_{SHEET1}.ipynb",
         f"student_{SHEET2}.ipynb", "raises.ipynb", "never_ends.ipynb", "loops.ipynb", "missing.ipynb", "crashes.ipynb",
           "deaf.ipynb", "not_json.ipynb", f"bob_{SHEET2}.ipynb"])


def test_instructor_versions_score_full_marks(graded):
    assert len(NOTEBOOKS) >= 4 and sum(map(len, NOTEBOOKS.values())) >= 6
    for stem in NOTEBOOKS:
        notebook = f"alice/{stem}.ipynb" if stem == SHEET1 else f"instructor_{stem}.ipynb"
        rows = rows_of(graded, notebook)
        assert tuple(rows) == NOTEBOOKS[stem]
        for name in rows:
            assert full_marks(rows, name), rows[name]["message"]
            assert "passed" in rows[name]["message"]
        assert {**graded[0], **graded[3]}[notebook].status == "ok"


def test_student_versions_score_zero_with_helpful_messages(graded):
    for stem in NOTEBOOKS:
        rows = rows_of(graded, f"student_{stem}.ipynb")
        assert tuple(rows) == NOTEBOOKS[stem]
        for name, row in rows.items():
            assert row["points"] == 0 and row["max_points"] == EXERCISES[name].max_points
            assert "not written yet" in row["message"]
            assert "while running the notebook" not in row["message"]   # stubs raise by design


def test_a_cell_that_raises_costs_only_what_it_broke(graded):
    rows = rows_of(graded, "raises.ipynb")
    assert rows["ik"]["points"] == 0
    assert "defines no function `ik`" in rows["ik"]["message"]
    assert "ZeroDivisionError" in rows["ik"]["message"]
    assert full_marks(rows, "move_duration")


def test_a_cell_that_never_ends_is_interrupted_and_grading_goes_on(graded):
    g = graded[0]["never_ends.ipynb"]
    assert g.status == "cell stopped"
    assert any(f"stopped after {CELL_TIMEOUT} s" in n for n in g.notes)
    rows = rows_of(graded, "never_ends.ipynb")
    assert full_marks(rows, "ik") and full_marks(rows, "move_duration")


def test_a_function_that_loops_forever_scores_zero_on_its_exercise(graded):
    rows = rows_of(graded, "loops.ipynb")
    assert rows["move_duration"]["points"] == 0
    assert "did not finish" in rows["move_duration"]["message"]
    assert full_marks(rows, "ik")


def test_a_missing_function_scores_zero_on_its_exercise(graded):
    rows = rows_of(graded, "missing.ipynb")
    assert rows["natural_accelerations"]["points"] == 0
    assert "defines no function `natural_accelerations`" in \
        rows["natural_accelerations"]["message"]
    assert full_marks(rows, "virtual_positions") and full_marks(rows, "virtual_system")


def test_a_dead_or_deaf_kernel_scores_zero_and_grading_goes_on(graded):
    crashed = graded[0]["crashes.ipynb"]
    assert crashed.status == "kernel died"
    assert all(r["points"] == 0 and "kernel died" in r["message"] for r in crashed.rows)
    deaf = graded[0]["deaf.ipynb"]
    assert deaf.status == "kernel stopped answering"
    assert all(r["points"] == 0 for r in deaf.rows)
    assert "did not respond to an interrupt" in deaf.rows[0]["message"]


def test_files_that_are_not_notebooks_score_zero(graded):
    rows = rows_of(graded, "not_json.ipynb")
    assert tuple(rows) == tuple(EXERCISES)          # no sheet in its name: every exercise
    assert all(r["points"] == 0 and r["message"].startswith("not a notebook") for r in
               rows.values())
    rows = rows_of(graded, f"bob_{SHEET2}.ipynb")
    assert tuple(rows) == NOTEBOOKS[SHEET2]          # the sheet named in the file name
    assert graded[0][f"bob_{SHEET2}.ipynb"].status == "not a notebook"


def _csv(out):
    with open(out, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        assert tuple(reader.fieldnames) == COLUMNS == ("notebook", "exercise", "points",
                                                       "max_points", "message")
        return list(reader)


def test_the_csv_has_one_row_per_notebook_and_exercise(graded):
    grades, out, _, _ = graded
    rows = _csv(out)
    keys = [(r["notebook"], r["exercise"]) for r in rows]
    assert len(keys) == len(set(keys)) == sum(len(g.rows) + len(g.manual)
                                              for g in grades.values())
    checked = [r for r in rows if r["exercise"] in EXERCISES]
    assert len(checked) == sum(len(g.rows) for g in grades.values())
    for r in checked:
        assert 0 <= int(r["points"]) <= int(r["max_points"]) == EXERCISES[r["exercise"]].max_points
        assert r["message"] and not r["message"].startswith("manual")


def test_written_questions_follow_their_sheets_rows_marked_manual(graded):
    """Issue 17: after a sheet's checker rows, one row per written question of that sheet,
    points blank, max_points and title from the kit's CSV."""
    grades, out, _, _ = graded
    kit = ROOT / "docs" / "teaching" / "written_questions.csv"
    with open(kit, newline="", encoding="utf-8") as f:
        questions = list(csv.DictReader(f))
    rows = _csv(out)
    mine = [r for r in rows if r["notebook"] == f"alice/{SHEET1}.ipynb"]
    own = [q for q in questions if q["sheet"] == SHEET1]
    assert own and [r["exercise"] for r in mine] == list(NOTEBOOKS[SHEET1]) + [q["id"] for q in own]
    for r, q in zip(mine[len(NOTEBOOKS[SHEET1]):], own):
        assert r["points"] == "" and r["max_points"] == q["max_points"]
        assert r["message"] == f"manual: {q['title']} (docs/teaching/questions.md)"
    # A file with no sheet in its name should have held every exercise: every sheet's rows, each
    # followed by that sheet's questions; a question of no sheet is never emitted.
    everything = [r["exercise"] for r in rows if r["notebook"] == "not_json.ipynb"]
    expected = []
    for stem, names in NOTEBOOKS.items():
        expected += list(names) + [q["id"] for q in questions if q["sheet"] == stem]
    assert everything == expected
    # The summary counts are the checkers' alone.
    g = grades[f"alice/{SHEET1}.ipynb"]
    assert g.max_points == sum(EXERCISES[n].max_points for n in NOTEBOOKS[SHEET1])


def test_the_questions_file_is_checked_before_grading(tmp_path):
    _write(_instructor(SHEET1), tmp_path / "subs" / f"{SHEET1}.ipynb")
    bad = {"columns.csv": "id,sheet,points\nw1,x,2\n",
           "points.csv": f"id,lesson,sheet,max_points,title\nw1,01,{SHEET1},two,A\n",
           "sheet.csv": "id,lesson,sheet,max_points,title\nw1,01,ex99_nothing,2,A\n",
           "twice.csv": f"id,lesson,sheet,max_points,title\nw1,01,{SHEET1},2,A\nw1,01,,1,B\n"}
    for name, text in bad.items():
        (tmp_path / name).write_text(text, encoding="utf-8")
    for name, match in (("columns.csv", "line 1: the columns must be"),
                        ("points.csv", "line 2: max_points of w1 must be a positive"),
                        ("sheet.csv", "line 2: w1's sheet 'ex99_nothing' is not a sheet"),
                        ("twice.csv", "line 3: the id 'w1' is given twice"),
                        ("missing.csv", "is not a file")):
        lines = []
        with pytest.raises(GradeError, match=match):
            grade(tmp_path / "subs", tmp_path / "g.csv", questions=tmp_path / name,
                  log=lines.append)
        assert lines == [] and not (tmp_path / "g.csv").exists()
    # A file of one's own: its questions, its own document named.
    (tmp_path / "kit").mkdir()
    (tmp_path / "kit" / "mine.csv").write_text(
        f"id,lesson,sheet,max_points,title\nq1,01,{SHEET1},4,\"Why, in words\"\nq2,02,,1,Later\n",
        encoding="utf-8")
    questions = read_questions(tmp_path / "kit" / "mine.csv")
    g = NotebookGrade("a.ipynb", [{"notebook": "a.ipynb", "exercise": n, "points": 0,
                                   "max_points": EXERCISES[n].max_points, "message": "x"}
                                  for n in NOTEBOOKS[SHEET1]], 0.0)
    g.add_questions(questions)
    assert g.csv_rows()[-1] == {"notebook": "a.ipynb", "exercise": "q1", "points": "",
                                "max_points": 4, "message": "manual: Why, in words "
                                f"({tmp_path / 'kit' / 'questions.md'})"}
    assert len(g.csv_rows()) == len(NOTEBOOKS[SHEET1]) + 1


def test_progress_line_per_notebook_and_a_summary(graded):
    grades, out, lines, _ = graded
    progress = [line for line in lines if line.startswith("[")]
    assert len(progress) == len(grades)
    for g in grades.values():
        line = next(p for p in progress if f"] {g.notebook}:" in p)
        assert f"{g.points}/{g.max_points} points in " in line and " s" in line
    assert any(line.startswith(f"graded {len(grades)} notebooks in ") for line in lines)
    assert any("kernel died: crashes.ipynb" in line for line in lines)
    manual = sum(len(g.manual) for g in grades.values())
    assert lines[-1] == (f"wrote {out} ({sum(len(g.rows) for g in grades.values()) + manual} rows, "
                         f"{manual} of them written questions marked manual, points left blank)")


def test_the_notebooks_time_limit_covers_its_cells_and_checks(tmp_path):
    nb = _instructor(SHEET1)
    spin = "while True:\n    pass"
    for start in ("for elbow in", "q0 = np.array"):
        nb.cells[_cell(nb, start)].source = spin
    path = tmp_path / "slow.ipynb"
    _write(nb, path)
    g = grade_notebook(path, tmp_path, timeout=3, cell_timeout=2)
    assert g.status == "time limit"
    assert {r["exercise"]: r["points"] for r in g.rows}["move_duration"] == 0
    assert any("time limit of 3 s" in r["message"] for r in g.rows)


def test_command_line_grade(tmp_path, capsys):
    (tmp_path / "subs").mkdir()
    (tmp_path / "subs" / f"x_{SHEET1}.ipynb").write_text("nope", encoding="utf-8")
    out = tmp_path / "g.csv"
    assert main(["grade", str(tmp_path / "subs"), "--out", str(out), "--timeout", "10"]) == 0
    text = capsys.readouterr().out
    assert "[1/1]" in text and "not a notebook" in text and f"wrote {out}" in text
    assert out.read_text(encoding="utf-8").startswith("notebook,exercise,points,max_points,message")
    assert ",w01.2,,2,manual: Unwrapping (docs/teaching/questions.md)" in \
        out.read_text(encoding="utf-8")
    assert main(["grade", str(tmp_path / "subs"), "--out", str(out), "--timeout", "10",
                 "--no-manual"]) == 0
    assert "manual" not in out.read_text(encoding="utf-8")
    capsys.readouterr()
    assert main(["grade", str(tmp_path / "missing")]) == 2
    assert main(["grade", str(tmp_path / "subs"), "--timeout", "0"]) == 2


@pytest.mark.parametrize("kwargs, match", [
    ({"timeout": "long"}, "`timeout` must be a number"),
    ({"cell_timeout": 0}, "`cell_timeout` must be positive"),
    ({"jobs": 2.5}, "`jobs` must be a whole number of at least 1"),
    ({"jobs": 0}, "`jobs` must be a whole number"),
])
def test_bad_limits_are_named_before_any_notebook_runs(tmp_path, kwargs, match):
    _write(_instructor(SHEET1), tmp_path / f"{SHEET1}.ipynb")
    lines = []
    with pytest.raises(ValueError, match=match):
        grade(tmp_path, tmp_path / "grades.csv", log=lines.append, **kwargs)
    assert lines == [] and not (tmp_path / "grades.csv").exists()


def test_an_out_that_is_a_folder_is_refused_before_grading(tmp_path, capsys):
    # Regression: the whole folder was graded, then writing the CSV raised IsADirectoryError.
    _write(_instructor(SHEET1), tmp_path / "subs" / f"{SHEET1}.ipynb")
    (tmp_path / "out").mkdir()
    lines = []
    with pytest.raises(ValueError, match="`out` .* is a folder"):
        grade(tmp_path / "subs", tmp_path / "out", log=lines.append)
    assert lines == []
    assert main(["grade", str(tmp_path / "subs"), "--out", str(tmp_path / "out")]) == 2
    assert "is a folder" in capsys.readouterr().err


# ----------------------------------------------------------------------------- the pieces
def test_every_declared_shortcut_exists_and_refuses_while_blocked():
    # A target moved by a refactoring must fail here, not silently stop being refused.
    import numpy as np
    from scara_lab.exercises import _tripwire
    tripwire = _tripwire.load()
    targets = {s.target for e in EXERCISES.values() for s in e.shortcuts}
    assert len(targets) >= 12
    for target in sorted(targets):
        _, _, obj = tripwire.resolve(target)
        assert callable(obj), target
    import scara_lab as sl
    t, q = np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.0])
    before = sl.natural_spline(t, q)(t, 2)
    records = [tripwire.block(EXERCISES["natural_accelerations"].shortcuts[0].target,
                              "natural_accelerations")]
    saved = sl.natural_spline                        # a reference saved before: refuses too
    try:
        with pytest.raises(tripwire.ShortcutRefused, match="asks you to build it"):
            saved(t, q)
    finally:
        tripwire.unblock(records)
    assert (sl.natural_spline(t, q)(t, 2) == before).all()


@pytest.mark.parametrize("cells, found", [
    (["from scipy.interpolate import CubicSpline as CS",
      "def natural_accelerations(t, q):\n    return CS(t, q, bc_type='natural')(t, 2)"],
     "scipy.interpolate.CubicSpline"),
    (["import scara_lab as sl\nf = sl.natural_spline",
      "def helper(t, q):\n    return f(t, q)",
      "def natural_accelerations(t, q):\n    return helper(t, q)(t, 2)"],
     "scara_lab.natural_spline"),
    (["def natural_accelerations(t, q):\n    import scipy.interpolate as si\n"
      "    return si.make_interp_spline(t, q, bc_type='natural')(t, 2)"],
     "scipy.interpolate.make_interp_spline"),
    # Not a shortcut: a docstring that mentions one, a helper of the student's own with a
    # shortcut's name, a local variable, an unrelated top-level name.
    (["def natural_system(t, q):\n    return t",
      "natural_spline = 3",
      "def natural_accelerations(t, q):\n    '''Like CubicSpline(bc_type=\"natural\").'''\n"
      "    trapezoidal = natural_system(t, q)\n    return trapezoidal"], None),
    (["%matplotlib widget\nspline = sl.natural_spline(t, q)",
      "def natural_accelerations(t, q):\n    spline = 1\n    return t * spline"], None),
    # A nested helper of the student's own with the name of a top-level library answer.
    (["spline = sl.natural_spline(t, q)",
      "def natural_accelerations(t, q):\n    def spline(x):\n        return 0 * x\n"
      "    return spline(t)"], None),
])
def test_the_source_scan_follows_names_but_not_a_students_own(cells, found):
    from scara_lab.exercises._shortcuts import scan_notebook
    hit = scan_notebook(cells, "natural_accelerations")
    assert (hit.shortcut.shown if hit else None) == found


def test_the_codec_carries_plain_data_only_and_bounded():
    import numpy as np
    from scara_lab.exercises import _codec
    value = {"a": (1, 2.5, float("nan")), "b": [np.arange(6.0).reshape(2, 3), None, True],
             "c": np.float32(0.5), "s": "x" * 10}
    back = _codec.decode(json.loads(json.dumps(_codec.encode(value))))
    assert back["a"][:2] == (1, 2.5) and np.isnan(back["a"][2]) and isinstance(back["a"], tuple)
    np.testing.assert_array_equal(back["b"][0], np.arange(6.0).reshape(2, 3))
    assert back["c"] == 0.5 and back["s"] == "x" * 10

    class Weird:
        def __repr__(self):
            return "<weird>"
    opaque = _codec.decode(_codec.encode(Weird()))
    assert repr(opaque) == "<weird>" and opaque.type.endswith("Weird")
    from scara_lab.robot_side.controller import PDGains
    gains = _codec.decode(_codec.encode(PDGains((1.0,) * 4, (2.0,) * 4)))
    assert gains.kp == (1.0,) * 4 and gains.kd == (2.0,) * 4        # the checker reads .kp
    with pytest.raises(_codec.TooLarge):
        _codec.encode(np.zeros(_codec.MAX_ELEMENTS + 1))
    with pytest.raises(_codec.TooLarge):
        _codec.decode({"__ndarray__": {"dtype": "float64", "shape": [10**9], "data": []}})
    with pytest.raises(_codec.TooLarge):
        _codec.decode({"__pickle__": "gASV..."})                # never unpickled
    err = _codec.decode_error(_codec.encode_error(ValueError("out of reach")))
    assert err.is_a(ValueError) and not err.is_a(KeyError) and str(err) == "out of reach"


def test_a_submission_cannot_leave_an_exercise_out_of_its_sheet(tmp_path):
    from scara_lab.exercises.grade import expected_exercises
    nb = _instructor(SHEET2)
    nb.metadata["scara_lab"]["exercises"] = ["virtual_system"]          # edited by the student
    assert expected_exercises(tmp_path / "submission.ipynb", nb) == NOTEBOOKS[SHEET2]
    del nb.metadata["scara_lab"]
    nb.cells = [c for c in nb.cells if "check_natural_accelerations(" not in c.source]
    assert expected_exercises(tmp_path / "submission.ipynb", nb) == NOTEBOOKS[SHEET2]
