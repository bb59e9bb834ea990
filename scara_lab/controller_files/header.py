"""The ``#`` header of a controller file: its keys, how it is written, how strictly it is read.

A header is a few ``# key: value`` lines before the data (so that
``numpy.loadtxt`` still reads the data alone): the format, the columns and
units, the row count, times, the method and its parameters, the robot, the
partner file of a pair and two CRC-32s.  Reading it is strict: the first line
names the format, every key appears once, no key is unknown, numbers are
written exactly as the writer writes them (the shortest decimal that reads
back), JSON values are bounded in depth, times are bounded so that float64
resolves them finely, and the header's own CRC matches.  A header is at most
16 lines and 16 MiB (a long trajectory's parameters need room).
"""

from __future__ import annotations

import json
import math
import re
import zlib
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from ..trajectories.trajectory import unnamed_method
from .errors import Refusal
from .layout import (COEFFICIENT_FORMAT, MAX_DEGREE, MIN_DEGREE, REFERENCE, REFERENCE_FORMAT,
                     Layout, coefficient_layout)

__all__ = ["Header", "read_header", "build_header", "header_json", "MAX_TIME", "MIN_DT",
           "MAX_HEADER_BYTES", "MAX_JSON_DEPTH", "reference_rows"]

#: Times in a file stay within ±10^6 s, where float64 resolves 1.2e-10 s: a larger
#: ``t0`` would round the breakpoints coarsely enough to hide damage.
MAX_TIME = 1e6
#: The shortest sample period a reference file may have (a 1 MHz controller).
MIN_DT = 1e-6
MAX_HEADER_BYTES = 16 * 2**20
MAX_JSON_DEPTH = 16

_KEYS = {
    "reference": ("format", "writer", "columns", "units", "number_format", "dt", "rows", "t0",
                  "duration", "method", "parameters", "robot", "partner",
                  "partner_data_crc32", "data_crc32", "header_crc32"),
    "coefficient": ("format", "writer", "columns", "units", "number_format", "degree", "rows",
                    "t0", "duration", "method", "parameters", "robot", "partner",
                    "partner_data_crc32", "data_crc32", "header_crc32"),
}
_OPTIONAL = {"degree", "partner", "partner_data_crc32"}
_KINDS = {REFERENCE_FORMAT: "reference", COEFFICIENT_FORMAT: "coefficient"}
_LINE = re.compile(r"# ([a-z0-9_]+): (.*)\n")
TOKEN = re.compile(r"[A-Za-z0-9_.+/-]+")
_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"')


@dataclass(frozen=True)
class Header:
    """A verified header: its values, the line of each key, the data's layout."""

    entries: dict[str, Any]
    lines: dict[str, int]             # key -> 0-based line of the file
    count: int                        # number of header lines
    layout: Layout


def reference_rows(duration: float, dt: float) -> int:
    """Lines of a reference file: one per tick from 0 to ``duration``, the final instant included."""
    return int(math.ceil(duration / dt - 1e-9)) + 1


# ----------------------------------------------------------------------------- writing
def header_json(value: Any) -> str:
    """``value`` as one line of JSON (numpy arrays and numbers as plain lists and numbers)."""
    def default(o: Any) -> Any:
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (np.floating, np.integer, np.bool_)):
            return o.item()
        raise TypeError(f"cannot write {type(o).__name__} in a file header")
    return json.dumps(value, sort_keys=True, allow_nan=False, ensure_ascii=True, default=default)


def build_header(layout: Layout, entries: dict[str, str], data_crc: int) -> bytes:
    """The header lines of a file whose data have CRC-32 ``data_crc``."""
    from .. import __version__
    lines = [f"# format: {layout.format}", f"# writer: scara_lab {__version__}",
             f"# columns: {' '.join(layout.columns)}", f"# units: {' '.join(layout.units)}",
             f"# number_format: {layout.number_format}"]
    lines += [f"# {key}: {value}" for key, value in entries.items()]
    lines.append(f"# data_crc32: {data_crc:08x}")
    head = "".join(line + "\n" for line in lines).encode("ascii")
    return head + f"# header_crc32: {zlib.crc32(head):08x}\n".encode("ascii")


