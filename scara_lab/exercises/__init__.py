"""Homework for the course: checkers with a tutor's feedback, student versions, a grader.

Each exercise asks for one function; its checker ``check_<name>(function)``
runs it on many randomised cases against the library and answers like a
tutor: which case failed, expected against got, and a hint (never the
solution).  A passing checker prints one "passed" line and returns a
:class:`CheckResult`; a failing one raises :class:`ExerciseFailed` (so that
the check cell shows as failed) unless called with ``raise_on_fail=False``.

The exercises (:data:`EXERCISES`; sheet, points):

- ``check_ik``: ``ik(x, y, l1, l2, elbow)``, the arm's inverse kinematics (sheet 1, 7)
- ``check_move_duration``: ``move_duration(q0, qf, vmax, amax)``, the shortest
  synchronised trapezoidal move (sheet 1, 6)
- ``check_natural_accelerations``: ``natural_accelerations(t, q)``, the natural
  spline's tridiagonal system (sheet 2, 4)
- ``check_virtual_positions``: ``virtual_positions(t, q, v0, vf, a0, af, t_virtual,
  m_virtual)``, the virtual points for any end conditions (sheet 2, 4)
- ``check_virtual_system``: ``virtual_system(t, q, v0, vf, a0, af, t_virtual)``, the
  paper's ``A`` and ``b``, n = 2 and 3 included (sheet 2, 5)
- ``check_verify_reference_file``: ``verify_reference_file(path)``, a damaged
  controller file (sheet 3, 5)
- ``check_tune_gains``: ``tune_gains(path, bound)``, PD gains for a following-error
  bound on the simulated robot (sheet 4, 5)
- ``check_hermite_coefficients``: ``hermite_coefficients(q0, qd0, q1, qd1, h)``, the
  four coefficients of one cubic from ``(q, q̇)`` at both ends (sheet 5, 4)
- ``check_computed_velocities``: ``computed_velocities(t, q, v0, vf)``, the heuristic
  velocity rule (sheet 5, 4)
- ``check_blend_timing``: ``blend_timing(t, q, qdd_max)``, the blend durations and the
  starts of the linear parts of parabolic blends (sheet 5, 5)
- ``check_choose_times``: ``choose_times(t, q, vmax, amax, virtual)``, a design exercise:
  times (and virtual points) within 5 % of the fastest timing, no limit broken (sheet 6, 6)

The cases are random but fixed (``seed=`` draws another set), so a failing
case stays the same while the student works on it.  Each exercise declares
the library functions that would solve it in one call
(:attr:`Exercise.shortcuts`); a function that uses one scores 0, with a
message that says what the exercise asks to build.

The grader (:mod:`scara_lab.exercises.grade`) draws its own cases from a
secret seed, runs each submission in a sandboxed kernel
(:mod:`scara_lab.exercises._sandbox`), takes back only what the student's
function returned, and judges it in its own process with the same code.

The instructor versions (``instructor/``) hold the solutions between
``### BEGIN SOLUTION`` and ``### END SOLUTION``; from the command line::

    python -m scara_lab.exercises release --out notebooks/exercises
    python -m scara_lab.exercises grade SUBMISSIONS --out grades.csv

(:func:`scara_lab.exercises.release.release`, :func:`scara_lab.exercises.grade.grade`).
"""

from ._control import check_tune_gains
from ._fastest import check_choose_times
from ._files import check_verify_reference_file
from ._framework import CheckResult, ExerciseFailed
from ._kinematics import check_ik, check_move_duration
from ._per_point import check_blend_timing, check_computed_velocities, check_hermite_coefficients
from ._registry import EXERCISES, NOTEBOOKS, Exercise, Shortcut
from ._splines import check_natural_accelerations, check_virtual_positions, check_virtual_system

__all__ = [
    "CheckResult",
    "ExerciseFailed",
    "Exercise",
    "Shortcut",
    "EXERCISES",
    "NOTEBOOKS",
    "check_ik",
    "check_move_duration",
    "check_natural_accelerations",
    "check_virtual_system",
    "check_virtual_positions",
    "check_verify_reference_file",
    "check_tune_gains",
    "check_hermite_coefficients",
    "check_computed_velocities",
    "check_blend_timing",
    "check_choose_times",
]
