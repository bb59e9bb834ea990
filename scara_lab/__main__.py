"""Command line: ``python -m scara_lab <command> …`` (also the ``scara-lab`` script).

Commands
--------
plan
    Cartesian path points (a CSV file, or the built-in example path) →
    inverse kinematics → trajectory → the reference file and the coefficient
    file of section 4, with a summary.
verify
    Read and verify a controller file (the paper's step a); exit status 0
    only for a good file.

Exit status: 0 success; 1 bad input, an unreadable, missing or damaged file;
2 a usage error; 3 (``plan``) the files were written but the trajectory
breaks the robot's limits.  Every error is one line on stderr.

To add a command, write a ``_cmd_<name>(args) -> int`` function and register
it in :func:`_build_parser` with ``_add_command``.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .controller_files import files
from .robot.path import PathPoints, example_path, joint_conditions, joint_path, read_path_csv
from .robot.scara import Scara, UnreachableError
from .trajectories import methods
from .trajectories.plan import END_CONDITIONS, honoured_points, plan_trajectory, point_conditions
from .trajectories.timing import check_limits, sample_times, scale_to_limits

PROG = "python -m scara_lab"

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_LIMITS = 0, 1, 2, 3

REFERENCE_NAME = "reference.txt"
COEFFICIENT_NAME = "coefficients.txt"


class _Parser(argparse.ArgumentParser):
    """An argument parser that reports usage errors in one line and returns a status."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


class _UsageError(Exception):
    pass


