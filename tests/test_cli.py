"""The command line: exit statuses and messages (``main([...])``, and one real process)."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from scara_lab import Scara, example_path, read_coefficient_file, read_reference_file
from scara_lab.__main__ import _build_parser, main


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return status, out, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def csv_file(tmp_path, rows, header="t,x,y,z,phi", name="points.csv"):
    path = tmp_path / name
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


GOOD_ROWS = [(0.0, 0.45, -0.2, 0.02, 0.0), (1.0, 0.35, 0.12, 0.16, 0.7),
             (2.0, 0.05, 0.42, 0.1, 1.4)]


# ---------------------------------------------------------------------------- plan
@pytest.mark.parametrize("method", ["virtual", "natural", "trapezoidal", "hermite", "heuristic",
                                    "quintic", "parabolic_blends"])
def test_plan_the_example_path(tmp_path, capsys, method):
    status, out, err = run(capsys, "plan", "--method", method, "--out", str(tmp_path / "out"))
    assert status == 0 and err == ""
    ref, coef = tmp_path / "out" / "reference.txt", tmp_path / "out" / "coefficients.txt"
    data = read_reference_file(ref)
    traj = read_coefficient_file(coef)
    assert traj.method == data.method == method
    assert f"{method} method" in out and "the built-in example path" in out
    assert f"duration {traj.duration:.3f} s, {traj.c.shape[1]} segments" in out
    assert f"{data.rows} rows" in out
    assert f"{ref.stat().st_size} bytes" in out and f"{coef.stat().st_size} bytes" in out
    assert "limits: within the robot's joint, velocity and acceleration limits" in out
    assert data.duration == pytest.approx(example_path().t[-1])


def test_plan_a_csv_with_end_velocities_bare_and_left_elbow(tmp_path, capsys):
    rows = [r + (0, 0, 0, 0) for r in GOOD_ROWS]
    rows[0] = GOOD_ROWS[0] + (0.05, 0.0, 0.0, 0.0)
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi")
    status, out, err = run(capsys, "plan", str(path), "--out", str(tmp_path / "o"), "--bare",
                           "--elbow", "left", "--dt", "0.002")
    assert status == 0, err
    assert "elbow left" in out and "at 0.002 s" in out
    ref = read_reference_file(tmp_path / "o" / "reference.txt", dt=0.002)
    assert ref.bare and ref.rows == 1001
    q0 = Scara().ik(np.array(GOOD_ROWS[0][1:]), elbow="left")
    np.testing.assert_allclose(ref.positions[0], q0, atol=1e-9)
    # The tool starts moving along x at 0.05 m/s.
    tool = (Scara().fk(ref.positions[1]) - Scara().fk(ref.positions[0])) / 0.002
    np.testing.assert_allclose(tool[:2], [0.05, 0.0], atol=2e-3)


def test_plan_reports_moves_lengthened_by_the_limits(tmp_path, capsys):
    rows = [(0.0, 0.45, -0.2, 0.02, 0.0), (0.05, 0.05, 0.42, 0.1, 1.4)]
    status, out, err = run(capsys, "plan", str(csv_file(tmp_path, rows)), "--method",
                           "trapezoidal", "--out", str(tmp_path / "o"))
    assert status == 0, err
    assert "lengthen" in out and "late" in out


def test_plan_beyond_the_limits_writes_and_warns(tmp_path, capsys):
    rows = [(0.0, 0.45, -0.2, 0.02, 0.0), (0.2, 0.05, 0.42, 0.1, 1.4)]
    path = csv_file(tmp_path, rows)
    status, out, err = run(capsys, "plan", str(path), "--out", str(tmp_path / "o"))
    assert status == 3
    assert "violation" in out
    assert "warning" in one_line(err) and "--scale-to-limits" in err
    assert (tmp_path / "o" / "reference.txt").exists()
    status, out, err = run(capsys, "verify", str(tmp_path / "o" / "reference.txt"),
                           "--robot-limits")
    assert status == 1 and "limits" in one_line(err)
    status, out, err = run(capsys, "plan", str(path), "--out", str(tmp_path / "o2"),
                           "--scale-to-limits")
    assert status == 0 and "within the robot's" in out


@pytest.mark.parametrize("rows,header,match", [
    ([(0.0, 0.45, -0.2, 0.02, 0.0), (1.0, 0.9, 0.0, 0.1, 0.0)], "t,x,y,z,phi",
     r"points.csv, line 3: point 1 .*outside the reachable annulus: r = 0.9 m, "
     r"valid 0.1676 m ≤ r ≤ 0.6 m$"),
    ([(0.0, 0.45, -0.2, 0.02, 0.0), (1.0, 0.1, 0.0, 0.1, 0.0)], "t,x,y,z,phi",
     r"line 3: point 1 .*r = 0.1 m, valid 0.1676 m ≤ r ≤ 0.6 m \(the elbow's limit"),
    ([(0.0, 0.45, -0.2, 0.02, 0.0), (1.0, 0.4, 0.0, 0.5, 0.0)], "t,x,y,z,phi",
     r"line 3: .*stroke"),
    ([(0.0, 0.45, -0.2, 0.02), (1.0, 0.4, 0.0, 0.5)], "t,x,y,z", "missing column"),
    ([(0.0, 0.45, -0.2, 0.02, "x"), (1.0, 0.4, 0.0, 0.5, 0)], "t,x,y,z,phi",
     "line 2: phi = 'x' is not a number"),
    ([(1.0, 0.45, -0.2, 0.02, 0), (0.5, 0.4, 0.0, 0.1, 0)], "t,x,y,z,phi",
     "line 3: t = 0.5 s does not come after"),
])
def test_plan_bad_input_is_one_line_and_status_1(tmp_path, capsys, rows, header, match):
    status, out, err = run(capsys, "plan", str(csv_file(tmp_path, rows, header)), "--out",
                           str(tmp_path / "o"))
    assert status == 1
    line = one_line(err)
    assert line.startswith("python -m scara_lab plan: error: ")
    assert re.search(match, line), line
    assert not (tmp_path / "o" / "reference.txt").exists()


def test_plan_end_velocities_need_the_virtual_method(tmp_path, capsys):
    rows = [GOOD_ROWS[0] + (0.05, 0, 0, 0), GOOD_ROWS[1] + (0, 0, 0, 0)]
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi")
    status, out, err = run(capsys, "plan", str(path), "--method", "natural", "--out",
                           str(tmp_path / "o"))
    assert status == 1 and "--method virtual" in one_line(err)


# ---------------------------------------------------------------------------- per-point columns
# Tool velocities / accelerations on the CSV rows, checked independently of the Jacobian that
# converts them: by central differences of the forward kinematics along the planned trajectory.
FIVE_ROWS = [(0.0, 0.45, -0.2, 0.02, 0.0), (0.8, 0.42, -0.02, 0.12, 0.3),
             (1.6, 0.35, 0.12, 0.16, 0.7), (2.4, 0.2, 0.32, 0.14, 1.1),
             (3.2, 0.05, 0.42, 0.1, 1.4)]
EMPTY = ("",) * 4


def tool_rates(traj, t, h=1e-4):
    """Tool velocity and acceleration at time t, by differences of fk along the trajectory.

    Second-order one-sided differences inside the segment after t (before t at the end), so
    that an acceleration or jerk jump at a path point does not blur them.
    """
    fk = Scara().fk
    h = -h if t >= traj.x[-1] else h
    p = [fk(traj(t + k * h)) for k in range(4)]
    return ((-3 * p[0] + 4 * p[1] - p[2]) / (2 * h),
            (2 * p[0] - 5 * p[1] + 4 * p[2] - p[3]) / (h * h))


def test_plan_hermite_honours_a_velocity_on_every_row(tmp_path, capsys):
    v = {0: (0.05, 0.0, 0.0, 0.0), 2: (-0.1, 0.15, 0.02, 0.4), 4: (0.0, 0.0, 0.0, 0.0)}
    rows = [r + v.get(i, EMPTY) for i, r in enumerate(FIVE_ROWS)]
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi")
    status, out, err = run(capsys, "plan", str(path), "--method", "hermite", "--out",
                           str(tmp_path / "o"))
    assert status == 0, err
    traj = read_coefficient_file(tmp_path / "o" / "coefficients.txt")
    assert traj.method == "hermite"
    t = np.array([r[0] for r in FIVE_ROWS])
    for i, want in v.items():
        np.testing.assert_allclose(tool_rates(traj, t[i])[0], want, atol=1e-6)
    # The free points got the heuristic velocity (in joint space).
    q = read_reference_file(tmp_path / "o" / "reference.txt")
    from scara_lab import heuristic_velocities, joint_path
    qj = joint_path(t, np.array([r[1:] for r in FIVE_ROWS]))
    np.testing.assert_allclose(traj(t[[1, 3]], 1), heuristic_velocities(t, qj)[[1, 3]],
                               atol=1e-12)
    assert q.method == "hermite"


def test_plan_quintic_honours_velocities_and_accelerations(tmp_path, capsys):
    # Needs the degree-generic coefficient and reference files (another branch).
    v = {1: (0.0, 0.2, 0.05, 0.3), 3: (-0.15, 0.1, 0.0, 0.2)}
    a = {1: (0.3, -0.2, 0.0, 0.5), 2: (0.0, 0.0, -0.1, 0.0)}
    rows = [r + v.get(i, EMPTY) + a.get(i, EMPTY) for i, r in enumerate(FIVE_ROWS)]
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi,ax,ay,az,aphi")
    status, out, err = run(capsys, "plan", str(path), "--method", "quintic", "--out",
                           str(tmp_path / "o"))
    assert status == 0, err
    traj = read_coefficient_file(tmp_path / "o" / "coefficients.txt")
    assert traj.method == "quintic" and traj.degree == 5
    t = np.array([r[0] for r in FIVE_ROWS])
    for i, want in v.items():
        np.testing.assert_allclose(tool_rates(traj, t[i])[0], want, atol=1e-6)
    for i, want in a.items():
        np.testing.assert_allclose(tool_rates(traj, t[i])[1], want, atol=1e-4)


def test_plan_virtual_takes_end_accelerations_from_the_end_rows(tmp_path, capsys):
    rows = [r + EMPTY + EMPTY for r in FIVE_ROWS]
    rows[0] = FIVE_ROWS[0] + (0.05, 0.0, 0.0, 0.0) + (0.2, 0.1, 0.0, 0.0)
    rows[-1] = FIVE_ROWS[-1] + EMPTY + (0.0, -0.1, 0.0, 0.0)
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi,ax,ay,az,aphi")
    status, out, err = run(capsys, "plan", str(path), "--out", str(tmp_path / "o"))
    assert status == 0, err
    traj = read_coefficient_file(tmp_path / "o" / "coefficients.txt")
    v0, a0 = tool_rates(traj, 0.0)
    vf, af = tool_rates(traj, 3.2)
    np.testing.assert_allclose(v0, [0.05, 0, 0, 0], atol=1e-6)
    np.testing.assert_allclose(a0, [0.2, 0.1, 0, 0], atol=1e-4)
    np.testing.assert_allclose(vf, 0.0, atol=1e-6)          # an empty end row: rest, as before
    np.testing.assert_allclose(af, [0, -0.1, 0, 0], atol=1e-4)


@pytest.mark.parametrize("method, header, rows, match", [
    ("virtual", "v", {2: (0.1, 0, 0, 0)},
     r"points.csv, line 4: a velocity on an interior point, which the virtual method cannot "
     r"honour .*use --method hermite or quintic"),
    ("heuristic", "v", {1: (0.1, 0, 0, 0)},
     r"line 3: a velocity on an interior point, which the heuristic method"),
    ("natural", "v", {4: (0, 0.1, 0, 0)},
     r"line 6: the natural method takes no velocity conditions \(vx,vy,vz,vphi\); use "
     r"--method virtual, hermite, heuristic or quintic"),
    ("parabolic_blends", "v", {0: (0.1, 0, 0, 0)}, r"line 2: the parabolic_blends method takes no"),
    ("hermite", "a", {1: (0.1, 0, 0, 0)},
     r"line 3: the hermite method takes no acceleration conditions \(ax,ay,az,aphi\); use "
     r"--method virtual or quintic"),
    ("virtual", "a", {3: (0.1, 0, 0, 0)},
     r"line 5: an acceleration on an interior point, which the virtual method cannot honour .*"
     r"use --method quintic"),
])
def test_plan_refuses_a_column_the_method_cannot_honour(tmp_path, capsys, method, header, rows,
                                                        match):
    cols = "vx,vy,vz,vphi" if header == "v" else "ax,ay,az,aphi"
    data = [r + rows.get(i, EMPTY) for i, r in enumerate(FIVE_ROWS)]
    path = csv_file(tmp_path, data, "t,x,y,z,phi," + cols)
    status, out, err = run(capsys, "plan", str(path), "--method", method, "--out",
                           str(tmp_path / "o"))
    assert status == 1
    assert re.search(match, one_line(err)), err
    assert not (tmp_path / "o").exists()


def test_plan_zero_or_empty_columns_stay_harmless_for_every_method(tmp_path, capsys):
    # The layout before per-point columns: zeros on the rows a method does not use.
    data = [r + (0, 0, 0, 0) for r in FIVE_ROWS]
    path = csv_file(tmp_path, data, "t,x,y,z,phi,vx,vy,vz,vphi")
    for method in ("natural", "virtual", "heuristic", "parabolic_blends", "hermite"):
        status, out, err = run(capsys, "plan", str(path), "--method", method, "--out",
                               str(tmp_path / method))
        assert status == 0, (method, err)
    # ... and for hermite a zero is a condition: the arm stops at every point.
    traj = read_coefficient_file(tmp_path / "hermite" / "coefficients.txt")
    np.testing.assert_allclose(traj(np.array([r[0] for r in FIVE_ROWS]), 1), 0.0, atol=1e-12)


def test_plan_refuses_a_velocity_at_a_singular_point_with_its_line(tmp_path, capsys):
    rows = [(0.0, 0.6, 0.0, 0.1, 0.0) + (0.1, 0.0, 0.0, 0.0), (1.0, 0.4, 0.2, 0.1, 0.0) + EMPTY]
    path = csv_file(tmp_path, rows, "t,x,y,z,phi,vx,vy,vz,vphi")
    status, out, err = run(capsys, "plan", str(path), "--method", "hermite", "--out",
                           str(tmp_path / "o"))
    assert status == 1 and re.search(r"points.csv, line 2: .*singular", one_line(err)), err


def test_plan_missing_csv_and_unwritable_out(tmp_path, capsys):
    status, out, err = run(capsys, "plan", str(tmp_path / "nope.csv"), "--out", str(tmp_path))
    assert status == 1 and "nope.csv: No such file" in one_line(err)
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    status, out, err = run(capsys, "plan", "--out", str(blocker))
    assert status == 1 and "file" in one_line(err)


# ---------------------------------------------------------------------------- verify
def test_verify_good_files(tmp_path, capsys):
    assert run(capsys, "plan", "--out", str(tmp_path))[0] == 0
    for name, words in (("reference.txt", "good reference file (virtual): 3001 rows"),
                        ("coefficients.txt", "good coefficient file (virtual): 7 segments")):
        status, out, err = run(capsys, "verify", str(tmp_path / name), "--robot-limits")
        assert status == 0 and err == ""
        assert words in out and "within the default robot's limits" in out


def test_verify_bare_files_and_their_sample_period(tmp_path, capsys):
    assert run(capsys, "plan", "--out", str(tmp_path), "--bare", "--dt", "0.002")[0] == 0
    status, out, err = run(capsys, "verify", str(tmp_path / "reference.txt"))
    assert status == 1 and "integrated velocities" in one_line(err)
    status, out, err = run(capsys, "verify", str(tmp_path / "reference.txt"), "--dt", "0.002")
    assert status == 0 and "good bare reference file: 1501 rows at 0.002 s" in out
    status, out, err = run(capsys, "verify", str(tmp_path / "coefficients.txt"))
    assert status == 0 and "good bare coefficient file" in out


def test_verify_damaged_missing_and_odd_files(tmp_path, capsys):
    assert run(capsys, "plan", "--out", str(tmp_path))[0] == 0
    ref = tmp_path / "reference.txt"
    lines = ref.read_text().splitlines(keepends=True)
    lines[500] = lines[500][:6] + ("1" if lines[500][6] != "1" else "2") + lines[500][7:]
    ref.write_text("".join(lines))
    status, out, err = run(capsys, "verify", str(ref))
    assert status == 1 and out == ""
    line = one_line(err)
    assert "line 501" in line and "changed after writing" in line
    status, out, err = run(capsys, "verify", str(tmp_path / "missing.txt"))
    assert status == 1 and "missing.txt: no such file" in one_line(err)
    status, out, err = run(capsys, "verify", str(tmp_path))
    assert status == 1 and "folder" in one_line(err)
    (tmp_path / "empty.txt").write_text("")
    status, out, err = run(capsys, "verify", str(tmp_path / "empty.txt"))
    assert status == 1 and "empty" in one_line(err)
    (tmp_path / "junk.txt").write_text("hello world\n")
    status, out, err = run(capsys, "verify", str(tmp_path / "junk.txt"))
    assert status == 1 and "2 numbers on the first line" in one_line(err)
    status, out, err = run(capsys, "verify", str(tmp_path / "coefficients.txt"), "--dt", "0.001")
    assert status == 1 and "reference files only" in one_line(err)


# ---------------------------------------------------------------------------- usage
@pytest.mark.parametrize("argv", [
    ["plan"],                                       # --out is required
    ["plan", "--out", "x", "--method", "cubic"],
    ["plan", "--out", "x", "--dt", "-1"],
    ["plan", "--out", "x", "--dt", "abc"],
    ["verify"],
    ["frobnicate"],
    ["verify", "a", "b", "c"],                     # one file, a pair or a folder
])
def test_usage_errors_are_one_line_and_status_2(capsys, argv):
    status, out, err = run(capsys, *argv)
    assert status == 2
    assert "--help" in one_line(err)


def test_help_and_no_command(capsys):
    status, out, err = run(capsys, "--help")
    assert status == 0 and "plan" in out and "verify" in out and "exit status" in out
    status, out, err = run(capsys, "plan", "--help")
    assert status == 0 and "t,x,y,z,phi" in out
    status, out, err = run(capsys)
    assert status == 2 and "COMMAND" in err


def test_parser_is_built_by_one_function_with_a_command_per_subparser():
    parser = _build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert set(sub.choices) == {"plan", "verify"}
    assert all(callable(p.get_default("func")) for p in sub.choices.values())


def test_internal_errors_are_one_line_too(capsys, monkeypatch):
    import scara_lab.__main__ as cli

    def broken(args):
        raise ZeroDivisionError("boom")
    monkeypatch.setattr(cli, "_cmd_verify", broken)
    status, out, err = run(capsys, "verify", "x")
    assert status == 1 and "internal error (ZeroDivisionError: boom)" in one_line(err)


def test_a_real_process(tmp_path):
    done = subprocess.run([sys.executable, "-m", "scara_lab", "plan", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "reference file" in done.stdout and done.stderr == ""
    done = subprocess.run([sys.executable, "-m", "scara_lab", "verify",
                           str(tmp_path / "reference.txt")], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "good reference file" in done.stdout
    done = subprocess.run([sys.executable, "-m", "scara_lab", "verify",
                           str(tmp_path / "absent.txt")], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 1 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


# ---------------------------------------------------------------------------- plan --fastest
def test_plan_fastest_writes_the_minimum_time_trajectory(tmp_path, capsys):
    import scara_lab as sl
    status, out, err = run(capsys, "plan", "--fastest", "--out", str(tmp_path / "o"))
    assert status == 0 and err == ""
    traj = read_coefficient_file(tmp_path / "o" / "coefficients.txt")
    path = example_path()
    q = sl.joint_path(path.t, path.poses)
    expected = sl.fastest_timing(path.t, q)
    np.testing.assert_array_equal(traj.c, expected.c)
    uniform = expected.parameters["fastest"]["uniform_duration"]
    assert f"fastest timing: {traj.duration:.3f} s against {uniform:.3f} s" in out
    assert "limits reached: " in out and "on segment" in out
    assert "virtual points at 0.050 of the first" in out
    assert sl.check_limits(traj) == []
    assert "limits: within the robot's joint, velocity and acceleration limits" in out


def test_plan_fastest_with_jerk_limits_and_a_csv(tmp_path, capsys):
    import scara_lab as sl
    path = csv_file(tmp_path, GOOD_ROWS)
    status, out, err = run(capsys, "plan", str(path), "--fastest", "--method", "natural",
                           "--jerk-limits", "80,120,40,300", "--out", str(tmp_path / "o"))
    assert status == 0, err
    traj = read_coefficient_file(tmp_path / "o" / "coefficients.txt")
    assert traj.method == "natural" and traj.c.shape[1] == 2
    assert sl.check_limits(traj, jerk_limits=[80, 120, 40, 300]) == []
    assert "and the jerk limits" in out
    assert traj.parameters["fastest"]["jerk_limits"] == [80.0, 120.0, 40.0, 300.0]


@pytest.mark.parametrize("argv, status, match", [
    (["--fastest", "--method", "trapezoidal"], 1,
     "minimum-time timing does not apply to the 'trapezoidal' method"),
    (["--jerk-limits", "100"], 2, "--jerk-limits applies with --fastest only"),
    (["--fastest", "--scale-to-limits"], 2, "not allowed with argument --fastest"),
    (["--fastest", "--jerk-limits", "1,2"], 2, "must be one positive number or four"),
    (["--fastest", "--jerk-limits", "-3"], 2, "must be one positive number or four"),
    (["--fastest", "--jerk-limits", "x"], 2, "is not one number or four"),
])
def test_plan_fastest_refusals(tmp_path, capsys, argv, status, match):
    got, out, err = run(capsys, "plan", *argv, "--out", str(tmp_path / "o"))
    assert got == status
    assert match in one_line(err)
    assert not (tmp_path / "o").exists()
