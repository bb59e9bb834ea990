"""Path points from a CSV file: columns in any order, per-point velocities and accelerations,
every refusal names the line; their conversion to joint rates with the Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from scara_lab import PathPoints, Scara, joint_path, read_path_csv
from scara_lab.robot.path import joint_conditions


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
    # (An interior velocity was refused here before per-point columns; the methods that cannot
    # honour one refuse it now: tests/test_cli.py.)
    ("t,x,y,z,phi,ax,ay\n", "all four acceleration columns"),
    ("t,x,y,z,phi,vx,vy,vz,vphi\n0,0.4,0,0.1,0,,,,\n1,0.4,0,0.1,0,1,,0,0\n",
     "line 3: vy empty but not the other velocity columns"),
    ("t,x,y,z,phi,ax,ay,az,aphi\n0,0.4,0,0.1,0,1,2,3,\n1,0.4,0,0.1,0,,,,\n",
     "line 2: aphi empty but not the other acceleration columns"),
    ("t,x,y,z,phi,vx,vy,vz,vphi\n0,0.4,0,0.1,0,,,,\n1,0.4,0,0.1,0,1,inf,0,0\n",
     "line 3: vy = 'inf' is not a finite"),
    ("t,x,y,z,phi,vx,vy,vz,vphi\n0,0.4,0,0.1,0,,,,\n1,0.4,0,0.1,0,1,0x1,0,0\n",
     "line 3: vy = '0x1' is not a number"),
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




def test_read_path_csv_velocities_and_accelerations_on_any_row(tmp_path):
    path = write(tmp_path, "t,x,y,z,phi,ax,ay,az,aphi,vx,vy,vz,vphi\n"
                           "0,0.4,0,0.1,0,,,,,0.1,0,0,0\n"
                           "1,0.4,0.1,0.1,0,1,2,3,4,0,0.2,0,0.5\n"
                           "2,0.3,0.2,0.1,0,,,,,,,,\n")
    points, vel = read_path_csv(path)
    nan = np.nan
    np.testing.assert_array_equal(points.velocities, [[0.1, 0, 0, 0], [0, 0.2, 0, 0.5],
                                                      [nan] * 4])
    np.testing.assert_array_equal(points.accelerations, [[nan] * 4, [1, 2, 3, 4], [nan] * 4])
    np.testing.assert_array_equal(points.given("velocities"), [True, True, False])
    np.testing.assert_array_equal(points.given("accelerations"), [False, True, False])
    # The end velocities of the virtual method: an empty last row is rest, as before.
    np.testing.assert_array_equal(vel, [[0.1, 0, 0, 0], [0, 0, 0, 0]])
    points, vel = read_path_csv(write(tmp_path, "t,x,y,z,phi\n0,0.4,0,0.1,0\n1,0.3,0,0.1,0\n",
                                      "plain.csv"))
    assert points.velocities is None and points.accelerations is None and vel is None
    assert not points.given("velocities").any()


def test_path_points_refuse_partial_rows_and_bad_shapes():
    t, poses = [0.0, 1.0], [[0.4, 0, 0.1, 0], [0.3, 0.1, 0.1, 0]]
    with pytest.raises(ValueError, match=r"`velocities\[1\]` .* some of the four components"):
        PathPoints(t, poses, velocities=[[np.nan] * 4, [1.0, np.nan, 0, 0]])
    with pytest.raises(ValueError, match="`accelerations` must have the shape of `poses`"):
        PathPoints(t, poses, accelerations=np.zeros((3, 4)))
    with pytest.raises(ValueError, match=r"`velocities\[\(0, 2\)\]` is inf"):
        PathPoints(t, poses, velocities=[[0, 0, np.inf, 0], [0] * 4])


ROBOT = Scara()


def test_joint_conditions_invert_the_forward_kinematics():
    rng = np.random.default_rng(3)
    t = np.array([0.0, 0.7, 1.5, 2.0])
    poses = np.array([[0.45, -0.2, 0.02, 0.0], [0.40, 0.0, 0.1, 0.3],
                      [0.3, 0.25, 0.15, 0.8], [0.1, 0.4, 0.1, 1.2]])
    vel = rng.normal(scale=0.3, size=(4, 4))
    vel[2] = np.nan                                   # free: the heuristic rule there
    acc = rng.normal(scale=2.0, size=(4, 4))
    acc[0] = np.nan
    points = PathPoints(t, poses, vel, acc)
    q = joint_path(t, poses, ROBOT)
    qd, qdd = joint_conditions(points, q, ROBOT)
    assert np.isnan(qd[2]).all() and np.isnan(qdd[0]).all()
    # Independent check: the tool motion of the joint motion, by differentiating fk along
    # q(s) = q + qd s + qdd s²/2 with central differences.
    from scara_lab import heuristic_velocities
    moving = np.where(np.isnan(qd), heuristic_velocities(t, q), qd)
    h = 1e-4
    for i in range(4):
        a_i = np.nan_to_num(qdd[i])
        path = lambda s: ROBOT.fk(q[i] + moving[i] * s + 0.5 * a_i * s * s)   # noqa: E731
        v_num = (path(h) - path(-h)) / (2 * h)
        a_num = (path(h) - 2 * path(0.0) + path(-h)) / (h * h)
        if not np.isnan(vel[i, 0]):
            np.testing.assert_allclose(v_num, vel[i], atol=1e-7)
        if not np.isnan(acc[i, 0]):
            np.testing.assert_allclose(a_num, acc[i], atol=1e-5)
    # No columns: nothing to convert.
    assert joint_conditions(PathPoints(t, poses), q) == (None, None)


def test_joint_conditions_refuse_a_singular_point_by_name():
    t = [0.0, 1.0]
    poses = [[0.6, 0.0, 0.1, 0.0], [0.4, 0.2, 0.1, 0.0]]          # point 0: arm stretched
    q = np.array([[0.0, 0.0, 0.1, 0.0], ROBOT.ik(np.array(poses[1]))])
    points = PathPoints(t, poses, velocities=[[0.1, 0.0, 0.0, 0.0], [np.nan] * 4])
    with pytest.raises(ValueError, match="file.csv, line 2: .*singular"):
        joint_conditions(points, q, ROBOT, where=lambda i: f"file.csv, line {i + 2}")
    with pytest.raises(ValueError, match="`points` must be a scara_lab.PathPoints"):
        joint_conditions("points", q)


def test_random_path_is_reproducible_reachable_and_named():
    from scara_lab import Scara, random_path
    t, q = random_path(8, 3)
    t2, q2 = random_path(8, 3)
    np.testing.assert_array_equal(q, q2)
    np.testing.assert_array_equal(t, np.arange(8.0))
    Scara().check_joint_limits(q)
    poses = Scara().fk(q)
    r = np.hypot(poses[:, 0], poses[:, 1])
    assert np.all((r > 0.25 - 1e-12) & (r < 0.55 + 1e-12))
    assert random_path(3, 0, spacing=0.5)[0].tolist() == [0.0, 0.5, 1.0]
    for bad, match in ((dict(n=1), "`n` must be"), (dict(n=3, seed=-1), "`seed` must be"),
                       (dict(n=3, spacing=0), "`spacing` must be")):
        with pytest.raises(ValueError, match=match):
            random_path(**bad)
