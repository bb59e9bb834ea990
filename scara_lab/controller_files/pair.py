"""The two files as a pair: which file is which, writing both or neither, reading them together.

:func:`write_controller_files` writes the reference file and the coefficient
file of one trajectory into a folder as a pair: both are written and verified
to temporaries first, then renamed into place together (a failed rename rolls
back the other), so on any failure the old pair stays.  With headers, each
file names its partner and the CRC-32 of the partner's data, so that
:func:`read_controller_files` (and ``python -m scara_lab verify DIR``) tells
when the two in a folder do not belong together, for instance after a
process was killed between the two renames.  Bare files carry no names: their
positions are compared instead.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import PPoly

from ..robot.scara import JOINT_NAMES, Scara
from ..trajectories.trajectory import Trajectory
from .coefficients import coefficient_text, read_coefficients, stage_coefficients
from .errors import ControllerFileError
from .header import Header, reference_rows
from .io import FileReader, commit, terminate_cleanly
from .layout import COEFFICIENT_FORMAT, REFERENCE_FORMAT, layout_for_columns
from .reference import ReferenceData, read_reference, stage_reference

__all__ = ["REFERENCE_NAME", "COEFFICIENT_NAME", "ControllerFiles", "write_controller_files",
           "read_controller_files", "detect_layout"]

REFERENCE_NAME = "reference.txt"
COEFFICIENT_NAME = "coefficients.txt"

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class ControllerFiles:
    """The pair written: both paths, the reference file's lines and the segments."""

    reference: Path
    coefficients: Path
    reference_rows: int
    segments: int


def write_controller_files(folder: str | os.PathLike, traj: PPoly, *, dt: float = 1e-3,
                           bare: bool = False, robot: Scara | None = None,
                           reference_name: str = REFERENCE_NAME,
                           coefficient_name: str = COEFFICIENT_NAME) -> ControllerFiles:
    """Write the reference file and the coefficient file of ``traj`` into ``folder``, as a pair.

    Both files or neither: each is written to a temporary file and verified,
    then both are renamed into place; if anything fails the files already in
    the folder stay as they were.  With headers, each file names its partner
    (``partner``) and the CRC-32 of its partner's data (``partner_data_crc32``).

    Parameters
    ----------
    folder : path-like
        An existing folder.
    traj : PPoly
        As for :func:`~scara_lab.controller_files.write_reference_file`.
    dt, bare, robot
        As for :func:`~scara_lab.controller_files.write_reference_file`.
    reference_name, coefficient_name : str
        The files' names in ``folder``.

    Returns
    -------
    ControllerFiles
        The two paths, the reference file's rows and the number of segments.

    Raises
    ------
    ValueError, OSError
        As the two writers; nothing in ``folder`` has changed then.
    """
    folder = Path(folder)
    for name in (reference_name, coefficient_name):
        if not isinstance(name, str) or not name or os.sep in name or name in (".", ".."):
            raise ValueError(f"file names must be plain names in the folder, got {name!r}")
    if reference_name == coefficient_name:
        raise ValueError(f"the two files need two names, got {reference_name!r} twice")
    coef = coefficient_text(traj, bare, robot)
    with terminate_cleanly():
        ref = stage_reference(folder / reference_name, traj, dt, bare, robot,
                              None if bare else (coefficient_name, coef.crc))
        try:
            coef_file = stage_coefficients(folder / coefficient_name, coef,
                                           None if bare else (reference_name, ref.data_crc))
        except BaseException:
            ref.file.discard()
            raise
        commit([ref.file, coef_file])
    return ControllerFiles(folder / reference_name, folder / coefficient_name, ref.rows,
                           int(traj.c.shape[1]))


def read_controller_files(first: str | os.PathLike, second: str | os.PathLike | None = None, *,
                          robot: Scara | None = None, dt: float | None = None
                          ) -> tuple[ReferenceData, Trajectory]:
    """Read and verify a pair: a folder (its ``reference.txt`` and ``coefficients.txt``) or two files.

    Each file is verified as its reader does; then the two must belong
    together: with headers, each names the CRC-32 of the other's data; bare,
    the reference file's positions are the coefficient file's trajectory at
    every tick (within 1e-9 and the float64 rounding of the times).

    Returns
    -------
    (ReferenceData, Trajectory)

    Raises
    ------
    ControllerFileError
        As the readers, or ``reason="pair"`` for two files that do not belong
        together (or are not one of each layout).
    """
    if second is None:
        folder = Path(first)
        if not folder.is_dir():
            raise ControllerFileError("is not a folder: give a folder or the two files",
                                      path=folder, reason="unreadable")
        ref_path, coef_path = folder / REFERENCE_NAME, folder / COEFFICIENT_NAME
    else:
        paths = {detect_layout(first): Path(first)}
        other = detect_layout(second)
        if other in paths:
            raise ControllerFileError(f"both this and {first} are {other} files: a pair is one "
                                      f"reference file and one coefficient file", path=second,
                                      reason="pair")
        paths[other] = Path(second)
        ref_path, coef_path = paths["reference"], paths["coefficient"]
    ref, ref_header = read_reference(ref_path, robot, dt)
    traj, coef_header = read_coefficients(coef_path, robot)
    if ref_header is None and coef_header is None:
        _same_motion(ref, ref_path, traj, coef_path)
    elif ref_header is None or coef_header is None:
        bare, full = (ref_path, coef_path) if ref_header is None else (coef_path, ref_path)
        raise ControllerFileError(f"has no header but {full.name} has one: the two files of a "
                                  f"pair are written alike", path=bare, reason="pair")
    else:
        for path, header, partner_path, partner in ((ref_path, ref_header, coef_path, coef_header),
                                                    (coef_path, coef_header, ref_path, ref_header)):
            _check_partner(path, header, partner_path, partner.entries["data_crc32"])
    return ref, traj


