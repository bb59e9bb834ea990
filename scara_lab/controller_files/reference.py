"""The reference file: one line per controller tick, positions and velocities (section 4).

Writing samples the trajectory at ``k·dt`` from its start (the final instant
last), in blocks of lines: each block is formatted with one ``%`` format
string, read back with the reader's own parser, added to the CRC and written
out, so that memory holds the parsed samples but never the whole text.  The
samples are then verified with the reader's rules before the file replaces
anything.  Reading is verifying (the paper's step a): the header, the layout
of every line, the rows, the CRCs, positions against integrated velocities
and, with a robot, its limits.
"""

from __future__ import annotations

import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_scalar
from ..robot.scara import Scara
from .errors import ControllerFileError, Refusal
from .header import (MAX_TIME, MIN_DT, Header, build_header, checked_header_size, partner_entries,
                     reference_rows, trajectory_entries)
from .integration import verify_motion
from .integrity import reference_limits, writable_trajectory
from .io import AtomicFile, commit, terminate_cleanly
from .layout import MAX_REFERENCE_ROWS, REFERENCE, prepare_values
from .reading import crc_problem, crc_refusal, open_file, read_data

__all__ = ["ReferenceData", "write_reference_file", "read_reference_file"]

_CHUNK = 1 << 15             # lines sampled, formatted and written at once (5 MB of text)


@dataclass(frozen=True, eq=False)
class ReferenceData:
    """A verified reference file.

    Attributes
    ----------
    positions, velocities : ndarray, shape (rows, 4)
        θ1 θ2 d3 θ4 in rad, rad, m, rad and their rates, one row per tick.
    dt : float
        The sample period in s (the controller's 1 ms unless written otherwise).
    t0 : float
        Time of the first row (0 for a bare file).
    duration : float
        Time from the first row to the last; the last step is shorter than
        ``dt`` when the duration is not a whole number of ticks.
    method : str or None
        The trajectory's method (``None`` for a bare file).
    parameters : dict
        The method's parameters (empty for a bare file).
    robot : dict or None
        The robot's parameters from the header (``None`` for a bare file).
    bare : bool
        True for the paper's matrix without a header.
    path : pathlib.Path
        The file read.
    header : dict
        Every header entry, as read.
    """

    positions: np.ndarray
    velocities: np.ndarray
    dt: float
    t0: float
    duration: float
    method: str | None
    parameters: dict[str, Any]
    robot: dict[str, Any] | None
    bare: bool
    path: Path
    header: dict[str, Any] = field(default_factory=dict)

    @property
    def rows(self) -> int:
        """Number of data lines (ticks)."""
        return int(self.positions.shape[0])

    @property
    def times(self) -> np.ndarray:
        """Time of each row: ``t0 + k dt``, the last one the final instant."""
        t = self.t0 + self.dt * np.arange(self.rows)
        if self.rows > 1:
            t[-1] = self.t0 + self.duration
        return t


@dataclass
class Staged:
    """A verified file written to its temporary, waiting for :func:`~.io.commit`."""

    file: AtomicFile
    data_crc: int
    rows: int


def _period(dt: Any) -> float:
    return as_scalar("dt", dt, positive=True, unit="s", minimum=MIN_DT, maximum=MAX_TIME)


