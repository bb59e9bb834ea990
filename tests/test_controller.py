"""The robot's side: steps a-f on the simulated SCARA, faults, and files fetched by TFTP.

Independent references: the references sent are compared with scipy's own
PPoly evaluation of the trajectory; the tracking bound is the one the docs
state (``TRACKING_BOUND``); faults are injected in the simulated hardware,
not in the supervisor.
"""

import math

import numpy as np
import pytest
from scipy.interpolate import BPoly, PPoly

from scara_lab import (Scara, example_path, joint_path, natural_spline, time_scaled,
                       virtual_point_spline)
from scara_lab.robot_side.controller import (CONTROL_PERIOD, DEFAULT_FOLLOWING_ERROR, TRACKING_BOUND,
                                  EveryEvent, JointPD, PDGains, PolynomialReference,
                                  RobotController, RunRefusedError, Scheduler, Task,
                                  default_gains, execute, home_position)
from scara_lab.robot_side.dynamics import BlockedJoint, ScaraDynamics
from scara_lab.controller_files.files import ControllerFileError, write_coefficient_file, write_reference_file
from scara_lab.robot_side.transfer import TransferError, serve

robot = Scara()
_path = example_path()
Q = joint_path(_path.t, _path.poses, robot)
VIRTUAL = virtual_point_spline(_path.t, Q)
NATURAL = natural_spline(_path.t, Q)


def write(tmp_path, traj, kind, name=None):
    path = tmp_path / (name or f"{traj.method}.{'ref' if kind == 'reference' else 'coef'}")
    if kind == "reference":
        write_reference_file(path, traj)
    else:
        write_coefficient_file(path, traj)
    return path


def sent_rows(run):
    """Indices of the ticks at which a reference was sent."""
    return np.flatnonzero(~np.isnan(run.q_ref[:, 0]))


def trajectory_rows(run):
    k0 = int(round(run.trajectory_start / CONTROL_PERIOD))
    rows = sent_rows(run)
    return rows[rows >= k0] - k0, rows[rows >= k0]


# ---------------------------------------------------------------------- tracking
@pytest.mark.parametrize("kind", ["coefficient", "reference"])
def test_virtual_point_trajectory_is_tracked_within_the_documented_bound(tmp_path, kind):
    run = execute(write(tmp_path, VIRTUAL, kind))
    assert run.completed and run.fault is None
    assert run.kind == kind
    err = run.max_following_error()
    assert np.all(err < np.array(TRACKING_BOUND)), f"max following error {err}"
    # The every-event task sent the trajectory itself: compare with scipy's PPoly.
    k, rows = trajectory_rows(run)
    t = np.minimum(k * CONTROL_PERIOD, VIRTUAL.duration)
    ref = PPoly.__call__(VIRTUAL, t)
    np.testing.assert_allclose(run.q_ref[rows], ref, atol=1e-8)
    np.testing.assert_allclose(run.qd_ref[rows], PPoly.__call__(VIRTUAL, t, 1), atol=1e-7)
    assert k[-1] * CONTROL_PERIOD == pytest.approx(VIRTUAL.duration)
    # The run ends with the arm at rest at the last point.
    assert np.all(np.abs(run.q[-1] - Q[-1]) < np.array(TRACKING_BOUND))
    assert np.max(np.abs(run.qd[-1])) < 1e-3


@pytest.mark.parametrize("kind", ["coefficient", "reference"])
def test_natural_spline_start_velocity_jump_shows_as_a_larger_start_error(tmp_path, kind):
    runs = {name: execute(write(tmp_path, traj, kind)) for name, traj in
            (("virtual", VIRTUAL), ("natural", NATURAL))}
    start_err = {}
    for name, run in runs.items():
        assert run.completed
        ts = run.trajectory_start
        start_err[name] = run.max_following_error(ts, ts + 0.05)
        k0 = int(round(ts / CONTROL_PERIOD))
        jump = run.qd_ref[k0] - run.qd_ref[k0 - 1]          # the approach ends at rest
        v0 = (NATURAL if name == "natural" else VIRTUAL)(0.0, 1)
        np.testing.assert_allclose(jump, v0, atol=1e-7)
    assert np.abs(NATURAL(0.0, 1)).min() > 0.1               # the natural spline starts moving
    # The course's point: the jump in the velocity reference shows as following error.
    assert np.all(start_err["natural"] > start_err["virtual"])
    assert np.all(start_err["natural"][:2] > 2 * start_err["virtual"][:2])


