"""Checker for the controller-file exercise: verify a reference file as the controller must.

Section 4, step a) of the paper: "leitura e verificação da integridade do
arquivo de dados".  The student writes ``verify_reference_file(path)`` that
returns None for an intact reference file and raises
:class:`scara_lab.controller_files.files.ControllerFileError` with the right ``reason`` for a
damaged one: an edited header (``"header"``), a file cut short
(``"truncated"``) or a line with a number lost (``"columns"``), a line lost
or doubled (``"rows"``), a changed digit (``"crc"``).  The truth for every
case is :func:`scara_lab.controller_files.files.read_reference_file`.

The checker writes its files to a temporary folder, which it keeps when a
case fails so that the student can open the file it names.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..trajectories import natural_spline
from ._framework import Case, CheckResult, Mismatch, Part, _finish, case_rng, fmt, run_check

__all__ = ["check_verify_reference_file"]

SEED_FILES = 6301
REASONS = ("header", "truncated", "columns", "rows", "crc")


def _trajectory(rng: np.random.Generator):
    """A short natural spline of the four joints (a few dozen to a few hundred ticks)."""
    n = int(rng.integers(2, 5))
    t = np.concatenate([[0.0], np.cumsum(np.round(rng.uniform(0.02, 0.08, n - 1), 3))])
    base = np.array([0.2, 1.0, 0.1, 0.0])
    q = base + np.round(rng.uniform(-0.02, 0.02, (n, 4)) * np.array([1, 1, 0.2, 1]), 4)
    return natural_spline(t, q)


class _Files:
    """The checker's files: written once, damaged copies, the library's verdict on each."""

    def __init__(self, rng: np.random.Generator, folder: Path | None = None) -> None:
        from ..controller_files import files  # the module of section 4 (imported when needed)
        self.files = files
        self.rng = rng
        self.folder = Path(folder) if folder is not None else \
            Path(tempfile.mkdtemp(prefix="scara_check_files_"))
        self.count = 0

    def original(self) -> bytes:
        self.count += 1
        path = self.folder / f"original_{self.count:02d}.txt"
        self.files.write_reference_file(path, _trajectory(self.rng))
        raw = path.read_bytes()
        path.unlink()
        return raw

    def case(self, raw: bytes, about: str) -> Case:
        """A case for the file ``raw``: the library's verdict is the expected answer."""
        self.count += 1
        path = self.folder / f"case_{self.count:02d}.txt"
        path.write_bytes(raw)
        try:
            self.files.read_reference_file(path)
        except self.files.ControllerFileError as exc:
            reason = exc.reason
            data = {"about": about, "reason": reason,
                    "check_error": lambda err, want=reason: _check_reason(err, want),
                    "no_error_hint": _HINTS.get(reason),
                    "wrong_error_hint": "raise scara_lab.controller_files.files.ControllerFileError(message, "
                                        "path=path, line=..., reason=...) so that the "
                                        "controller can tell a damaged file from a bug."}
            return Case({"path": str(path)}, self.files.ControllerFileError, data)
        return Case({"path": str(path)}, None, {"about": about,
                                                "error_hint": _INTACT_HINT if b"\r\n" in raw
                                                else "this file is intact: return None."})

    # -- the damage ------------------------------------------------------------
    @staticmethod
    def _split(raw: bytes) -> tuple[list[bytes], list[bytes]]:
        lines = raw.splitlines(keepends=True)
        head = [line for line in lines if line.startswith(b"#")]
        return head, lines[len(head):]

    def edit_header(self, raw: bytes) -> tuple[bytes, str]:
        head, data = self._split(raw)
        edits = [(b"# dt: 0.001\n", b"# dt: 0.002\n", "the header's dt: 0.001 became 0.002"),
                 (b"# method: natural\n", b"# method: virtual\n",
                  "the header's method: natural became virtual")]
        rows = next(line for line in head if line.startswith(b"# rows: "))
        n = int(rows.split()[-1])
        edits.append((rows, f"# rows: {n + 1}\n".encode(), f"the header's rows: {n} became "
                      f"{n + 1}"))
        old, new, about = edits[int(self.rng.integers(len(edits)))]
        return raw.replace(old, new, 1), about

    def cut_short(self, raw: bytes) -> tuple[bytes, str]:
        _, data = self._split(raw)
        keep = int(self.rng.integers(5, len(data[-1]) - 5))
        return raw[:len(raw) - len(data[-1]) + keep], (f"the file cut short in its last line, "
                                                       f"after {keep} of its characters")

    def lose_number(self, raw: bytes) -> tuple[bytes, str]:
        head, data = self._split(raw)
        i = int(self.rng.integers(len(data)))
        k = int(self.rng.integers(8))
        # A data line is 8 fixed-width fields, each followed by one space or the end of line.
        text = data[i].decode("ascii")
        width = len(text) // 8
        cut = (text[:k * width] + text[(k + 1) * width:]).rstrip("\n") + "\n"
        data = list(data)
        data[i] = cut.encode("ascii")
        return b"".join(head + data), (f"number {k + 1} of data line {i + 1} (file line "
                                       f"{len(head) + i + 1}) lost")

    def lose_or_double_line(self, raw: bytes) -> tuple[bytes, str]:
        head, data = self._split(raw)
        data = list(data)
        i = int(self.rng.integers(len(data)))
        if self.rng.random() < 0.5:
            del data[i]
            about = f"data line {i + 1} (file line {len(head) + i + 1}) lost"
        else:
            data.insert(i, data[i])
            about = f"data line {i + 1} (file line {len(head) + i + 1}) doubled"
        return b"".join(head + data), about

    def change_digit(self, raw: bytes) -> tuple[bytes, str]:
        head, data = self._split(raw)
        i = int(self.rng.integers(len(data)))
        line = bytearray(data[i])
        digits = [j for j, c in enumerate(line) if chr(c).isdigit()
                  and j + 3 < len(line) and chr(line[j - 1]) not in "e+-"
                  and chr(line[j - 2]) not in "e"]
        j = int(self.rng.choice(digits))
        old = chr(line[j])
        new = str((int(old) + int(self.rng.integers(1, 10))) % 10)
        line[j] = ord(new)
        data = list(data)
        data[i] = bytes(line)
        return b"".join(head + data), (f"one digit of data line {i + 1} (file line "
                                       f"{len(head) + i + 1}) changed from {old!r} to {new!r}")

    def cleanup(self) -> None:
        shutil.rmtree(self.folder, ignore_errors=True)


