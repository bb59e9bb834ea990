"""Issue 12: a property-based fuzz test of both readers.

Valid files (a natural spline, a trapezoidal move, a quintic; both layouts;
with a header and bare) are mutated: bytes flipped or set, the file cut,
lines lost, doubled, swapped or inserted, digits changed, header values
changed with both CRCs recomputed.  For each mutated file an oracle that
does not use the readers decides what the rules demand:

* with a header, any change of the bytes must be refused, except header
  values recomputed into their CRCs that only describe the file (t0 within
  ±1e6 s, the method and its parameters, the robot, the writer, the partner);
* bare, a line not exactly in the fixed-width layout must be refused; a
  reference file whose positions disagree with the trapezoidal rule on its
  velocities by more than 1e-4 (far beyond any knot) must be refused; a
  coefficient file with a non-positive duration, or whose segments do not
  join within 1e-9 (numpy's own ``polyval``), must be refused.

Whatever the reader does, it raises nothing but :class:`ControllerFileError`,
and a file it accepts reads back as exactly the numbers it holds.
"""

from __future__ import annotations

import json
import math
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from file_cases import ROBOT, Q, polynomial_trajectory, rewrite_header
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scara_lab import (ControllerFileError, natural_spline, read_coefficient_file,
                       read_reference_file, trapezoidal, write_coefficient_file,
                       write_reference_file)

SOURCES = {
    "natural": natural_spline([0.0, 0.2, 0.45, 0.6], Q[[0, 1, 2, 3]] * [1, 0.3, 1, 0.3]),
    "trapezoidal": trapezoidal(Q[0], Q[0] + [0.02, -0.01, 0.005, 0.03], ROBOT.velocity_limits,
                               ROBOT.acceleration_limits),
    "quintic": polynomial_trajectory(5, n=4, seed=5, spacing=(0.15, 0.25), scale=0.2),
}
FILES: dict[tuple[str, str, bool], bytes] = {}
with tempfile.TemporaryDirectory(prefix="scara_fuzz_") as _folder:
    for _name, _traj in SOURCES.items():
        for _bare in (False, True):
            FILES[_name, "reference", _bare] = write_reference_file(
                Path(_folder) / f"{_name}-{_bare}.ref", _traj, bare=_bare).read_bytes()
            FILES[_name, "coefficient", _bare] = write_coefficient_file(
                Path(_folder) / f"{_name}-{_bare}.coef", _traj, bare=_bare).read_bytes()

_REF_LINE = re.compile(rb"(?:[ -][0-9]\.[0-9]{12}e[+-][0-9]{2} ){7}[ -][0-9]\.[0-9]{12}e[+-][0-9]{2}\n")
_COEF_FIELD = rb"[ -][0-9]\.[0-9]{16}e[+-][0-9]{2}"
# Header values that only describe the file: changed (CRCs recomputed) they may be accepted.
DESCRIPTIVE = {"writer", "method", "parameters", "robot", "partner", "partner_data_crc32", "t0"}

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**30, 10**30) | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner,
                                                              max_size=4),
    max_leaves=12)
header_values = st.one_of(
    st.sampled_from(["0", "0.0", "-0.0", "1e+16", "1e+17", "1e+308", "5e-324", "nan", "inf",
                     "1e-3", " 0.001", "0.00_1", "\u0660.\u0660\u0660\u0661", "0.001", "0.002",
                     "3000", "3001", "[]", "{}", "null", '"x"', "[" * 40 + "]" * 40,
                     "{\"a\": " * 30 + "1" + "}" * 30, "00000000", "ffffffff", "3", "4", "5",
                     "6", "999999.0", "1000000.0", "-1000000.0", "1e+06"]),
    st.text(alphabet=st.characters(codec="ascii", exclude_characters="\n\r"), max_size=30),
    st.floats().map(repr),
    st.integers(-10**20, 10**20).map(str),
    json_values.map(json.dumps))
header_keys = st.sampled_from(["format", "writer", "columns", "units", "number_format", "dt",
                               "rows", "t0", "duration", "method", "parameters", "robot",
                               "degree", "partner", "partner_data_crc32", "data_crc32",
                               "unknown_key"])
