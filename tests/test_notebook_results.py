"""What the lessons compute and state, checked here instead of in their assert cells.

The lessons keep in their assert cells the few results a student should see confirmed; the other
checks they used to make (issue 16: "about 200 assert cells reading like a test suite") moved
here, each as a test that checks the same thing on the same data.  Every test is named after the
lesson and the section whose computation it repeats, so a change to a lesson's data shows up here
as well; numbers a lesson's text states are checked here too.

Independent references as elsewhere: closed forms, scipy, the symbolic derivation, the
controller files' own readers.
"""

import numpy as np
import pytest

import scara_lab as sl
from scara_lab.course import lessons

ROBOT = sl.Scara()
PATH = sl.example_path()
Q = sl.joint_path(PATH.t, PATH.poses, ROBOT)


# ====================================================================== 00 · introduction
def _race_00():
    """Point-to-point or path motion: six points of one joint, stopping or passing."""
    q_points = np.array([0.0, 0.5, 1.0, 1.4, 1.9, 2.4])
    vmax, amax = 1.0, 2.0
    stepwise = lessons.point_to_point_sequence(q_points, vmax, amax)
    t_guess = lessons.path_timing(q_points, vmax, amax)
    through = lessons.fastest_scaling(sl.virtual_point_spline(t_guess, q_points),
                                      vmax=vmax, amax=amax)
    return stepwise, through, vmax, amax


def test_00_race_both_moves_respect_the_same_limits():
    stepwise, through, vmax, amax = _race_00()
    for traj in (stepwise, through):
        peaks = sl.peak_values(traj)
        assert peaks["velocity"] <= vmax + 1e-9 and peaks["acceleration"] <= amax + 1e-9
    # The spline is scaled until a limit is just reached.
    peaks = sl.peak_values(through)
    assert max(peaks["velocity"] / vmax, np.sqrt(peaks["acceleration"] / amax)) == \
        pytest.approx(1.0, abs=1e-9)


def test_00_first_taste_the_spline_is_within_the_limits_and_through_the_poses():
    traj = sl.virtual_point_spline(PATH.t, Q)
    assert sl.check_limits(traj, ROBOT) == []
    assert np.allclose(ROBOT.fk(traj(PATH.t)), PATH.poses, atol=1e-12)


# ====================================================================== 01 · kinematics
POSE_01 = np.array([0.30, 0.35, 0.08, 0.5])


def test_01_inverse_kinematics_branches_have_the_sign_of_theta2():
    for elbow, sign in (("right", 1), ("left", -1)):
        qe = ROBOT.ik(POSE_01, elbow=elbow)
        assert sign * qe[1] >= 0


def test_01_two_elbows_put_the_tool_on_the_same_point():
    arms = {elbow: lessons.arm_points(ROBOT, ROBOT.ik(POSE_01, elbow=elbow))
            for elbow in ("right", "left")}
    assert np.allclose(arms["right"][2], arms["left"][2])
    assert np.allclose(arms["right"][2], POSE_01[:2])
    # The elbows are mirror images about the line from the base to the tool.
    u = POSE_01[:2] / np.linalg.norm(POSE_01[:2])
    mirror = 2 * np.outer(u, u) - np.eye(2)
    assert np.allclose(mirror @ arms["right"][1], arms["left"][1])


def test_01_workspace_the_outer_radius_and_the_outlines_lie_in_the_reach():
    reach_in, reach_out = ROBOT.reach
    assert reach_in == pytest.approx(0.1676, abs=5e-5)
    assert np.isclose(reach_out, ROBOT.l1 + ROBOT.l2)
    for elbow in ("right", "left"):
        xy = ROBOT.workspace_outline(elbow)
        radius = np.hypot(xy[:, 0], xy[:, 1])
        assert np.all((radius >= reach_in - 1e-12) & (radius <= reach_out + 1e-12))


def test_01_workspace_grid_reachable_points_lie_in_the_reach_and_the_branches_differ():
    g = np.linspace(-0.62, 0.62, 63)
    gx, gy = np.meshgrid(g, g)
    grid = np.stack([gx, gy, np.full_like(gx, 0.1), np.zeros_like(gx)], axis=-1)
    ok = {elbow: ROBOT.is_reachable(grid, elbow=elbow) for elbow in ("right", "left")}
    radius = np.hypot(gx, gy)
    reach_in, reach_out = ROBOT.reach
    for mask in ok.values():
        assert np.all((radius[mask] >= reach_in - 1e-9) & (radius[mask] <= reach_out + 1e-9))
    # The branches overlap but neither covers the other, and they are mirror images about x.
    assert (ok["right"] & ok["left"]).any()
    assert (ok["right"] & ~ok["left"]).any() and (ok["left"] & ~ok["right"]).any()
    assert np.array_equal(ok["right"], ok["left"][::-1, :])


