"""Planning helpers: CSV path points, tool-to-joint velocity, stop-at-every-point moves."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

from scara_lab import Scara, check_limits, example_path, joint_path, peak_values
from scara_lab.trajectories.plan import (plan_trajectory, read_path_csv, tool_to_joint_velocity,
                            trapezoidal_path)

ROBOT = Scara()
PATH = example_path()
Q = joint_path(PATH.t, PATH.poses, ROBOT)


def write(tmp_path, text, name="points.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ---------------------------------------------------------------------------- CSV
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


# ---------------------------------------------------------------------------- Jacobian
def test_tool_to_joint_velocity_against_finite_differences_of_the_kinematics():
    rng = np.random.default_rng(3)
    for q, p_rate in zip(Q, rng.normal(size=(len(Q), 4))):
        qd = tool_to_joint_velocity(ROBOT, q, p_rate)
        eps = 1e-6
        numeric = (ROBOT.fk(q + eps * qd) - ROBOT.fk(q - eps * qd)) / (2 * eps)
        np.testing.assert_allclose(numeric, p_rate, atol=1e-8)


def test_tool_to_joint_velocity_at_a_singularity():
    with pytest.raises(ValueError, match="singular"):
        tool_to_joint_velocity(ROBOT, [0.3, 0.0, 0.1, 0.0], [0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="4 values"):
        tool_to_joint_velocity(ROBOT, [0.3, 0.5, 0.1], [0.1, 0, 0, 0])


# ---------------------------------------------------------------------------- trapezoidal path
def test_trapezoidal_path_stops_at_every_point_on_time():
    traj = trapezoidal_path(PATH.t, Q, ROBOT)
    assert traj.method == "trapezoidal"
    assert traj.parameters["durations"] == pytest.approx(np.diff(PATH.t).tolist())
    assert traj.parameters["delays"] == pytest.approx([0.0] * len(PATH.t))
    np.testing.assert_allclose(PPoly.__call__(traj, PATH.t), Q, atol=1e-12)
    np.testing.assert_allclose(PPoly.__call__(traj, PATH.t, 1), 0.0, atol=1e-12)
    assert check_limits(traj, ROBOT) == []
    # Thirds: all joints cruise over the middle third at 1.5 D / T.
    for i in range(len(PATH.t) - 1):
        t0, t1 = PATH.t[i], PATH.t[i + 1]
        T = t1 - t0
        for frac in (0.4, 0.5, 0.6):
            np.testing.assert_allclose(PPoly.__call__(traj, t0 + frac * T, 1),
                                       1.5 * (Q[i + 1] - Q[i]) / T, atol=1e-12)
        # ... and switch together, at T/3 and 2T/3.
        np.testing.assert_allclose(PPoly.__call__(traj, t0 + T / 6, 2),
                                   4.5 * (Q[i + 1] - Q[i]) / T**2, atol=1e-9)


def test_trapezoidal_path_lengthens_moves_the_limits_forbid():
    fast_t = PATH.t * 0.1
    traj = trapezoidal_path(fast_t, Q, ROBOT)
    delays = np.array(traj.parameters["delays"])
    assert delays[-1] > 0 and np.all(np.diff(delays) >= -1e-15)
    assert check_limits(traj, ROBOT) == []
    # A lengthened move takes its shortest time: one joint reaches one limit.
    peaks = peak_values(traj)
    ratio = max(np.max(peaks["velocity"] / ROBOT.velocity_limits),
                np.max(peaks["acceleration"] / ROBOT.acceleration_limits))
    assert ratio == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(PPoly.__call__(traj, traj.parameters["arrival_times"]), Q,
                               atol=1e-12)


def test_trapezoidal_path_dwells_when_nothing_moves():
    q = np.array([Q[0], Q[0], Q[1]])
    traj = trapezoidal_path([0.0, 0.5, 1.5], q, ROBOT)
    np.testing.assert_allclose(PPoly.__call__(traj, np.linspace(0, 0.5, 11)), Q[0][None, :].repeat(
        11, axis=0), atol=1e-15)


def test_trapezoidal_path_checks_its_input():
    with pytest.raises(ValueError, match="strictly increasing"):
        trapezoidal_path([0.0, 0.0], Q[:2])
    with pytest.raises(ValueError, match="4 joint columns"):
        trapezoidal_path([0.0, 1.0], [0.0, 1.0])


# ---------------------------------------------------------------------------- plan_trajectory
def test_plan_trajectory_methods():
    natural = plan_trajectory(PATH.t, Q, "natural")
    ref = CubicSpline(PATH.t, Q, bc_type="natural")
    t = np.linspace(0, 3, 301)
    np.testing.assert_allclose(PPoly.__call__(natural, t), ref(t), atol=1e-12)
    v0 = np.array([0.1, -0.2, 0.0, 0.3])
    virtual = plan_trajectory(PATH.t, Q, "virtual", v0=v0)
    np.testing.assert_allclose(PPoly.__call__(virtual, 0.0, 1), v0, atol=1e-12)
    np.testing.assert_allclose(PPoly.__call__(virtual, 3.0, 1), 0.0, atol=1e-12)
    assert plan_trajectory(PATH.t, Q, "trapezoidal").method == "trapezoidal"


def test_plan_trajectory_errors():
    with pytest.raises(ValueError, match="one of virtual, natural, trapezoidal"):
        plan_trajectory(PATH.t, Q, "cubic")
    with pytest.raises(ValueError, match="only the virtual-point method"):
        plan_trajectory(PATH.t, Q, "natural", v0=[0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="stops at every point"):
        plan_trajectory(PATH.t, Q, "trapezoidal", vf=[0.1, 0, 0, 0])
    plan_trajectory(PATH.t, Q, "natural", v0=np.zeros(4))      # zero is no condition
