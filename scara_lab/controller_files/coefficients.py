"""The coefficient file: one line per segment, the polynomial of each joint and its duration.

The paper's layout is the cubic: ``a3 a2 a1 a0`` of joint 1, then of joints 2,
3 and 4, then ``Δt_k`` (17 numbers).  A trajectory of degree ``d`` up to 5
has ``d + 1`` coefficients per joint (4·(d + 1) + 1 numbers, the header's
``degree`` says which); a degree below 3 is written as a cubic.  Written as
``% .16e`` the coefficients read back bit for bit, and the reader returns a
:class:`~scara_lab.Trajectory` of the file's degree.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PPoly

from ..robot.scara import Scara
from ..trajectories.trajectory import Trajectory
from ..trajectories.timing import check_limits
from .errors import ControllerFileError, Refusal
from .header import (Header, build_header, checked_header_size, default_method, partner_entries,
                     trajectory_entries)
from .integrity import breakpoints, join_problem, writable_trajectory
from .io import AtomicFile, commit, terminate_cleanly
from .layout import (MAX_COEFFICIENT_ROWS, MIN_DEGREE, Layout, coefficient_layout,
                     layout_for_columns, prepare_values)
from .reading import crc_problem, crc_refusal, open_file, read_data

__all__ = ["write_coefficient_file", "read_coefficient_file"]

_EPS = float(np.finfo(float).eps)


@dataclass
class CoefficientText:
    """A coefficient file's data lines, ready to be written (and their CRC-32)."""

    layout: Layout
    data: bytes
    crc: int
    entries: dict[str, str]          # the header's lines after the layout's (empty: bare)
    bare: bool


# ----------------------------------------------------------------------------- writing
def write_coefficient_file(path: str | os.PathLike, traj: PPoly, bare: bool = False, *,
                           robot: Scara | None = None) -> Path:
    """Write the coefficient file: one line per segment (section 4).

    Each line holds the coefficients of joint 1, highest power first (for a
    cubic ``a3 a2 a1 a0`` of ``q(τ) = a3 τ³ + a2 τ² + a1 τ + a0``), then of
    joints 2, 3 and 4, in the segment's local time ``τ ∈ [0, Δt_k]``, then
    ``Δt_k``: 17 numbers for a cubic, 21 for a quartic, 25 for a quintic, in
    ``% .16e`` (17 significant digits), which read back bit for bit.

    Parameters
    ----------
    path : path-like
        The file to write (replaced atomically if it exists; a symbolic link
        is written through).
    traj : PPoly
        A polynomial trajectory of the 4 joints, of degree at most 5 (a lower
        degree than 3 is written as a cubic), whose segments join in position
        and velocity; virtual-point segments are segments like the others.
    bare : bool
        Write the paper's matrix alone, without the ``#`` header.
    robot : Scara, optional
        The robot whose parameters go into the header (default ``Scara()``).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    ValueError
        A trajectory that is not a 4-joint polynomial of degree ≤ 5, has a
        segment of no duration, is not C1, holds values beyond 1e100, starts
        beyond ±1e6 s or has more than 10^6 segments.
    OSError
        The file cannot be written; an existing file is then left untouched.
    """
    text = coefficient_text(traj, bare, robot)
    with terminate_cleanly():
        f = stage_coefficients(path, text)
        commit([f])
    return Path(path)


def coefficient_text(traj: PPoly, bare: bool, robot: Scara | None) -> CoefficientText:
    """The data lines of ``traj``'s coefficient file, verified with the reader's rules."""
    c, x = writable_trajectory(traj)
    degree = c.shape[0] - 1
    layout = coefficient_layout(degree)
    segments = c.shape[1]
    if segments > MAX_COEFFICIENT_ROWS:
        raise ValueError(f"`traj` has {segments} segments, more than the {MAX_COEFFICIENT_ROWS} "
                         f"a coefficient file may hold")
    durations = np.diff(x)
    rows = np.concatenate([c.transpose(1, 2, 0).reshape(segments, 4 * (degree + 1)),
                           durations[:, None]], axis=1)
    data = layout.format_block(prepare_values(rows, layout, "the trajectory's coefficients"))
    back, _ = layout.parse_block(data)
    try:
        _trajectory_of(back, layout, float(x[0]))
    except Refusal as exc:
        raise ValueError(f"`traj` cannot be written as a coefficient file: {exc.detail}") from None
    entries: dict[str, str] = {}
    if not bare:
        entries = {"degree": str(degree), "rows": str(segments), "t0": repr(float(x[0])),
                   "duration": repr(float(x[-1] - x[0]))}
        entries |= trajectory_entries(traj, robot, degree)
    return CoefficientText(layout, data, zlib.crc32(data), entries, bare)


