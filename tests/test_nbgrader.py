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
# Sheet 5: Hermite coefficients right (4 of 4); the sign test written as a product, which lets
# a zero slope through (3 of 4); blends that never refuse a short segment (4 of 5).
HERMITE = '''def hermite_coefficients(q0, qd0, q1, qd1, h):
    q0, qd0, q1, qd1 = (np.asarray(v, dtype=float) for v in (q0, qd0, q1, qd1))
    s = (q1 - q0) / h
    return np.array([(qd0 + qd1 - 2 * s) / h**2, (3 * s - 2 * qd0 - qd1) / h, qd0, q0])
'''
VELOCITIES = '''def computed_velocities(t, q, v0=0.0, vf=0.0):
    v = np.diff(q) / np.diff(t)
    qd = np.empty(len(q))
    qd[1:-1] = np.where(v[:-1] * v[1:] < 0, 0.0, (v[:-1] + v[1:]) / 2)
    qd[0], qd[-1] = v0, vf
    return qd
'''
BLENDS = '''def blend_timing(t, q, qdd_max):
    t, q, a = np.asarray(t, float), np.asarray(q, float), float(qdd_max)
    n, dt, dq = len(t), np.diff(t), np.diff(q)
    tb = np.zeros(n)
    with np.errstate(invalid="ignore"):
        if n == 2:
            tb[:] = dt[0] / 2 - np.sqrt(dt[0] ** 2 / 4 - abs(dq[0]) / a)
            return tb, np.array([t[0] + tb[0]])
        v = dq / dt
        for k, end in ((0, 0), (n - 2, n - 1)):
            tb[end] = dt[k] - np.sqrt(dt[k] ** 2 - 2 * abs(dq[k]) / a)
            v[k] = dq[k] / (dt[k] - tb[end] / 2)
    tb[1:-1] = np.abs(np.diff(v)) / a
    starts = t[:-1] + tb[:-1] / 2
    starts[0] = t[0] + tb[0]
    return tb, starts
'''

#: Sheet → (its filled-in functions by grade_id, the points each exercise must get).
SHEETS = {
    "ex01_kinematics_and_timing": ({"ik": IK, "move_duration": MOVE},
                                   {"ik": 6, "move_duration": 0}),
    "ex05_hermite_and_blends": ({"hermite_coefficients": HERMITE,
                                 "computed_velocities": VELOCITIES, "blend_timing": BLENDS},
                                {"hermite_coefficients": 4, "computed_velocities": 3,
                                 "blend_timing": 4}),
}


def nbgrader(course: Path, *args: str) -> subprocess.CompletedProcess:
    # nbgrader runs the environment's `alembic` command: the environment's bin/ comes first.
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run([sys.executable, "-m", "nbgrader", *args,
                           f"--CourseDirectory.root={course}"],
                          cwd=course, capture_output=True, text=True, timeout=240, env=env)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return done


@pytest.fixture(scope="module", params=list(SHEETS))
def course(request, tmp_path_factory):
    sheet = request.param
    fills, _ = SHEETS[sheet]
    course = tmp_path_factory.mktemp("course")
    (course / "nbgrader_config.py").write_text(
        "c = get_config()\n"
        "c.CourseDirectory.course_id = 'scara_lab'\n"
        "c.ClearSolutions.code_stub = {'python': '# YOUR CODE HERE\\n"
        "raise NotImplementedError(\"write your code here\")'}\n"
        "c.Execute.timeout = 120\n", encoding="utf-8")
    assignment = sheet[:4]
    source = course / "source" / assignment
    source.mkdir(parents=True)
    shutil.copy(ROOT / "instructor" / f"{sheet}.ipynb", source)
    nbgrader(course, "generate_assignment", assignment, "--force")
    released = nbformat.read(course / "release" / assignment / f"{sheet}.ipynb", as_version=4)

    # A student fills in the solution cells (nbgrader's own, with its checksums) and submits.
    filled = nbformat.read(course / "release" / assignment / f"{sheet}.ipynb", as_version=4)
    for cell in filled.cells:
        grade_id = cell.metadata.get("nbgrader", {}).get("grade_id")
        if grade_id in fills:
            cell.source = fills[grade_id]
    submitted = course / "submitted" / "alice" / assignment
    submitted.mkdir(parents=True)
    nbformat.write(filled, submitted / f"{sheet}.ipynb")
    nbgrader(course, "autograde", assignment, "--force")

    from nbgrader.api import Gradebook
    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        nb = gb.find_submission_notebook(sheet, assignment, "alice")
        points = {g.name: (g.score, g.max_score) for g in nb.grades}

    ours_folder = course / "ours"
    ours_folder.mkdir()
    nbformat.write(filled, ours_folder / f"alice_{sheet}.ipynb")
    ours = grade(ours_folder, None, timeout=60, cell_timeout=30, log=None)[0]
    return sheet, released, points, {r["exercise"]: r for r in ours.rows}


def test_nbgrader_writes_the_student_version_release_writes(course):
    sheet, released, _, _ = course
    ours = student_version(nbformat.read(ROOT / "instructor" / f"{sheet}.ipynb", as_version=4))
    assert [c.source for c in released.cells] == [c.source for c in ours.cells]
    assert [c.cell_type for c in released.cells] == [c.cell_type for c in ours.cells]


def test_nbgrader_autograde_gives_the_points_our_grader_gives(course):
    sheet, _, points, ours = course
    _, expected = SHEETS[sheet]
    assert set(points) == {f"check_{name}" for name in expected}
    for name, want in expected.items():
        score, max_score = points[f"check_{name}"]
        assert max_score == EXERCISES[name].max_points == ours[name]["max_points"]
        assert score == ours[name]["points"], (name, score, ours[name]["message"])
        assert ours[name]["points"] == want, ours[name]["message"]
