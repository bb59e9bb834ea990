"""The one error a controller file gives: :class:`ControllerFileError`, with line and reason."""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["ControllerFileError", "Refusal"]


class ControllerFileError(ValueError):
    """A controller file that failed verification (or could not be read).

    Attributes
    ----------
    path : pathlib.Path or None
        The file.
    line : int or None
        The 1-based line of the file the problem is on, when there is one.
    reason : str
        A short code for the kind of problem: ``"unreadable"``, ``"layout"``,
        ``"header"``, ``"truncated"``, ``"columns"``, ``"format"``,
        ``"not-finite"``, ``"rows"``, ``"crc"``, ``"integration"``,
        ``"duration"``, ``"join"``, ``"limits"`` or ``"pair"``.
    detail : str
        The message without the file and line prefix.
    """

    def __init__(self, detail: str, *, path: str | os.PathLike | None = None,
                 line: int | None = None, reason: str = "invalid") -> None:
        self.path = None if path is None else Path(path)
        self.line = line
        self.reason = reason
        self.detail = detail
        where = "" if path is None else f"{path}"
        if line is not None:
            where += f", line {line}" if where else f"line {line}"
        super().__init__(f"{where}: {detail}" if where else detail)


class Refusal(Exception):
    """Internal: a check failed; ``row`` counts from the first line of the part checked.

    The reader that knows the file and where that part starts turns it into a
    :class:`ControllerFileError` with :meth:`error`.
    """

    def __init__(self, detail: str, reason: str, row: int | None = None) -> None:
        super().__init__(detail)
        self.detail, self.reason, self.row = detail, reason, row

    def error(self, path: str | os.PathLike, first_line: int) -> ControllerFileError:
        """The public error, ``row`` 0 being line ``first_line`` of the file."""
        line = None if self.row is None else first_line + self.row
        return ControllerFileError(self.detail, path=path, line=line, reason=self.reason)