def test_01_points_out_of_reach_the_other_messages():
    with pytest.raises(sl.UnreachableError, match="is outside the stroke"):
        ROBOT.ik(np.array([0.40, 0.10, 0.30, 0.0]))
    with pytest.raises(sl.UnreachableError, match=r"theta1 = .* beyond its joint limit"):
        ROBOT.ik(np.array([-0.45, -0.20, 0.10, 0.0]), elbow="right")
    with pytest.raises(sl.UnreachableError, match="outside the reachable annulus: r = 0.7 m"):
        ROBOT.ik(np.array([0.70, 0.00, 0.10, 0.0]))
    assert issubclass(sl.UnreachableError, ValueError)


def test_01_unwrapping_keeps_the_poses_and_the_limits():
    t_turn = np.linspace(0.0, 2.0, 6)
    angle = np.linspace(-0.2, 0.6, 6)
    turning = np.stack([0.45 * np.cos(angle), 0.45 * np.sin(angle), np.full(6, 0.1),
                        np.linspace(0.0, 5.0, 6)], axis=-1)
    wrapped = ROBOT.ik(turning, check_limits=False)
    unwrapped = sl.joint_path(t_turn, turning, ROBOT)
    assert np.allclose(np.exp(1j * wrapped[:, 3]), np.exp(1j * unwrapped[:, 3]))
    assert np.allclose(ROBOT.fk(unwrapped), turning)
    ROBOT.check_joint_limits(unwrapped)


# ====================================================================== 02 · point to point
def test_02_one_joint_three_phases_accelerations_and_peak_speed():
    D, v, a = 1.2, 1.0, 2.0
    move = sl.trapezoidal(0.0, D, vmax=v, amax=a)
    T = D / v + v / a
    assert np.allclose(move(move.x[:-1], 2), [a, 0.0, -a])
    assert np.isclose(move(T), D) and np.isclose(sl.peak_values(move)["velocity"][0], v)


def test_02_triangular_case_peaks_half_way():
    D, v, a = 0.3, 1.0, 2.0
    assert D < v**2 / a
    tri = sl.trapezoidal(0.0, D, vmax=v, amax=a)
    T_tri = 2 * np.sqrt(D / a)
    assert np.isclose(tri(T_tri / 2, 1), np.sqrt(D * a))


def _sync_02():
    q0, qf = Q[0], Q[-1]
    return q0, qf, sl.trapezoidal(q0, qf, vmax=ROBOT.velocity_limits,
                                  amax=ROBOT.acceleration_limits)


def test_02_synchronised_every_joint_arrives_at_rest_within_the_limits():
    q0, qf, sync = _sync_02()
    assert np.allclose(sync(sync.duration), qf) and np.allclose(sync(sync.duration, 1), 0.0)
    assert sl.check_limits(sync, ROBOT) == []


def test_02_synchronised_the_acceleration_times_the_text_states():
    # "θ1 accelerates for a quarter of a second; θ2, d3 and θ4 need only 2 to 19 ms".
    _, _, sync = _sync_02()
    ramp = sl.peak_values(sync)["velocity"] / ROBOT.acceleration_limits
    assert ramp[0] == pytest.approx(0.25, abs=1e-9)
    assert np.all((ramp[1:] > 0.0015) & (ramp[1:] < 0.0195))
    assert np.isclose(ramp[1:].min(), 0.002, atol=5e-4) and np.isclose(ramp[1:].max(), 0.019, atol=5e-4)


def test_02_many_points_both_pass_through_within_the_limits():
    vmax, amax = ROBOT.velocity_limits, ROBOT.acceleration_limits
    stepwise = lessons.point_to_point_sequence(Q, vmax, amax)
    arrivals = np.array(stepwise.parameters["arrival_times"])
    spline = lessons.fastest_scaling(
        sl.virtual_point_spline(lessons.path_timing(Q, vmax, amax), Q), ROBOT)
    t_points = np.delete(spline.x, [1, spline.x.size - 2])
    assert np.allclose(stepwise(arrivals), Q) and np.allclose(spline(t_points), Q)
    assert sl.check_limits(stepwise, ROBOT) == [] and sl.check_limits(spline, ROBOT) == []


@pytest.mark.parametrize("n", [3, 6, 12, 24, 48, 96])
def test_02_arc_the_stops_cost_leg_by_leg(n):
    vmax, amax = ROBOT.velocity_limits, ROBOT.acceleration_limits
    arc = lessons.arc_path(n)
    q_arc = sl.joint_path(arc.t, arc.poses, ROBOT)
    p2p = lessons.point_to_point_sequence(q_arc, vmax, amax)
    legs = sl.minimum_time(np.abs(np.diff(q_arc, axis=0)), vmax, amax).max(axis=1)
    assert np.isclose(p2p.duration, legs.sum())


