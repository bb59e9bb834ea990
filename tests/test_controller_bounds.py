"""The controller's bounds (issue 12): record memory, run duration, option ranges, hard stops.

Memory is measured with :mod:`tracemalloc` (every Python and numpy
allocation), against bounds stated in docs/controller.md.
"""

import tracemalloc

import numpy as np
import pytest
from scipy.interpolate import PPoly

from scara_lab import Scara, example_path, joint_path, time_scaled, virtual_point_spline
from scara_lab.controller_files.files import write_coefficient_file, write_reference_file
from scara_lab.robot_side.controller import (CONTROL_PERIOD, MAX_DURATION, TRACKING_BOUND,
                                             PDGains, RobotController, RunRefusedError,
                                             default_gains, execute, home_position)
from scara_lab.robot_side.dynamics import BlockedJoint

robot = Scara()
_path = example_path()
VIRTUAL = virtual_point_spline(_path.t, joint_path(_path.t, _path.poses, robot))

#: The bound issue 12 sets for the run record (it was about 1.1 KB per tick).
RECORD_BYTES_PER_TICK = 250


def peak_bytes(fn):
    """``(result, peak bytes allocated while fn ran)``."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        out = fn()
        return out, tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


# ---------------------------------------------------------------------- the record
@pytest.mark.parametrize("kind", ["coefficient", "reference"])
def test_a_run_costs_at_most_250_bytes_per_tick(tmp_path, kind):
    # A 12 s trajectory: long enough that the fixed costs (the file's few segments, the
    # event log) do not hide the cost per tick.
    traj = time_scaled(VIRTUAL, 4.0)
    path = tmp_path / f"long.{kind}"
    (write_coefficient_file if kind == "coefficient" else write_reference_file)(path, traj)
    execute(path, q_initial=traj(0.0))                         # warm caches and imports
    run, peak = peak_bytes(lambda: execute(path, q_initial=traj(0.0)))
    assert run.completed
    ticks = run.time.size
    assert ticks > 12_000
    if kind == "coefficient":
        # The whole execution's peak, record included, per tick (it was 937 bytes).
        assert peak / ticks <= RECORD_BYTES_PER_TICK, f"{peak / ticks:.0f} bytes per tick"
    # What the run keeps: the record's arrays.
    kept = sum(getattr(run, name).nbytes for name in
               ("time", "q_ref", "qd_ref", "q", "qd", "torques", "saturated"))
    assert kept / ticks <= RECORD_BYTES_PER_TICK
    np.testing.assert_array_equal(run.following_error, run.q_ref - run.q)


def test_a_reference_file_run_keeps_its_rows_as_floats_not_python_objects(tmp_path):
    # A reference file's rows are held in float64 buffers (64 bytes a row), not as lists of
    # Python floats (about 370 bytes a row): the run's peak beyond the reader's own arrays
    # stays within the record's bound plus those 64 bytes.
    traj = time_scaled(VIRTUAL, 4.0)
    path = tmp_path / "long.ref"
    write_reference_file(path, traj)
    cabinet = RobotController(q_initial=traj(0.0))
    src, peak_read = peak_bytes(lambda: cabinet.read(path))
    assert isinstance(src.positions, np.ndarray) and src.positions.dtype == float
    assert src.at(5)[0].tolist() == src.positions[5].tolist()
    run, peak_run = peak_bytes(lambda: execute(path, q_initial=traj(0.0)))
    assert (peak_run - peak_read) / run.time.size <= RECORD_BYTES_PER_TICK + 64


def test_a_408_byte_file_that_holds_still_for_1e5_s_is_refused_without_memory(tmp_path):
    # Regression: a run record of 1.1 KB per tick made this MemoryError at 4 GB.
    c = np.zeros((4, 1, 4))
    c[-1, 0] = home_position(robot)
    path = tmp_path / "still.coef"
    write_coefficient_file(path, PPoly(c, [0.0, 1e5]), bare=True)
    assert path.stat().st_size == 408
    cabinet = RobotController()

    def run():
        with pytest.raises(RunRefusedError) as info:
            cabinet.execute(path)
        return info.value

    err, peak = peak_bytes(run)
    assert isinstance(err, ValueError)
    text = str(err)
    assert "100000 s" in text and f"{MAX_DURATION:g} s" in text and "`max_duration`" in text
    assert "18 GB" in text                                     # what it would have cost
    assert peak < 2e6
    assert cabinet.simulator.steps == 0
    assert cabinet.events[-1].kind == "a-refused" and "nothing moves" in cabinet.events[-1].message


def test_max_duration_counts_the_approach_and_can_be_raised(tmp_path):
    path = tmp_path / "v.coef"
    write_coefficient_file(path, VIRTUAL)
    with pytest.raises(RunRefusedError, match=r"would last [\d.]+ s \(trajectory 3 s, "
                                              r"approach [\d.]+ s\), beyond the 3 s"):
        execute(path, max_duration=3.0)                        # 3 s of trajectory + approach
    assert execute(path, max_duration=3.0, q_initial=VIRTUAL(0.0)).completed
    assert execute(path, max_duration=10.0).completed


@pytest.mark.parametrize("kwargs, match", [
    ({"approach_fraction": 1e-6}, r"`approach_fraction` must be in \[0.01, 1\], got 1e-06"),
    ({"approach_fraction": 1.5}, r"`approach_fraction` must be in \[0.01, 1\], got 1.5"),
    ({"supervisor_period": 100_000}, r"`supervisor_period` must be a positive whole number of "
                                     r"1 ms ticks, at most 100 .*got 100000"),
    ({"supervisor_period": 101}, r"at most 100"),
    ({"settle_time": 1e9}, r"`settle_time` must be at most 10 s, got 1e\+09 s"),
    ({"velocity_tolerance": 5.0}, r"`velocity_tolerance` must be at most 1, got 5"),
    ({"max_duration": 1e9}, r"`max_duration` must be at most 3600 s, got 1e\+09 s"),
    ({"max_duration": 0}, r"`max_duration` must be positive"),
])
def test_option_ranges_are_named(tmp_path, kwargs, match):
    # Regression: approach_fraction=1e-6 reached 11.7 GB; supervisor_period=1e5 left a
    # seized joint unnoticed for 100 s.
    path = tmp_path / "v.coef"
    write_coefficient_file(path, VIRTUAL)
    cabinet = RobotController()
    with pytest.raises(ValueError, match=match):
        cabinet.execute(path, **kwargs)
    assert cabinet.simulator.steps == 0


def test_the_slowest_supervisor_still_notices_a_seized_joint_within_its_period(tmp_path):
    path = tmp_path / "v.coef"
    write_coefficient_file(path, VIRTUAL)
    run = execute(path, q_initial=VIRTUAL(0.0), supervisor_period=100,
                  faults=[BlockedJoint(1, 0.5)])
    assert run.fault is not None and "theta2" in run.fault.message
    seized = run.events_of("injected")[0].time
    # The following error passes its bound some 30 ms after the seizure; the check comes
    # within one period of that.
    assert seized < run.fault.time <= seized + 0.1 + 0.05


@pytest.mark.parametrize("kwargs", [{"approach_fraction": 0.01}, {"supervisor_period": 1},
                                    {"settle_time": 0.0}])
def test_the_ends_of_the_option_ranges_run(tmp_path, kwargs):
    path = tmp_path / "v.coef"
    write_coefficient_file(path, VIRTUAL)
    q0 = VIRTUAL(0.0) + np.array([0.02, 0.0, 0.0, 0.0])         # a short approach
    assert execute(path, q_initial=q0, **kwargs).completed


# ---------------------------------------------------------------------- a hard stop
def ending_at_the_bottom():
    """The example path with its last point at z = 0: the quill's lowest position."""
    poses = _path.poses.copy()
    poses[-1, 2] = 0.0
    return virtual_point_spline(_path.t, joint_path(_path.t, poses, robot))