# ----------------------------------------------------------------------------- writing
def write_reference_file(path: str | os.PathLike, traj: PPoly, dt: float = 1e-3,
                         bare: bool = False, *, robot: Scara | None = None) -> Path:
    """Write the reference file: one line per controller tick (section 4).

    Parameters
    ----------
    path : path-like
        The file to write (replaced atomically if it exists; a symbolic link
        is written through).
    traj : PPoly
        A polynomial trajectory of the 4 joints, of degree at most 5, whose
        segments join in position and velocity (every trajectory of this
        package).
    dt : float
        Sample period in s: the controller's 1 ms (at least 1 µs).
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
        A trajectory that is not a 4-joint polynomial of degree ≤ 5, is not
        C1, holds values beyond 1e100, starts beyond ±1e6 s, would need more
        than 10^7 + 1 lines (10^4 s at 1 ms: write the coefficient file), or
        changes within one tick in a way that a file at this sample period
        cannot show (the writer verifies its own text with the reader's rules
        before writing; see ``docs/controller-files.md``).
    OSError
        The file cannot be written; an existing file is then left untouched.

    Notes
    -----
    Row ``k`` is the trajectory at ``t0 + k·dt`` (evaluated at ``k·dt`` from
    its start, so that ``t0`` rounds nothing), the last row the final instant.
    Numbers are written as ``% .12e``: 13 significant digits, so every value
    reads back within half a unit of its 13th digit (a relative 5e-13).
    """
    with terminate_cleanly():
        staged = stage_reference(path, traj, dt, bare, robot)
        commit([staged.file])
    return Path(path)


def stage_reference(path: str | os.PathLike, traj: PPoly, dt: float, bare: bool,
                    robot: Scara | None, partner: tuple[str, int] | None = None) -> Staged:
    """Write and verify the reference file to a temporary beside ``path``."""
    c, x = writable_trajectory(traj)
    dt = _period(dt)
    duration = float(x[-1] - x[0])
    rows = reference_rows(duration, dt)
    if rows > MAX_REFERENCE_ROWS:
        raise ValueError(
            f"`traj` lasts {duration:.6g} s: at dt = {dt:g} s its reference file would have "
            f"{rows} lines ({rows * REFERENCE.line_length / 1e9:.2g} GB), more than the "
            f"{MAX_REFERENCE_ROWS} a reference file may hold; write the coefficient file (one "
            f"line per segment) or use a larger dt")
    entries: dict[str, str] = {}
    if not bare:
        entries = {"dt": repr(dt), "rows": str(rows), "t0": repr(float(x[0])),
                   "duration": repr(duration)}
        entries |= trajectory_entries(traj, robot, c.shape[0] - 1) | partner_entries(partner)
    head_size = 0 if bare else checked_header_size(REFERENCE, entries)
    out = AtomicFile(path)
    try:
        values, exponents, crc = _write_samples(out, head_size, c, x, dt, rows)
        try:
            verify_motion(values, exponents, REFERENCE, dt, None if bare else duration, bare)
        except Refusal as exc:
            k = min(exc.row or 0, rows - 1)
            near = x[0] + (duration if k == rows - 1 else k * dt)
            raise ValueError(
                f"`traj` cannot be written as a{' bare' if bare else ''} reference file at "
                f"dt = {dt:g} s: near t = {near:.6g} s it changes within one sample period in a "
                f"way that the file's positions and velocities cannot confirm ({exc.detail}); "
                f"write the coefficient file, a smaller dt"
                + (", or the file with its header" if bare else "")) from None
        if not bare:
            out.write(build_header(REFERENCE, entries, crc), offset=0)
    except BaseException:
        out.discard()
        raise
    return Staged(out, crc, rows)