# ====================================================================== 03 · cubic splines
def test_03_one_polynomial_or_many_cubics_both_interpolate():
    t9 = np.arange(9.0)
    q9 = np.array([0.0, 0.0, 0.1, 1.0, 1.0, 1.0, 0.9, 0.0, 0.0])
    poly = np.polynomial.Polynomial.fit(t9, q9, deg=8)
    assert np.allclose(poly(t9), q9) and np.allclose(sl.natural_spline(t9, q9)(t9), q9)


def test_03_counting_free_conditions_of_degrees_one_to_three():
    assert [lessons.condition_count(6, d)["free"] for d in (1, 2, 3)] == [0, 1, 2]
    # The text's count: velocity and acceleration at both ends of plain cubics.
    for n in range(2, 12):
        c = lessons.condition_count(n, 3)
        assert c["positions"] + c["continuity"] + 4 == 4 * n - 2 and c["unknowns"] == 4 * n - 4


T5 = np.array([0.0, 0.5, 1.5, 2.0, 3.0])
Q5 = np.array([0.0, 0.4, 1.0, 0.7, 0.2])


def test_03_tridiagonal_system_one_row_by_hand():
    A, b = lessons.natural_system(T5, Q5)
    dt = np.diff(T5)
    assert np.allclose(A[1, :3], [dt[1], 2 * (dt[1] + dt[2]), dt[2]])
    assert np.isclose(b[1], 6 * ((Q5[3] - Q5[2]) / dt[2] - (Q5[2] - Q5[1]) / dt[1]))


def test_03_the_library_has_scipys_coefficients():
    from scipy.interpolate import CubicSpline
    ours, reference = sl.natural_spline(T5, Q5), CubicSpline(T5, Q5, bc_type="natural")
    assert np.allclose(ours.c, reference.c, atol=1e-12) and np.allclose(ours.x, reference.x)


def test_03_all_joints_share_the_matrix_scipy_agrees():
    from scipy.interpolate import CubicSpline
    A, B = lessons.natural_system(PATH.t, Q)
    M = np.linalg.solve(A, B)
    assert np.allclose(M, CubicSpline(PATH.t, Q, bc_type="natural")(PATH.t[1:-1], 2), atol=1e-12)


def test_03_uncontrolled_ends_the_numbers_the_text_states():
    from scipy.interpolate import CubicSpline
    v_nat = sl.natural_spline(PATH.t, Q)(PATH.t[[0, -1]], 1)
    assert np.all(np.abs(v_nat[0, :2]) > 0.1)
    # "sets off at about 0.18 rad/s and arrives at about 0.62 rad/s" (θ1)
    assert np.allclose(v_nat[:, 0], [0.18, 0.62], atol=0.005)
    # "θ̈1 = +1.03 rad/s² at the start and −3.57 rad/s² at the end" (clamped)
    a_clamped = CubicSpline(PATH.t, Q, bc_type="clamped")(PATH.t[[0, -1]], 2)[:, 0]
    assert np.allclose(a_clamped, [1.03, -3.57], atol=0.005)


# ====================================================================== 05 · natural vs virtual
def _model_05(**kw):
    from scara_lab.course.compare import ComparisonModel
    return ComparisonModel(joint=0, **kw)


def test_05_readouts_are_the_packages_exact_peaks_and_limit_checks():
    from scipy.interpolate import CubicSpline
    model = _model_05()
    r = model.result
    for name, traj in r.trajectories.items():
        peaks = sl.peak_values(traj)
        assert np.allclose(r.readouts[name].peak_velocity, peaks["velocity"])
        assert np.allclose(r.readouts[name].peak_acceleration, peaks["acceleration"])
        assert list(r.readouts[name].violations) == sl.check_limits(traj, model.robot)
    nat = r.readouts["natural"]
    cs = CubicSpline(model.t, model.q[:, 0], bc_type="natural")
    assert abs(nat.a_start) < 1e-12 and abs(nat.v_start) > 0.05
    assert np.isclose(nat.v_start, cs(model.t[0], 1))