def test_reference_and_coefficient_files_run_the_same_motion(tmp_path):
    a = execute(write(tmp_path, VIRTUAL, "reference"))
    b = execute(write(tmp_path, VIRTUAL, "coefficient"))
    assert a.time.shape == b.time.shape
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)


def test_record_fields_and_event_log_follow_steps_a_to_f(tmp_path):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"))
    n = run.time.size
    for name in ("q_ref", "qd_ref", "q", "qd", "following_error", "torques", "saturated"):
        assert getattr(run, name).shape == (n, 4), name
    np.testing.assert_allclose(np.diff(run.time), CONTROL_PERIOD)
    np.testing.assert_array_equal(run.following_error, run.q_ref - run.q)
    assert all(isinstance(e, tuple) and len(e) == 3 for e in run.events)
    letters = [e.kind[0] for e in run.events]
    first = [letters.index(c) for c in "abcdef"]
    assert first == sorted(first), letters
    assert [e.kind for e in run.events_of("f")] == ["f-end", "f-uninstall", "f-hold",
                                                     "f-uninstall"]
    times = [e.time for e in run.events]
    assert times == sorted(times)
    assert run.stopped_at == pytest.approx(run.events_of("f-end")[0].time)


def test_approach_is_a_trapezoid_within_the_scaled_limits(tmp_path):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"), approach_fraction=0.5)
    k0 = int(round(run.trajectory_start / CONTROL_PERIOD))
    assert k0 > 0
    approach = slice(0, k0)
    np.testing.assert_allclose(run.q_ref[0], home_position(robot), atol=1e-12)
    np.testing.assert_allclose(run.q_ref[k0], Q[0], atol=1e-9)
    peak_v = np.abs(run.qd_ref[approach]).max(axis=0)
    assert np.all(peak_v <= 0.5 * robot.velocity_limits + 1e-9)
    # A synchronised trapezoid: every joint reaches its cruise speed and is at rest at both ends.
    np.testing.assert_allclose(run.qd_ref[0], 0.0, atol=1e-9)
    np.testing.assert_allclose(run.qd_ref[k0 - 1], 0.0, atol=0.05)
    acc = np.diff(run.qd_ref[approach], axis=0) / CONTROL_PERIOD
    assert np.all(np.abs(acc).max(axis=0) <= 0.5 * robot.acceleration_limits * (1 + 1e-6))


def test_no_approach_when_the_arm_stands_at_the_start(tmp_path):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"), q_initial=Q[0])
    assert run.trajectory_start == 0.0
    assert "already" in run.events_of("d-approach")[0].message


def test_controller_keeps_the_arm_where_the_last_run_left_it(tmp_path):
    cabinet = RobotController()
    first = cabinet.execute(write(tmp_path, VIRTUAL, "coefficient"))
    np.testing.assert_allclose(cabinet.simulator.q, first.q[-1], atol=1e-3)
    second = cabinet.execute(write(tmp_path, VIRTUAL, "coefficient"))
    np.testing.assert_allclose(second.q[0], first.q[-1], atol=1e-3)
    assert second.completed and second.trajectory_start > 0


def test_gravity_compensation_removes_the_quill_sag(tmp_path):
    path = write(tmp_path, VIRTUAL, "coefficient")
    plain = execute(path).max_following_error()
    compensated = execute(path, gravity_compensation=True).max_following_error()
    # Plain PD holds the quill's weight with a static error m3 g0 / Kp; the feed-forward
    # takes exactly that off the quill's worst error, and leaves the arm alone.
    dyn = ScaraDynamics()
    sag = dyn.quill_mass * dyn.gravity / default_gains(dyn).kp[2]
    assert plain[2] - compensated[2] == pytest.approx(sag, rel=0.1)
    np.testing.assert_allclose(compensated[[0, 1, 3]], plain[[0, 1, 3]], rtol=0.05)


