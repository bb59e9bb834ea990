"""The methods of issue 13 through every consumer: plan, limits, both files, execute, both models.

The quintic's files need the degree-generic reference and coefficient files (another branch):
test_both_files_round_trip_and_execute[quintic] fails until it is merged.  The controller already
evaluates any degree online (test_execute_evaluates_each_method_online).
"""

from __future__ import annotations

import numpy as np
import pytest

from scara_lab import (ComparisonModel, Scara, TeachInModel, check_limits, example_path,
                       joint_path, plan_trajectory, read_coefficient_file, read_reference_file,
                       scale_to_limits, write_coefficient_file, write_reference_file)
from scara_lab.robot_side.controller import CONTROL_PERIOD, execute
from scara_lab.trajectories.timing import sample_times

PATH = example_path()
ROBOT = Scara()
Q = joint_path(PATH.t, PATH.poses, ROBOT)
NEW = ("hermite", "heuristic", "quintic", "parabolic_blends")


def conditions(name):
    """Non-default conditions, so that the files carry real parameters (a free row included)."""
    qd = np.full_like(Q, np.nan)
    qd[2] = [0.8, -0.3, 0.05, 0.2]
    qdd = np.full_like(Q, np.nan)
    qdd[3] = [0.5, 0.5, 0.0, -0.5]
    return {"hermite": {"qd": qd}, "heuristic": {"v0": [0.1, 0.0, 0.0, 0.0]},
            "quintic": {"qd": qd, "qdd": qdd},
            "parabolic_blends": {"qdd_max": ROBOT.acceleration_limits / 2}}[name]


@pytest.mark.parametrize("name", NEW)
def test_plan_limits_and_scaling(name):
    traj = plan_trajectory(PATH.t, Q, name, ROBOT, **conditions(name))
    assert traj.method == name
    if name != "parabolic_blends":
        np.testing.assert_allclose(traj(PATH.t), Q, atol=1e-10)
    # Four times faster breaks the limits; stretching time repairs it.  (The blends at the
    # robot's own limits cannot be that fast at all: give them four times the acceleration.)
    extra = {"qdd_max": 4 * ROBOT.acceleration_limits} if name == "parabolic_blends" else {}
    fast = plan_trajectory(PATH.t / 4, Q, name, ROBOT, **extra)
    assert check_limits(fast, ROBOT)
    assert check_limits(scale_to_limits(fast, ROBOT), ROBOT) == []


@pytest.mark.parametrize("name", NEW)
def test_both_files_round_trip_and_execute(name, tmp_path):
    traj = scale_to_limits(plan_trajectory(PATH.t, Q, name, ROBOT, **conditions(name)), ROBOT)
    ref = read_reference_file(write_reference_file(tmp_path / "r.txt", traj))
    assert ref.method == name and ref.parameters == traj.parameters
    np.testing.assert_allclose(ref.positions, traj(sample_times(traj, ref.dt)), atol=1e-9)
    coef = read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", traj))
    assert coef.method == name and coef.parameters == traj.parameters
    np.testing.assert_array_equal(coef.x, traj.x)
    x = np.linspace(traj.x[0], traj.x[-1], 777)
    np.testing.assert_allclose(coef(x), traj(x), atol=1e-12)
    for path in (tmp_path / "r.txt", tmp_path / "c.txt"):
        run = execute(path)
        assert run.completed, run.events[-1]


@pytest.mark.parametrize("name", NEW)
def test_both_models(name):
    model = ComparisonModel(methods=("virtual", name))
    ro = model.result.readouts[name]
    assert ro.method == name and ro.duration == pytest.approx(3.0)
    teach = TeachInModel(method=name)
    assert teach.result.trajectory.method == name
    teach.add_point(-0.2, 0.4)
    assert teach.result.trajectory.method == name and teach.n_points == 7


@pytest.mark.parametrize("name", NEW)
def test_execute_evaluates_each_method_online(name):
    # From the trajectory itself (no file): the every-event task evaluates its coefficients
    # at every tick, the quintic's six per joint included, and the arm follows.
    traj = scale_to_limits(plan_trajectory(PATH.t, Q, name, ROBOT, **conditions(name)), ROBOT)
    run = execute(traj, q_initial=traj(traj.x[0]))
    assert run.completed and run.kind == "coefficient", run.events[-1]
    sent = np.flatnonzero(~np.isnan(run.q_ref[:, 0]))
    k0 = int(round(run.trajectory_start / CONTROL_PERIOD))
    k = sent[sent >= k0] - k0
    t = np.minimum(traj.x[0] + k * CONTROL_PERIOD, traj.x[-1])
    np.testing.assert_allclose(run.q_ref[sent[sent >= k0]], traj(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.qd_ref[sent[sent >= k0]], traj(t, 1), rtol=1e-12, atol=1e-11)
