"""The exercises of the course's homework: which notebook holds which, their points, their shortcuts.

The grader uses this table to know what a submitted notebook should contain
even when the file is broken (a file that is not a notebook still gets one
row per exercise, at zero points), what each exercise is worth (never what
a kernel says), and which library functions would solve it.  Each
exercise's checker, ``scara_lab.exercises.check_<name>``, tests the
student's function ``<name>``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Exercise", "Shortcut", "EXERCISES", "NOTEBOOKS", "exercises_in"]


@dataclass(frozen=True)
class Shortcut:
    """A library function that would solve an exercise in one call.

    Attributes
    ----------
    target : str
        ``"module:Qual.name"`` of the function or class.
    shown : str
        How a message names it, e.g. ``"scipy.interpolate.CubicSpline"``.
    words : tuple of str
        Identifiers that give its use away in the student's source.
    attribute_only : bool
        The words count only as an attribute (``robot.ik``), not as a plain
        name (the student's own function may be called ``ik``).
    """

    target: str
    shown: str
    words: tuple[str, ...]
    attribute_only: bool = False


def _s(target: str, shown: str, *words: str, attribute_only: bool = False) -> Shortcut:
    return Shortcut(target, shown, words or (target.rpartition(".")[2].rpartition(":")[2],),
                    attribute_only)


_IK = _s("scara_lab.robot.scara:Scara.ik", "Scara.ik", "ik", attribute_only=True)
_LAW_IK = _s("scara_lab.course.lessons:law_of_cosines_ik", "scara_lab.course.lessons.law_of_cosines_ik")
_REF_IK = _s("scara_lab.exercises._kinematics:_reference_ik", "the checker's own reference")
_MIN_TIME = _s("scara_lab.trajectories.point_to_point:minimum_time", "scara_lab.minimum_time")
_TRAPEZOID = _s("scara_lab.trajectories.point_to_point:trapezoidal", "scara_lab.trapezoidal")
_PER_JOINT = _s("scara_lab.exercises._kinematics:_per_joint_time", "the checker's own reference")
_NATURAL = _s("scara_lab.trajectories.natural:natural_spline", "scara_lab.natural_spline")
_NAT_SYSTEM = _s("scara_lab.course.lessons:natural_system", "scara_lab.course.lessons.natural_system")
_CONTINUITY = _s("scara_lab.course.lessons:continuity_system",
                 "scara_lab.course.lessons.continuity_system")
_CUBIC = _s("scipy.interpolate:CubicSpline", "scipy.interpolate.CubicSpline")
_INTERP = _s("scipy.interpolate:make_interp_spline", "scipy.interpolate.make_interp_spline")
_SMOOTH = _s("scipy.interpolate:make_smoothing_spline", "scipy.interpolate.make_smoothing_spline")
_VIRTUAL = _s("scara_lab.trajectories.virtual_points:virtual_point_spline", "scara_lab.virtual_point_spline")
_NUMERIC = _s("scara_lab.course.symbolic:numeric_system", "scara_lab.course.symbolic.numeric_system")
_REF_SYSTEM = _s("scara_lab.exercises._splines:virtual_system_reference",
                 "the checker's own reference")
_READ_REF = _s("scara_lab.controller_files.files:read_reference_file", "scara_lab.read_reference_file")
_OPEN = _s("scara_lab.controller_files.files:_open", "the library's file reader (files._open)",
           "_open", attribute_only=True)
_CRC = _s("scara_lab.controller_files.files:_crc_problem", "the library's CRC check (files._crc_problem)")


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
    asks : str
        What the exercise asks the student to build (said when a shortcut is refused).
    shortcuts : tuple of Shortcut
        The library functions (and their obvious scipy equivalents) that
        would solve it, refused while its cases run.
    """

    name: str
    title: str
    notebook: str
    max_points: int
    asks: str = ""
    shortcuts: tuple[Shortcut, ...] = ()

    @property
    def checker(self) -> str:
        """The checker's name in :mod:`scara_lab.exercises`."""
        return f"check_{self.name}"


_SHEET_1 = "ex01_kinematics_and_timing"
_SHEET_2 = "ex02_splines_by_hand"
_SHEET_3 = "ex03_controller_files"
_SHEET_4 = "ex04_pd_tuning"

EXERCISES: dict[str, Exercise] = {e.name: e for e in [
    Exercise("ik", "inverse kinematics of the SCARA's arm, both elbows", _SHEET_1, 7,
             "work out both angles yourself from the triangle base-elbow-tool",
             (_IK, _LAW_IK, _REF_IK)),
    Exercise("move_duration", "duration of a synchronised trapezoidal move", _SHEET_1, 6,
             "work out each joint's time from its distance, vmax and amax yourself",
             (_MIN_TIME, _TRAPEZOID, _PER_JOINT)),
    Exercise("natural_accelerations", "the natural spline's tridiagonal system", _SHEET_2, 4,
             "assemble the tridiagonal system yourself and solve it with numpy",
             (_NATURAL, _NAT_SYSTEM, _CONTINUITY, _CUBIC, _INTERP, _SMOOTH)),
    Exercise("virtual_positions", "virtual positions for non-zero end velocities", _SHEET_2, 4,
             "integrate the first and last segments' accelerations yourself",
             (_VIRTUAL, _NUMERIC, _INTERP)),
    Exercise("virtual_system", "the virtual-point system A x = b, n = 2, 3 included", _SHEET_2, 5,
             "assemble A and b yourself from the continuity conditions",
             (_VIRTUAL, _NUMERIC, _REF_SYSTEM)),
    Exercise("verify_reference_file", "verifying a damaged controller file", _SHEET_3, 5,
             "check the header, the lines, the row count and the CRCs yourself",
             (_READ_REF, _OPEN, _CRC)),
    # No library function tunes gains: the student runs the simulated robot, as intended.
    Exercise("tune_gains", "PD gains that keep the following error within a bound", _SHEET_4, 5,
             "choose the gains by running the simulated robot", ()),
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


def shortcuts_of(names: tuple[str, ...] | list[str]) -> list[tuple[str, Shortcut]]:
    """(exercise, shortcut) for every shortcut of the given exercises, each target once."""
    seen: set[str] = set()
    out = []
    for name in names:
        for shortcut in EXERCISES[name].shortcuts:
            if shortcut.target not in seen:
                seen.add(shortcut.target)
                out.append((name, shortcut))
    return out
