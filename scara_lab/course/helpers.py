"""Small tested helpers for the course notebooks 07 and 08 (controller files, the robot's side).

Notebook 07 damages controller files on purpose and compares the sizes of
the paper's two layouts (section 4); the few lines that do so live here, so
that a test reaches them.  Both notebooks keep their files in a
:func:`scratch_folder`.  No matplotlib here: the core never imports it.
"""

from __future__ import annotations

import atexit
import os
import re
import secrets
import shutil
import tempfile
from pathlib import Path
from typing import NamedTuple, Sequence

from scipy.interpolate import PPoly

from .._validate import as_int, as_scalar, as_text
from ..controller_files import write_coefficient_file, write_reference_file
from ..trajectories.timing import time_scaled
from ..trajectories.trajectory import check_trajectory

__all__ = ["Damage", "change_digit", "LayoutSize", "layout_sizes", "scratch_folder"]

# A number as both layouts write it: sign or space, d.ddd…, e, sign, two digits.
_NUMBER = re.compile(rb"[ -]([0-9])\.([0-9]+)e[+-][0-9]{2}")


def scratch_folder(prefix: str = "scara_lab_") -> Path:
    """A new temporary folder for a notebook's files, removed when the kernel stops.

    Not at the notebook's end: a student runs cells again in any order, and
    a folder removed by a last cell made every cell above it fail when run
    again.  The folder (and everything in it) goes when the Python process
    exits, as a kernel does when it is shut down or restarted.

    Parameters
    ----------
    prefix : str
        The start of the folder's name, e.g. ``"scara_lab_07_"``.

    Returns
    -------
    Path
        The folder, empty.
    """
    prefix = as_text("prefix", prefix)
    if os.sep in prefix or (os.altsep and os.altsep in prefix):
        raise ValueError(f"`prefix` is the start of a folder's name, not a path: got {prefix!r}")
    path = Path(tempfile.mkdtemp(prefix=prefix))
    atexit.register(shutil.rmtree, path, ignore_errors=True)
    return path


class Damage(NamedTuple):
    """One changed digit: where it is and the number before and after."""

    line: int       #: 1-based line of the file
    field: int      #: 0-based number on that line
    before: str     #: the number as written
    after: str      #: the number as damaged


def _write_atomically(path: Path, data: bytes) -> None:
    tmp = path.parent / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def change_digit(src: str | os.PathLike, dest: str | os.PathLike, line: int, field: int = 0,
                 digit: int = 1) -> Damage:
    """Copy a controller file with one digit of one number changed (a damaged transfer).

    Parameters
    ----------
    src, dest : path-like
        The good file and where to write the damaged copy (may be the same).
    line : int
        1-based line of the file; it must be a data line, not a ``#`` line.
    field : int
        Which number on the line, from 0 (8 per line in a reference file, 17
        in a coefficient file).
    digit : int
        Which digit of the mantissa: 0 is the one before the decimal point,
        1 the first after it, and so on.  It becomes the next digit, ``9``
        becoming ``0``; everything else stays byte for byte.

    Returns
    -------
    Damage
        The line, the field and the number before and after.

    Raises
    ------
    ValueError
        A line that does not exist or is not a data line, or a field or digit
        that the line does not have.
    """
    raw = Path(src).read_bytes()
    lines = raw.splitlines(keepends=True)
    line = as_int("line", line, minimum=1, maximum=len(lines),
                  what=f"a line of {src} (1..{len(lines)})")
    text = lines[line - 1]
    if text.startswith(b"#"):
        raise ValueError(f"`line` {line} of {src} is a '#' header line, not a data line")
    numbers = list(_NUMBER.finditer(text))
    field = as_int("field", field, minimum=0, maximum=len(numbers) - 1,
                   what=f"0..{len(numbers) - 1} on line {line} of {src} ({len(numbers)} numbers)")
    m = numbers[field]
    n_digits = 1 + len(m.group(2))
    digit = as_int("digit", digit, minimum=0, maximum=n_digits - 1,
                   what=f"0..{n_digits - 1} (the mantissa's digits)")
    # Byte offset of the chosen digit: the one before the point, or the k-th after it.
    at = m.start(1) if digit == 0 else m.start(2) + digit - 1
    new_digit = b"%d" % ((text[at] - 48 + 1) % 10)
    damaged = text[:at] + new_digit + text[at + 1:]
    lines[line - 1] = damaged
    _write_atomically(Path(dest), b"".join(lines))
    before = m.group(0).decode("ascii")
    after = damaged[m.start():m.end()].decode("ascii")
    return Damage(line, field, before, after)


class LayoutSize(NamedTuple):
    """The two files of one trajectory: how long it lasts, how many data lines, how many bytes."""

    duration: float
    reference_rows: int
    reference_bytes: int
    coefficient_rows: int
    coefficient_bytes: int


def layout_sizes(traj: PPoly, durations: Sequence[float], folder: str | os.PathLike,
                 dt: float = 1e-3) -> list[LayoutSize]:
    """Sizes of both controller files of ``traj`` slowed down or sped up to each duration.

    Section 4 of the paper: the reference file needs 1000 lines per second of
    motion, the coefficient file one line per segment, whatever the duration.
    Each trajectory is ``traj`` uniformly time-scaled
    (:func:`~scara_lab.trajectories.timing.time_scaled`) to the duration; its two files
    are written into ``folder`` (with their ``#`` headers), measured and
    removed again.

    Parameters
    ----------
    traj : PPoly
        A 4-joint cubic trajectory of this package.
    durations : sequence of float
        Durations to measure, s (each > 0).
    folder : path-like
        An existing folder for the files while they are measured.
    dt : float
        Sample period of the reference file, s.

    Returns
    -------
    list of LayoutSize
        One per duration, in order.
    """
    check_trajectory(traj, joints=4)
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"`folder` must be an existing folder, got {str(folder)!r}")
    if isinstance(durations, (str, bytes)) or not hasattr(durations, "__iter__"):
        raise ValueError(f"`durations` must be a sequence of times in s, got {durations!r:.80}")
    rows = []
    for i, duration in enumerate(durations):
        duration = as_scalar(f"durations[{i}]", duration, positive=True, unit="s",
                             what="a positive time in s")
        scaled = time_scaled(traj, duration / (traj.x[-1] - traj.x[0]))
        ref = write_reference_file(folder / f".sizes_{i}.ref", scaled, dt=dt)
        coef = write_coefficient_file(folder / f".sizes_{i}.coef", scaled)
        try:
            rows.append(LayoutSize(duration, _data_lines(ref), ref.stat().st_size,
                                   _data_lines(coef), coef.stat().st_size))
        finally:
            ref.unlink(missing_ok=True)
            coef.unlink(missing_ok=True)
    return rows


def _data_lines(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for text in f if not text.startswith(b"#"))