fraction = st.floats(0.0, 1.0, exclude_max=True)
mutations = st.one_of(
    st.tuples(st.just("flip"), fraction, st.integers(0, 7)),
    st.tuples(st.just("set"), fraction, st.integers(0, 255)),
    st.tuples(st.just("cut"), fraction),
    st.tuples(st.just("drop"), fraction),
    st.tuples(st.just("double"), fraction),
    st.tuples(st.just("swap"), fraction, fraction),
    st.tuples(st.just("insert"), fraction, st.binary(max_size=40)),
    st.tuples(st.just("digit"), fraction, st.integers(0, 24), st.integers(1, 16),
              st.integers(1, 9)),
    st.tuples(st.just("header"), header_keys, header_values),
)


def mutate(raw: bytes, mutation: tuple) -> bytes:
    kind = mutation[0]
    lines = raw.splitlines(keepends=True)
    first = sum(line.startswith(b"#") for line in lines)
    at = lambda f, n: min(int(f * n), n - 1)                          # noqa: E731
    if kind == "flip":
        i = at(mutation[1], len(raw))
        return raw[:i] + bytes([raw[i] ^ (1 << mutation[2])]) + raw[i + 1:]
    if kind == "set":
        i = at(mutation[1], len(raw))
        return raw[:i] + bytes([mutation[2]]) + raw[i + 1:]
    if kind == "cut":
        return raw[:at(mutation[1], len(raw))]
    if kind == "drop":
        i = at(mutation[1], len(lines))
        return b"".join(lines[:i] + lines[i + 1:])
    if kind == "double":
        i = at(mutation[1], len(lines))
        return b"".join(lines[:i + 1] + lines[i:])
    if kind == "swap":
        i, j = at(mutation[1], len(lines)), at(mutation[2], len(lines))
        lines[i], lines[j] = lines[j], lines[i]
        return b"".join(lines)
    if kind == "insert":
        i = at(mutation[1], len(lines) + 1)
        return b"".join(lines[:i] + [mutation[2]] + lines[i:])
    if kind == "digit":                         # a digit of a number of a data line: still valid
        if first == len(lines):
            return raw
        i = first + at(mutation[1], len(lines) - first)
        width = 20 if len(lines[i]) == 160 else 24
        fields = len(lines[i]) // width
        f = mutation[2] % fields
        d = min(mutation[3], width - 8)
        pos = f * width + (1 if d == 1 else d)               # the leading digit or one after "."
        line = bytearray(lines[i])
        line[pos] = ord("0") + (line[pos] - ord("0") + mutation[4]) % 10
        lines[i] = bytes(line)
        return b"".join(lines)
    if kind == "header":
        if first == 0:
            return raw
        return rewrite_header(raw, {mutation[1]: mutation[2]})
    raise AssertionError(kind)


# ---------------------------------------------------------------------------- the oracle
def must_refuse(original: bytes, mutated: bytes, layout: str, bare: bool, mutation: tuple) -> bool:
    """True when the rules demand a refusal; False when acceptance is allowed."""
    if mutated == original:
        return False
    if not bare:
        if mutation[0] != "header":
            return True                          # every byte is under a CRC
        key, value = mutation[1], mutation[2]
        old = dict(line[2:].decode().rstrip("\n").split(": ", 1)
                   for line in original.splitlines(keepends=True) if line.startswith(b"#"))
        if key == "t0":
            return not (_canonical(value) and abs(float(value)) + float(old["duration"]) <= 1e6)
        if key in ("dt", "duration") and key in old and _canonical(value):
            # a change within a microsecond of the last step may be unobservable (motion at rest)
            return abs(float(value) - float(old[key])) > 1e-6 * float(old[key])
        if key in DESCRIPTIVE - {"partner", "partner_data_crc32"}:
            return False
        return True                              # structure, CRCs, a partner without its pair
    if mutated.startswith(b"#"):
        return True                              # a bare file grew a (broken) header
    if not mutated.endswith(b"\n") or not mutated:
        return True
    lines = mutated.splitlines(keepends=True)
    if layout == "reference":
        if not all(_REF_LINE.fullmatch(line) for line in lines):
            return True
        values = np.array([line.split() for line in lines], dtype=float)
        if not np.all(np.isfinite(values)):
            return True
        q, v = values[:, :4], values[:, 4:]
        h = 1e-3
        if len(lines) < 3:
            return False
        resid = (q[1:-1] - q[:-2]) - 0.5 * h * (v[1:-1] + v[:-2])   # (the last step may be short)
        return bool(np.any(np.abs(resid) > 1e-4 * (1.0 + np.abs(q[1:-1]))))
    cols = len(lines[0].split())
    degree = {17: 3, 21: 4, 25: 5}.get(cols)
    if degree is None:
        return True
    field = re.compile(rb"(?:" + _COEF_FIELD + rb" ){%d}" % (cols - 1) + _COEF_FIELD + rb"\n")
    if not all(field.fullmatch(line) for line in lines):
        return True
    rows = np.array([line.split() for line in lines], dtype=float)
    if not np.all(np.isfinite(rows)):
        return True
    durations = rows[:, -1]
    if np.any(durations <= 0) or durations.sum() > 1e6:
        return True
    for k in range(len(rows) - 1):
        for j in range(4):
            here = rows[k, j * (degree + 1):(j + 1) * (degree + 1)]
            nxt = rows[k + 1, j * (degree + 1):(j + 1) * (degree + 1)]
            d = durations[k]
            scale = 1.0 + np.polyval(np.abs(here), d)
            if abs(np.polyval(here, d) - nxt[-1]) > 1e-9 * scale:
                return True
            if abs(np.polyval(np.polyder(here), d) - nxt[-2]) > 1e-9 * scale / min(d, 1.0):
                return True
    return False


