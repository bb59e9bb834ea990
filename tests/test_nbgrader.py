"""The sheets under the real nbgrader: generate the student version, autograde a submission.

An instructor who runs nbgrader on a JupyterHub uses ``instructor/`` as its
``source/``: ``nbgrader generate_assignment`` must accept the sheet's cell
metadata and write the same student version as ``release``, and ``nbgrader
autograde`` of a filled-in submission must give each check cell the points
our grader gives the exercise (the checkers report partial credit to
nbgrader as a number).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from scara_lab.exercises import EXERCISES
from scara_lab.exercises.grade import grade
from scara_lab.exercises.release import student_version

ROOT = Path(__file__).resolve().parents[1]
SHEET = "ex01_kinematics_and_timing"

pytestmark = [pytest.mark.timeout(300), pytest.mark.slow]

# ik that never refuses a point out of reach: every part but the last one (6 of 7 points);
# move_duration that ignores the acceleration limit: no part (0 of 6).
IK = '''def ik(x, y, l1, l2, elbow="right"):
    c2 = np.clip((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1)
    t2 = np.arccos(c2) * (1 if elbow == "right" else -1)
    return np.arctan2(y, x) - np.arctan2(l2 * np.sin(t2), l1 + l2 * np.cos(t2)), t2
'''
MOVE = '''def move_duration(q0, qf, vmax, amax):
    return float(np.max(np.abs(np.subtract(qf, q0)) / vmax))
'''


def nbgrader(course: Path, *args: str) -> subprocess.CompletedProcess:
    # nbgrader runs the environment's `alembic` command: the environment's bin/ comes first.
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run([sys.executable, "-m", "nbgrader", *args,
                           f"--CourseDirectory.root={course}"],
                          cwd=course, capture_output=True, text=True, timeout=240, env=env)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    course = tmp_path_factory.mktemp("course")
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\n"
        "c.CourseDirectory.course_id = 'scara_lab'\n"
        "c.ClearSolutions.code_stub = {'python': '# YOUR CODE HERE\\n"
        "raise NotImplementedError(\"write your code here\")'}\n"
        "c.Execute.timeout = 120\n", encoding="utf-8")
    source = course / "source" / "ex01"
    source.mkdir(parents=True)
    shutil.copy(ROOT / "instructor" / f"{SHEET}.ipynb", source)
    nbgrader(course, "generate_assignment", "ex01", "--force")
    released = nbformat.read(course / "release" / "ex01" / f"{SHEET}.ipynb", as_version=4)

    # A student fills in the solution cells (nbgrader's own, with its checksums) and submits.
    filled = nbformat.read(course / "release" / "ex01" / f"{SHEET}.ipynb", as_version=4)
    for cell in filled.cells:
        grade_id = cell.metadata.get("nbgrader", {}).get("grade_id")
        if grade_id == "ik":
            cell.source = IK
        elif grade_id == "move_duration":
            cell.source = MOVE
    submitted = course / "submitted" / "alice" / "ex01"
    submitted.mkdir(parents=True)
    nbformat.write(filled, submitted / f"{SHEET}.ipynb")
    nbgrader(course, "autograde", "ex01", "--force")

    from nbgrader.api import Gradebook
    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        nb = gb.find_submission_notebook(SHEET, "ex01", "alice")
        points = {g.name: (g.score, g.max_score) for g in nb.grades}

    ours_folder = course / "ours"
    ours_folder.mkdir()
    nbformat.write(filled, ours_folder / f"alice_{SHEET}.ipynb")
    ours = grade(ours_folder, None, timeout=60, cell_timeout=30, log=None)[0]
    return released, points, {r["exercise"]: r for r in ours.rows}


def test_nbgrader_writes_the_student_version_release_writes(course):
    released, _, _ = course
    ours = student_version(nbformat.read(ROOT / "instructor" / f"{SHEET}.ipynb", as_version=4))
    assert [c.source for c in released.cells] == [c.source for c in ours.cells]
    assert [c.cell_type for c in released.cells] == [c.cell_type for c in ours.cells]


def test_nbgrader_autograde_gives_the_points_our_grader_gives(course):
    _, points, ours = course
    assert set(points) == {"check_ik", "check_move_duration"}
    for name in ("ik", "move_duration"):
        score, max_score = points[f"check_{name}"]
        assert max_score == EXERCISES[name].max_points == ours[name]["max_points"]
        assert score == ours[name]["points"], (name, score, ours[name]["message"])
    assert ours["ik"]["points"] == 6 and ours["move_duration"]["points"] == 0
