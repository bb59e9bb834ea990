r"""Controller files of section 4: the 1 ms reference file and the coefficient file.

The trajectory reaches the robot's controller as an ASCII file in one of the
paper's two layouts (section 4):

* the **reference file**, one line per controller tick (1 ms), eight numbers
  ``θ1 θ2 d3 θ4 θ̇1 θ̇2 ḋ3 θ̇4`` (rad, rad, m, rad, rad/s, rad/s, m/s,
  rad/s), the final instant included;
* the **coefficient file**, one line per segment, the cubic's coefficients
  ``a3 a2 a1 a0`` of joint 1, then of joints 2, 3 and 4, in the segment's
  local time ``τ ∈ [0, Δt_k]``, then ``Δt_k``: 17 numbers.

Both carry, before the data, ``#`` comment lines (so ``numpy.loadtxt`` still
reads the data alone) with the format, the columns and units, the row count,
the method and its parameters, the robot and two CRC-32s; ``bare=True``
writes the paper's matrix alone.  The full specification, for whoever writes
a controller, is ``docs/controller-files.md``.

Reading is verifying (the paper's step a, "leitura e verificação da
integridade do arquivo de dados"): the readers return data only from a file
that passes every check, and otherwise raise :class:`ControllerFileError`
naming the line and the reason.  The writers check their own output with the
same rules before it replaces anything, so they never write a file that their
reader would refuse, and they write atomically.

Numbers are written in fixed width (``% .12e`` in reference files, ``% .16e``
in coefficient files): every line of a layout has the same length, which
makes a line cut short, a lost character or an added column visible at once,
and lets the reader parse a 60 s file with a few array operations.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_finite_array
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from ..trajectories import Trajectory
from ..trajectories.timing import check_limits, sample

__all__ = [
    "ControllerFileError",
    "ReferenceData",
    "write_reference_file",
    "read_reference_file",
    "write_coefficient_file",
    "read_coefficient_file",
    "detect_layout",
    "REFERENCE_FORMAT",
    "COEFFICIENT_FORMAT",
]

REFERENCE_FORMAT = "scara-reference/1"
COEFFICIENT_FORMAT = "scara-coefficients/1"

# Digits after the decimal point: 13 significant digits for the 1 ms samples
# (round trip within half a unit of the 13th digit), 17 for the coefficients
# (enough to read back every float64 bit for bit).
REFERENCE_DIGITS = 12
COEFFICIENT_DIGITS = 16

_REF_COLUMNS = tuple(JOINT_NAMES) + tuple(f"{n}_dot" for n in JOINT_NAMES)
_REF_UNITS = tuple(JOINT_UNITS) + tuple(f"{u}/s" for u in JOINT_UNITS)
_COEF_COLUMNS = tuple(f"a{p}_{n}" for n in JOINT_NAMES for p in (3, 2, 1, 0)) + ("duration",)
_COEF_UNITS = tuple(f"{u}/s^{p}" if p > 1 else (f"{u}/s" if p == 1 else u)
                    for u in JOINT_UNITS for p in (3, 2, 1, 0)) + ("s",)

_EPS = float(np.finfo(float).eps)
_HALF_UNIT = 0.5 * (1.0 + 1e-9)    # rounding to the printed digits: at most half a unit
_BIG = 1e100                        # values must stay below this (two-digit exponents)
_TINY = 1e-99                       # values below this are written as 0
_POW10 = 10.0 ** np.arange(23)      # exact powers of ten
_UNIT_TABLE = 10.0 ** np.arange(-120, 101, dtype=float)     # 10**e for e = -120 … 100


# ----------------------------------------------------------------------------- errors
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
        ``"duration"``, ``"join"`` or ``"limits"``.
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


class _Refusal(Exception):
    """Internal: a verification failure before the file and line offset are known."""

    def __init__(self, detail: str, reason: str, row: int | None = None) -> None:
        super().__init__(detail)
        self.detail, self.reason, self.row = detail, reason, row


# ----------------------------------------------------------------------------- result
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


# ----------------------------------------------------------------------------- layouts
class _Layout:
    """The fixed-width text of one layout: ``cols`` numbers in ``% .{digits}e``."""

    def __init__(self, cols: int, digits: int, name: str, fmt: str,
                 columns: tuple[str, ...], units: tuple[str, ...]) -> None:
        self.cols, self.digits, self.name, self.format = cols, digits, name, fmt
        self.columns, self.units = columns, units
        self.number_format = f"% .{digits}e"
        self.width = digits + 7                     # sign, d, ".", digits, "e", sign, dd
        self.line_length = cols * (self.width + 1)  # fields joined by " ", then "\n"
        field_re = rf"[ -][0-9]\.[0-9]{{{digits}}}e[+-][0-9]{{2}}"
        self.field_re = re.compile(field_re.encode())
        # Byte classes of a line, for a vectorised check: byte - base < span.
        base = np.zeros(self.line_length, np.uint8)
        span = np.ones(self.line_length, np.uint8)
        w = self.width + 1
        for f in range(cols):
            o = f * w
            base[o], span[o] = 32, 14                 # " " or "-" (exact test below)
            base[o + 1], span[o + 1] = 48, 10
            base[o + 2] = 46                          # "."
            base[o + 3:o + 3 + digits], span[o + 3:o + 3 + digits] = 48, 10
            base[o + 3 + digits] = 101                # "e"
            base[o + 4 + digits], span[o + 4 + digits] = 43, 3   # "+" or "-" (exact test below)
            base[o + 5 + digits:o + 7 + digits], span[o + 5 + digits:o + 7 + digits] = 48, 10
            base[o + w - 1] = 32 if f < cols - 1 else 10
        self.base, self.span = base, span
        self.sign_cols = np.arange(cols) * w
        self.exp_sign_cols = self.sign_cols + 4 + digits

    def describe(self) -> str:
        return (f"{self.cols} numbers in {self.number_format!r} ({self.width} characters each), "
                f"separated by one space")


_REFERENCE = _Layout(8, REFERENCE_DIGITS, "reference", REFERENCE_FORMAT, _REF_COLUMNS, _REF_UNITS)
_COEFFICIENTS = _Layout(17, COEFFICIENT_DIGITS, "coefficient", COEFFICIENT_FORMAT,
                        _COEF_COLUMNS, _COEF_UNITS)
_LAYOUTS = {REFERENCE_FORMAT: _REFERENCE, COEFFICIENT_FORMAT: _COEFFICIENTS}


# ----------------------------------------------------------------------------- formatting
def _prepare_values(a: np.ndarray, what: str) -> np.ndarray:
    """Finite, below 1e100, tiny values flushed to 0 and -0 made +0."""
    if not np.all(np.isfinite(a)):
        i = tuple(int(v) for v in np.argwhere(~np.isfinite(a))[0])
        raise ValueError(f"{what} holds a value that is not finite at index {i}: {a[i]}")
    mag = np.abs(a)
    if np.any(mag >= _BIG):
        i = tuple(int(v) for v in np.argwhere(mag >= _BIG)[0])
        raise ValueError(f"{what} holds {a[i]:.3g} at index {i}: controller files take numbers "
                         f"of magnitude below 1e100")
    return np.where(mag < _TINY, 0.0, a) + 0.0


def _format_python(a: np.ndarray, layout: _Layout) -> bytes:
    """The text of ``a`` (rows, cols) with Python's correctly rounded ``%`` formatting."""
    line = " ".join([layout.number_format] * layout.cols) + "\n"
    return ((line * a.shape[0]) % tuple(a.ravel().tolist())).encode("ascii")