def _add_command(sub: argparse._SubParsersAction, name: str, func: Callable[[argparse.Namespace], int],
                 help: str, description: str) -> argparse.ArgumentParser:
    parser = sub.add_parser(name, help=help, description=description,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.set_defaults(func=func)
    return parser


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number of seconds")
    return value


def _methods_help() -> str:
    """One line per registered method, for ``plan --help``."""
    width = max(len(m.name) for m in methods.all_methods()) + 1
    return "\n".join(f"  {m.name:<{width}} {m.summary or m.label}" for m in methods.all_methods())


def _build_parser() -> argparse.ArgumentParser:
    """The parser with every command; extend it with one ``_add_command`` call per command."""
    parser = _Parser(prog=PROG, description="Cubic-spline trajectories for a 4-axis SCARA, "
                     "from Cartesian path points to the controller files of section 4.",
                     epilog="exit status: 0 success, 1 bad input or damaged file, 2 usage "
                            "error, 3 (plan) files written but the robot's limits are broken")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    plan = _add_command(
        sub, "plan", _cmd_plan, help="plan a trajectory and write both controller files",
        description=(
            "Path points -> inverse kinematics -> trajectory -> the reference file (one line "
            "per tick) and the coefficient file (one line per segment) in DIR.\n\n"
            "PATH.csv has a header row t,x,y,z,phi (s, m, m, m, rad) and one row per point.\n"
            "Optional columns vx,vy,vz,vphi (m/s, rad/s) and ax,ay,az,aphi (m/s², rad/s²) give\n"
            "the tool's velocity and acceleration at a point: all four of a group on a row, or\n"
            "all four empty (free: computed by the method, or its default). Methods that take\n"
            "them at every point (hermite: velocities; quintic: velocities and accelerations)\n"
            "use every row; methods with end conditions (virtual: v0, vf, a0, af; heuristic:\n"
            "v0, vf) use the first and the last row, and the other rows stay empty or 0; the\n"
            "others take none. A non-zero value a method cannot honour is an error that says\n"
            "which methods take it. Without PATH.csv the built-in example path is planned.\n\n"
            "methods:\n" + _methods_help()))
    plan.add_argument("csv", nargs="?", metavar="PATH.csv", type=Path,
                      help="path points (default: the built-in example path)")
    plan.add_argument("--method", choices=methods.names(), default="virtual",
                      help="interpolation (default: virtual)")
    plan.add_argument("--out", required=True, type=Path, metavar="DIR",
                      help="folder for the two files (created if missing)")
    plan.add_argument("--elbow", choices=("right", "left"), default="right",
                      help="elbow branch of the inverse kinematics (default: right)")
    plan.add_argument("--dt", type=_positive_float, default=1e-3,
                      help="sample period of the reference file in s (default: 0.001)")
    plan.add_argument("--bare", action="store_true",
                      help="write the paper's matrices alone, without the # header")
    plan.add_argument("--scale-to-limits", action="store_true",
                      help="stretch time until the robot's limits are respected")

    verify = _add_command(
        sub, "verify", _cmd_verify, help="verify a reference or coefficient file",
        description=("Read FILE with the matching reader (the layout comes from its header, "
                     "or a bare file's number of columns) and report whether it is good.\n"
                     "Exit status 0 only for a good file."))
    verify.add_argument("file", type=Path, metavar="FILE")
    verify.add_argument("--robot-limits", action="store_true",
                        help="also check the default Scara's joint, velocity and acceleration "
                             "limits")
    verify.add_argument("--dt", type=_positive_float, default=None,
                        help="sample period of a bare reference file in s (default: 0.001)")
    return parser


# ----------------------------------------------------------------------------- commands
def _cmd_plan(args: argparse.Namespace) -> int:
    robot = Scara()
    if args.csv is None:
        points, source = example_path(), "the built-in example path"
    else:
        points, _ = read_path_csv(args.csv)
        source = str(args.csv)
    try:
        q = joint_path(points.t, points.poses, robot, args.elbow)
    except UnreachableError as exc:
        if args.csv is None:
            raise
        raise ValueError(f"{args.csv}{_line_of_point(args.csv, exc.point)}: {exc}") from None
    method = methods.get(args.method)
    conditions = {} if args.csv is None else _csv_conditions(args.csv, points, q, method, robot)
    traj = plan_trajectory(points.t, q, method.name, robot, **conditions)
    if args.scale_to_limits:
        traj = scale_to_limits(traj, robot)
    args.out.mkdir(parents=True, exist_ok=True)
    ref = files.write_reference_file(args.out / REFERENCE_NAME, traj, dt=args.dt,
                                     bare=args.bare, robot=robot)
    coef = files.write_coefficient_file(args.out / COEFFICIENT_NAME, traj, bare=args.bare,
                                        robot=robot)
    rows = sample_times(traj, args.dt).size
    segments = traj.c.shape[1]
    print(f"planned {points.t.size} path points from {source}: {args.method} method, "
          f"elbow {args.elbow}")
    print(f"duration {traj.duration:.3f} s, {segments} segments")
    delays = traj.parameters.get("delays")
    if delays and max(delays) > 0:
        print(f"the robot's limits lengthen some moves: the last point is reached "
              f"{max(delays):.3f} s late")
    print(f"reference file    {ref}  {rows} rows at {args.dt:g} s, {ref.stat().st_size} bytes")
    print(f"coefficient file  {coef}  {segments} rows, {coef.stat().st_size} bytes")
    violations = check_limits(traj, robot)
    if not violations:
        print("limits: within the robot's joint, velocity and acceleration limits")
        return EXIT_OK
    print(f"limits: {len(violations)} violation(s), the first: {violations[0]}")
    print(f"{PROG} plan: warning: the trajectory breaks the robot's limits "
          f"({violations[0]}); a controller that checks them will refuse the files "
          f"(try --scale-to-limits)", file=sys.stderr)
    return EXIT_LIMITS


_COLUMNS = {"velocity": "vx,vy,vz,vphi", "acceleration": "ax,ay,az,aphi"}


def _takers(quantity: str, per_point_only: bool = False) -> str:
    """"virtual, hermite or quintic": the registered methods that honour these columns."""
    names = [m.name for m in methods.all_methods()
             if (honoured_points(m, quantity, 3)[1] if per_point_only
                 else honoured_points(m, quantity, 3).any())]
    return " or ".join(", ".join(names).rsplit(", ", 1)) if names else "none"


def _csv_conditions(csv_path: Path, points: PathPoints, q: np.ndarray, method: methods.Method,
                    robot: Scara) -> dict[str, Any]:
    """The method's conditions from the CSV's velocity and acceleration columns.

    A method with a per-point condition of the quantity takes every row (NaN
    rows free); one with end conditions takes the first and the last row and
    tolerates only empty or zero interior rows (the layout before per-point
    columns); any other method tolerates only empty or zero values.  What a
    method cannot honour is a ValueError naming the line and the methods
    that can.
    """
    lines = _data_lines(csv_path)
    where = lambda i: f"{csv_path}, line {lines[i]}"          # noqa: E731
    for quantity, tool_values in (("velocity", points.velocities),
                                  ("acceleration", points.accelerations)):
        if tool_values is None:
            continue
        nonzero = ~np.isnan(tool_values[:, 0]) & np.any(np.nan_to_num(tool_values) != 0, axis=1)
        refused = np.flatnonzero(nonzero & ~honoured_points(method, quantity, len(nonzero)))
        if not refused.size:
            continue
        i = int(refused[0])
        columns = _COLUMNS[quantity]
        if honoured_points(method, quantity, len(nonzero)).any():
            ends = END_CONDITIONS[quantity]
            raise ValueError(
                f"{where(i)}: a{'n' if quantity[0] == 'a' else ''} {quantity} on an interior "
                f"point, which the {method.name} method cannot honour (it takes {ends[0]} and "
                f"{ends[1]}, the first and the last row); use --method "
                f"{_takers(quantity, True)} to impose it, or leave {columns} empty there")
        raise ValueError(f"{where(i)}: the {method.name} method takes no {quantity} conditions "
                         f"({columns}); use --method {_takers(quantity)}, or leave them empty")
    qd, qdd = joint_conditions(points, q, robot, where=where)
    # Rows the method does not use (empty, or zero as in the layout before per-point columns)
    # drop out here.
    return point_conditions(method, qd, qdd)


def _data_lines(csv_path: Path) -> list[int]:
    """File line numbers of the data rows of a path CSV (point i is on ``lines[i]``)."""
    with open(csv_path, newline="", encoding="utf-8-sig") as f:
        lines = [i + 1 for i, row in enumerate(csv.reader(f)) if any(c.strip() for c in row)]
    return lines[1:]                         # skip the header row


def _line_of_point(csv_path: Path, point: int | None) -> str:
    """", line N" for the data row of point ``point`` (0-based) of a path CSV."""
    if not isinstance(point, int):
        return ""
    lines = _data_lines(csv_path)
    return f", line {lines[point]}" if 0 <= point < len(lines) else ""


def _cmd_verify(args: argparse.Namespace) -> int:
    robot = Scara() if args.robot_limits else None
    layout = files.detect_layout(args.file)
    limits = ", within the default robot's limits" if robot is not None else ""
    if layout == "reference":
        ref = files.read_reference_file(args.file, robot=robot, dt=args.dt)
        kind = "bare reference file" if ref.bare else f"reference file ({ref.method})"
        print(f"{args.file}: good {kind}: {ref.rows} rows at {ref.dt:g} s, "
              f"{ref.duration:.3f} s{limits}")
    else:
        if args.dt is not None:
            raise ValueError("--dt applies to reference files only")
        traj = files.read_coefficient_file(args.file, robot=robot)
        bare = _is_bare(args.file)
        kind = "bare coefficient file" if bare else f"coefficient file ({traj.method})"
        print(f"{args.file}: good {kind}: {traj.c.shape[1]} segments, "
              f"{traj.duration:.3f} s{limits}")
    return EXIT_OK


def _is_bare(path: Path) -> bool:
    with open(path, "rb") as f:
        return not f.read(1) == b"#"


# ----------------------------------------------------------------------------- entry point
def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status (never raises for bad input)."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_USAGE
    except SystemExit as exc:            # --help
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        print(f"{PROG} {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{PROG} {args.command}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:             # a bug: still one line, but say so
        if os.environ.get("SCARA_LAB_DEBUG"):
            raise
        print(f"{PROG} {args.command}: internal error ({type(exc).__name__}: "
              f"{_one_line(exc)}); set SCARA_LAB_DEBUG=1 for the traceback", file=sys.stderr)
        return EXIT_ERROR


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":
    raise SystemExit(main())