# ---------------------------------------------------------------------- refused files
def damaged_versions(good: str):
    lines = good.splitlines(keepends=True)
    numeric = [i for i, line in enumerate(lines)
               if line.strip() and line.lstrip()[0] in "+-.0123456789"]
    i = numeric[len(numeric) // 2]
    words = lines[i].split()
    yield "truncated", "".join(lines[: i]) + " ".join(words[: len(words) // 2]) + "\n"
    yield "letters", "".join(lines[:i]) + lines[i].replace(words[1], "x1y") + "".join(lines[i + 1:])
    yield "nan", "".join(lines[:i]) + lines[i].replace(words[0], "nan", 1) + "".join(lines[i + 1:])
    yield "extra column", ("".join(lines[:i]) + lines[i].rstrip("\n") + " 1.0\n"
                           + "".join(lines[i + 1:]))
    yield "empty", ""
    yield "binary", "\x00\x01\x02garbage\n"


@pytest.mark.parametrize("bare", [False, True])
@pytest.mark.parametrize("kind", ["coefficient", "reference"])
def test_damaged_file_is_refused_before_anything_moves(tmp_path, kind, bare):
    path = tmp_path / f"good.{kind}"
    if kind == "reference":
        write_reference_file(path, VIRTUAL, bare=bare)
    else:
        write_coefficient_file(path, VIRTUAL, bare=bare)
    good = path.read_text()
    assert execute(path, kind=kind).completed            # the undamaged file runs
    for label, text in damaged_versions(good):
        bad = tmp_path / f"damaged-{label.replace(' ', '-')}.{kind}"
        bad.write_text(text)
        cabinet = RobotController()
        q_before = list(cabinet.simulator.q)
        with pytest.raises(ControllerFileError):
            cabinet.execute(bad)
        assert cabinet.simulator.steps == 0, label                 # nothing moved
        assert cabinet.simulator.q == q_before
        assert cabinet.events[-1].kind == "a-refused"
        assert "nothing moves" in cabinet.events[-1].message
        with pytest.raises(ControllerFileError):
            execute(bad, kind=kind)


def test_missing_file_raises_and_nothing_moves(tmp_path):
    cabinet = RobotController()
    with pytest.raises(ControllerFileError, match="nope.coef"):
        cabinet.execute(tmp_path / "nope.coef")
    assert cabinet.simulator.steps == 0


def test_trajectory_beyond_the_limits_is_refused_before_moving(tmp_path):
    q = Q.copy()
    q[3, 1] = 2.7                                          # θ2 beyond its 2.6 rad limit
    beyond = virtual_point_spline(_path.t, q)
    for kind in ("coefficient", "reference"):
        cabinet = RobotController(robot=Scara())
        with pytest.raises(ControllerFileError, match="theta2"):
            cabinet.execute(write(tmp_path, beyond, kind, f"beyond.{kind}"))
        assert cabinet.simulator.steps == 0


def test_reference_file_with_another_time_step_is_refused(tmp_path):
    path = tmp_path / "coarse.ref"
    write_reference_file(path, VIRTUAL, dt=2e-3)
    cabinet = RobotController()
    with pytest.raises(ControllerFileError, match="sample period"):
        cabinet.execute(path)
    assert cabinet.simulator.steps == 0


# ---------------------------------------------------------------------- faults stop the robot
def assert_defined_stop(run, mode="hold"):
    assert not run.completed
    assert run.fault is not None and run.fault.kind == "f-fault"
    stop_tick = int(round(run.stopped_at / CONTROL_PERIOD))
    assert run.stopped_at == pytest.approx(run.fault.time)
    # No reference is sent after the fault: the every-event task is gone.
    assert sent_rows(run)[-1] <= stop_tick
    assert np.all(np.isnan(run.q_ref[stop_tick + 1:]))
    kinds = [e.kind for e in run.events_of("f")]
    assert kinds[:3] == ["f-fault", "f-uninstall", f"f-{mode}"]
    assert "every-event task uninstalled" in run.events_of("f-uninstall")[0].message
    assert kinds[-1] == "f-uninstall" and "supervisor" in run.events_of("f-uninstall")[-1].message
    # A defined stop: the arm ends at rest.
    assert np.max(np.abs(run.qd[-1])) < 1e-2


def test_gains_too_low_trip_the_following_error(tmp_path):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"), q_initial=Q[0],
                  gains=default_gains().scaled(0.01))
    assert_defined_stop(run)
    assert "following error" in run.fault.message
    j = next(j for j, name in enumerate(("theta1", "theta2", "d3", "theta4"))
             if name in run.fault.message)
    k = int(round(run.stopped_at / CONTROL_PERIOD))
    assert abs(run.following_error[k, j]) > DEFAULT_FOLLOWING_ERROR[j]
    # Up to the previous supervisor check it was still within the bound.
    assert np.all(np.abs(run.following_error[: k - 9]) <= np.array(DEFAULT_FOLLOWING_ERROR))


@pytest.mark.parametrize("stop", ["hold", "brake"])
def test_blocked_joint_trips_the_supervisor(tmp_path, stop):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"), q_initial=Q[0], stop=stop,
                  faults=[BlockedJoint(joint=1, at=0.5)])
    assert_defined_stop(run, stop)
    injected = run.events_of("injected")[0]
    assert injected.time == pytest.approx(0.5)
    k = int(round(injected.time / CONTROL_PERIOD))
    assert np.all(run.q[k + 1:, 1] == run.q[k + 1, 1])          # θ2 does not move again
    assert run.fault.time > injected.time
    assert "theta2" in run.fault.message
    if stop == "brake":
        k_stop = int(round(run.stopped_at / CONTROL_PERIOD))
        after = run.q[k_stop + 1:]
        np.testing.assert_array_equal(after, np.broadcast_to(after[0], after.shape))
        assert np.all(run.torques[k_stop + 1:] == 0.0)


def test_joint_limit_trips_the_supervisor_when_not_checked_before(tmp_path):
    q = Q.copy()
    q[3, 1] = 2.7
    beyond = virtual_point_spline(_path.t, q)
    run = execute(write(tmp_path, beyond, "coefficient", "beyond.coef"), check_file_limits=False)
    assert_defined_stop(run)
    assert "joint limit" in run.fault.message and "theta2" in run.fault.message
    k = int(round(run.stopped_at / CONTROL_PERIOD))
    assert run.q[k, 1] > robot.joint_limits[1, 1]
    assert np.all(run.q[: k - 9, 1] <= robot.joint_limits[1, 1])


def test_velocity_limit_trips_the_supervisor(tmp_path):
    slow_robot = Scara(velocity_limits=[1.0, 5.0, 1.0, 8.0])      # θ1 may not exceed 1 rad/s
    path = write(tmp_path, VIRTUAL, "coefficient")
    with pytest.raises(ControllerFileError, match="velocity"):
        execute(path, robot=slow_robot)
    run = execute(path, robot=slow_robot, check_file_limits=False)
    assert_defined_stop(run)
    assert "velocity limit" in run.fault.message and "theta1" in run.fault.message
    k = int(round(run.stopped_at / CONTROL_PERIOD))
    assert abs(run.qd[k, 0]) > 1.1


def test_fault_during_the_approach_also_stops(tmp_path):
    run = execute(write(tmp_path, VIRTUAL, "coefficient"), gains=default_gains().scaled(0.003))
    assert_defined_stop(run)
    assert math.isnan(run.trajectory_start)
    assert not run.events_of("e-send")


# ---------------------------------------------------------------------- TFTP sources
def test_file_fetched_by_tftp_runs_like_the_local_file(tmp_path):
    folder = tmp_path / "workstation"
    folder.mkdir()
    local = write(folder, VIRTUAL, "coefficient", "traj.coef")
    expected = execute(local)
    cabinet_dir = tmp_path / "cabinet"
    cabinet_dir.mkdir()
    with serve(folder) as server:
        by_tuple = execute(("127.0.0.1", server.port, "traj.coef"), download_dir=cabinet_dir)
        by_url = execute(server.url("traj.coef"), download_dir=cabinet_dir)
    for run in (by_tuple, by_url):
        assert run.completed
        np.testing.assert_array_equal(run.q, expected.q)
        assert run.events[0].kind == "a-fetch" and "traj.coef" in run.events[0].message
        assert run.source == f"tftp://127.0.0.1:{server.port}/traj.coef"
    assert (cabinet_dir / "traj.coef").read_bytes() == local.read_bytes()


def test_download_without_a_folder_leaves_no_temporary_files(tmp_path, monkeypatch):
    import tempfile

    scratch = tmp_path / "tmp"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    folder = tmp_path / "workstation"
    folder.mkdir()
    write(folder, VIRTUAL, "coefficient", "traj.coef")
    with serve(folder) as server:
        assert execute(server.url("traj.coef")).completed
        with pytest.raises(TransferError):
            execute(server.url("missing.coef"), timeout=0.2, retries=2)
    assert list(scratch.iterdir()) == []


def test_missing_file_on_the_server_and_stopped_server_are_clear_errors(tmp_path):
    folder = tmp_path / "workstation"
    folder.mkdir()
    with serve(folder) as server:
        port = server.port
        with pytest.raises(TransferError, match="not found"):
            execute(("127.0.0.1", port, "missing.coef"), download_dir=tmp_path, timeout=0.2,
                    retries=2)
    with pytest.raises(TransferError, match=f"127.0.0.1:{port}"):
        execute(f"tftp://127.0.0.1:{port}/traj.coef", download_dir=tmp_path, timeout=0.2,
                retries=2)
    assert not (tmp_path / "missing.coef").exists()


# ---------------------------------------------------------------------- the pieces
class Recorder(Task):
    def __init__(self, name, period, priority, log):
        super().__init__(period, priority)
        self.name, self.log = name, log

    def run(self, tick, scheduler):
        self.log.append((tick, self.name))
        if tick >= 25:
            scheduler.uninstall(self)


def test_scheduler_runs_due_tasks_in_priority_order_then_the_servo():
    sim = ScaraDynamics().simulator(home_position())
    ctrl = JointPD(default_gains())
    ctrl.hold(home_position())
    log = []
    sched = Scheduler(ctrl, sim)
    sched.install(Recorder("main", 10, 1, log))
    sched.install(Recorder("every", 1, 0, log))
    every = EveryEvent([], ctrl)
    sched.run(every, max_ticks=100)
    assert log[:3] == [(0, "every"), (0, "main"), (1, "every")]
    assert [t for t, name in log if name == "main"] == [0, 10, 20, 30]
    assert sim.steps == sched.tick == 31


def test_pd_law_is_plain_pd_by_default():
    gains = PDGains(kp=(1.0, 2.0, 3.0, 4.0), kd=(0.5, 0.5, 0.5, 0.5))
    pd = JointPD(gains)
    pd.set_reference([1.0, 1.0, 1.0, 1.0], [2.0, 0.0, 0.0, 0.0])
    assert pd.torque([0.0] * 4, [0.0] * 4) == [2.0, 2.0, 3.0, 4.0]
    pd.hold([0.0, 0.0, 0.0, 0.0])
    assert pd.torque([0.0] * 4, [1.0] * 4) == [-0.5] * 4
    pd.off()
    assert pd.torque([1.0] * 4, [1.0] * 4) == [0.0] * 4


def test_default_gains_place_each_joint_at_the_bandwidth():
    dyn = ScaraDynamics()
    g = default_gains(dyn, bandwidth=50.0, damping=0.8)
    J = dyn.nominal_inertias()
    for j in range(4):
        poles = np.roots([J[j], g.kd[j], g.kp[j]])
        assert np.abs(poles) == pytest.approx([50.0, 50.0])
        assert -poles[0].real / abs(poles[0]) == pytest.approx(0.8)


@pytest.mark.parametrize("kwargs, match", [
    ({"stop": "coast"}, "stop"),
    ({"approach_fraction": 0.0}, "approach_fraction"),
    ({"max_following_error": [0.1, 0.1, 0.1]}, "max_following_error"),
    ({"gains": PDGains((1, 1, 1, 1), (1, 1, 1, 1)), "kind": "other"}, "kind"),
])
def test_bad_options_are_named(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        execute(write(tmp_path, VIRTUAL, "coefficient"), **kwargs)


def test_bad_gains_and_sources():
    with pytest.raises(ValueError, match=r"kp\[2\].*d3"):
        PDGains((1, 1, -1, 1), (1, 1, 1, 1))
    with pytest.raises(ValueError, match="kd"):
        PDGains((1, 1, 1, 1), (1, 1, 1))
    with pytest.raises(ValueError, match="source"):
        execute(42)
    with pytest.raises(ValueError, match="host, port, filename"):
        execute(("127.0.0.1", 69))
    with pytest.raises(ValueError, match="q_initial"):
        RobotController(q_initial=[0, 0, 0.5, 0])          # z beyond its stroke
    with pytest.raises(ValueError, match="bandwidth"):
        default_gains(bandwidth=-1)


def test_trajectory_scaled_slower_still_completes(tmp_path):
    slow = time_scaled(VIRTUAL, 2.0)
    run = execute(write(tmp_path, slow, "reference", "slow.ref"))
    assert run.completed
    assert np.all(run.max_following_error() < np.array(TRACKING_BOUND))


def test_plot_tracking_draws_tracking_and_following_error(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from scara_lab.course.plots import plot_tracking

    run = execute(write(tmp_path, VIRTUAL, "coefficient"), faults=[BlockedJoint(1, 0.5)])
    ax_q, ax_e = plot_tracking(run)
    assert len(ax_q.get_lines()) >= 8 and len(ax_e.get_lines()) >= 4
    assert "supervisor" in ax_q.get_title()
    fig, axes = plt.subplots(2, 1)
    assert plot_tracking(run, ax=axes, joints=(0,)) == tuple(axes)
    with pytest.raises(ValueError, match="joints"):
        plot_tracking(run, joints=(5,))
    plt.close("all")


# ---------------------------------------------------------------------- bad arguments, named
@pytest.mark.parametrize("kwargs, match", [
    ({"gains": "abc"}, r"`gains` must be a PDGains or a pair \(kp, kd\)"),
    ({"gains": 5}, r"`gains` must be a PDGains or a pair"),
    ({"approach_fraction": "x"}, "`approach_fraction` must be a number"),
    ({"velocity_tolerance": None}, "`velocity_tolerance` must be a number, got None"),
    ({"velocity_tolerance": -0.1}, "`velocity_tolerance` must not be negative"),
    ({"settle_time": "1"}, "`settle_time` must be a number"),
    ({"settle_time": math.inf}, "`settle_time` must be a finite number"),
    ({"supervisor_period": 0}, "`supervisor_period` must be a positive whole number"),
    ({"supervisor_period": 2.5}, "`supervisor_period` must be a positive whole number"),
    ({"faults": 3}, "`faults` must be a sequence of BlockedJoint"),
    ({"faults": [3]}, r"`faults\[0\]` must be a BlockedJoint"),
    ({"faults": [(1.0, 0.1)]}, r"`faults\[0\]`: `joint` must be a joint index 0..3"),
    ({"faults": [(1, "x")]}, r"`faults\[0\]`: `at` must be a number"),
    ({"dynamics": "x"}, "`dynamics` must be a scara_lab.ScaraDynamics"),
    ({"robot": "x"}, "`robot` must be a scara_lab.Scara"),
])
def test_bad_arguments_are_named_before_anything_moves(tmp_path, kwargs, match):
    # Regression: these raised TypeError, AttributeError or OverflowError from deep inside.
    with pytest.raises(ValueError, match=match):
        execute(write(tmp_path, VIRTUAL, "coefficient"), **kwargs)


def test_one_fault_and_a_gains_pair_are_accepted(tmp_path):
    path = write(tmp_path, VIRTUAL, "coefficient")
    g = default_gains()
    run = execute(path, q_initial=Q[0], gains=(g.kp, g.kd), faults=BlockedJoint(1, 0.5))
    assert run.fault is not None and "theta2" in run.fault.message
    assert run.gains == g


@pytest.mark.parametrize("source, match", [
    (("127.0.0.1", "x", "a.coef"), r"port of the TFTP `source` must be an integer in 1..65535"),
    (("127.0.0.1", 0, "a.coef"), r"port of the TFTP `source`"),
    (("127.0.0.1", True, "a.coef"), r"port of the TFTP `source`"),
    ((None, 69, "a.coef"), r"host of the TFTP `source` must be a non-empty string"),
    (("127.0.0.1", 69, ""), r"file name of the TFTP `source`"),
])
def test_bad_tftp_tuples_are_named(source, match):
    with pytest.raises(ValueError, match=match):
        execute(source)


def test_missing_download_dir_is_named_before_any_transfer(tmp_path):
    # Regression: a missing folder became the downloaded file's name.
    cabinet = RobotController()
    with pytest.raises(ValueError, match="`download_dir` must be an existing folder"):
        cabinet.execute(("127.0.0.1", 9, "a.coef"), download_dir=tmp_path / "nope")
    assert not (tmp_path / "nope").exists() and cabinet.simulator.steps == 0


def test_bad_helper_arguments_are_named():
    with pytest.raises(ValueError, match="`bandwidth` must be a number"):
        default_gains(bandwidth="fast")
    with pytest.raises(ValueError, match="`damping` must be a number, got None"):
        default_gains(damping=None)
    with pytest.raises(ValueError, match="`dynamics` must be a scara_lab.ScaraDynamics"):
        default_gains("robot")
    with pytest.raises(ValueError, match="`factor` must not be negative"):
        default_gains().scaled(-1)
    with pytest.raises(ValueError, match="`factor` must be a number"):
        default_gains().scaled("x")
    with pytest.raises(ValueError, match="`robot` must be a scara_lab.Scara"):
        home_position("scara")
    with pytest.raises(ValueError, match="`kp` must be an array of real numbers, got None"):
        PDGains(None, (1, 1, 1, 1))


# ---------------------------------------------------------------------- any degree up to 5
def quintic_trajectory():
    """A 4-joint quintic through rest-to-rest knots: scipy builds it, in Bernstein form first."""
    t = np.array([0.0, 0.7, 1.55, 2.3])
    q = np.array([home_position(robot), [0.3, 0.5, 0.15, -0.4], [0.6, 0.9, 0.12, -0.8],
                  [0.8, 1.0, 0.1, -1.0]])
    qd = np.array([[0.0] * 4, [0.5, 0.6, -0.05, -0.6], [0.3, 0.2, -0.03, -0.3], [0.0] * 4])
    qdd = np.array([[0.0] * 4, [0.1, -0.5, 0.0, 0.2], [-0.4, -0.6, 0.02, 0.5], [0.0] * 4])
    traj = PPoly.from_bernstein_basis(BPoly.from_derivatives(t, np.stack([q, qd, qdd], axis=1)))
    assert traj.c.shape == (6, 3, 4)
    return traj


def test_quintic_ppoly_is_evaluated_online_like_scipy():
    traj = quintic_trajectory()
    # Run from the PPoly itself (no file), from its start: step a) checks it against the
    # robot's limits, the every-event task evaluates the 6 coefficients per joint online.
    run = execute(traj, q_initial=traj(0.0))
    assert run.completed and run.kind == "coefficient" and run.trajectory_start == 0.0
    assert "quintic coefficients of 3 segments" in run.events_of("b-convert")[0].message
    k, rows = trajectory_rows(run)
    t = np.minimum(k * CONTROL_PERIOD, traj.x[-1])
    assert k[-1] * CONTROL_PERIOD == pytest.approx(traj.x[-1])
    np.testing.assert_allclose(run.q_ref[rows], traj(t), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(run.qd_ref[rows], traj(t, 1), rtol=1e-12, atol=1e-12)
    assert np.all(run.max_following_error() < np.array(TRACKING_BOUND))


@pytest.mark.parametrize("degree", range(6))
def test_every_degree_up_to_five_matches_scipy_at_every_tick(degree):
    rng = np.random.default_rng(degree)
    x = np.array([0.0, 0.25, 0.4, 0.9])
    traj = PPoly(rng.normal(size=(degree + 1, 3, 4)), x)
    ref = PolynomialReference(traj)
    assert ref.degree == degree and ref.ticks == 901
    got = np.array([ref.at(k) for k in range(ref.ticks)])           # (ticks, 2, 4)
    t = np.arange(ref.ticks) * CONTROL_PERIOD
    np.testing.assert_allclose(got[:, 0], traj(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], traj(t, 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ref.end, traj(x[-1]), rtol=1e-12)
    np.testing.assert_array_equal(ref.start, traj.c[-1, 0])


@pytest.mark.parametrize("c, match", [
    (np.zeros((7, 2, 4)), r"degree 0..5 for 4 joints.*\(7, 2, 4\)"),
    (np.zeros((4, 2, 3)), r"\(4, 2, 3\)"),
    (np.full((4, 2, 4), np.nan), r"finite"),
])
def test_coefficients_beyond_quintic_or_not_four_joints_are_named(c, match):
    with pytest.raises(ValueError, match=match):
        PolynomialReference(PPoly(c, [0.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match="scipy.interpolate.PPoly"):
        PolynomialReference(np.zeros((4, 2, 4)))


def test_a_quintic_beyond_the_limits_is_refused_before_moving():
    traj = quintic_trajectory()
    # Ten times faster: q_fast(τ) = q(10 τ), so the coefficient of τ^(5-k) gains 10^(5-k).
    fast = PPoly(traj.c * 10.0 ** np.arange(5, -1, -1)[:, None, None], traj.x / 10)
    np.testing.assert_allclose(fast(0.1, 1), 10 * traj(1.0, 1))
    cabinet = RobotController()
    with pytest.raises(RunRefusedError, match=r"breaks the robot's limits: .* (velocity|"
                                              r"acceleration) .* beyond the limit"):
        cabinet.execute(fast)
    assert cabinet.simulator.steps == 0


def test_ppoly_source_beyond_the_limits_is_refused_before_moving():
    q = Q.copy()
    q[3, 1] = 2.7                                          # θ2 beyond its 2.6 rad limit
    cabinet = RobotController()
    with pytest.raises(RunRefusedError, match=r"`source`: the trajectory breaks the robot's "
                                              r"limits: theta2 position"):
        cabinet.execute(virtual_point_spline(_path.t, q))
    assert cabinet.simulator.steps == 0 and cabinet.events[-1].kind == "a-refused"
    # The same trajectory within the limits runs like its coefficient file.
    run = cabinet.execute(VIRTUAL)
    assert run.completed and run.events_of("a-read")[0].message.startswith("took a Trajectory")


def test_ppoly_source_runs_exactly_like_its_coefficient_file(tmp_path):
    a = execute(VIRTUAL)
    b = execute(write(tmp_path, VIRTUAL, "coefficient"))
    np.testing.assert_array_equal(a.q, b.q)


def test_robot_equal_to_the_dynamics_robot_is_accepted():
    # Regression (issue 11): `dynamics.robot != robot` compared the Scara dataclasses, whose
    # fields are numpy arrays, and raised "truth value of an array ... is ambiguous".
    cabinet = RobotController(robot=Scara(), dynamics=ScaraDynamics(Scara()))
    assert cabinet.robot.parameters() == Scara().parameters()
    with pytest.raises(ValueError, match="`robot` and `dynamics.robot` differ"):
        RobotController(robot=Scara(l1=0.4), dynamics=ScaraDynamics(Scara()))
    with pytest.raises(ValueError, match="differ"):
        RobotController(robot=Scara(velocity_limits=[1.0, 5.0, 1.0, 8.0]),
                        dynamics=ScaraDynamics())


def test_the_controller_steps_the_simulator_through_its_public_fast_step(monkeypatch):
    from scara_lab.robot_side.dynamics import ScaraSimulator

    calls = []
    original = ScaraSimulator.step_unchecked
    monkeypatch.setattr(ScaraSimulator, "step", lambda self, tau: pytest.fail("checked step"))
    monkeypatch.setattr(ScaraSimulator, "step_unchecked",
                        lambda self, tau: (calls.append(type(tau)), original(self, tau)))
    run = execute(VIRTUAL, q_initial=Q[0])
    assert run.completed and len(calls) == run.time.size and set(calls) == {list}
