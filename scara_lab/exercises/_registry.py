"""The exercises of the course's homework: which notebook holds which, and their points.

The grader uses this table to know what a submitted notebook should contain
even when the file is broken (a file that is not a notebook still gets one
row per exercise, at zero points), and to find each exercise's checker,
``scara_lab.exercises.check_<name>``, which tests the student's function
``<name>``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Exercise", "EXERCISES", "NOTEBOOKS", "exercises_in"]


@dataclass(frozen=True)
class Exercise:
    """One exercise.

    Attributes
    ----------
    name : str
        The student's function, and the exercise's name in the grades
        (its checker is ``check_<name>``).
    title : str
        What it asks, in a few words.
    notebook : str
        The stem of the exercise sheet that holds it.
    max_points : int
        What its checker awards for a perfect answer.
    """

    name: str
    title: str
    notebook: str
    max_points: int

    @property
    def checker(self) -> str:
        """The checker's name in :mod:`scara_lab.exercises`."""
        return f"check_{self.name}"


_SHEET_1 = "ex01_kinematics_and_timing"
_SHEET_2 = "ex02_splines_by_hand"
_SHEET_3 = "ex03_controller_files"
_SHEET_4 = "ex04_pd_tuning"

EXERCISES: dict[str, Exercise] = {e.name: e for e in [
    Exercise("ik", "inverse kinematics of the SCARA's arm, both elbows", _SHEET_1, 7),
    Exercise("move_duration", "duration of a synchronised trapezoidal move", _SHEET_1, 6),
    Exercise("natural_accelerations", "the natural spline's tridiagonal system", _SHEET_2, 4),
    Exercise("virtual_positions", "virtual positions for non-zero end velocities", _SHEET_2, 4),
    Exercise("virtual_system", "the virtual-point system A x = b, n = 2, 3 included", _SHEET_2, 5),
    Exercise("verify_reference_file", "verifying a damaged controller file", _SHEET_3, 5),
    Exercise("tune_gains", "PD gains that keep the following error within a bound", _SHEET_4, 5),
]}

NOTEBOOKS: dict[str, tuple[str, ...]] = {}
for _e in EXERCISES.values():
    NOTEBOOKS[_e.notebook] = NOTEBOOKS.get(_e.notebook, ()) + (_e.name,)


def exercises_in(stem: str) -> tuple[str, ...]:
    """The exercises of the sheet whose file name contains ``stem`` (empty if none)."""
    for sheet, names in NOTEBOOKS.items():
        if sheet in stem:
            return names
    return ()