_INTACT_HINT = ("this file is intact: a text-mode transfer turned its line ends into CR LF, "
                "but the CRCs are over the LF lines. Turn each CR LF back into LF first.")
_HINTS = {
    "header": "the header was edited after writing: its last line, `# header_crc32: …`, is the "
              "CRC-32 (zlib.crc32) of all the header lines before it, line ends included.",
    "truncated": "the last line has no end of line: the file was cut short.",
    "columns": "every data line holds 8 numbers; this one does not.",
    "rows": "the header's `# rows: …` says how many data lines there are.",
    "crc": "every line looks fine, but `# data_crc32: …` is the CRC-32 of all the data lines "
           "(the bytes after the header): compare it.",
}
_ORDER = ("Check the header first (its CRC), then each data line (the end of the last line, the "
          "count of numbers), then the number of lines, and the data CRC last: the first check "
          "that fails gives the reason.")


def _check_reason(err: Exception, want: str) -> Mismatch | None:
    got = getattr(err, "reason", None)
    if got == want:
        return None
    return Mismatch(f"expected a ControllerFileError with reason {want!r}, got reason "
                    f"{fmt(got)}: {err}", _HINTS[want] + " " + _ORDER)


def _compare_intact(case: Case, got: Any) -> Mismatch | None:
    if got is None:
        return None
    return Mismatch(f"expected None (the file is intact), got {fmt(got)}",
                    "return None for an intact file; raise ControllerFileError for a damaged one.")


def build_parts(rng: np.random.Generator, folder: Path) -> list[Part]:
    """The cases, their files written into ``folder`` (the grader's way)."""
    return _parts(_Files(rng, folder))


def _parts(files: _Files) -> list[Part]:
    intact = []
    for k in range(6):
        raw = files.original()
        if k % 2:
            intact.append(files.case(raw.replace(b"\n", b"\r\n"),
                                     "an intact file after a text-mode transfer (CR LF)"))
        else:
            intact.append(files.case(raw, "an intact file"))

    def damaged(how: Callable[[bytes], tuple[bytes, str]], count: int) -> list[Case]:
        out = []
        for _ in range(count):
            raw, about = how(files.original())
            out.append(files.case(raw, about))
        return out

    cut = damaged(files.cut_short, 3) + damaged(files.lose_number, 3)
    return [
        Part("intact files are accepted, also with CR LF line ends", 1, intact,
             "an intact file must pass: return None."),
        Part("an edited header (reason 'header')", 1, damaged(files.edit_header, 5),
             _HINTS["header"]),
        Part("a file cut short, a number lost (reasons 'truncated', 'columns')", 1, cut,
             "look at each data line: does it end with an end of line, does it hold 8 numbers?"),
        Part("a line lost or doubled (reason 'rows')", 1, damaged(files.lose_or_double_line, 6),
             _HINTS["rows"]),
        Part("a changed digit (reason 'crc')", 1, damaged(files.change_digit, 6), _HINTS["crc"]),
    ]


def check_verify_reference_file(verify_reference_file: Callable, *, seed: int | None = None,
                                quiet: bool = False, raise_on_fail: bool = True) -> CheckResult:
    """Check a student's verification of a reference file (section 4, step a).

    Parameters
    ----------
    verify_reference_file : callable
        ``verify_reference_file(path)`` returns None for an intact reference
        file and raises :class:`scara_lab.controller_files.files.ControllerFileError` with
        ``reason`` one of ``"header"``, ``"truncated"``, ``"columns"``,
        ``"rows"``, ``"crc"`` for a damaged one.
    seed, quiet, raise_on_fail
        As for :func:`scara_lab.exercises.check_ik`.

    Returns
    -------
    CheckResult
        5 points: intact files, the header, a line cut or short of a
        number, a line lost or doubled, a changed digit.
    """
    files = _Files(case_rng(seed, SEED_FILES))
    keep = False
    try:
        result = run_check("verify_reference_file", verify_reference_file, _parts(files),
                           _compare_intact, quiet=True, raise_on_fail=False)
        # Keep the files of a failed check for the student to open (not when grading).
        keep = (not result.passed and "not written yet" not in result.message
                and "asks you to build it" not in result.message
                and os.environ.get("SCARA_LAB_GRADING") != "1")
        if keep:
            result.message += f"\n(The files are kept in {files.folder} for you to look at.)"
    finally:
        if not keep:
            files.cleanup()
    return _finish(result, quiet, raise_on_fail)