def _words(strings: Iterable[str]) -> np.ndarray:
    """Four-character strings as little-endian uint32 words (their bytes in order)."""
    return np.frombuffer("".join(strings).encode("ascii"), "<u4").copy()


# A reference field is 20 bytes, five 4-byte words:
#   [sign, d0, ".", d1] [d2 … d5] [d6 … d9] [d10 d11 d12 "e"] [exp sign, e1, e2, " " or "\n"]
_HEAD_WORDS = _words(f"{s}{a}.{b}" for s in " -" for a in range(10) for b in range(10))
_FOUR_DIGITS = _words(f"{i:04d}" for i in range(10000))
_THREE_DIGITS_E = _words(f"{i:03d}e" for i in range(1000))
_TAIL_WORDS = {end: _words(f"{'-' if e < 0 else '+'}{abs(e):02d}{end}" for e in range(-99, 100))
               for end in " \n"}


def _format_fast(a: np.ndarray, layout: _Layout) -> bytes:
    """Byte for byte the text of :func:`_format_python`, built with array operations.

    Each value is ``x = m · 10^(e - 12)`` with a 13-digit integer ``m``: the
    scaling by an exact power of ten rounds once, so ``rint`` gives Python's
    correctly rounded digits except within 2e-3 of a tie (or when ``log10``
    misjudges the exponent); those few values are formatted by Python.  The
    digits are then looked up four at a time as whole words.
    """
    assert layout.digits == 12 and layout.width == 19
    n, cols = a.shape
    P = layout.digits
    x = np.abs(a)
    nz = x > 0
    with np.errstate(divide="ignore"):
        e = np.floor(np.log10(np.where(nz, x, 1.0))).astype(np.int64)
    k = P - e
    s = x * _POW10[np.clip(k, 0, 22)]
    m = np.rint(s)
    slow = nz & ((k < 0) | (k > 22) | (m < 1e12) | (m >= 1e13)
                 | (np.abs(s - np.floor(s) - 0.5) < 2e-3))
    fast = nz & ~slow
    m = np.where(fast, m, 0.0).astype(np.int64)
    e = np.where(fast, e, 0)
    lead, r = np.divmod(m, 10**12)
    d1, r = np.divmod(r, 10**11)
    g2, r = np.divmod(r, 10**7)
    g3, g4 = np.divmod(r, 10**3)
    out = np.empty((n, cols, 5), "<u4")
    out[..., 0] = _HEAD_WORDS[(a < 0) * 100 + lead * 10 + d1]
    out[..., 1] = _FOUR_DIGITS[g2]
    out[..., 2] = _FOUR_DIGITS[g3]
    out[..., 3] = _THREE_DIGITS_E[g4]
    out[:, :-1, 4] = _TAIL_WORDS[" "][e[:, :-1] + 99]
    out[:, -1, 4] = _TAIL_WORDS["\n"][e[:, -1] + 99]
    if slow.any():
        idx = np.nonzero(slow)
        text = _format_python(a[idx].reshape(-1, 1), _Layout(1, P, "", "", (), ()))
        fields = out.view(np.uint8).reshape(n, cols, 20)
        fields[idx[0], idx[1], :19] = np.frombuffer(text, np.uint8).reshape(-1, 20)[:, :19]
    return out.tobytes()