# ----------------------------------------------------------------------------- reading
def read_header(lines: Iterable[bytes], kind: str) -> Header | None:
    """Check the ``#`` lines (LF-terminated, in order) of a ``kind`` file; None when there are none.

    Each line is checked as it comes, so that a reader stops at the first bad
    one without reading on.  Raises :class:`Refusal` with the 0-based line.
    """
    raw: list[bytes] = []
    found: dict[str, tuple[str, int]] = {}
    keys = _KEYS[kind]
    for i, line in enumerate(lines):
        try:
            text = line.decode("ascii")
        except UnicodeDecodeError:
            raise Refusal("the header line is not ASCII text", "header", i) from None
        mo = _LINE.fullmatch(text)
        if mo is None:
            raise Refusal(f"the header line {text.strip()[:80]!r} is not '# key: value'",
                          "header", i)
        key, value = mo.groups()
        if i == 0:
            if key != "format":
                raise Refusal("the first header line must be '# format: …'", "header", 0)
            if value not in _KINDS:
                raise Refusal(f"unknown file format {value[:80]!r}: expected "
                              f"{REFERENCE_FORMAT!r} or {COEFFICIENT_FORMAT!r}", "header", 0)
            if _KINDS[value] != kind:
                raise Refusal(f"this is a {_KINDS[value]} file ({value}), not a {kind} file",
                              "layout", 0)
        if key in found:
            raise Refusal(f"the header key {key!r} appears twice", "header", i)
        if key not in keys:
            raise Refusal(f"unknown header key {key!r} for format {found['format'][0]}",
                          "header", i)
        found[key] = (value, i)
        raw.append(line)
    if not raw:
        return None
    last = len(raw) - 1
    if "header_crc32" not in found or found["header_crc32"][1] != last:
        raise Refusal("the header must end with the line '# header_crc32: …'", "header", last)
    crc = _parse("header_crc32", found["header_crc32"][0], last, REFERENCE)
    actual = zlib.crc32(b"".join(raw[:-1]))
    if crc != actual:
        raise Refusal(f"the header was changed after writing: its CRC-32 is {actual:08x}, the "
                      f"header_crc32 line says {crc:08x}", "header", last)
    for key in keys:
        if key not in found and key not in _OPTIONAL:
            raise Refusal(f"the header lacks the key {key!r}", "header", last)
    if ("partner" in found) != ("partner_data_crc32" in found):
        raise Refusal("the header names a partner file without its data CRC, or the other "
                      "way round: 'partner' and 'partner_data_crc32' come together", "header",
                      found.get("partner", found.get("partner_data_crc32"))[1])
    layout = REFERENCE
    if kind == "coefficient":
        degree = _parse("degree", *found.get("degree", ("3", last)), layout)
        layout = coefficient_layout(degree)
    entries = {key: _parse(key, value, i, layout) for key, (value, i) in found.items()}
    header = Header(entries, {key: i for key, (_, i) in found.items()}, len(raw), layout)
    _check_consistency(header)
    return header


def _check_consistency(header: Header) -> None:
    """Times within ±MAX_TIME; a reference file's rows agree with its duration and dt."""
    e, lines = header.entries, header.lines
    if abs(e["t0"]) + e["duration"] > MAX_TIME:
        key = "t0" if abs(e["t0"]) > e["duration"] else "duration"
        raise Refusal(f"header {key}: a file spans t0 = {e['t0']!r} s to t0 + duration = "
                      f"{e['t0'] + e['duration']!r} s, but times must stay within ±{MAX_TIME:g} s "
                      f"(beyond, float64 resolves time too coarsely to check the data: shift "
                      f"the trajectory to start near 0)", "header", lines[key])
    rows = e["rows"]
    if rows > header.layout.max_rows:
        raise Refusal(f"header rows: {rows} lines, more than a {header.layout.title} may hold "
                      f"({header.layout.max_rows})", "header", lines["rows"])
    if header.layout.kind == "reference":
        expected = reference_rows(e["duration"], e["dt"])
        if rows != expected:
            raise Refusal(f"the header is inconsistent: {e['duration']!r} s at {e['dt']!r} s per "
                          f"row makes {expected} rows, not the {rows} it announces", "header", 0)


class _Bad(Exception):
    """A header value of the wrong kind: what it must be."""


def _parse(key: str, value: str, line: int, layout: Layout) -> Any:
    try:
        return _VALUES[key](value, layout)
    except _Bad as exc:
        raise Refusal(f"header {key}: {exc}, got {value[:80]!r}", "header", line) from None


def _layout_text(text: Callable[[Layout], str], what: str,
                 split: bool = False) -> Callable[[str, Layout], Any]:
    """The value the layout dictates (``what`` says whose it is, e.g. "the columns of")."""
    def check(value: str, layout: Layout) -> Any:
        if value != text(layout):
            raise _Bad(f"{what.format(title=layout.title)} {text(layout)!r}")
        return value.split() if split else value
    return check


def _crc(value: str, layout: Layout) -> int:
    if not re.fullmatch(r"[0-9a-f]{8}", value):
        raise _Bad("must be 8 lowercase hexadecimal digits")
    return int(value, 16)


def _number(low: float, high: float) -> Callable[[str, Layout], float]:
    """A float64 written as Python's ``repr`` writes it (the shortest decimal that reads back)."""
    def check(value: str, layout: Layout) -> float:
        try:
            number = float(value)
        except ValueError:
            raise _Bad("must be a number") from None
        if repr(number) != value:
            raise _Bad(f"must be written as the shortest decimal that reads back to the number, "
                       f"as the writer writes it (e.g. {0.001!r})")
        if not low <= number <= high:
            raise _Bad(f"must be a finite number from {low:g} to {high:g}")
        return number
    return check