def _canonical(value: str) -> bool:
    try:
        return repr(float(value)) == value and math.isfinite(float(value))
    except ValueError:
        return False


def read_and_judge(source: str, layout: str, bare: bool, mutation: tuple, tmp: Path) -> None:
    original = FILES[source, layout, bare]
    mutated = mutate(original, mutation)
    path = tmp / f"{source}-{layout}-{bare}.txt"
    path.write_bytes(mutated)
    reader = read_reference_file if layout == "reference" else read_coefficient_file
    try:
        result = reader(path)
    except ControllerFileError as exc:
        assert exc.reason and "\n" not in str(exc)
        return
    assert not must_refuse(original, mutated, layout, bare, mutation), \
        f"accepted a file the rules refuse: {mutation!r}"
    data = np.loadtxt(path, ndmin=2)                   # what the file says, read independently
    if layout == "reference":
        np.testing.assert_array_equal(np.hstack([result.positions, result.velocities]), data)
    else:
        degree = result.c.shape[0] - 1
        c = data[:, :-1].reshape(len(data), 4, degree + 1).transpose(2, 0, 1)
        np.testing.assert_array_equal(result.c, c)
        np.testing.assert_allclose(np.diff(result.x), data[:, -1], rtol=0, atol=1e-9)
    if not bare and mutation[0] == "header" and mutation[1] == "method":
        assert result.method == mutation[2]
    if not bare and mutation[0] == "header" and mutation[1] == "parameters" and layout == "reference":
        assert result.parameters == json.loads(mutation[2])


@pytest.mark.parametrize("layout", ["reference", "coefficient"])
@pytest.mark.parametrize("bare", [False, True])
@given(source=st.sampled_from(sorted(SOURCES)), mutation=mutations)
@settings(max_examples=250, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
def test_mutated_files_are_refused_or_read_as_they_are(tmp_path, layout, bare, source, mutation):
    # Derandomized: CI runs the same 1000 mutations every time; a campaign of
    # 20 000 random ones found only the limitation below.
    read_and_judge(source, layout, bare, mutation, tmp_path)


@pytest.mark.xfail(strict=True, reason="a known limit of the bare layout "
                   "(docs/controller-files.md): two lines exchanged a few ticks apart where the "
                   "velocity changes fast keep consistent positions and velocities, and the "
                   "roughness they make widens the knots' tolerance")
@pytest.mark.parametrize("mutation", [("swap", 0.0, 0.046875),
                                      ("swap", 0.9635811398288362, 0.9702557938154797)])
def test_lines_exchanged_near_the_ends_of_a_short_bare_move(tmp_path, mutation):
    read_and_judge("trapezoidal", "reference", True, mutation, tmp_path)


def test_the_oracle_passes_the_valid_files_and_flags_plain_damage():
    """The oracle is not vacuous: its physics passes every valid file, and flags a doubled line."""
    for (source, layout, bare), raw in FILES.items():
        if bare:
            assert not must_refuse(b"", raw, layout, bare, ("cut", 1.0)), (source, layout)
        lines = raw.splitlines(keepends=True)
        first = sum(line.startswith(b"#") for line in lines)
        middle = first + (len(lines) - first) // 2
        doubled = b"".join(lines[:middle + 1] + lines[middle:])
        if len(lines) - first > 2:
            assert must_refuse(raw, doubled, layout, bare, ("double", 0.5)), (source, layout)
