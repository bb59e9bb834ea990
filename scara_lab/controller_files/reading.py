"""The steps both readers share: open, read the header, read the data within a bound.

The bound comes before the data are read: a file with a header may hold its
announced rows (plus a little, so that an added line is still diagnosed as
one), a bare file at most the layout's ``max_rows``; a larger file is refused
from its size on disk.  The data are then read in blocks, each checked
against the layout and parsed into one preallocated array, the CRC-32 updated
on the way.
"""

from __future__ import annotations

import os
import zlib
from typing import Any

import numpy as np

from .errors import ControllerFileError, Refusal
from .header import MAX_HEADER_BYTES, Header, read_header
from .io import FileReader
from .layout import Layout

__all__ = ["open_file", "read_data", "crc_problem", "crc_refusal"]

_SLACK = 1 << 20          # bytes beyond the announced rows that are still read and diagnosed


def open_file(path: str | os.PathLike, kind: str) -> tuple[FileReader, Header | None, int]:
    """The open file, its verified header (None when bare) and the 1-based line of the data."""
    reader = FileReader(path)
    try:
        header = read_header(reader.header_lines(MAX_HEADER_BYTES), kind)
    except Refusal as exc:
        reader.close()
        raise exc.error(path, 1) from None
    except BaseException:
        reader.close()
        raise
    return reader, header, (0 if header is None else header.count) + 1


def read_data(reader: FileReader, layout: Layout, first_line: int, rows: int | None
              ) -> tuple[np.ndarray, np.ndarray, int]:
    """Values (n, cols), printed exponents (n, cols) and CRC-32 of the data lines.

    ``rows``: the rows the header announces (None for a bare file).
    """
    path, L = reader.path, layout.line_length
    on_disk = reader.size - reader.consumed + reader.pending
    limit = (layout.max_rows if rows is None else rows) * (L + 1) + (0 if rows is None else _SLACK)
    if on_disk > limit:
        if rows is None:
            detail = (f"the data take {on_disk} bytes: more than a {layout.title} may hold "
                      f"({layout.max_rows} lines of {L} bytes)")
        else:
            detail = (f"the header announces {rows} data lines ({rows * L} bytes), but the data "
                      f"take {on_disk} bytes: far more lines than announced")
        raise ControllerFileError(detail, path=path, reason="rows",
                                  line=first_line + (layout.max_rows if rows is None else rows))
    capacity = on_disk // L
    values = np.empty((capacity, layout.cols))
    exponents = np.empty((capacity, layout.cols), np.int8)
    n, crc = 0, 0
    try:
        for block in reader.data_blocks(limit, L + 64):
            v, e = layout.parse_block(block)
            m = v.shape[0]
            if n + m > capacity:
                raise Refusal("the file grew while it was read", "rows", m)
            values[n:n + m], exponents[n:n + m] = v, e
            crc = zlib.crc32(block, crc)
            n += m
    except Refusal as exc:                  # (its row counts from the lines not yet read)
        if exc.row is not None:
            exc.row += n
        raise exc.error(path, first_line) from None
    if n == 0:
        raise ControllerFileError("the file has no data lines", path=path, line=first_line,
                                  reason="rows")
    return values[:n], exponents[:n], crc


def crc_problem(crc: int, header: Header | None) -> str | None:
    """Why the data's CRC-32 disagrees with the header's, or None."""
    if header is None or crc == header.entries["data_crc32"]:
        return None
    return (f"the data were changed after writing: their CRC-32 is {crc:08x}, the header "
            f"says {header.entries['data_crc32']:08x}")


def crc_refusal(exc: Refusal, path: Any, first_line: int, crc: str | None
                ) -> ControllerFileError:
    """The public error; with a CRC mismatch, the check that failed only locates it."""
    if crc is None:
        return exc.error(path, first_line)
    line = None if exc.row is None else first_line + exc.row
    return ControllerFileError(f"{crc}; the first inconsistency is on this line: {exc.detail}",
                               path=path, line=line, reason="crc")