def _write_samples(out: AtomicFile, offset: int, c: np.ndarray, x: np.ndarray, dt: float,
                   rows: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Sample, format and write the data lines block by block; their parsed values and CRC."""
    from_start = PPoly.construct_fast(c, x - x[0])    # checked by writable_trajectory
    duration = float(x[-1] - x[0])
    values = np.empty((rows, REFERENCE.cols))
    exponents = np.empty((rows, REFERENCE.cols), np.int8)
    crc = 0
    out.seek(offset)
    for start in range(0, rows, _CHUNK):
        stop = min(rows, start + _CHUNK)
        t = dt * np.arange(start, stop, dtype=float)
        if stop == rows:
            t[-1] = duration
        block = prepare_values(np.hstack([from_start(t), from_start(t, 1)]), REFERENCE,
                               "the sampled trajectory")
        text = REFERENCE.format_block(block)
        values[start:stop], exponents[start:stop] = REFERENCE.parse_block(text)
        crc = zlib.crc32(text, crc)
        out.write(text)
    return values, exponents, crc


# ----------------------------------------------------------------------------- reading
def read_reference_file(path: str | os.PathLike, robot: Scara | None = None, *,
                        dt: float | None = None) -> ReferenceData:
    """Read and verify a reference file (one line per controller tick).

    Parameters
    ----------
    path : path-like
        The file, with its header or bare.
    robot : Scara, optional
        When given, the samples must also respect its joint, velocity and
        acceleration limits (the acceleration as the mean over each tick).
    dt : float, optional
        Sample period of a *bare* file, in s (default the paper's 1 ms).  A
        file with a header states its own; giving another one is an error.

    Returns
    -------
    ReferenceData
        ``positions`` and ``velocities`` (rows, 4), ``dt`` and the header.

    Raises
    ------
    ControllerFileError
        With the line and the reason (``.reason``): not a regular file, a
        missing or changed header, a line cut short, the wrong number of
        columns or rows, a number not written in the layout or not finite, a
        CRC mismatch, positions that disagree with the integrated velocities,
        or a limit exceeded.  See ``docs/controller-files.md`` for what each
        check can and cannot catch, in particular in a bare file, and for the
        bounds on what is read.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from scara_lab import natural_spline, write_reference_file, read_reference_file
    >>> traj = natural_spline([0.0, 0.5], [[0.0, 1.0, 0.1, 0.0], [0.2, 1.1, 0.1, 0.3]])
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "reference.txt"
    >>> _ = write_reference_file(path, traj)
    >>> ref = read_reference_file(path)
    >>> ref.rows, ref.dt, ref.positions.shape
    (501, 0.001, (501, 4))
    """
    return read_reference(path, robot, dt)[0]


def read_reference(path: str | os.PathLike, robot: Scara | None = None, dt: float | None = None
                   ) -> tuple[ReferenceData, Header | None]:
    """:func:`read_reference_file`, and the file's header (None when bare)."""
    asked = None if dt is None else _period(dt)
    reader, header, first_line = open_file(path, "reference")
    with reader:
        if header is None:
            period, t0, duration = 1e-3 if asked is None else asked, 0.0, None
            entries: dict[str, Any] = {}
        else:
            entries = header.entries
            period, t0, duration = entries["dt"], entries["t0"], entries["duration"]
            if asked is not None and abs(asked - period) > 1e-12 * period:
                raise ControllerFileError(f"the header's sample period is {period:g} s, not "
                                          f"the {asked:g} s asked for", path=path, line=1,
                                          reason="header")
        values, exponents, crc = read_data(reader, REFERENCE, first_line,
                                           None if header is None else entries["rows"])
    n = values.shape[0]
    if header is not None and n != entries["rows"]:
        announced = entries["rows"]
        what = "fewer" if n < announced else "more"
        raise ControllerFileError(
            f"the header announces {announced} data lines but the file has {n} ({what}: a line "
            f"lost{', the file cut short' if n < announced else ''} or a line doubled?)",
            path=path, line=first_line + min(n, announced), reason="rows")
    crc_text = crc_problem(crc, header)
    try:
        duration = verify_motion(values, exponents, REFERENCE, period, duration, header is None)
        if crc_text is not None:
            raise ControllerFileError(crc_text, path=path, reason="crc")
        if robot is not None:
            reference_limits(values, exponents, REFERENCE, period, duration, robot)
    except Refusal as exc:
        raise crc_refusal(exc, path, first_line, crc_text) from None
    return ReferenceData(values[:, :4], values[:, 4:], period, t0, duration,
                         entries.get("method"), entries.get("parameters", {}),
                         entries.get("robot"), header is None, Path(path), entries), header
