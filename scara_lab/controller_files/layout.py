r"""The data lines of the two layouts (section 4): columns, units and fixed-width numbers.

* the **reference file**, one line per controller tick (1 ms), eight numbers
  ``θ1 θ2 d3 θ4 θ̇1 θ̇2 ḋ3 θ̇4`` (rad, rad, m, rad, rad/s, rad/s, m/s,
  rad/s), the final instant included;
* the **coefficient file**, one line per segment: the polynomial's
  coefficients of joint 1, highest power first, then of joints 2, 3 and 4,
  in the segment's local time ``τ ∈ [0, Δt_k]``, then ``Δt_k``.  A cubic
  (the paper's layout) has 4·4 + 1 = 17 numbers; degree ``d`` has
  4·(d + 1) + 1, so 21 for a quartic and 25 for a quintic.  A degree below 3
  is written as a cubic whose leading coefficients are zero.

Numbers are written in fixed width (``% .12e`` in reference files, ``% .16e``
in coefficient files): every line of a layout has the same length, so a line
cut short, a lost character or an added column shows at once, a vectorised
check of the bytes tells a well-formed block from a damaged one, and numpy
parses the checked block in one call.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ..robot.scara import JOINT_NAMES, JOINT_UNITS
from .errors import Refusal

__all__ = [
    "REFERENCE_FORMAT", "COEFFICIENT_FORMAT", "REFERENCE_DIGITS", "COEFFICIENT_DIGITS",
    "MIN_DEGREE", "MAX_DEGREE", "MAX_REFERENCE_ROWS", "MAX_COEFFICIENT_ROWS", "Layout",
    "REFERENCE", "coefficient_layout", "layout_for_columns", "prepare_values",
]

REFERENCE_FORMAT = "scara-reference/1"
COEFFICIENT_FORMAT = "scara-coefficients/1"

# Digits after the decimal point: 13 significant digits for the 1 ms samples
# (round trip within half a unit of the 13th digit), 17 for the coefficients
# (enough to read back every float64 bit for bit).
REFERENCE_DIGITS = 12
COEFFICIENT_DIGITS = 16

#: Polynomial degrees a coefficient file holds (lower degrees are written as cubics).
MIN_DEGREE, MAX_DEGREE = 3, 5

#: The most data lines a file may hold: 10^4 s (2 h 46 min) at 1 ms plus the final
#: instant (1.6 GB), and a million segments (408 MB as cubics).  Readers refuse larger
#: files before reading them; writers refuse to write them.
MAX_REFERENCE_ROWS = 10**7 + 1
MAX_COEFFICIENT_ROWS = 10**6

_TINY = 1e-99                      # values below this are written as 0 (two-digit exponents)


def _power_unit(unit: str, power: int) -> str:
    return unit if power == 0 else (f"{unit}/s" if power == 1 else f"{unit}/s^{power}")


@dataclass(frozen=True, eq=False)
class Layout:
    """The fixed-width text of one layout: ``len(columns)`` numbers in ``% .{digits}e``."""

    kind: str                      # "reference" or "coefficient"
    format: str
    columns: tuple[str, ...]
    units: tuple[str, ...]
    digits: int
    max_rows: int
    degree: int | None = None
    _classes: tuple[np.ndarray, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        # Byte classes of a line, for the vectorised check: byte - base < span.
        base = np.zeros(self.line_length, np.uint8)
        span = np.ones(self.line_length, np.uint8)
        w, p = self.width + 1, self.digits
        for f in range(self.cols):
            o = f * w
            base[o], span[o] = 32, 14                  # " " or "-" (exact test below)
            base[o + 1], span[o + 1] = 48, 10
            base[o + 2] = 46                           # "."
            base[o + 3:o + 3 + p], span[o + 3:o + 3 + p] = 48, 10
            base[o + 3 + p] = 101                      # "e"
            base[o + 4 + p], span[o + 4 + p] = 43, 3   # "+" or "-" (exact test below)
            base[o + 5 + p:o + 7 + p], span[o + 5 + p:o + 7 + p] = 48, 10
            base[o + w - 1] = 32 if f < self.cols - 1 else 10
        object.__setattr__(self, "_classes", (base, span))

    # -- what the layout is ---------------------------------------------------------
    @property
    def cols(self) -> int:
        return len(self.columns)

    @property
    def number_format(self) -> str:
        return f"% .{self.digits}e"

    @property
    def width(self) -> int:
        """Characters of one number: sign, d, ".", digits, "e", sign, two digits."""
        return self.digits + 7

    @property
    def line_length(self) -> int:
        """Bytes of one line: the numbers joined by one space, then LF."""
        return self.cols * (self.width + 1)

    @property
    def title(self) -> str:
        """``"reference file"``, ``"coefficient file"`` or ``"coefficient file of degree 5"``."""
        if self.kind == "reference" or self.degree == MIN_DEGREE:
            return f"{self.kind} file"
        return f"coefficient file of degree {self.degree}"

    @property
    def largest(self) -> float:
        """Magnitudes from this one up would print a three-digit exponent."""
        return float(f"9.{'9' * self.digits}5e99")

    def describe(self) -> str:
        return (f"{self.cols} numbers in {self.number_format!r} ({self.width} characters each), "
                f"separated by one space")

    # -- text ---------------------------------------------------------------------------
    def format_block(self, values: np.ndarray) -> bytes:
        """The lines of ``values`` (rows, cols): one ``%`` format string for the whole block."""
        line = " ".join([self.number_format] * self.cols) + "\n"
        return ((line * values.shape[0]) % tuple(values.ravel().tolist())).encode("ascii")

    def parse_block(self, block: bytes | memoryview) -> tuple[np.ndarray, np.ndarray]:
        """Values (rows, cols) and printed decimal exponents (int8) of whole data lines.

        Every line must be exactly the layout (checked byte by byte, all lines at
        once); numpy then parses the block as fixed-width fields, each the
        correctly rounded float64 of its text (what ``strtod`` gives).  Raises
        :class:`Refusal` at the first line that is not the layout, its row
        counted from the block's first line.
        """
        L, w, p = self.line_length, self.width + 1, self.digits
        u = np.frombuffer(block, np.uint8)
        if len(u) % L or np.any(u[L - 1::L] != 10):
            ends = np.flatnonzero(u == 10)
            wrong = ends != L - 1 + L * np.arange(ends.size)
            row = int(np.argmax(wrong)) if wrong.any() else ends.size
            raise Refusal(*self.diagnose(_line_at(block, row * L)), row)
        rows = u.reshape(-1, L)
        fields = rows.reshape(-1, self.cols, w)
        base, span = self._classes
        s, es = fields[..., 0], fields[..., p + 4]                      # the two signs
        shifted = rows - base
        outside = np.greater_equal(shifted, span, out=shifted.view(np.bool_))
        signs = ((s == 32) | (s == 45)) & ((es == 43) | (es == 45))
        if outside.any() or not signs.all():           # (whole-block tests first: fast)
            row = int(np.argmax(outside.any(axis=1) | ~signs.all(axis=1)))
            raise Refusal(*self.diagnose(_line_at(block, row * L)), row)
        values = np.frombuffer(block, f"S{w}").astype(float).reshape(-1, self.cols)
        exponents = ((fields[..., p + 5] - 48) * 10 + (fields[..., p + 6] - 48)).astype(np.int8)
        np.negative(exponents, out=exponents, where=fields[..., p + 4] == 45)
        return values, exponents

    def diagnose(self, line: bytes) -> tuple[str, str]:
        """Why one data line is not in the layout: (message, reason)."""
        text = line.decode("ascii", errors="replace")
        if text.startswith("#"):
            return ("a comment line among the data: header lines must all come before the data",
                    "format")
        if not text.strip():
            return "an empty line among the data", "format"
        tokens = text.split()
        if len(tokens) != self.cols:
            other = _OTHER.get(len(tokens))
            hint = f" (as in a {other})" if other and other != self.title else ""
            return (f"{len(tokens)} numbers on the line{hint}, but a {self.title} has "
                    f"{self.cols} ({' '.join(self.columns)})", "columns")
        for i, tok in enumerate(tokens):
            try:
                value = float(tok)
            except ValueError:
                return (f"number {i + 1} ({self.columns[i]}), {tok[:30]!r}, is not a number",
                        "format")
            if not math.isfinite(value):
                return (f"number {i + 1} ({self.columns[i]}) is {tok!r}, not a finite number",
                        "not-finite")
        field_re = re.compile(rf"[ -][0-9]\.[0-9]{{{self.digits}}}e[+-][0-9]{{2}}")
        for i, tok in enumerate(re.split(r"(?<=\d) (?=[ -])", text)):
            if not field_re.fullmatch(tok):
                return (f"number {i + 1} ({self.columns[min(i, self.cols - 1)]}), "
                        f"{tok.strip()!r}, is not written as {self.number_format!r}: the layout "
                        f"is {self.describe()}", "format")
        return f"the line is not laid out as {self.describe()}", "format"

    def units_of(self, exponents: np.ndarray) -> np.ndarray:
        """The printed unit of each number: ``10**(exponent - digits)``."""
        return _POW10[exponents.astype(np.int16) + (_POW10_OFFSET - self.digits)]


_POW10_OFFSET = 120
_POW10 = 10.0 ** np.arange(-_POW10_OFFSET, 101, dtype=float)      # 10**e, e = -120 … 100


def _line_at(block: bytes | memoryview, start: int) -> bytes:
    block = bytes(block)
    end = block.find(b"\n", start)
    return block[start:] if end < 0 else block[start:end]


REFERENCE = Layout(
    "reference", REFERENCE_FORMAT,
    tuple(JOINT_NAMES) + tuple(f"{n}_dot" for n in JOINT_NAMES),
    tuple(JOINT_UNITS) + tuple(f"{u}/s" for u in JOINT_UNITS),
    REFERENCE_DIGITS, MAX_REFERENCE_ROWS)


def _coefficient_layout(degree: int) -> Layout:
    powers = range(degree, -1, -1)
    return Layout(
        "coefficient", COEFFICIENT_FORMAT,
        tuple(f"a{p}_{n}" for n in JOINT_NAMES for p in powers) + ("duration",),
        tuple(_power_unit(u, p) for u in JOINT_UNITS for p in powers) + ("s",),
        COEFFICIENT_DIGITS, MAX_COEFFICIENT_ROWS, degree)


_COEFFICIENTS = {d: _coefficient_layout(d) for d in range(MIN_DEGREE, MAX_DEGREE + 1)}


def coefficient_layout(degree: int) -> Layout:
    """The coefficient file for polynomials of ``degree`` (3 to 5): 4·(degree + 1) + 1 columns."""
    return _COEFFICIENTS[degree]


_BY_COLUMNS = {REFERENCE.cols: REFERENCE} | {layout.cols: layout for layout in _COEFFICIENTS.values()}
_OTHER = {n: layout.title for n, layout in _BY_COLUMNS.items()}


def layout_for_columns(count: int) -> Layout | None:
    """The layout of a bare file whose lines hold ``count`` numbers (8, 17, 21 or 25)."""
    return _BY_COLUMNS.get(count)


def prepare_values(values: np.ndarray, layout: Layout, what: str) -> np.ndarray:
    """Values as the layout writes them: finite, tiny ones flushed to +0, below 1e100.

    Raises
    ------
    ValueError
        A value that is not finite, or so large that it would print a
        three-digit exponent.
    """
    mag = np.abs(values)
    bad = ~(mag < layout.largest)                    # also NaN
    if bad.any():
        i = tuple(int(v) for v in np.argwhere(bad)[0])
        raise ValueError(f"{what} holds {values[i]:.3g} at index {i}: controller files take "
                         f"finite numbers of magnitude below 1e100")
    return np.where(mag < _TINY, 0.0, values) + 0.0