def stage_coefficients(path: str | os.PathLike, text: CoefficientText,
                       partner: tuple[str, int] | None = None) -> AtomicFile:
    """Write the coefficient file to a temporary beside ``path``."""
    head = b""
    if not text.bare:
        entries = text.entries | partner_entries(partner)
        checked_header_size(text.layout, entries)
        head = build_header(text.layout, entries, text.crc)
    out = AtomicFile(path)
    try:
        out.write(head + text.data)
    except BaseException:
        out.discard()
        raise
    return out


# ----------------------------------------------------------------------------- reading
def read_coefficient_file(path: str | os.PathLike, robot: Scara | None = None) -> Trajectory:
    """Read and verify a coefficient file (one line per segment).

    Parameters
    ----------
    path : path-like
        The file, with its header or bare.
    robot : Scara, optional
        When given, the trajectory must also respect its limits, checked
        exactly from the polynomials (:func:`scara_lab.check_limits`).

    Returns
    -------
    Trajectory
        The piecewise polynomial (a :class:`scipy.interpolate.PPoly`) of the
        file's degree, starting at the header's ``t0`` (0 for a bare file),
        with the header's method and parameters.  The coefficients read back
        bit for bit.

    Raises
    ------
    ControllerFileError
        As :func:`~scara_lab.controller_files.read_reference_file`, and for
        durations that are not positive or too short for float64 to resolve at
        their time, segments that do not join in position and velocity, or a
        limit exceeded.
    """
    return read_coefficients(path, robot)[0]


def read_coefficients(path: str | os.PathLike, robot: Scara | None = None
                      ) -> tuple[Trajectory, Header | None]:
    """:func:`read_coefficient_file`, and the file's header (None when bare)."""
    reader, header, first_line = open_file(path, "coefficient")
    with reader:
        if header is None:
            layout = (layout_for_columns(len(reader.first_data_line().split()))
                      or coefficient_layout(MIN_DEGREE))
            if layout.kind != "coefficient":
                layout = coefficient_layout(MIN_DEGREE)     # it diagnoses the line
            announced = None
        else:
            layout, announced = header.layout, header.entries["rows"]
        values, _, crc = read_data(reader, layout, first_line, announced)
    n = values.shape[0]
    if announced is not None and n != announced:
        raise ControllerFileError(
            f"the header announces {announced} segments but the file has {n} (a line lost, "
            f"doubled, or the file cut short?)", path=path,
            line=first_line + min(n, announced), reason="rows")
    crc_text = crc_problem(crc, header)
    t0 = 0.0 if header is None else header.entries["t0"]
    try:
        c, x = _trajectory_of(values, layout, t0)
    except Refusal as exc:
        raise crc_refusal(exc, path, first_line, crc_text) from None
    if crc_text is not None:
        raise ControllerFileError(crc_text, path=path, reason="crc")
    if header is None:
        method, params = default_method(layout.degree), {}
    else:
        total, stated = float(x[-1] - x[0]), header.entries["duration"]
        # cumsum of n durations: within n ulps of the absolute time.
        allowed = 4.0 * max(16, n) * _EPS * (abs(t0) + abs(stated))
        if abs(total - stated) > allowed:
            raise ControllerFileError(f"the segments last {total!r} s in all, the header says "
                                      f"{stated!r} s", path=path, line=1, reason="header")
        method, params = header.entries["method"], header.entries["parameters"]
    try:
        traj = Trajectory.from_coefficients(c, x, method, params)
    except (TypeError, ValueError) as exc:
        raise ControllerFileError(f"header parameters: {exc}", path=path, reason="header",
                                  line=1 + header.lines["parameters"]) from None
    if robot is not None:
        try:
            bad = check_limits(traj, robot)
        except ValueError as exc:
            raise ControllerFileError(f"the robot's limits cannot be checked: {exc}", path=path,
                                      line=first_line, reason="limits") from None
        if bad:
            seg = int(np.clip(np.searchsorted(x, bad[0].time, side="right") - 1, 0, n - 1))
            raise ControllerFileError(f"the trajectory breaks the robot's limits: {bad[0]}"
                                      + (f" ({len(bad) - 1} more)" if len(bad) > 1 else ""),
                                      path=path, line=first_line + seg, reason="limits")
    return traj, header


def _trajectory_of(values: np.ndarray, layout: Layout, t0: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients c[power, segment, joint] and breakpoints of the data lines, checked.

    Raises :class:`Refusal`: a duration that is not positive or not resolved
    at its time, or segments that do not join.
    """
    n, degree = values.shape[0], layout.degree
    c = values[:, :-1].reshape(n, 4, degree + 1).transpose(2, 0, 1)
    durations = values[:, -1]
    x = breakpoints(durations, t0)
    problem = join_problem(c, durations, abs(t0) + float(x[-1] - x[0]))
    if problem is not None:
        what, reason, s = problem
        raise Refusal(f"{what} (a damaged digit, or a line lost or doubled?)", reason, s)
    return np.ascontiguousarray(c), x
