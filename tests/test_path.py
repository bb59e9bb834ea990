"""Path points from a CSV file: columns in any order, end velocities, every refusal names the line."""

from __future__ import annotations

import numpy as np
import pytest

from scara_lab import read_path_csv


def write(tmp_path, text, name="points.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_read_path_csv_any_column_order_and_blank_lines(tmp_path):
    path = write(tmp_path, "\ufeffPHI, t ,x,y,z\n0.0,0,0.4,0.1,0.05\n\n0.5,1.5,0.3,0.2,0.1\n")
    points, vel = read_path_csv(path)
    np.testing.assert_array_equal(points.t, [0.0, 1.5])
    np.testing.assert_array_equal(points.poses, [[0.4, 0.1, 0.05, 0.0], [0.3, 0.2, 0.1, 0.5]])
    assert vel is None


def test_read_path_csv_end_velocities(tmp_path):
    path = write(tmp_path, "t,x,y,z,phi,vx,vy,vz,vphi\n0,0.4,0,0.1,0,0.1,0,0,0\n"
                           "1,0.4,0.1,0.1,0,,,,\n2,0.3,0.2,0.1,0,0,0.2,0,0.5\n")
    _, vel = read_path_csv(path)
    np.testing.assert_array_equal(vel, [[0.1, 0, 0, 0], [0, 0.2, 0, 0.5]])


@pytest.mark.parametrize("text,match", [
    ("", "empty"),
    ("0,0.4,0,0.1,0\n1,0.3,0.2,0.1,0\n", r"line 1: unknown column '0'.*header row missing"),
    ("t,x,y,z\n0,0.4,0,0.1\n1,0.3,0.2,0.1\n", "line 1: missing column.*phi"),
    ("t,x,y,z,phi,speed\n", "line 1: unknown column 'speed'"),
    ("t,x,y,z,phi,x\n", "appears twice"),
    ("t,x,y,z,phi,vx\n", "all four velocity columns"),
    ("t,x,y,z,phi\n0,0.4,0,0.1,0\n", "1 point"),
    ("t,x,y,z,phi\n0,0.4,0,0.1,0\n1,abc,0,0.1,0\n", "line 3: x = 'abc' is not a number"),
    ("t,x,y,z,phi\n0,0.4,0,0.1,0\n1,nan,0,0.1,0\n", "line 3: x = 'nan' is not a finite"),
    ("t,x,y,z,phi\n0,0.4,0,0.1,0\n1,0.4,0,0.1\n", "line 3: 4 values"),
    ("t,x,y,z,phi\n1,0.4,0,0.1,0\n1,0.3,0,0.1,0\n", "line 3: t = 1 s does not come after"),
    ("t,x,y,z,phi,vx,vy,vz,vphi\n0,0.4,0,0.1,0,,,,\n1,0.4,0,0.1,0,1,0,0,0\n"
     "2,0.4,0,0.1,0,,,,\n", "line 3: a velocity on an interior point"),
])
def test_read_path_csv_errors_name_the_file_and_line(tmp_path, text, match):
    path = write(tmp_path, text)
    with pytest.raises(ValueError, match=match) as info:
        read_path_csv(path)
    assert str(path) in str(info.value)


def test_read_path_csv_binary_file(tmp_path):
    path = tmp_path / "points.csv"
    path.write_bytes(b"\xff\xfe\x00garbage\x80")
    with pytest.raises(ValueError, match="not a text file"):
        read_path_csv(path)


