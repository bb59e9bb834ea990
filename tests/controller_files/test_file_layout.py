"""The data lines: fixed-width numbers as numpy writes and reads them, the layouts told apart."""

from __future__ import annotations

import io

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
from scara_lab import controller_files
from scara_lab.controller_files.layout import (REFERENCE, coefficient_layout, layout_for_columns,
                                             prepare_values)


@pytest.mark.parametrize("writer", ["reference", "coefficient"])
@pytest.mark.parametrize("bare", [False, True])
def test_numpy_loadtxt_reads_the_data_of_both_layouts(tmp_path, writer, bare):
    traj = TRAJECTORIES["virtual"]
    if writer == "reference":
        path = write_reference_file(tmp_path / "f.txt", traj, bare=bare)
        ref = read_reference_file(path)
        mine = np.hstack([ref.positions, ref.velocities])
    else:
        path = write_coefficient_file(tmp_path / "f.txt", traj, bare=bare)
        mine = np.loadtxt(path)                    # layout test above compares with traj
    loaded = np.loadtxt(path)
    np.testing.assert_array_equal(loaded, mine)      # our parser: bit for bit strtod's values

@given(st.lists(st.floats(min_value=-1e20, max_value=1e20, allow_nan=False), min_size=8,
                max_size=64),
       st.integers(-30, 30))
@settings(max_examples=200, deadline=None)
def test_formatting_is_byte_for_byte_numpy_savetxt(values, shift):
    """The data lines are numpy's own: one ``%`` format string, exactly what savetxt writes."""
    a = np.array(values[:len(values) // 8 * 8]).reshape(-1, 8) * 10.0**shift
    a = prepare_values(np.clip(a, -9e99, 9e99), REFERENCE, "a")
    theirs = io.BytesIO()
    np.savetxt(theirs, a, fmt="% .12e")
    assert REFERENCE.format_block(a) == theirs.getvalue()
    parsed, exponents = REFERENCE.parse_block(theirs.getvalue())
    np.testing.assert_array_equal(parsed, np.loadtxt(io.BytesIO(theirs.getvalue()), ndmin=2))
    printed = [[int(field.split(b"e")[1]) for field in line.split()]
               for line in theirs.getvalue().splitlines()]
    np.testing.assert_array_equal(exponents, printed)      # the printed decimal exponents


def test_formatting_edge_values():
    edge = np.array([[0.0, -0.0, 1e-99, 9.9999999999995e-3, 9.99999999999949e-3, 0.5, -1.5, 1e22],
                     [1e23, 9.9e99, -1e-10, 1e-11, 123456789012.5, 2.5e-13, 1.0, 99.99999999999995]])
    edge = prepare_values(edge, REFERENCE, "edge")
    theirs = io.BytesIO()
    np.savetxt(theirs, edge, fmt="% .12e")
    assert REFERENCE.format_block(edge) == theirs.getvalue()
    assert set(len(line) for line in theirs.getvalue().splitlines(keepends=True)) == {160}
    coefficient = coefficient_layout(3)
    rows = np.concatenate([edge, edge, edge[:, :1]], axis=1)
    theirs = io.BytesIO()
    np.savetxt(theirs, rows, fmt="% .16e")
    assert coefficient.format_block(rows) == theirs.getvalue()
    # Below 1e-99 written as 0 (no three-digit exponents), -0 as 0; 1e100 and beyond refused.
    np.testing.assert_array_equal(prepare_values(np.array([[9e-100, -0.0, -1e-300]]), REFERENCE,
                                                 "tiny"), [[0.0, 0.0, 0.0]])
    assert not np.signbit(prepare_values(np.array([-0.0]), REFERENCE, "zero")).any()
    for huge in (1e100, 9.99999999999996e99, np.inf, np.nan):
        with pytest.raises(ValueError, match="below 1e100"):
            prepare_values(np.array([[1.0, huge]]), REFERENCE, "huge")
    # The largest value still written with two exponent digits.
    assert REFERENCE.format_block(prepare_values(np.array([[9.99999999999949e99] * 8]), REFERENCE,
                                                 "big")).count(b"e+99") == 8


def test_the_number_format_is_checked_and_explained(tmp_path):
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"], bare=True)
    lines = path.read_text().splitlines(keepends=True)
    lines[10] = lines[10].replace(lines[10][:19], f"{float(lines[10][:19]): .6e}      ")
    path.write_text("".join(lines))
    with pytest.raises(ControllerFileError, match=r"% \.12e") as info:
        read_reference_file(path)
    assert info.value.reason == "format" and info.value.line == 11

def test_a_file_of_the_other_layout_is_refused(tmp_path):
    ref = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"])
    coef = write_coefficient_file(tmp_path / "c.txt", TRAJECTORIES["virtual"])
    with pytest.raises(ControllerFileError, match="reference file") as info:
        read_coefficient_file(ref)
    assert info.value.reason == "layout"
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(coef)
    assert info.value.reason == "layout"
    bare = write_coefficient_file(tmp_path / "cb.txt", TRAJECTORIES["virtual"], bare=True)
    with pytest.raises(ControllerFileError, match="17 numbers.*coefficient file") as info:
        read_reference_file(bare)
    assert info.value.reason == "columns"
    assert controller_files.detect_layout(ref) == controller_files.detect_layout(
        write_reference_file(tmp_path / "rb.txt", TRAJECTORIES["virtual"], bare=True)) == "reference"
    assert controller_files.detect_layout(coef) == controller_files.detect_layout(bare) == "coefficient"

@pytest.mark.parametrize("content,reason", [
    (None, "unreadable"), (b"", "rows"), (b"# format: something-else/1\n", "header"),
    (b"# hello\n", "header"), (b"1 2 3\n", "columns"),
    (b" 1.000000000000e+00" * 8 + b"\n", "format"),         # no space between the numbers
])
def test_unreadable_and_malformed_files(tmp_path, content, reason):
    path = tmp_path / "f.txt"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(path)
    assert info.value.reason == reason
    with pytest.raises(ControllerFileError):
        read_coefficient_file(path)
    if content is None:
        with pytest.raises(ControllerFileError):
            read_reference_file(tmp_path)         # a folder