# ----------------------------------------------------------------------------- parsing
def _swar_digits8(v: np.ndarray) -> np.ndarray:
    """Eight ASCII digits read as a little-endian uint64, to their integer value."""
    v = v - np.uint64(0x3030303030303030)
    v = (v * np.uint64(10) + (v >> np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
    v = (v * np.uint64(100) + (v >> np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
    return (v * np.uint64(10000) + (v >> np.uint64(32))) & np.uint64(0xFFFFFFFF)


def _swar_digits4(v: np.ndarray) -> np.ndarray:
    """Four ASCII digits read as a little-endian uint32, to their integer value."""
    v = v - np.uint32(0x30303030)
    v = (v * np.uint32(10) + (v >> np.uint32(8))) & np.uint32(0x00FF00FF)
    return (v * np.uint32(100) + (v >> np.uint32(16))) & np.uint32(0xFFFF)


def _check_lines(raw: bytes, offset: int, layout: _Layout) -> int:
    """Number of data lines from ``raw[offset:]``; raises :class:`_Refusal` at the first bad one."""
    size = len(raw) - offset
    if size <= 0:
        raise _Refusal("the file has no data lines", "rows", 0)
    if not raw.endswith(b"\n"):
        last = raw.rfind(b"\n") + 1
        row = raw.count(b"\n", offset)
        raise _Refusal(f"the last line is incomplete ({len(raw) - max(last, offset)} characters "
                       f"and no end of line): the file was cut short, e.g. by a transfer that "
                       f"died", "truncated", row)
    L = layout.line_length
    buf = np.frombuffer(raw, np.uint8, offset=offset)
    if size % L or np.any(buf[L - 1::L] != 10):
        ends = np.flatnonzero(buf == 10)
        wrong = ends != L - 1 + L * np.arange(ends.size)
        row = int(np.argmax(wrong)) if wrong.any() else ends.size
        raise _Refusal(*_diagnose(_line(raw[offset:], row), layout), row)
    n = size // L
    if layout is _REFERENCE:
        return n                     # its fields are checked while parsing them
    else:
        ok = ~(buf.reshape(n, L) - layout.base >= layout.span).any(axis=1)
        u = buf.reshape(n, L)
        s, es = u[:, layout.sign_cols], u[:, layout.exp_sign_cols]
        ok &= ((s == 32) | (s == 45)).all(axis=1) & ((es == 43) | (es == 45)).all(axis=1)
    if not ok.all():
        row = int(np.flatnonzero(~ok)[0])
        raise _Refusal(*_diagnose(_line(raw[offset:], row), layout), row)
    return n


def _digits_ok(word: np.ndarray, ones: int) -> np.ndarray:
    """Every byte of the words an ASCII digit: high nibble 3, low nibble at most 9."""
    hi = word.dtype.type(0xF0 * ones)
    three = word.dtype.type(0x30 * ones)
    return ((word & hi) == three) & (((word + word.dtype.type(0x06 * ones)) & hi) == three)


def _line(data: bytes, row: int) -> bytes:
    """Line ``row`` (0-based) of ``data``, without its end of line."""
    start = 0
    for _ in range(row):
        start = data.index(b"\n", start) + 1
    end = data.find(b"\n", start)
    return data[start:] if end < 0 else data[start:end]


def _diagnose(line: bytes, layout: _Layout) -> tuple[str, str]:
    """Why one data line is not in the layout: (message, reason)."""
    text = line.decode("ascii", errors="replace")
    if text.startswith("#"):
        return ("a comment line among the data: header lines must all come before the data",
                "format")
    if not text.strip():
        return "an empty line among the data", "format"
    tokens = text.split()
    if len(tokens) != layout.cols:
        other = {8: "a reference file", 17: "a coefficient file"}.get(len(tokens))
        hint = f" (as in {other})" if other and other != f"a {layout.name} file" else ""
        return (f"{len(tokens)} numbers on the line{hint}, but a {layout.name} file has "
                f"{layout.cols} ({' '.join(layout.columns)})", "columns")
    for i, tok in enumerate(tokens):
        try:
            value = float(tok)
        except ValueError:
            return (f"number {i + 1} ({layout.columns[i]}), {tok[:30]!r}, is not a number",
                    "format")
        if not math.isfinite(value):
            return (f"number {i + 1} ({layout.columns[i]}) is {tok!r}, not a finite number",
                    "not-finite")
    for i, tok in enumerate(re.split(r"(?<=\d) (?=[ -])", text)):
        if not layout.field_re.fullmatch(tok.encode("ascii", errors="replace")):
            return (f"number {i + 1} ({layout.columns[min(i, layout.cols - 1)]}), "
                    f"{tok.strip()!r}, is not written as {layout.number_format!r}: the layout "
                    f"is {layout.describe()}", "format")
    return f"the line is not laid out as {layout.describe()}", "format"


def _parse_reference(raw: bytes, offset: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Values and printed units (10**(e - 12)) of a reference data block of ``n`` lines.

    Every field must be ``[ -]d.dddddddddddde[+-]dd`` followed by a space (the
    line ends were checked before); raises :class:`_Refusal` at the first
    line that is not.  The twelve fraction digits are read as one 8-byte and
    one 4-byte word per field.
    """
    lay = _REFERENCE
    L, w, P = lay.line_length, lay.width + 1, lay.digits
    u = np.frombuffer(raw, np.uint8, offset=offset).reshape(n, lay.cols, w)
    hi = np.ndarray((n, lay.cols), dtype="<u8", buffer=raw, offset=offset + 3, strides=(L, w))
    lo = np.ndarray((n, lay.cols), dtype="<u4", buffer=raw, offset=offset + 11, strides=(L, w))
    sign, lead, esign = u[..., 0], u[..., 1] - np.uint8(48), u[..., P + 4]
    e1, e2 = u[..., P + 5] - np.uint8(48), u[..., P + 6] - np.uint8(48)
    ok = _digits_ok(hi, 0x0101010101010101) & _digits_ok(lo, 0x01010101)
    ok &= (lead < 10) & (e1 < 10) & (e2 < 10)
    ok &= ((sign == 32) | (sign == 45)) & ((esign == 43) | (esign == 45))
    ok &= (u[..., 2] == 46) & (u[..., P + 3] == 101)
    line_ok = ok.all(axis=1) & (u[:, :-1, w - 1] == 32).all(axis=1)
    if not line_ok.all():
        row = int(np.flatnonzero(~line_ok)[0])
        raise _Refusal(*_diagnose(_line(raw[offset:], row), lay), row)
    # The 13-digit mantissa is an exact float64; m / 10^k with 10^k exact is
    # one correctly rounded division: the value strtod gives.
    m = lead * 1e12 + _swar_digits8(hi) * 1e4 + _swar_digits4(lo)
    e = e1 * np.int16(10) + e2
    e = np.where(esign == 45, -e, e)
    k = P - e
    values = m / _POW10[np.clip(k, 0, 22)]
    odd = (k < 0) | (k > 22)             # 10^k not exact: let float() do it
    if odd.any():
        for i, j in zip(*np.nonzero(odd)):
            o = offset + int(i) * L + int(j) * w
            values[i, j] = abs(float(raw[o:o + w - 1]))
    np.negative(values, out=values, where=sign == 45)
    units = _UNIT_TABLE[e + (120 - P)]
    return values, units


def _parse_coefficients(raw: bytes, offset: int, n: int) -> np.ndarray:
    values = np.array(raw[offset:].split(), dtype=float)
    return values.reshape(n, _COEFFICIENTS.cols)


# ----------------------------------------------------------------------------- headers
_HEADER_KEYS = {
    "reference": ("format", "writer", "columns", "units", "number_format", "dt", "rows", "t0",
                  "duration", "method", "parameters", "robot", "data_crc32", "header_crc32"),
    "coefficient": ("format", "writer", "columns", "units", "number_format", "rows", "t0",
                    "duration", "method", "parameters", "robot", "data_crc32", "header_crc32"),
}
_TOKEN = re.compile(r"[A-Za-z0-9_.+/-]+")


def _json(value: Any) -> str:
    def default(o: Any) -> Any:
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, (np.floating, np.integer, np.bool_)):
            return o.item()
        raise TypeError(f"cannot write {type(o).__name__} in a file header")
    return json.dumps(value, sort_keys=True, allow_nan=False, ensure_ascii=True, default=default)


def _build_header(layout: _Layout, entries: dict[str, str], data: bytes) -> bytes:
    from .. import __version__
    lines = [f"# format: {layout.format}", f"# writer: scara_lab {__version__}",
             f"# columns: {' '.join(layout.columns)}", f"# units: {' '.join(layout.units)}",
             f"# number_format: {layout.number_format}"]
    lines += [f"# {key}: {value}" for key, value in entries.items()]
    lines.append(f"# data_crc32: {zlib.crc32(data):08x}")
    head = "".join(line + "\n" for line in lines).encode("ascii")
    return head + f"# header_crc32: {zlib.crc32(head):08x}\n".encode("ascii")


def _split_header(raw: bytes) -> tuple[list[bytes], int]:
    """Header lines (with their end of line) and the offset of the data after them."""
    lines: list[bytes] = []
    pos = 0
    while raw.startswith(b"#", pos):
        end = raw.find(b"\n", pos)
        if end < 0:
            raise _Refusal("the header's last line is incomplete: the file was cut short",
                           "truncated", len(lines))
        lines.append(raw[pos:end + 1])
        pos = end + 1
    return lines, pos


def _parse_header(lines: list[bytes], kind: str) -> dict[str, Any]:
    """Check the header of a ``kind`` file and return its entries."""
    entries: dict[str, tuple[str, int]] = {}
    for i, raw in enumerate(lines):
        try:
            text = raw.decode("ascii")
        except UnicodeDecodeError:
            raise _Refusal("the header line is not ASCII text", "header", i) from None
        mo = re.fullmatch(r"# ([a-z0-9_]+): (.*)\n", text)
        if mo is None:
            raise _Refusal(f"the header line {text.strip()!r} is not '# key: value'", "header", i)
        key, value = mo.groups()
        if key in entries:
            raise _Refusal(f"the header key {key!r} appears twice", "header", i)
        entries[key] = (value, i)
    fmt = entries.get("format", ("", 0))[0]
    if lines and not lines[0].startswith(b"# format: "):
        raise _Refusal("the first header line must be '# format: …'", "header", 0)
    if fmt not in _LAYOUTS:
        raise _Refusal(f"unknown file format {fmt!r}: expected {REFERENCE_FORMAT!r} or "
                       f"{COEFFICIENT_FORMAT!r}", "header", 0)
    layout = _LAYOUTS[fmt]
    if layout.name != kind:
        raise _Refusal(f"this is a {layout.name} file ({fmt}), not a {kind} file", "layout", 0)
    # The header CRC first: any edit of the header shows here.
    last_key = re.match(rb"# ([a-z0-9_]+):", lines[-1])
    if last_key is None or last_key.group(1) != b"header_crc32":
        raise _Refusal("the header must end with the line '# header_crc32: …'", "header",
                       len(lines) - 1)
    crc = _hex32(entries["header_crc32"][0], "header_crc32", len(lines) - 1)
    actual = zlib.crc32(b"".join(lines[:-1]))
    if crc != actual:
        raise _Refusal(f"the header was changed after writing: its CRC-32 is {actual:08x}, the "
                       f"header_crc32 line says {crc:08x}", "header", len(lines) - 1)
    expected = _HEADER_KEYS[kind]
    for key in expected:
        if key not in entries:
            raise _Refusal(f"the header lacks the key {key!r}", "header", len(lines) - 1)
    for key, (_, i) in entries.items():
        if key not in expected:
            raise _Refusal(f"unknown header key {key!r} for format {fmt}", "header", i)
    out: dict[str, Any] = {}
    for key, (value, i) in entries.items():
        out[key] = _header_value(key, value, layout, i)
    return out


def _hex32(value: str, key: str, line: int) -> int:
    if not re.fullmatch(r"[0-9a-f]{8}", value):
        raise _Refusal(f"{key} must be 8 lowercase hexadecimal digits, got {value!r}", "header",
                       line)
    return int(value, 16)


def _header_value(key: str, value: str, layout: _Layout, line: int) -> Any:
    def bad(what: str) -> _Refusal:
        return _Refusal(f"header {key}: {what}, got {value!r}", "header", line)
    if key in ("format", "writer"):
        return value
    if key == "columns":
        if value != " ".join(layout.columns):
            raise bad(f"the columns of {layout.format} are {' '.join(layout.columns)!r}")
        return value.split()
    if key == "units":
        if value != " ".join(layout.units):
            raise bad(f"the units of {layout.format} are {' '.join(layout.units)!r}")
        return value.split()
    if key == "number_format":
        if value != layout.number_format:
            raise bad(f"{layout.format} writes numbers as {layout.number_format!r}")
        return value
    if key in ("data_crc32", "header_crc32"):
        return _hex32(value, key, line)
    if key == "rows":
        if not re.fullmatch(r"[0-9]+", value) or int(value) < 1:
            raise bad("must be a positive whole number")
        return int(value)
    if key in ("dt", "t0", "duration"):
        try:
            number = float(value)
        except ValueError:
            raise bad("must be a number") from None
        if not math.isfinite(number) or (key == "dt" and number <= 0) or (
                key == "duration" and number < 0):
            raise bad("must be a finite number" + (", positive" if key == "dt" else "")
                      + (", not negative" if key == "duration" else ""))
        return number
    if key == "method":
        if not _TOKEN.fullmatch(value):
            raise bad("must be one word")
        return value
    if key in ("parameters", "robot"):
        try:
            obj = json.loads(value)
        except ValueError:
            raise bad("must be a JSON object on one line") from None
        if not (isinstance(obj, dict) or (key == "robot" and obj is None)):
            raise bad("must be a JSON object")
        return obj
    raise bad("unknown key")  # pragma: no cover - keys are checked before


# ----------------------------------------------------------------------------- reading
def _read_bytes(path: str | os.PathLike) -> bytes:
    try:
        with open(path, "rb") as f:
            raw = f.read()
    except FileNotFoundError:
        raise ControllerFileError("no such file", path=path, reason="unreadable") from None
    except IsADirectoryError:
        raise ControllerFileError("is a folder, not a file", path=path,
                                  reason="unreadable") from None
    except OSError as exc:
        raise ControllerFileError(f"cannot be read: {exc.strerror or exc}", path=path,
                                  reason="unreadable") from None
    if b"\r" in raw:
        # A text-mode transfer turns LF into CR LF; the CRCs are over LF lines.
        fixed = raw.replace(b"\r\n", b"\n")
        if b"\r" in fixed:
            row = fixed[:fixed.index(b"\r")].count(b"\n")
            raise ControllerFileError("a carriage return inside a line", path=path,
                                      line=row + 1, reason="format")
        raw = fixed
    return raw


def _open(path: str | os.PathLike, kind: str) -> tuple[dict[str, Any] | None, bytes, int, int]:
    """Header entries (None when bare), the file's bytes, the data's offset and first line."""
    raw = _read_bytes(path)
    try:
        lines, offset = _split_header(raw)
        header = _parse_header(lines, kind) if lines else None
    except _Refusal as exc:
        raise ControllerFileError(exc.detail, path=path, line=(exc.row or 0) + 1,
                                  reason=exc.reason) from None
    return header, raw, offset, len(lines) + 1


def _refuse(exc: _Refusal, path, first_line: int, crc: str | None = None) -> ControllerFileError:
    """The public error; with a CRC mismatch, the check that failed only locates it."""
    line = None if exc.row is None else first_line + exc.row
    if crc is not None:
        return ControllerFileError(f"{crc}; the first inconsistency is on this line: "
                                   f"{exc.detail}", path=path, line=line, reason="crc")
    return ControllerFileError(exc.detail, path=path, line=line, reason=exc.reason)


def _crc_problem(raw: bytes, offset: int, header: dict[str, Any]) -> str | None:
    actual = zlib.crc32(memoryview(raw)[offset:])
    if actual == header["data_crc32"]:
        return None
    return (f"the data were changed after writing: their CRC-32 is {actual:08x}, the header "
            f"says {header['data_crc32']:08x}")


def detect_layout(path: str | os.PathLike) -> str:
    """``"reference"`` or ``"coefficient"``: from the header, or a bare file's column count.

    Raises
    ------
    ControllerFileError
        The file cannot be read, or is of neither layout.
    """
    raw = _read_bytes(path)
    if raw.startswith(b"# format: "):
        first = raw.split(b"\n", 1)[0].decode("ascii", errors="replace")[len("# format: "):]
        if first in _LAYOUTS:
            return _LAYOUTS[first].name
        raise ControllerFileError(f"unknown file format {first!r}: expected "
                                  f"{REFERENCE_FORMAT!r} or {COEFFICIENT_FORMAT!r}",
                                  path=path, line=1, reason="header")
    if raw.startswith(b"#"):
        raise ControllerFileError("the first header line must be '# format: …'", path=path,
                                  line=1, reason="header")
    if not raw:
        raise ControllerFileError("the file is empty", path=path, reason="rows")
    first = raw.split(b"\n", 1)[0]
    n = len(first.split())
    if n == _REFERENCE.cols:
        return "reference"
    if n == _COEFFICIENTS.cols:
        return "coefficient"
    raise ControllerFileError(f"{n} numbers on the first line: a reference file has 8, a "
                              f"coefficient file 17", path=path, line=1, reason="columns")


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
        With the line and the reason (``.reason``): a missing or changed
        header, a line cut short, the wrong number of columns or rows, a
        number not written in the layout or not finite, a CRC mismatch,
        positions that disagree with the integrated velocities, or a limit
        exceeded.  See ``docs/controller-files.md`` for what each check can
        and cannot catch, in particular in a bare file.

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
    header, raw, offset, first_line = _open(path, "reference")
    try:
        n = _check_lines(raw, offset, _REFERENCE)
        values, units = _parse_reference(raw, offset, n)
    except _Refusal as exc:
        raise _refuse(exc, path, first_line) from None
    bare = header is None
    if bare:
        period = 1e-3 if dt is None else _positive("dt", dt)
        t0, duration, method, params, robot_params = 0.0, None, None, {}, None
    else:
        period = header["dt"]
        if dt is not None and abs(_positive("dt", dt) - period) > 1e-12 * period:
            raise ControllerFileError(f"the header's sample period is {period:g} s, not the "
                                      f"{dt:g} s asked for", path=path, line=1, reason="header")
        t0, duration = header["t0"], header["duration"]
        method, params, robot_params = header["method"], header["parameters"], header["robot"]
        expected = int(np.ceil(duration / period - 1e-9)) + 1
        if header["rows"] != expected:
            raise ControllerFileError(
                f"the header is inconsistent: {duration!r} s at {period!r} s per row makes "
                f"{expected} rows, not the {header['rows']} it announces", path=path,
                line=1, reason="header")
        if n != header["rows"]:
            what = "fewer" if n < header["rows"] else "more"
            raise ControllerFileError(
                f"the header announces {header['rows']} data lines but the file has {n} "
                f"({what}: a line lost{', the file cut short' if n < header['rows'] else ''} "
                f"or a line doubled?)", path=path, line=first_line + min(n, header["rows"]),
                reason="rows")
    crc = None if bare else _crc_problem(raw, offset, header)
    q, qd = values[:, :4], values[:, 4:]
    uq, uqd = units[:, :4], units[:, 4:]
    try:
        duration = _verify_reference(q, qd, uq, uqd, period, t0, duration, bare)
        if crc is not None:
            raise ControllerFileError(crc, path=path, reason="crc")
        if robot is not None:
            _reference_limits(q, qd, uq, uqd, period, duration, robot)
    except _Refusal as exc:
        raise _refuse(exc, path, first_line, crc) from None
    return ReferenceData(q, qd, period, t0, duration, method, params, robot_params, bare,
                         Path(path), header or {})


def read_coefficient_file(path: str | os.PathLike, robot: Scara | None = None) -> Trajectory:
    """Read and verify a coefficient file (one line per segment).

    Parameters
    ----------
    path : path-like
        The file, with its header or bare.
    robot : Scara, optional
        When given, the trajectory must also respect its limits, checked
        exactly from the cubics (:func:`scara_lab.check_limits`).

    Returns
    -------
    Trajectory
        The piecewise cubic (a :class:`scipy.interpolate.PPoly`), starting at
        the header's ``t0`` (0 for a bare file), with the header's method and
        parameters.  The coefficients read back bit for bit.

    Raises
    ------
    ControllerFileError
        As :func:`read_reference_file`, and for non-positive durations or
        segments that do not join in position and velocity.
    """
    header, raw, offset, first_line = _open(path, "coefficient")
    try:
        n = _check_lines(raw, offset, _COEFFICIENTS)
    except _Refusal as exc:
        raise _refuse(exc, path, first_line) from None
    if header is not None:
        if n != header["rows"]:
            raise ControllerFileError(
                f"the header announces {header['rows']} segments but the file has {n} "
                f"(a line lost, doubled, or the file cut short?)", path=path,
                line=first_line + min(n, header["rows"]), reason="rows")
    crc = None if header is None else _crc_problem(raw, offset, header)
    rows = _parse_coefficients(raw, offset, n)
    c = rows[:, :16].reshape(n, 4, 4).transpose(2, 0, 1)       # c[power, segment, joint]
    durations = rows[:, 16]
    t0 = 0.0 if header is None else header["t0"]
    try:
        _verify_coefficients(c, durations, t0)
    except _Refusal as exc:
        raise _refuse(exc, path, first_line, crc) from None
    if crc is not None:
        raise ControllerFileError(crc, path=path, reason="crc")
    x = t0 + np.concatenate([[0.0], np.cumsum(durations)])
    if header is not None:
        total = float(x[-1] - x[0])
        # cumsum of n durations: within n ulps of the absolute time.
        allowed = 4.0 * max(16, n) * _EPS * (abs(t0) + abs(header["duration"]))
        if abs(total - header["duration"]) > allowed:
            raise ControllerFileError(
                f"the segments last {total!r} s in all, the header says {header['duration']!r} s",
                path=path, line=1, reason="header")
    if header is None:
        traj = Trajectory(c, x)
    else:
        traj = Trajectory(c, x, header["method"], header["parameters"])
    if robot is not None:
        bad = check_limits(traj, robot)
        if bad:
            seg = int(np.clip(np.searchsorted(x, bad[0].time, side="right") - 1, 0, n - 1))
            raise ControllerFileError(f"the trajectory breaks the robot's limits: {bad[0]}"
                                      + (f" ({len(bad) - 1} more)" if len(bad) > 1 else ""),
                                      path=path, line=first_line + seg, reason="limits")
    return traj


def _positive(name: str, value: Any) -> float:
    v = float(as_finite_array(name, value, ndim=0))
    if v <= 0:
        raise ValueError(f"`{name}` must be a positive period in s, got {v:g}")
    return v


# ----------------------------------------------------------------------------- verification
# Positions against integrated velocities (see docs/controller-files.md).  For
# interval k the quadrature integrates the polynomial through the velocities at
# ticks k-1 … k+2 (the first and last interval: the three nearest ticks); it is
# exact while the velocity is one quadratic over those ticks, i.e. away from the
# knots of a cubic trajectory.  Near a knot its error is bounded by the local
# roughness of the data: the third differences of the velocities (Δ³v, which
# vanish on a quadratic) or the fourth differences of the positions (Δ⁴q,
# which vanish on a cubic), each over every stencil that overlaps the
# quadrature's.  The bound is the smaller of the two, so that a damaged
# velocity (which inflates Δ³v) or a damaged position (which inflates Δ⁴q)
# cannot widen its own tolerance.  The constants are twice the worst ratio
# error/roughness found over single and clustered knots (acceleration jumps,
# jerk jumps, both) in every position relative to the ticks; by offset of the
# interval from the nearest end of the file:
_C_VEL = np.array([0.8, 1.0, 1.2])
# Near the ends Δ⁴q sees a knot inside the first or last tick too weakly to be
# a bound; a file with a header (its CRC guards the end lines) uses Δ³v only
# there, a bare file assumes that its first and last tick hold no knot (its
# writer checks that) and so can guard the end velocities too (with a generous
# 2.0, which costs little: away from knots Δ⁴q is only rounding noise).
_C_POS = {False: np.array([np.inf, np.inf, 2.0, 1.2]), True: np.array([2.0, 2.0, 2.0, 1.2])}


def _quadrature_weights(nodes: np.ndarray, a: float, b: float, scale: float) -> np.ndarray:
    """Weights of the integral over [a, b] of the polynomial through ``nodes``."""
    x = (nodes - a) / scale
    p = np.arange(nodes.size)
    lhs = x[None, :] ** p[:, None]
    rhs = ((b - a) / scale) ** (p + 1) / (p + 1)
    return np.linalg.solve(lhs, rhs) * scale


def _divided(values: np.ndarray, t: np.ndarray, order: int, h: float) -> np.ndarray:
    """``order! h^order`` times the divided difference: Δ^order on a uniform grid."""
    d = values.astype(float).copy()
    for m in range(1, order + 1):
        d = (d[1:] - d[:-1]) / (t[m:] - t[:-m])[:, None] * (m * h)
    return d


def _motion(q, qd, uq, uqd, t, h, strict, first_is_start=True, span=None):
    """Residuals ``Δq - ∫v`` per interval, their tolerances and the integrals.

    ``strict``: the rules of a bare file (no knot inside the first and last
    tick).  ``first_is_start``: the first row is the file's first (not a
    slice's).  ``span``: largest absolute time of the file.
    """
    n = q.shape[0]
    k = n - 1
    dq = q[1:] - q[:-1]
    integral = np.empty_like(dq)
    if n == 2:
        integral[0] = 0.5 * (t[1] - t[0]) * (qd[0] + qd[1])
    else:
        if n > 3:
            integral[1:k - 1] = (h / 24.0) * (13.0 * (qd[1:k - 1] + qd[2:k])
                                              - (qd[0:k - 2] + qd[3:k + 1]))
        integral[0] = (h / 12.0) * (5.0 * qd[0] + 8.0 * qd[1] - qd[2])
        integral[k - 1] = (h / 12.0) * (-qd[k - 2] + 8.0 * qd[k - 1] + 5.0 * qd[k])
        # The last step may be shorter than h: redo the intervals that use it.
        if abs((t[-1] - t[-2]) - h) > 1e-12 * h:
            for i in range(max(0, k - 2), k):
                lo, hi = max(0, i - 1), min(n - 1, i + 2)
                if i == 0 or i == k - 1:
                    lo, hi = (0, 2) if i == 0 else (k - 2, k)
                w = _quadrature_weights(t[lo:hi + 1], t[i], t[i + 1], h)
                integral[i] = w @ qd[lo:hi + 1]
    resid = dq - integral

    # Rounding of the printed digits and float64 arithmetic.
    if span is None:
        span = abs(t[0]) + (t[-1] - t[0])
    vmax = np.abs(qd).max(axis=0)
    floor = 64.0 * _EPS * (np.abs(q).max(axis=0) + span * vmax) + 1.2 * h * uqd.max(axis=0)
    tol = _HALF_UNIT * (uq[1:] + uq[:-1]) + floor
    # The knot term only where the tight test fails (near knots, or damage).
    need = np.flatnonzero((np.abs(resid) > tol).any(axis=1))
    if need.size == 0:
        return resid, tol, integral
    every = need.size > k // 8
    if every:
        need = np.arange(k)
    short_last = abs((t[-1] - t[-2]) - h) > 1e-12 * h
    if n >= 4:
        last = np.abs(_divided(qd[-4:], t[-4:], 3, h))[0] if short_last else None
        wv = _rough(qd, 3, last, None if every else need, k, 3, 1)
    else:
        wv = np.broadcast_to(np.abs(qd[1:] - qd[:-1]).max(axis=0), (need.size, 4))
    if n >= 12:                  # (a shorter file has too few Δ⁴q stencils to be a bound)
        last = np.abs(_divided(q[-5:], t[-5:], 4, h))[0] if short_last else None
        wq = _rough(q, 4, last, None if every else need, k, 4, 1)
    else:
        wq = np.full((need.size, 4), np.inf)
    offset = np.minimum(need if first_is_start else k, k - 1 - need)
    cv = _C_VEL[np.minimum(offset, 2)][:, None] if n >= 4 else 1.0
    cq = _C_POS[strict][np.minimum(offset, 3)][:, None]
    with np.errstate(invalid="ignore"):
        rough = np.minimum(cv * h * wv, np.where(np.isfinite(cq) & np.isfinite(wq), cq * wq,
                                                 np.inf))
    tol[need] += rough
    return resid, tol, integral


def _differences(a: np.ndarray, order: int) -> np.ndarray:
    for _ in range(order):
        a = a[1:] - a[:-1]
    return a


_BINOMIAL = {3: np.array([-1.0, 3.0, -3.0, 1.0]), 4: np.array([1.0, -4.0, 6.0, -4.0, 1.0])}


def _rough(a: np.ndarray, order: int, last: np.ndarray | None, at: np.ndarray | None, k: int,
           before: int, after: int) -> np.ndarray:
    """Windowed maxima of |Δ^order a| for the intervals ``at`` (None: all ``k``).

    ``last`` replaces the last difference (a short last step's divided one).
    """
    if at is None:
        d = np.abs(_differences(a, order))
        if last is not None:
            d[-1] = last
        return _window(d, None, k, before, after)
    count = a.shape[0] - order                 # number of differences
    j = at[:, None] + np.arange(-before, after + 1)
    inside = (j >= 0) & (j < count)
    jc = np.clip(j, 0, count - 1)
    d = sum(c * a[jc + i] for i, c in enumerate(_BINOMIAL[order]))
    d = np.abs(d)
    if last is not None:
        d = np.where((jc == count - 1)[..., None], last, d)
    return np.where(inside[..., None], d, 0.0).max(axis=1)


def _window(d: np.ndarray, at: np.ndarray | None, k: int, before: int,
            after: int) -> np.ndarray:
    """For each interval i in ``at`` (None: all ``k``), the maximum of d[j], j = i - before … i + after."""
    if at is None:                             # every interval: shifted maxima
        pad = np.zeros((k + before + after,) + d.shape[1:])
        pad[before:before + d.shape[0]] = d
        out = pad[0:k].copy()
        for s in range(1, before + after + 1):
            np.maximum(out, pad[s:s + k], out=out)
        return out
    j = at[:, None] + np.arange(-before, after + 1)
    inside = (j >= 0) & (j < d.shape[0])
    return np.where(inside[..., None], d[np.clip(j, 0, d.shape[0] - 1)], 0.0).max(axis=1)


def _first_motion_failure(resid, tol) -> int | None:
    bad = np.abs(resid) > tol
    if not bad.any():
        return None
    return int(np.flatnonzero(bad.any(axis=1))[0])


def _verify_reference(q, qd, uq, uqd, h, t0, duration, bare) -> float:
    """Positions against integrated velocities; returns the duration.

    ``duration`` None (a bare file): the last step is found from the data.
    """
    n = q.shape[0]
    if n == 1:
        return 0.0 if duration is None else duration
    candidates = [duration]
    if duration is None:
        uniform = (n - 1) * h
        b = _last_step(q, qd, uq, uqd, h, abs(t0) + uniform, bare) if n >= 6 else h
        candidates = [(n - 2) * h + b] + ([uniform] if b != h else [])
    first = None
    for duration in candidates:
        t = t0 + h * np.arange(n)
        t[-1] = t0 + duration
        resid, tol, integral = _motion(q, qd, uq, uqd, t, h, strict=bare)
        k = _first_motion_failure(resid, tol)
        if k is None:
            return duration
        first = first or _motion_refusal(q, resid, tol, integral, k, h, bare)
    raise first


def _last_step(q, qd, uq, uqd, h, span, strict) -> float:
    """The last step of a bare file: ``h``, unless the data show a shorter one.

    The step ``b`` that best fits, in least squares weighted by their
    tolerances, the position changes of the two intervals whose quadrature
    uses the last velocity (the polynomials through ticks N-4 … N-1 and
    N-3 … N-1, the last at ``t_{N-2} + b``): on a grid, then by Gauss-Newton,
    the weights updated once.  A whole tick is kept when it fits within
    those tolerances too (as when the motion ends at rest).
    """
    m = min(q.shape[0], 16)
    qs, vs, us, uvs = q[-m:], qd[-m:], uq[-m:], uqd[-m:]
    dq = qs[-2:] - qs[-3:-1]                                   # intervals m-3, m-2

    def times(b: float) -> np.ndarray:
        t = h * np.arange(m, dtype=float)
        t[-1] = t[-2] + b
        return t

    def weights(b: float) -> np.ndarray:
        return _motion(qs, vs, us, uvs, times(b), h, strict, first_is_start=False,
                       span=span)[1][-2:]

    def residual(b: float, weight: np.ndarray) -> np.ndarray:
        t = times(b)
        w4 = _quadrature_weights(t[-4:], t[-3], t[-2], h)
        w3 = _quadrature_weights(t[-3:], t[-2], t[-1], h)
        return (np.stack([dq[0] - w4 @ vs[-4:], dq[1] - w3 @ vs[-3:]]) / weight).ravel()

    grid = h * np.linspace(0.0, 1.0, 129)[1:]
    weight = weights(h)
    costs = [float(np.sum(residual(b, weight) ** 2)) for b in grid]
    b = float(grid[int(np.argmin(costs))])
    eps = 1e-7 * h
    for _ in range(2):
        weight = weights(b)
        cost = float(np.sum(residual(b, weight) ** 2))
        for _ in range(60):
            r = residual(b, weight)
            lo, hi = max(b - eps, eps), min(b + eps, h)
            g = (residual(hi, weight) - residual(lo, weight)) / (hi - lo)
            gg = float(g @ g)
            if gg == 0.0:
                break
            step = float(r @ g) / gg
            for _ in range(30):           # backtrack until the misfit decreases
                b_new = min(max(b - step, 1e-9 * h), h)
                new_cost = float(np.sum(residual(b_new, weight) ** 2))
                if new_cost < cost:
                    break
                step *= 0.5
            else:
                break
            b, cost = b_new, new_cost
    if np.all(np.abs(residual(h, weights(b))) <= 1.0):
        return h
    return b


def _motion_refusal(q, resid, tol, integral, k, h, bare) -> _Refusal:
    bad = np.abs(resid) > tol
    j = int(np.argmax(bad[k] * np.abs(resid[k]) / tol[k]))
    n_int = resid.shape[0]
    # A damaged value makes the intervals on both sides fail (opposite signs):
    # blame the row they share; a lone failing interval blames its later row.
    if k + 1 < n_int and bad[k + 1, j] and np.sign(resid[k, j]) != np.sign(resid[k + 1, j]):
        row = k + 1
    elif k == 0 and not (n_int > 1 and bad[1].any()):
        row = 0
    else:
        row = k + 1
    name, unit = JOINT_NAMES[j], JOINT_UNITS[j]
    dq = q[k + 1, j] - q[k, j]
    between = "from this line to the next" if row == k else "from the line before to this one"
    return _Refusal(
        f"{name} does not agree with the integrated velocities: {between} it changes by "
        f"{dq:.12g} {unit}, the velocities integrate to {integral[k, j]:.12g} {unit} "
        f"(difference {abs(resid[k, j]):.2g} {unit}, tolerance {tol[k, j]:.2g} {unit}): a "
        f"damaged digit, a line lost or doubled, or a motion the sample period cannot show",
        "integration", row)


def _reference_limits(q, qd, uq, uqd, h, duration, robot: Scara) -> None:
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    rtol = 1e-9
    scale = np.maximum(np.abs(robot.joint_limits).max(axis=1), 1.0)
    problems = []
    out = (q < lo - rtol * scale - uq) | (q > hi + rtol * scale + uq)
    if out.any():
        i, j = (int(v) for v in np.argwhere(out)[0])
        problems.append((i, f"{JOINT_NAMES[j]} = {q[i, j]:.6g} {JOINT_UNITS[j]} is beyond its "
                            f"joint limit [{lo[j]:.4g}, {hi[j]:.4g}] {JOINT_UNITS[j]}"))
    vlim = robot.velocity_limits
    fast = np.abs(qd) > vlim * (1 + rtol) + uqd
    if fast.any():
        i, j = (int(v) for v in np.argwhere(fast)[0])
        problems.append((i, f"{JOINT_NAMES[j]} velocity {qd[i, j]:.6g} {JOINT_UNITS[j]}/s is "
                            f"beyond the limit {vlim[j]:.4g} {JOINT_UNITS[j]}/s"))
    if q.shape[0] > 1:
        steps = np.full(q.shape[0] - 1, h)
        steps[-1] = duration - (q.shape[0] - 2) * h
        acc = (qd[1:] - qd[:-1]) / steps[:, None]
        alim = robot.acceleration_limits
        hard = np.abs(acc) > alim * (1 + rtol) + (uqd[1:] + uqd[:-1]) / steps[:, None]
        if hard.any():
            i, j = (int(v) for v in np.argwhere(hard)[0])
            problems.append((i + 1, f"{JOINT_NAMES[j]} acceleration {acc[i, j]:.6g} "
                                    f"{JOINT_UNITS[j]}/s² (the mean over the tick before this "
                                    f"line) is beyond the limit {alim[j]:.4g} {JOINT_UNITS[j]}/s²"))
    if problems:
        row, text = min(problems)
        raise _Refusal(f"the trajectory breaks the robot's limits: {text}", "limits", row)


def _verify_coefficients(c: np.ndarray, durations: np.ndarray, t0: float) -> None:
    """Positive durations; consecutive segments join in position and velocity."""
    bad = ~(durations > 0)
    if bad.any():
        s = int(np.flatnonzero(bad)[0])
        raise _Refusal(f"segment {s + 1} lasts {durations[s]!r} s: durations must be positive",
                       "duration", s)
    problem = _join_problem(c, durations, abs(t0) + float(np.sum(durations)))
    if problem is not None:
        what, reason, s = problem
        raise _Refusal(f"{what} (a damaged digit, or a line lost or doubled?)", reason, s)


def _join_problem(c, durations, span) -> tuple[str, str, int] | None:
    """The first segment whose end does not meet the next segment's start."""
    if c.shape[1] < 2:
        return None
    a3, a2, a1, a0 = c[0, :-1], c[1, :-1], c[2, :-1], c[3, :-1]
    d = durations[:-1, None]
    pos = ((a3 * d + a2) * d + a1) * d + a0
    vel = (3.0 * a3 * d + 2.0 * a2) * d + a1
    acc = 6.0 * a3 * d + 2.0 * a2
    nxt0, nxt1 = c[3, 1:], c[2, 1:]
    # The writer's own float64 errors: relative to the terms summed, plus the
    # rounding of the breakpoints (absolute times) that the durations carry.
    tol_p = (64.0 * _EPS * (np.abs(a3) * d**3 + np.abs(a2) * d**2 + np.abs(a1) * d
                            + np.abs(a0) + np.abs(nxt0))
             + 16.0 * _EPS * (np.abs(c[3]).max(axis=0) + span * np.abs(vel)))
    # (velocities built from position differences carry the positions' errors / Δt)
    tol_v = (64.0 * _EPS * (3 * np.abs(a3) * d**2 + 2 * np.abs(a2) * d + np.abs(a1)
                            + np.abs(nxt1) + (np.abs(a0) + np.abs(nxt0)) / d)
             + 16.0 * _EPS * (np.abs(c[2]).max(axis=0) + span * np.abs(acc)))
    gap_p, gap_v = np.abs(pos - nxt0), np.abs(vel - nxt1)
    bad = (gap_p > tol_p) | (gap_v > tol_v)
    if not bad.any():
        return None
    s, j = (int(v) for v in np.argwhere(bad)[0])
    name, unit = JOINT_NAMES[j], JOINT_UNITS[j]
    if gap_p[s, j] > tol_p[s, j]:
        what = (f"ends at {name} = {pos[s, j]:.17g} {unit} but segment {s + 2} starts at "
                f"{nxt0[s, j]:.17g} {unit}: the segments do not join in position")
    else:
        what = (f"ends with {name} velocity {vel[s, j]:.17g} {unit}/s but segment {s + 2} "
                f"starts with {nxt1[s, j]:.17g} {unit}/s: the segments do not join in velocity")
    return f"segment {s + 1} {what}", "join", s


# ----------------------------------------------------------------------------- writing
def _check_trajectory(traj: Any) -> tuple[np.ndarray, np.ndarray]:
    """Cubic coefficients (4, segments, 4) and breakpoints of a writable trajectory."""
    if not isinstance(traj, PPoly):
        raise ValueError(f"`traj` must be a trajectory (a scipy PPoly), got "
                         f"{type(traj).__name__}")
    c = np.asarray(traj.c, dtype=float)
    if c.ndim != 3 or c.shape[2] != 4 or c.shape[0] > 4:
        raise ValueError(f"`traj` must be a cubic trajectory of 4 joints (coefficients of shape "
                         f"(4, segments, 4)), got shape {c.shape}")
    if c.shape[0] < 4:
        c = np.concatenate([np.zeros((4 - c.shape[0],) + c.shape[1:]), c])
    x = np.asarray(traj.x, dtype=float)
    for name, arr in (("coefficients", c), ("breakpoints", x)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"`traj` {name} must be finite numbers")
    d = np.diff(x)
    if np.any(d <= 0):
        s = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"`traj` segment {s} lasts {d[s]!r} s: every segment must last a "
                         f"positive time")
    problem = _join_problem(c, d, abs(float(x[0])) + float(x[-1] - x[0]))
    if problem is not None:
        raise ValueError(f"`traj` cannot go to the controller: {problem[0]}")
    return c, x


def _method_entries(traj: PPoly, robot: Scara | None) -> dict[str, str]:
    method = getattr(traj, "method", "piecewise-cubic") or "piecewise-cubic"
    if not _TOKEN.fullmatch(method):
        raise ValueError(f"`traj.method` must be one word for the file header, got {method!r}")
    params = dict(getattr(traj, "parameters", {}) or {})
    robot = Scara() if robot is None else robot
    try:
        return {"method": method, "parameters": _json(params), "robot": _json(robot.parameters())}
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`traj.parameters` cannot be written in the header: {exc}") from None


def write_reference_file(path: str | os.PathLike, traj: PPoly, dt: float = 1e-3,
                         bare: bool = False, *, robot: Scara | None = None) -> Path:
    """Write the reference file: one line per controller tick (section 4).

    Parameters
    ----------
    path : path-like
        The file to write (replaced atomically if it exists).
    traj : PPoly
        A cubic trajectory of the 4 joints whose segments join in position
        and velocity (every trajectory of this package).
    dt : float
        Sample period in s: the controller's 1 ms.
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
        A trajectory that is not a 4-joint cubic, is not C1, holds values
        beyond 1e100, or changes within one tick in a way that a file at this
        sample period cannot show (the writer verifies its own text with the
        reader's rules before writing; see ``docs/controller-files.md``).
    OSError
        The file cannot be written; an existing file is then left untouched.

    Notes
    -----
    Rows are ``sample(traj, dt)`` at ``t0, t0 + dt, …`` and the final instant.
    Numbers are written as ``% .12e``: 13 significant digits, so every value
    reads back within half a unit of its 13th digit (a relative 5e-13).
    """
    _, x = _check_trajectory(traj)
    dt = _positive("dt", dt)
    t, q, qd, _ = sample(traj, dt)
    values = _prepare_values(np.hstack([q, qd]), "the sampled trajectory")
    data = _format_fast(values, _REFERENCE)
    # Verify the very text we write, with the reader's rules.
    n = len(t)
    parsed, units = _parse_reference(data, 0, n)
    try:
        _verify_reference(parsed[:, :4], parsed[:, 4:], units[:, :4], units[:, 4:], dt,
                          0.0 if bare else float(x[0]), None if bare else float(x[-1] - x[0]),
                          bare)
    except _Refusal as exc:
        raise ValueError(
            f"`traj` cannot be written as a{' bare' if bare else ''} reference file at dt = "
            f"{dt:g} s: near t = {t[min(exc.row or 0, n - 1)]:.6g} s it changes within one "
            f"sample period in a way that the file's positions and velocities cannot confirm "
            f"({exc.detail}); write the coefficient file, a smaller dt"
            + (", or the file with its header" if bare else "")) from None
    chunks = [data]
    if not bare:
        entries = {"dt": repr(dt), "rows": str(n), "t0": repr(float(x[0])),
                   "duration": repr(float(x[-1] - x[0]))}
        entries.update(_method_entries(traj, robot))
        chunks.insert(0, _build_header(_REFERENCE, entries, data))
    return _atomic_write(path, chunks)


def write_coefficient_file(path: str | os.PathLike, traj: PPoly, bare: bool = False, *,
                           robot: Scara | None = None) -> Path:
    """Write the coefficient file: one line per segment (section 4).

    Each line holds ``a3 a2 a1 a0`` of joint 1, then joints 2, 3 and 4, for
    ``q(τ) = a3 τ³ + a2 τ² + a1 τ + a0`` in the segment's local time
    ``τ ∈ [0, Δt_k]``, then ``Δt_k``: 17 numbers in ``% .16e`` (17
    significant digits), which read back bit for bit.

    Parameters
    ----------
    path : path-like
        The file to write (replaced atomically if it exists).
    traj : PPoly
        A cubic trajectory of the 4 joints whose segments join in position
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
        A trajectory that is not a 4-joint cubic, has a segment of no
        duration, is not C1, or holds values beyond 1e100.
    OSError
        The file cannot be written; an existing file is then left untouched.
    """
    c, x = _check_trajectory(traj)
    durations = np.diff(x)
    rows = np.concatenate([c.transpose(1, 2, 0).reshape(c.shape[1], 16), durations[:, None]],
                          axis=1)
    rows = _prepare_values(rows, "the trajectory's coefficients")
    data = _format_python(rows, _COEFFICIENTS)
    n = rows.shape[0]
    back = _parse_coefficients(data, 0, n)
    cb = back[:, :16].reshape(n, 4, 4).transpose(2, 0, 1)
    try:
        _verify_coefficients(cb, back[:, 16], float(x[0]))
    except _Refusal as exc:   # pragma: no cover - _check_trajectory checked the same
        raise ValueError(f"`traj` cannot be written as a coefficient file: {exc.detail}") from None
    chunks = [data]
    if not bare:
        entries = {"rows": str(n), "t0": repr(float(x[0])), "duration": repr(float(x[-1] - x[0]))}
        entries.update(_method_entries(traj, robot))
        chunks.insert(0, _build_header(_COEFFICIENTS, entries, data))
    return _atomic_write(path, chunks)


def _atomic_write(path: str | os.PathLike, chunks: Iterable[bytes]) -> Path:
    """Write ``chunks`` to a temporary file in the same folder, then rename it over ``path``.

    On any failure the temporary file is removed and an existing ``path`` is
    left as it was.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not a file")
    for _ in range(100):
        tmp = folder / f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            break
        except FileExistsError:
            continue
    else:  # pragma: no cover - 100 random names all taken
        raise FileExistsError(f"cannot create a temporary file in {folder}")
    try:
        with os.fdopen(fd, "wb") as f:
            for chunk in chunks:
                f.write(chunk)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path