def test_05_what_rest_costs_the_numbers_the_text_states():
    from scipy.interpolate import CubicSpline
    model = _model_05()
    nat, vir = model.result.readouts["natural"], model.result.readouts["virtual"]
    # "arrives at 0.62 rad/s"; peaks 0.93 (natural) and 4.88 (virtual), "about five times".
    assert nat.v_end == pytest.approx(0.6174, abs=5e-5)
    assert nat.peak_acceleration[0] == pytest.approx(0.93, abs=0.005)
    assert vir.peak_acceleration[0] == pytest.approx(4.88, abs=0.005)
    assert 4.5 < vir.peak_acceleration[0] / nat.peak_acceleration[0] < 5.5
    # The clamped spline: at rest without virtual points, θ̈1 = −3.57 at its end, its peak.
    clamped = CubicSpline(model.t, model.q, bc_type="clamped")
    assert clamped(model.t[-1], 2)[0] == pytest.approx(-3.57, abs=0.005)
    assert sl.peak_values(clamped)["acceleration"][0] == pytest.approx(3.57, abs=0.005)
    # The last virtual point's placement: 6.36 at fb = 0.1, 3.69 at 0.95.
    for fb, expected in ((0.1, 6.36), (0.3, 5.53), (0.2, 5.91), (0.95, 3.69)):
        moved = _model_05(virtual_fractions=(0.5, fb)).result.readouts["virtual"]
        assert moved.peak_acceleration[0] == pytest.approx(expected, abs=0.005), fb
    # The first one's, seen on θ2: 4.47 at 0.5, 5.81 at 0.9 (θ1 barely moves: its peak is at the end).
    assert vir.peak_acceleration[1] == pytest.approx(4.47, abs=0.005)
    moved = _model_05(virtual_fractions=(0.9, 0.5)).result.readouts["virtual"]
    assert moved.peak_acceleration[1] == pytest.approx(5.81, abs=0.005)
    assert abs(moved.peak_acceleration[0] - vir.peak_acceleration[0]) < 0.01
    # best_virtual_points: the edges of its range, 3.69, as with fb = 0.95.
    best = sl.best_virtual_points(model.t, model.q[:, 0])
    assert best.parameters["best_virtual_points"]["fractions"] == pytest.approx([0.05, 0.95])
    assert sl.peak_values(best)["acceleration"][0] == pytest.approx(3.69, abs=0.005)


def test_05_where_the_limits_break_the_numbers_the_text_states():
    model = _model_05()
    onset = lessons.limit_onset(model, 4, stop=model.t[5])
    virtual, natural = onset["virtual"], onset["natural"]
    # "from t[4] ≈ 2.61 s: θ1's acceleration"; "≈ 2.85 s, θ1's end velocity passes 3 rad/s".
    assert 2.610 < virtual.time < 2.615 and 2.850 < natural.time < 2.855
    assert (virtual.violations[0].joint, virtual.violations[0].quantity) == (0, "acceleration")
    assert (natural.violations[0].joint, natural.violations[0].quantity) == (0, "velocity")
    assert natural.violations[0].time == pytest.approx(3.0)
    assert np.isclose(model.t[4], 2.4)                        # the model is put back
    # Just before each onset nothing is broken, just after something is (the bisection's claim).
    for o in (virtual, natural):
        for dt_, broken in ((-1e-5, False), (1e-5, True)):
            model.set_time(4, o.time + dt_)
            assert bool(model.result.readouts[o.method].violations) == broken
    # "at 2.84 s it breaks none; at 2.95 s both break several".
    model.set_time(4, 2.84)
    assert not model.result.readouts["natural"].violations and model.result.readouts["virtual"].violations
    model.set_time(4, 2.95)
    assert all(len(r.violations) >= 2 for r in model.result.readouts.values())


def test_05_limit_onset_refuses_bad_input_and_reports_a_method_that_never_breaks():
    model = _model_05()
    with pytest.raises(ValueError, match="`stop` = 3.5 s must lie between the neighbours of point 4"):
        lessons.limit_onset(model, 4, stop=3.5)
    with pytest.raises(ValueError, match="`index` 9 is out of range"):
        lessons.limit_onset(model, 9, stop=3.0)
    with pytest.raises(ValueError, match="`model` must be"):
        lessons.limit_onset(object(), 4, stop=3.0)
    # Moving t[4] back towards t[3] only lengthens the last interval: nothing breaks.
    calm = lessons.limit_onset(model, 4, stop=2.0, steps=10)
    assert all(np.isnan(o.time) and o.violations == () for o in calm.values())


# ====================================================================== 06 · teach-in
def test_06_the_pipeline_without_the_mouse_rest_to_rest_and_the_limits_readout():
    from scara_lab.course.teach import TeachInModel
    model = TeachInModel(method="virtual")
    r = model.result
    assert np.allclose(r.trajectory(r.t[[0, -1]], 1), 0, atol=1e-12)
    assert list(r.violations) == sl.check_limits(r.trajectory, model.robot)
    assert np.allclose(r.peak_velocity, sl.peak_values(r.trajectory)["velocity"])
    assert np.allclose(r.peak_acceleration, sl.peak_values(r.trajectory)["acceleration"])


# ====================================================================== 07 · controller files
@pytest.fixture(scope="module")
def files_07(tmp_path_factory):
    out = tmp_path_factory.mktemp("lesson07")
    traj = sl.scale_to_limits(sl.virtual_point_spline(PATH.t, Q), ROBOT)
    return (traj, sl.write_reference_file(out / "pick.ref", traj),
            sl.write_coefficient_file(out / "pick.coef", traj), out)


