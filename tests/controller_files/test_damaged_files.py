"""The damaged-file corpus: every kind of damage refused with the right reason and line."""

from __future__ import annotations

import numpy as np
import pytest
from file_cases import (KINDS, PATH, Q, REL, ROBOT, TRAJECTORIES, crc32_by_hand, data_block, exact,
                        random_trajectory, tick_times, trajectory_args)
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PPoly

from scara_lab import (ControllerFileError, Scara, Trajectory, natural_spline, read_coefficient_file,
                       read_reference_file, time_scaled, trapezoidal, virtual_point_spline,
                       write_coefficient_file, write_reference_file)


def damage(text: str, kind: str, rng: np.random.Generator, bare: bool) -> str:
    lines = text.splitlines(keepends=True)
    first = 0 if bare else next(i for i, x in enumerate(lines) if not x.startswith("#"))
    mid = first + (len(lines) - first) // 2
    if kind == "truncated inside a line":
        cut = len("".join(lines[:mid])) + 37
        return text[:cut]
    if kind == "truncated at a line end":
        return "".join(lines[:mid])
    if kind == "line lost":
        return "".join(lines[:mid] + lines[mid + 1:])
    if kind == "line doubled":
        return "".join(lines[:mid + 1] + lines[mid:])
    if kind == "column added":
        lines[mid] = lines[mid].rstrip("\n") + "  1.000000000000e+00\n"
        return "".join(lines)
    if kind == "NaN":
        lines[mid] = lines[mid].replace(lines[mid].split()[2], "nan", 1)
        return "".join(lines)
    if kind == "numbers swapped":                # two fixed-width fields of one line
        w = 20 if len(lines[mid]) == 160 else 24
        line = lines[mid]
        fields = [line[i:i + w - 1] for i in range(0, len(line) - 1, w)]
        a = next(i for i in range(len(fields) - 1) if fields[i] != fields[i + 1])
        fields[a], fields[a + 1] = fields[a + 1], fields[a]
        lines[mid] = " ".join(fields) + "\n"
        return "".join(lines)
    if kind == "digit changed":                  # (not on the last line: see the docs)
        row = int(rng.integers(first, len(lines) - 1))
        line = lines[row]
        # the third significant digit of the first number: always far beyond the tolerances
        pos = 4
        new = str((int(line[pos]) + 5) % 10)
        lines[row] = line[:pos] + new + line[pos + 1:]
        return "".join(lines)
    if kind == "header edited":
        i = next(i for i, x in enumerate(lines) if x.startswith("# rows:"))
        lines[i] = "# rows: 12\n"
        return "".join(lines)
    if kind == "header line lost":
        i = next(i for i, x in enumerate(lines) if x.startswith("# method:"))
        return "".join(lines[:i] + lines[i + 1:])
    raise AssertionError(kind)

CORPUS = {
    "truncated inside a line": ("truncated", "truncated", "truncated"),
    "truncated at a line end": ("rows", None, None),
    "line lost": ("rows", "integration", "join"),
    "line doubled": ("rows", "integration", "join"),
    "column added": ("columns", "columns", "columns"),
    "NaN": ("not-finite", "not-finite", "not-finite"),
    "numbers swapped": ("crc", "integration", "join"),
    "digit changed": ("crc", "integration", "join"),
    "header edited": ("header", None, None),
    "header line lost": ("header", None, None),
}

def _corpus_cases():
    """(damage, layout, bare, reason); a bare file has no header to edit, and a cut at a line
    end is what it cannot catch (docs/controller-files.md)."""
    for damage_kind, reasons in sorted(CORPUS.items()):
        for layout in ("reference", "coefficient"):
            for bare in (False, True):
                expected = reasons[0 if not bare else (1 if layout == "reference" else 2)]
                if expected is not None:
                    yield damage_kind, layout, bare, expected

@pytest.mark.parametrize("damage_kind,layout,bare,expected", list(_corpus_cases()))
def test_damaged_files_are_refused_with_the_right_reason(tmp_path, damage_kind, layout, bare,
                                                         expected):
    writer, reader = ((write_reference_file, read_reference_file) if layout == "reference"
                      else (write_coefficient_file, read_coefficient_file))
    rng = np.random.default_rng(abs(hash((damage_kind, layout, bare))) % 2**32)
    for kind in KINDS:
        good = writer(tmp_path / f"{kind}.txt", TRAJECTORIES[kind], bare=bare).read_text()
        for trial in range(3 if damage_kind == "digit changed" else 1):
            bad = tmp_path / f"bad-{kind}-{trial}.txt"
            bad.write_text(damage(good, damage_kind, rng, bare))
            with pytest.raises(ControllerFileError) as info:
                reader(bad)
            err = info.value
            assert err.reason == expected, (kind, str(err))
            assert err.path == bad and str(bad) in str(err)
            if expected not in ("header", "crc"):      # a CRC mismatch names a line when
                assert err.line is not None             # another check can locate it
            if err.line is not None:
                assert f"line {err.line}" in str(err)
            assert "\n" not in str(err)

def test_refusal_names_the_damaged_line(tmp_path):
    traj = TRAJECTORIES["virtual"]
    for bare in (False, True):
        path = write_reference_file(tmp_path / "r.txt", traj, bare=bare)
        lines = path.read_text().splitlines(keepends=True)
        target = len(lines) - 1000                 # a line in the middle of the motion
        lines[target] = lines[target][:5] + str((int(lines[target][5]) + 3) % 10) + \
            lines[target][6:]
        path.write_text("".join(lines))
        with pytest.raises(ControllerFileError) as info:
            read_reference_file(path)
        assert info.value.line == target + 1
        assert info.value.reason == ("integration" if bare else "crc")

def test_a_bare_file_cut_at_a_line_end_reads_as_a_shorter_motion(tmp_path):
    """The documented limit: without a header nothing tells a clean cut from a short file."""
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["natural"], bare=True)
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:2000]))
    assert read_reference_file(path).rows == 2000