def _check_partner(path: Path, header: Header, partner: Path, actual: int) -> None:
    """The header of ``path`` names ``partner``'s data CRC-32, ``actual``."""
    claim = header.entries
    if "partner_data_crc32" not in claim:
        raise ControllerFileError(f"was not written as one of a pair (its header names no "
                                  f"partner), so nothing says it belongs with {partner.name}",
                                  path=path, line=1 + header.lines["data_crc32"], reason="pair")
    if claim["partner_data_crc32"] != actual:
        raise ControllerFileError(
            f"does not belong with {partner.name}: its header names the partner "
            f"{claim['partner']!r} with data CRC-32 {claim['partner_data_crc32']:08x}, but "
            f"{partner.name}'s data have CRC-32 {actual:08x} (one of the two was replaced, or a "
            f"writer was stopped between the two files)", path=path,
            line=1 + header.lines["partner_data_crc32"], reason="pair")


def _same_motion(ref: ReferenceData, ref_path: Path, traj: Trajectory, coef_path: Path) -> None:
    """Bare files: the reference positions are the trajectory at the ticks."""
    duration, h = traj.duration, ref.dt
    expected = reference_rows(duration, h)
    if ref.rows != expected:
        raise ControllerFileError(
            f"has {ref.rows} lines, but the trajectory of {coef_path.name} lasts {duration:.6g} s, "
            f"{expected} lines at {h:g} s: the two files do not belong together", path=ref_path,
            reason="pair", line=1 + min(ref.rows, expected))
    from_start = PPoly.construct_fast(traj.c, traj.x - traj.x[0])
    vmax = np.maximum(ref.velocities.max(axis=0), -ref.velocities.min(axis=0))
    slack = 16.0 * _EPS * traj.c.shape[1] * duration * vmax
    for start in range(0, ref.rows, 1 << 16):
        stop = min(ref.rows, start + (1 << 16))
        t = h * np.arange(start, stop, dtype=float)
        if stop == ref.rows:
            t[-1] = duration
        q = from_start(t)
        bad = np.abs(q - ref.positions[start:stop]) > 1e-9 * (1.0 + np.abs(q)) + slack
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise ControllerFileError(
                f"{JOINT_NAMES[j]} = {ref.positions[start + i, j]:.12g}, but the trajectory of "
                f"{coef_path.name} is at {q[i, j]:.12g} at that tick: the two files do not "
                f"belong together", path=ref_path, line=start + i + 1, reason="pair")


def detect_layout(path: str | os.PathLike) -> str:
    """``"reference"`` or ``"coefficient"``: from the header, or a bare file's column count.

    Raises
    ------
    ControllerFileError
        The file cannot be read, is not a regular file, or is of neither layout.
    """
    with FileReader(path) as f:
        head = f.read(1 << 16)
    if head.startswith(b"# format: "):
        first = head.split(b"\n", 1)[0].decode("ascii", errors="replace")[len("# format: "):]
        kind = {REFERENCE_FORMAT: "reference", COEFFICIENT_FORMAT: "coefficient"}.get(
            first.rstrip("\r"))
        if kind is None:
            raise ControllerFileError(f"unknown file format {first[:80]!r}: expected "
                                      f"{REFERENCE_FORMAT!r} or {COEFFICIENT_FORMAT!r}",
                                      path=path, line=1, reason="header")
        return kind
    if head.startswith(b"#"):
        raise ControllerFileError("the first header line must be '# format: …'", path=path,
                                  line=1, reason="header")
    if not head:
        raise ControllerFileError("the file is empty", path=path, reason="rows")
    n = len(head.split(b"\n", 1)[0].split())
    layout = layout_for_columns(n)
    if layout is None:
        raise ControllerFileError(f"{n} numbers on the first line: a reference file has 8, a "
                                  f"coefficient file 17 (21 or 25 for degrees 4 and 5)",
                                  path=path, line=1, reason="columns")
    return layout.kind