def test_07_the_trajectory_to_send_is_already_within_the_limits(files_07):
    traj, *_ = files_07
    assert traj.duration == 3.0 and sl.check_limits(traj, ROBOT) == []
    assert np.allclose(traj(PATH.t), Q, atol=1e-12)


def test_07_inside_the_reference_file(files_07):
    import zlib
    traj, ref_file, _, _ = files_07
    raw_lines = ref_file.read_bytes().splitlines(keepends=True)
    n_header = sum(line.startswith(b"#") for line in raw_lines)
    header = dict(line[2:].decode().rstrip("\n").split(": ", 1) for line in raw_lines[:n_header])
    data = np.loadtxt(ref_file)
    assert data.shape == (3001, 8) == (int(header["rows"]), len(header["columns"].split()))
    assert {len(line) for line in raw_lines[n_header:]} == {8 * 20}       # 8 × 19 characters + a blank
    assert f"{zlib.crc32(b''.join(raw_lines[:n_header - 1])):08x}" == header["header_crc32"]
    assert np.abs(data[0, 4:]).max() < 1e-12                              # the start at rest


def test_07_inside_the_coefficient_file(files_07):
    traj, _, coef_file, _ = files_07
    rows = np.loadtxt(coef_file)
    assert rows.shape == (7, 17)
    assert np.allclose(rows[:, 16], [0.3, 0.3, 0.6, 0.6, 0.6, 0.3, 0.3])
    assert np.isclose(rows[:, 16].sum(), 3.0)
    assert np.allclose(rows[0, :16].reshape(4, 4)[:, 3], Q[0])          # a0: the first point


def test_07_sizes_grow_by_1000_lines_a_second_and_the_coefficients_stay(files_07):
    from scara_lab.course.helpers import layout_sizes
    traj, _, _, out = files_07
    sizes = layout_sizes(traj, [3.0, 6.0, 15.0, 30.0, 60.0], out)
    for s in sizes:
        assert s.reference_rows == 1000 * s.duration + 1
    assert max(s.coefficient_bytes for s in sizes) - min(s.coefficient_bytes for s in sizes) < 16
    assert sizes[-1].reference_bytes > 2000 * sizes[-1].coefficient_bytes
    # The summary's numbers: 480 kB and 9.6 MB against 3.7 kB.
    assert sizes[0].reference_bytes == pytest.approx(480e3, rel=0.01)
    assert sizes[-1].reference_bytes == pytest.approx(9.6e6, rel=0.01)
    assert sizes[0].coefficient_bytes == pytest.approx(3.7e3, rel=0.05)


def test_07_reading_is_verifying(files_07, tmp_path):
    traj, ref_file, coef_file, _ = files_07
    ref = sl.read_reference_file(ref_file, ROBOT)
    back = sl.read_coefficient_file(coef_file, ROBOT)
    t = np.linspace(0.0, 3.0, 3001)
    assert ref.rows == 3001 and ref.dt == 1e-3 and ref.method == "virtual"
    assert np.array_equal(back(t), traj(t)) and np.allclose(back.virtual_times, traj.virtual_times)
    too_fast = sl.write_coefficient_file(tmp_path / "too_fast.coef", sl.time_scaled(traj, 0.5))
    assert sl.read_coefficient_file(too_fast).duration == 1.5            # without a robot: valid


def test_07_the_command_line(files_07, tmp_path):
    import subprocess
    import sys
    traj, *_ = files_07
    csv = tmp_path / "pick.csv"
    np.savetxt(csv, np.column_stack([PATH.t, PATH.poses]), fmt="%.12g", delimiter=",",
               header="t,x,y,z,phi", comments="")

    def cli(*args):
        return subprocess.run([sys.executable, "-m", "scara_lab", *map(str, args)],
                              capture_output=True, text=True, timeout=60)

    planned = cli("plan", csv, "--method", "virtual", "--out", tmp_path / "cli")
    assert planned.returncode == 0 and len(list((tmp_path / "cli").iterdir())) == 2
    bare = sl.write_reference_file(tmp_path / "bare.ref", traj, bare=True)
    from scara_lab.course.helpers import change_digit
    change_digit(bare, tmp_path / "bare_digit.ref", 1501, field=0, digit=4)
    unreachable = tmp_path / "unreachable.csv"
    unreachable.write_text("t,x,y,z,phi\n0,0.45,-0.2,0.02,0\n1,0.9,0.0,0.1,0\n")
    bad, far = cli("verify", tmp_path / "bare_digit.ref"), cli("plan", unreachable, "--out",
                                                              tmp_path / "nowhere")
    for failed in (bad, far):
        assert failed.returncode != 0 and "Traceback" not in failed.stderr
        assert len(failed.stderr.strip().splitlines()) == 1
    assert "line 1501" in bad.stderr
    assert not (tmp_path / "nowhere").exists() or not any((tmp_path / "nowhere").iterdir())