@pytest.mark.parametrize("kind", ["coefficient", "reference"])
def test_a_file_ending_at_d3_0_completes_while_the_quill_sags_within_the_tracking_bound(
        tmp_path, kind):
    # Regression (issue 12): step a) accepts a file that ends exactly at the limit, and plain
    # PD then holds the quill m3 g0 / Kp ≈ 1.25 mm below it; the supervisor called that a
    # joint-limit fault.  A set point within the limits now allows the tracking bound.
    traj = ending_at_the_bottom()
    path = tmp_path / f"bottom.{kind}"
    (write_coefficient_file if kind == "coefficient" else write_reference_file)(path, traj)
    run = execute(path)
    assert run.completed and run.fault is None, run.fault
    sag = -run.q[:, 2].min()
    assert 0.5e-3 < sag < TRACKING_BOUND[2]
    assert np.nanmin(run.q_ref[:, 2]) >= 0.0                   # the reference keeps the limit


def _path_start():
    return ending_at_the_bottom()(0.0)


def test_a_sag_beyond_the_tracking_bound_at_a_stop_still_trips(tmp_path):
    path = tmp_path / "bottom.coef"
    write_coefficient_file(path, ending_at_the_bottom())
    # A softer quill: its static sag grows to m3 g0 / (0.2 Kp) ≈ 6 mm, beyond the 5 mm bound
    # (the damping kept, the following-error bound loosened so that the limit check speaks).
    g = default_gains()
    kp, kd = list(g.kp), list(g.kd)
    kp[2], kd[2] = 0.2 * kp[2], 0.2 ** 0.5 * kd[2]
    run = execute(path, gains=PDGains(kp, kd), q_initial=_path_start(),
                  max_following_error=(0.05, 0.05, 0.05, 0.1))
    assert not run.completed and run.fault is not None
    assert "d3" in run.fault.message and "joint limit" in run.fault.message
    assert "by more than the tracking bound 0.005 m" in run.fault.message
    k = int(round(run.fault.time / CONTROL_PERIOD))
    assert run.q[k, 2] < -TRACKING_BOUND[2]


def test_a_reference_beyond_a_limit_trips_as_soon_as_the_joint_passes_it(tmp_path):
    # The tolerance is for a servo at a stop, not for a trajectory through the limit.
    q = joint_path(_path.t, _path.poses, robot)
    q[-1, 2] = -0.002                                          # 2 mm below the stroke
    path = tmp_path / "below.coef"
    write_coefficient_file(path, virtual_point_spline(_path.t, q))
    run = execute(path, check_file_limits=False)
    assert run.fault is not None and "d3" in run.fault.message
    assert "tracking bound" not in run.fault.message
    k = int(round(run.fault.time / CONTROL_PERIOD))
    assert -TRACKING_BOUND[2] < run.q[k, 2] < 0.0