def _whole(low: int, high: int) -> Callable[[str, Layout], int]:
    def check(value: str, layout: Layout) -> int:
        if not re.fullmatch(r"[1-9][0-9]{0,9}", value) or not low <= int(value) <= high:
            raise _Bad(f"must be a whole number from {low} to {high}, without leading zeros")
        return int(value)
    return check


def _word(value: str, layout: Layout) -> str:
    if not TOKEN.fullmatch(value):
        raise _Bad("must be one word")
    return value


def _json_value(allow_null: bool) -> Callable[[str, Layout], Any]:
    def check(value: str, layout: Layout) -> Any:
        obj = parse_json(value)
        if not (isinstance(obj, dict) or (allow_null and obj is None)):
            raise _Bad("must be a JSON object")
        return obj
    return check


def _file_name(value: str, layout: Layout) -> str:
    name = parse_json(value)
    if not isinstance(name, str) or not name or "/" in name or "\0" in name:
        raise _Bad("must be a file name in JSON quotes")
    return name


def parse_json(value: str) -> Any:
    """One line of JSON, at most MAX_JSON_DEPTH deep, finite numbers only."""
    stripped = _JSON_STRING.sub('""', value)
    b = np.frombuffer(stripped.encode("ascii", errors="replace"), np.uint8)
    depth = np.cumsum((b == 91).astype(np.int32) + (b == 123) - (b == 93) - (b == 125))
    if depth.size and depth.max() > MAX_JSON_DEPTH:
        raise _Bad(f"must be JSON nested at most {MAX_JSON_DEPTH} deep")

    def finite(text: str) -> float:
        number = float(text)
        if not math.isfinite(number):
            raise ValueError(f"{text} is not a finite number")
        return number

    def constant(text: str) -> None:
        raise ValueError(f"{text} is not a JSON number")
    try:
        return json.loads(value, parse_float=finite, parse_constant=constant)
    except ValueError:
        raise _Bad("must be valid JSON on one line") from None


_VALUES: dict[str, Callable[[str, Layout], Any]] = {
    "format": lambda value, layout: value,
    "writer": lambda value, layout: value,
    "columns": _layout_text(lambda lay: " ".join(lay.columns), "the columns of a {title} are",
                            split=True),
    "units": _layout_text(lambda lay: " ".join(lay.units), "the units of a {title} are",
                          split=True),
    "number_format": _layout_text(lambda lay: lay.number_format, "a {title} writes numbers as"),
    "degree": _whole(MIN_DEGREE, MAX_DEGREE),
    "dt": _number(MIN_DT, MAX_TIME),
    "rows": _whole(1, 10**10),
    "t0": _number(-MAX_TIME, MAX_TIME),
    "duration": _number(0.0, MAX_TIME),
    "method": _word,
    "parameters": _json_value(allow_null=False),
    "robot": _json_value(allow_null=True),
    "partner": _file_name,
    "partner_data_crc32": _crc,
    "data_crc32": _crc,
    "header_crc32": _crc,
}


# ----------------------------------------------------------------------------- the writers' entries
def default_method(degree: int) -> str:
    """The method named in a file of a trajectory that names none (and read from a bare file)."""
    return unnamed_method(degree)


def trajectory_entries(traj: Any, robot: Any, degree: int) -> dict[str, str]:
    """The ``method``, ``parameters`` and ``robot`` lines: whatever the trajectory says."""
    from ..robot.scara import Scara
    method = getattr(traj, "method", None) or default_method(degree)
    if not isinstance(method, str) or not TOKEN.fullmatch(method):
        raise ValueError(f"`traj.method` must be one word for the file header, got {method!r}")
    params = getattr(traj, "parameters", None) or {}
    robot = Scara() if robot is None else robot
    try:
        return {"method": method, "parameters": header_json(dict(params)),
                "robot": header_json(robot.parameters())}
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`traj.parameters` cannot be written in the header: {exc}") from None


def partner_entries(partner: tuple[str, int] | None) -> dict[str, str]:
    """The lines that name the other file of a pair: its name and its data's CRC-32."""
    if partner is None:
        return {}
    name, crc = partner
    return {"partner": json.dumps(name, ensure_ascii=True), "partner_data_crc32": f"{crc:08x}"}


def checked_header_size(layout: Layout, entries: dict[str, str]) -> int:
    """Bytes of the header the writer will write, after reading it back with the reader's rules.

    Raises
    ------
    ValueError
        A header the reader would refuse (too long, JSON nested too deep…).
    """
    head = build_header(layout, entries, 0)
    try:
        if len(head) > MAX_HEADER_BYTES:
            raise Refusal(f"the header would take {len(head)} bytes, more than "
                          f"{MAX_HEADER_BYTES // 2**20} MiB", "header", None)
        read_header(head.splitlines(keepends=True), layout.kind)
    except Refusal as exc:
        raise ValueError(f"`traj` cannot be written with a header: {exc.detail}") from None
    return len(head)