# ====================================================================== 08 · the robot's side
@pytest.fixture(scope="module")
def workstation_08(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lesson08")
    splines = {"virtual": sl.virtual_point_spline(PATH.t, Q), "natural": sl.natural_spline(PATH.t, Q)}
    for name, traj in splines.items():
        sl.write_reference_file(folder / f"pick_{name}.ref", traj)
        sl.write_coefficient_file(folder / f"pick_{name}.coef", traj)
    return folder, splines


def test_08_both_splines_are_within_the_limits(workstation_08):
    _, splines = workstation_08
    assert all(sl.check_limits(traj, ROBOT) == [] for traj in splines.values())


def test_08_transfer_errors_name_the_file_and_the_cause(workstation_08, tmp_path):
    folder, _ = workstation_08
    with sl.serve(folder, host="127.0.0.1", port=0) as server:
        with pytest.raises(sl.TransferError) as missing:
            sl.fetch("127.0.0.1", server.port, "no_such_file.ref", tmp_path)
        port = server.port
    assert missing.value.filename == "no_such_file.ref" and "not found" in missing.value.cause
    with pytest.raises(sl.TransferError) as stopped:
        sl.fetch("127.0.0.1", port, "pick_virtual.ref", tmp_path / "late.ref", timeout=0.2, retries=1)
    assert "timeout" in stopped.value.cause and not (tmp_path / "late.ref").exists()
    assert list(tmp_path.iterdir()) == []


def test_08_the_controllers_tasks_send_the_whole_trajectory(workstation_08):
    from scara_lab.robot_side.controller import CONTROL_PERIOD
    folder, _ = workstation_08
    with sl.serve(folder, host="127.0.0.1") as server:
        run = sl.execute(server.url("pick_virtual.coef"), ROBOT)
    kinds = [e.kind for e in run.events]
    assert kinds[0] == "a-fetch" and "f-end" in kinds and run.fault is None
    k0 = int(round(run.trajectory_start / CONTROL_PERIOD))
    assert np.count_nonzero(~np.isnan(run.q_ref[k0:, 0])) == 3001         # 3 s at 1 ms, both ends
    assert np.allclose(run.q_ref[k0 + 3000], Q[-1], atol=1e-12)          # the last point


def test_08_natural_against_virtual_the_jump_and_the_start_error(workstation_08):
    from scara_lab.robot_side.controller import CONTROL_PERIOD
    folder, splines = workstation_08
    runs = {name: sl.execute(folder / f"pick_{name}.ref", ROBOT) for name in splines}
    jump, start_error = {}, {}
    for name, r in runs.items():
        k0 = int(round(r.trajectory_start / CONTROL_PERIOD))
        jump[name] = r.qd_ref[k0] - r.qd_ref[k0 - 1]
        start_error[name] = r.max_following_error(r.trajectory_start, r.trajectory_start + 0.05)
    assert np.abs(splines["natural"](PATH.t[0], 1)).max() > 0.5
    assert np.abs(jump["virtual"]).max() < 1e-3
    assert start_error["natural"][1] > 3 * start_error["virtual"][1]     # θ2: several times
    assert 3e-3 < start_error["natural"][1] < 5e-3                       # "about 4 mrad"
    assert all(r.completed for r in runs.values())


def test_08_a_seized_joint_the_supervisors_stop(workstation_08):
    folder, _ = workstation_08
    seized = sl.execute(folder / "pick_virtual.coef", ROBOT, faults=[sl.BlockedJoint(0, 1.0)])
    injected = seized.events_of("injected")[0]
    assert seized.fault.kind == "f-fault"
    assert 0 < seized.fault.time - injected.time < 0.2
    after_stop = seized.time > seized.stopped_at
    assert after_stop.any()
    sent = np.count_nonzero(~np.isnan(seized.q_ref[:, 0]))
    assert f"after {sent} references" in seized.events_of("f-uninstall")[0].message
    assert np.abs(seized.qd[-1]).max() < 1e-2                            # at rest at the end


def test_08_soft_gains_the_quill_sags_five_times_further(workstation_08):
    folder, _ = workstation_08
    soft_gains = sl.default_gains().scaled(0.2)
    soft = sl.execute(folder / "pick_virtual.coef", ROBOT, gains=soft_gains, stop="brake")
    dyn = sl.ScaraDynamics(robot=ROBOT)
    sag = {label: dyn.quill_mass * dyn.gravity / g.kp[2]
           for label, g in (("default", sl.default_gains(dyn)), ("soft", soft_gains))}
    assert np.isclose(sag["soft"], 5 * sag["default"])
    assert sag["default"] == pytest.approx(1.25e-3, abs=5e-6)         # "about 1.25 mm"
    assert soft.trajectory_start < soft.fault.time < soft.trajectory_start + 1.0
    assert np.isnan(soft.q_ref[soft.time > soft.stopped_at]).all()


# ====================================================================== 09 · beyond the two splines
def _hermite_09():
    velocities = np.full((PATH.t.size, 4), np.nan)
    velocities[2] = [-0.2, 0.35, 0.0, 0.7]
    velocities[3] = [-0.3, 0.25, 0.0, 0.6]
    points = sl.PathPoints(PATH.t, PATH.poses, velocities)
    q = sl.joint_path(points.t, points.poses, ROBOT)
    qd, _ = sl.robot.path.joint_conditions(points, q, ROBOT)
    return velocities, q, sl.plan_trajectory(points.t, q, "hermite", ROBOT, qd=qd)


def test_09_imposed_velocities_by_differences_of_fk_and_against_scipy():
    from scipy.interpolate import CubicHermiteSpline
    velocities, q, hermite = _hermite_09()
    for i in (2, 3):
        dt = 1e-6
        moved = (ROBOT.fk(hermite(PATH.t[i] + dt)) - ROBOT.fk(hermite(PATH.t[i] - dt))) / (2 * dt)
        assert np.allclose(moved, velocities[i], atol=1e-5)
    ref = CubicHermiteSpline(PATH.t, q, hermite(PATH.t, 1))
    tt = np.linspace(PATH.t[0], PATH.t[-1], 1001)
    assert np.allclose(hermite(tt), ref(tt), atol=1e-12)


def test_09_the_heuristic_rule_by_hand_interpolates_with_its_velocities():
    t_hand = np.array([0.0, 1.0, 3.0, 4.0, 6.0, 7.0])
    q_hand = np.array([0.0, 2.0, 6.0, 6.0, 2.0, 3.0])
    heuristic = sl.plan_trajectory(t_hand, q_hand, "heuristic")
    assert np.allclose(heuristic(t_hand, 1), sl.heuristic_velocities(t_hand, q_hand), atol=1e-12)
    assert np.allclose(heuristic(t_hand), q_hand, atol=1e-12)


def test_09_quintics_against_bpoly_rest_to_rest():
    from scipy.interpolate import BPoly
    from scara_lab.trajectories.quintic import quintic_hermite_coefficients
    assert np.allclose(quintic_hermite_coefficients(0.2, -0.5, 1.5, 1.1, 0.8, -2.0, 0.7)[3:],
                       [0.75, -0.5, 0.2])                               # c2 = q̈0/2, c1, c0
    quintic = sl.plan_trajectory(PATH.t, Q, "quintic", ROBOT)
    v_pts, a_pts = quintic(PATH.t, 1), quintic(PATH.t, 2)
    bp = BPoly.from_derivatives(PATH.t, np.stack([Q, v_pts, a_pts], axis=1))
    tt = np.linspace(PATH.t[0], PATH.t[-1], 1001)
    assert np.allclose(quintic(tt), bp(tt), atol=1e-12) and np.allclose(quintic(tt, 3), bp(tt, 3), atol=1e-8)
    assert np.allclose(v_pts[[0, -1]], 0.0) and np.allclose(a_pts[[0, -1]], 0.0)


def test_09_parabolic_blends_on_the_zigzag():
    from scara_lab.course.characteristics import continuity_class
    from scara_lab.trajectories.blends import parabolic_blend_timing
    t_zig = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    q_zig = np.array([0.0, 1.0, 0.2, 1.2, 1.2])
    blends = sl.parabolic_blends(t_zig, q_zig, qdd_max=4.0)
    timing = parabolic_blend_timing(t_zig, q_zig, qdd_max=4.0)
    assert np.isclose(timing.line_velocities[1], (0.2 - 1.0) / 1.0)       # through points 1 and 2
    assert np.isclose(timing.blend_durations[2], abs(1.0 - (-0.8)) / 4.0)
    assert np.allclose(blends(t_zig[[0, -1]]), q_zig[[0, -1]]) and np.allclose(blends(t_zig[[0, -1]], 1), 0.0)
    tz = np.linspace(0.0, 4.0, 2001)
    assert np.abs(blends(tz, 2)).max() <= 4.0 + 1e-12 and continuity_class(blends) == 1


def test_09_parabolic_blends_on_the_path_run_at_the_limits():
    blends_path = sl.plan_trajectory(PATH.t, Q, "parabolic_blends", ROBOT)
    assert np.allclose(sl.peak_values(blends_path)["acceleration"], ROBOT.acceleration_limits)
    assert np.allclose(blends_path(PATH.t[[0, -1]]), Q[[0, -1]])


def test_09_every_method_the_jumps_of_the_table():
    from scara_lab.course.characteristics import method_summaries
    summary = {r.name: r for r in method_summaries(PATH.t, Q, robot=ROBOT)}
    for name in ("natural", "virtual", "quintic"):
        assert summary[name].acceleration_jump.max() < 1e-9
    assert summary["heuristic"].acceleration_jump[0] > 0.5
    assert summary["parabolic_blends"].acceleration_jump[0] > 1.0
    assert summary["parabolic_blends"].distance_from_points > 1e-4


# ====================================================================== 10 · how fast
JERK_LIMITS_10 = np.array([150.0, 250.0, 60.0, 400.0])


@pytest.fixture(scope="module")
def answers_10():
    t_wish = PATH.t / 4
    wish = sl.virtual_point_spline(t_wish, Q)
    return {
        "t_wish": t_wish, "wish": wish,
        "uniform": sl.scale_to_limits(wish, ROBOT),
        "lengths": sl.fastest_timing(t_wish, Q, ROBOT, fix_virtual=True),
        "free": sl.fastest_timing(t_wish, Q, ROBOT),
        "smooth": sl.fastest_timing(t_wish, Q, ROBOT, jerk_limits=JERK_LIMITS_10),
    }


def test_10_optimal_lengths_keep_the_points_their_order_and_the_rest(answers_10):
    lengths = answers_10["lengths"]
    t_points = lengths.x[~np.isin(lengths.x, lengths.virtual_times)]
    assert np.allclose(lengths(t_points), Q, atol=1e-12) and np.all(np.diff(t_points) > 0)
    ends = lengths.x[[0, -1]]
    assert np.allclose(lengths(ends, 1), 0.0) and np.allclose(lengths(ends, 2), 0.0)


def test_10_free_virtual_points_are_faster_and_the_jerk_limits_hold(answers_10):
    free, smooth, lengths = answers_10["free"], answers_10["smooth"], answers_10["lengths"]
    assert free.duration <= lengths.duration
    assert sl.check_limits(smooth, ROBOT, jerk_limits=JERK_LIMITS_10) == []
    assert sl.peak_values(free)["jerk"].max() > 3 * JERK_LIMITS_10.max()


def test_10_side_by_side_every_spline_answer_is_within_the_limits(answers_10):
    from scara_lab.trajectories import fastest
    for name, tol in (("uniform", 1e-12), ("lengths", 0.0), ("free", 0.0), ("smooth", 0.0)):
        u = fastest.limit_usage(answers_10[name], ROBOT)
        assert max(u["velocity"].max(), u["acceleration"].max()) <= 1.0 + tol, name
        assert sl.check_limits(answers_10[name], ROBOT) == [], name
    # The table's percentages: −36 %, −41 %, −39 % against uniform scaling.
    uniform = answers_10["uniform"].duration
    for name, saved in (("lengths", 0.36), ("free", 0.41), ("smooth", 0.39)):
        assert 1 - answers_10[name].duration / uniform == pytest.approx(saved, abs=0.005), name


def test_10_toppra_the_exact_trajectory_is_its_own_output(answers_10):
    import logging
    import toppra as ta
    from scara_lab.trajectories import fastest
    logging.getLogger("toppra").setLevel(logging.ERROR)
    geometric = fastest.GeometricPath(answers_10["wish"])
    limits = [ta.constraint.JointVelocityConstraint(np.c_[-ROBOT.velocity_limits, ROBOT.velocity_limits]),
              ta.constraint.JointAccelerationConstraint(
                  np.c_[-ROBOT.acceleration_limits, ROBOT.acceleration_limits])]
    instance = ta.algorithm.TOPPRA(limits, geometric, parametrizer="ParametrizeConstAccel")
    out = instance.compute_trajectory(0, 0)
    grid = instance.problem_data
    topp = fastest.retime_path(geometric, grid.gridpoints, grid.sd_vec)
    ts = np.linspace(0.0, out.duration, 2001)
    assert np.allclose(topp(ts), out(ts), atol=1e-9)
    assert np.allclose(topp(ts, 2), out(ts, 2), atol=1e-7)
    assert (np.abs(topp(0.0, 2)) / ROBOT.acceleration_limits).max() < 1e-9     # from rest, too


def test_10_every_retimable_method_is_exactly_within_the_limits(answers_10):
    from scara_lab.trajectories import fastest
    for name in fastest.retimable_methods():
        best = sl.fastest_timing(answers_10["t_wish"], Q, ROBOT, method=name)
        assert sl.check_limits(best, ROBOT) == [], name


def test_10_every_answer_starts_at_rest_with_zero_acceleration(answers_10):
    for name in ("uniform", "lengths", "free", "smooth"):
        traj = answers_10[name]
        assert np.abs(traj(traj.x[0], 2)).max() / ROBOT.acceleration_limits.max() < 1e-9, name
