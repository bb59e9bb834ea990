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
_READ_REF = _s("scara_lab.controller_files.reference:read_reference_file",
               "scara_lab.read_reference_file")
_READ_REF_INNER = _s("scara_lab.controller_files.reference:read_reference",
                     "the library's reader (controller_files.reference.read_reference)",
                     "read_reference", attribute_only=True)
_READ_PAIR = _s("scara_lab.controller_files.pair:read_controller_files",
                "scara_lab.controller_files.read_controller_files")
_OPEN = _s("scara_lab.controller_files.reading:open_file",
           "the library's file reader (controller_files.reading.open_file)",
           "open_file", attribute_only=True)
_CRC = _s("scara_lab.controller_files.reading:crc_problem",
          "the library's CRC check (controller_files.reading.crc_problem)")
# Sheet 5: the per-point methods of lesson 09.
_HERMITE_COEF = _s("scara_lab.trajectories.hermite:cubic_hermite_coefficients",
                   "scara_lab.trajectories.hermite.cubic_hermite_coefficients")
_HERMITE_INTO = _s("scara_lab.trajectories.hermite:_hermite_into",
                   "the library's Hermite coefficients (trajectories.hermite._hermite_into)",
                   "_hermite_into", attribute_only=True)
_HERMITE = _s("scara_lab.trajectories.hermite:hermite_spline", "scara_lab.hermite_spline")
_CUBIC_HERMITE = _s("scipy.interpolate:CubicHermiteSpline", "scipy.interpolate.CubicHermiteSpline")
_FROM_DERIVATIVES = _s("scipy.interpolate:BPoly.from_derivatives",
                       "scipy.interpolate.BPoly.from_derivatives", "from_derivatives")
_KROGH = _s("scipy.interpolate:KroghInterpolator", "scipy.interpolate.KroghInterpolator")
_KROGH_FN = _s("scipy.interpolate:krogh_interpolate", "scipy.interpolate.krogh_interpolate")
_HEURISTIC = _s("scara_lab.trajectories.hermite:heuristic_velocities",
                "scara_lab.heuristic_velocities", "heuristic_velocities", attribute_only=True)
_HEURISTIC_INNER = _s("scara_lab.trajectories.hermite:_heuristic",
                      "the library's heuristic rule (trajectories.hermite._heuristic)",
                      "_heuristic", attribute_only=True)
_BLEND_TIMING = _s("scara_lab.trajectories.blends:parabolic_blend_timing",
                   "scara_lab.trajectories.blends.parabolic_blend_timing")
_BLEND_INNER = _s("scara_lab.trajectories.blends:_timing",
                  "the library's blend timing (trajectories.blends._timing)", "_timing",
                  attribute_only=True)
_BLENDS = _s("scara_lab.trajectories.blends:parabolic_blends", "scara_lab.parabolic_blends")
_REF_BLENDS = _s("scara_lab.exercises._per_point:_craig", "the checker's own reference")
# Sheet 6: the minimum-time timing of lesson 10.
_FASTEST = _s("scara_lab.trajectories.fastest:fastest_timing", "scara_lab.fastest_timing")
_BEST_VIRTUAL = _s("scara_lab.trajectories.fastest:best_virtual_points",
                   "scara_lab.best_virtual_points")
_FASTEST_SOLVER = _s("scara_lab.trajectories.fastest:_optimise",
                     "the library's minimum-time solver (trajectories.fastest._optimise)",
                     "_optimise", "_solve", attribute_only=True)
_FASTEST_FIT = _s("scara_lab.trajectories.fastest:_Problem.fit",
                  "the library's minimum-time solver (trajectories.fastest._Problem)",
                  "_Problem", attribute_only=True)
_RETIME = _s("scara_lab.trajectories.fastest:retime_path",
             "scara_lab.trajectories.fastest.retime_path (the toppra route)")
_TOPPRA = _s("toppra.algorithm:TOPPRA", "toppra's TOPPRA (time-optimal path parametrization)")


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
_SHEET_5 = "ex05_hermite_and_blends"
_SHEET_6 = "ex06_fastest_timing"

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
             (_READ_REF, _READ_REF_INNER, _READ_PAIR, _OPEN, _CRC)),
    # No library function tunes gains: the student runs the simulated robot, as intended.
    Exercise("tune_gains", "PD gains that keep the following error within a bound", _SHEET_4, 5,
             "choose the gains by running the simulated robot", ()),
    Exercise("hermite_coefficients", "the four coefficients of one Hermite cubic segment",
             _SHEET_5, 4, "solve the four end conditions for a, b, c, d yourself",
             (_HERMITE_COEF, _HERMITE_INTO, _HERMITE, _CUBIC_HERMITE, _FROM_DERIVATIVES, _KROGH,
              _KROGH_FN, _CUBIC, _INTERP)),
    # scipy's PchipInterpolator is not a shortcut here: it takes the harmonic mean, so it does
    # not solve the exercise (and the checker names that mistake).
    Exercise("computed_velocities", "the heuristic velocity rule", _SHEET_5, 4,
             "compute the slopes, compare their signs and take the means yourself",
             (_HEURISTIC, _HEURISTIC_INNER, _HERMITE)),
    Exercise("blend_timing", "blend durations and linear starts of parabolic blends", _SHEET_5, 5,
             "work out each blend's duration and each line's start yourself",
             (_BLEND_TIMING, _BLEND_INNER, _BLENDS, _TRAPEZOID, _REF_BLENDS)),
    # Uniform time scaling (scale_to_limits, course.lessons.fastest_scaling) stays allowed:
    # alone it rarely comes within 5 % (the cases are drawn so that it does not); with it a
    # student's own search of the intervals ends exactly on the limits.
    Exercise("choose_times", "times of a path within 5 % of the fastest, no limit broken",
             _SHEET_6, 6, "choose the interval lengths (and virtual points) yourself, "
             "with your own search",
             (_FASTEST, _BEST_VIRTUAL, _FASTEST_SOLVER, _FASTEST_FIT, _RETIME, _TOPPRA)),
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
