"""The helpers of notebooks 07 and 08, checked against the files themselves: byte comparisons,
numpy.loadtxt row counts and the fixed line lengths of the layouts."""

import numpy as np
import pytest

from scara_lab import example_path, joint_path, natural_spline, virtual_point_spline
from scara_lab.course.helpers import change_digit, layout_sizes
from scara_lab.controller_files import (
    ControllerFileError,
    read_coefficient_file,
    read_reference_file,
    write_coefficient_file,
    write_reference_file,
)

PATH = example_path()
VIRTUAL = virtual_point_spline(PATH.t, joint_path(PATH.t, PATH.poses))


@pytest.fixture
def reference(tmp_path):
    return write_reference_file(tmp_path / "good.ref", VIRTUAL)


def first_data_line(path):
    lines = path.read_bytes().splitlines()
    return next(i for i, text in enumerate(lines) if not text.startswith(b"#")) + 1


@pytest.mark.parametrize("digit", range(13))
@pytest.mark.parametrize("field", [0, 3, 7])
def test_change_digit_changes_exactly_that_digit(reference, tmp_path, field, digit):
    line = first_data_line(reference) + 100
    bad = tmp_path / "bad.ref"
    damage = change_digit(reference, bad, line, field=field, digit=digit)
    good_b, bad_b = reference.read_bytes(), bad.read_bytes()
    assert len(good_b) == len(bad_b)
    diff = [i for i in range(len(good_b)) if good_b[i] != bad_b[i]]
    assert len(diff) == 1
    i = diff[0]
    # The changed byte is on the asked line, in the asked number, and is the next digit.
    assert good_b[:i].count(b"\n") == line - 1
    assert bad_b[i] - 48 == (good_b[i] - 48 + 1) % 10
    text = good_b.splitlines()[line - 1].decode()
    assert damage.before == text[20 * field:20 * field + 19]
    assert damage.after != damage.before and len(damage.after) == len(damage.before)
    # The mantissa's digit `digit`: 0 before the point, then after it.
    mantissa = damage.before[1:15].replace(".", "")
    mantissa_after = damage.after[1:15].replace(".", "")
    assert [k for k in range(13) if mantissa[k] != mantissa_after[k]] == [digit]
    assert damage.line == line and damage.field == field


def test_a_changed_digit_is_refused_on_its_line_in_a_bare_file(tmp_path):
    good = write_reference_file(tmp_path / "bare.ref", VIRTUAL, bare=True)
    change_digit(good, tmp_path / "bad.ref", 1500, field=1, digit=4)
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(tmp_path / "bad.ref")
    assert info.value.line == 1500


def test_change_digit_in_place_and_in_a_coefficient_file(tmp_path):
    coef = write_coefficient_file(tmp_path / "c.coef", VIRTUAL)
    line = first_data_line(coef) + 2
    change_digit(coef, coef, line, field=16, digit=1)
    with pytest.raises(ControllerFileError, match="CRC"):
        read_coefficient_file(coef)


def test_change_digit_refuses_what_it_cannot_change(reference, tmp_path):
    first = first_data_line(reference)
    with pytest.raises(ValueError, match="header line"):
        change_digit(reference, tmp_path / "x", 1)
    with pytest.raises(ValueError, match="`line` must be a line"):
        change_digit(reference, tmp_path / "x", 10**6)
    with pytest.raises(ValueError, match="`field` must be 0..7"):
        change_digit(reference, tmp_path / "x", first, field=8)
    with pytest.raises(ValueError, match="`digit` must be 0..12"):
        change_digit(reference, tmp_path / "x", first, digit=13)
    assert not (tmp_path / "x").exists()


def test_layout_sizes_grow_with_duration_only_for_the_reference_file(tmp_path):
    rows = layout_sizes(VIRTUAL, [3.0, 6.0, 30.0], tmp_path)
    assert [r.duration for r in rows] == [3.0, 6.0, 30.0]
    for r, seconds in zip(rows, (3, 6, 30)):
        assert r.reference_rows == 1000 * seconds + 1
        assert r.coefficient_rows == VIRTUAL.x.size - 1
    # Independent count: write the same files and read them with numpy.loadtxt.
    from scara_lab import time_scaled
    scaled = time_scaled(VIRTUAL, 2.0)
    ref = write_reference_file(tmp_path / "r.ref", scaled)
    coef = write_coefficient_file(tmp_path / "c.coef", scaled)
    assert np.loadtxt(ref).shape[0] == rows[1].reference_rows
    assert np.loadtxt(coef).shape[0] == rows[1].coefficient_rows
    assert ref.stat().st_size == rows[1].reference_bytes
    assert coef.stat().st_size == rows[1].coefficient_bytes
    # Fixed-width lines: 8 numbers of 20 bytes per tick, so 27000 more ticks are 27000 × 160 bytes.
    assert rows[2].reference_bytes - rows[1].reference_bytes == pytest.approx(24000 * 160, abs=8)
    assert abs(rows[2].coefficient_bytes - rows[0].coefficient_bytes) < 16
    # Nothing is left behind but the two files written here.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.coef", "r.ref"]


def test_layout_sizes_refuses_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match=r"`durations\[1\]` must be a positive"):
        layout_sizes(natural_spline(PATH.t, joint_path(PATH.t, PATH.poses)), [1.0, 0.0], tmp_path)
    with pytest.raises(ValueError, match="`folder` must be an existing folder"):
        layout_sizes(VIRTUAL, [1.0], tmp_path / "missing")


@pytest.mark.parametrize("args, match", [
    (("spline", [1.0]), r"`traj` must be a trajectory \(a scipy PPoly\)"),
    ((VIRTUAL, "10"), "`durations` must be a sequence of times in s"),
    ((VIRTUAL, [1.0, "x"]), r"`durations\[1\]` must be a number"),
])
def test_layout_sizes_names_bad_arguments(tmp_path, args, match):
    with pytest.raises(ValueError, match=match):
        layout_sizes(*args, tmp_path)
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- scratch folders (issue 16)
def test_scratch_folder_stays_while_the_kernel_runs_and_goes_when_it_stops(tmp_path):
    import subprocess
    import sys

    from scara_lab.course.helpers import scratch_folder

    folder = scratch_folder("scara_lab_test_")
    assert folder.is_dir() and not any(folder.iterdir()) and folder.name.startswith("scara_lab_test_")
    (folder / "file.txt").write_text("kept until the process exits")
    assert (folder / "file.txt").exists()                  # no cell can take it away early
    # A process (a kernel) that made one and exits leaves nothing behind.
    code = ("from scara_lab.course.helpers import scratch_folder\n"
            "f = scratch_folder('scara_lab_exit_'); (f / 'sub').mkdir(); (f / 'sub' / 'x').write_text('x')\n"
            "print(f)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    gone = done.stdout.strip()
    assert gone and not __import__("pathlib").Path(gone).exists()
    with pytest.raises(ValueError, match="`prefix` is the start of a folder's name"):
        scratch_folder("a/b")
    with pytest.raises(ValueError, match="`prefix`"):
        scratch_folder(7)
