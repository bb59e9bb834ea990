"""The coefficient file: bit-for-bit round trips, the paper's 17 columns, any degree up to 5,
and changed digits caught by the joins."""

from __future__ import annotations

import numpy as np
import pytest
from file_cases import (KINDS, PATH, Q, REL, ROBOT, TRAJECTORIES, as_cubic, crc32_by_hand,
                        data_block, exact, random_trajectory, tick_times, trajectory_args)
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PPoly

from scara_lab import (ControllerFileError, Scara, Trajectory, natural_spline, read_coefficient_file,
                       read_reference_file, time_scaled, trapezoidal, virtual_point_spline,
                       write_coefficient_file, write_reference_file)


@pytest.mark.parametrize("bare", [False, True])
@pytest.mark.parametrize("kind", KINDS)
def test_coefficient_round_trip_is_bit_for_bit(tmp_path, kind, bare):
    traj = TRAJECTORIES[kind]
    path = write_coefficient_file(tmp_path / "coefficients.txt", traj, bare=bare)
    back = read_coefficient_file(path)
    assert isinstance(back, PPoly) and isinstance(back, Trajectory)
    np.testing.assert_array_equal(back.c, as_cubic(traj.c))
    np.testing.assert_allclose(back.x, traj.x, rtol=0, atol=16 * np.finfo(float).eps * 4)
    t = np.linspace(traj.x[0], traj.x[-1], 1001)
    np.testing.assert_allclose(exact(back, t), exact(traj, t), rtol=1e-15, atol=1e-15)
    assert back.method == ("piecewise-cubic" if bare else traj.method)
    if not bare:
        assert back.parameters == traj.parameters

def test_coefficient_file_restores_the_virtual_points(tmp_path):
    traj = TRAJECTORIES["virtual"]
    back = read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", traj))
    np.testing.assert_array_equal(back.virtual_times, traj.virtual_times)
    np.testing.assert_allclose(back.virtual_positions, traj.virtual_positions, atol=1e-15)

def test_coefficient_layout_is_the_papers(tmp_path):
    """17 columns: a3 a2 a1 a0 of joints 1-4 in local time, then the duration."""
    traj = TRAJECTORIES["virtual"]
    rows = np.loadtxt(write_coefficient_file(tmp_path / "c.txt", traj))
    assert rows.shape == (traj.c.shape[1], 17)
    for k in range(rows.shape[0]):
        tau = rows[k, 16]
        assert tau == pytest.approx(traj.x[k + 1] - traj.x[k], abs=1e-15)
        for j in range(4):
            a3, a2, a1, a0 = rows[k, 4 * j:4 * j + 4]
            mid = traj.x[k] + 0.4 * tau
            s = mid - traj.x[k]
            assert a3 * s**3 + a2 * s**2 + a1 * s + a0 == pytest.approx(
                exact(traj, mid)[j], abs=1e-12)

@given(trajectory_args, st.integers(0, 10**9), st.integers(0, 16), st.integers(0, 12),
       st.integers(1, 9))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_a_changed_coefficient_digit_is_caught_by_the_joins(tmp_path, args, pick, col, digit, add):
    """Any change that moves a segment's end or start by more than 1e-9 (the docs' bound).

    Every segment but the last, whose end no other segment checks in a bare file.
    """
    traj = random_trajectory(*args)
    path = write_coefficient_file(tmp_path / "c.txt", traj, bare=True)
    lines = path.read_text().splitlines(keepends=True)
    assume(len(lines) >= 2)
    row = pick % (len(lines) - 1)                  # not the last segment
    field = lines[row][col * 24:col * 24 + 23]
    at = 1 if digit == 0 else 2 + digit
    new = field[:at] + str((int(field[at]) + add) % 10) + field[at + 1:]
    before = np.array(lines[row].split(), dtype=float)
    lines[row] = lines[row][:col * 24] + new + lines[row][col * 24 + 23:]
    after = np.array(lines[row].split(), dtype=float)

    def ends(r):                                   # end position and velocity, start values
        d = r[16]
        cubic = [np.poly1d(r[4 * j:4 * j + 4]) for j in range(4)]
        return np.array([[p(d), p.deriv()(d), p(0.0), p.deriv()(0.0)] for p in cubic])
    assume(np.max(np.abs(ends(after) - ends(before))) > 1e-9)
    path.write_text("".join(lines))
    with pytest.raises(ControllerFileError) as info:
        read_coefficient_file(path)
    assert info.value.reason in ("join", "duration")
    assert info.value.line == row + 1             # the damaged line (1-based), not a neighbour


# ---------------------------------------------------------------------------- any degree up to 5
from pathlib import Path  # noqa: E402

from file_cases import data_block, header_entries, polynomial_trajectory, rewrite_header  # noqa: E402

from scara_lab import controller_files  # noqa: E402
from scara_lab.trajectories.timing import check_limits  # noqa: E402

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("degree", [3, 4, 5])
@pytest.mark.parametrize("bare", [False, True])
def test_any_degree_up_to_five_round_trips_bit_for_bit(tmp_path, degree, bare):
    traj = polynomial_trajectory(degree, n=6, seed=degree)
    path = write_coefficient_file(tmp_path / "c.txt", traj, bare=bare)
    rows = np.loadtxt(path)
    assert rows.shape == (5, 4 * (degree + 1) + 1)          # the columns grow with the degree
    for k in range(5):
        assert rows[k, -1] == traj.x[k + 1] - traj.x[k]
        for j in range(4):                                  # joint j, highest power first
            np.testing.assert_array_equal(rows[k, j * (degree + 1):(j + 1) * (degree + 1)],
                                          traj.c[:, k, j])
    back = read_coefficient_file(path)
    assert isinstance(back, Trajectory) and back.c.shape == traj.c.shape
    np.testing.assert_array_equal(back.c, traj.c)
    t = np.linspace(traj.x[0], traj.x[-1], 777)
    np.testing.assert_allclose(exact(back, t), exact(traj, t), rtol=1e-14, atol=1e-14)
    assert controller_files.detect_layout(path) == "coefficient"
    if bare:
        assert back.method == {3: "piecewise-cubic", 4: "piecewise-quartic",
                               5: "piecewise-quintic"}[degree]
    else:
        entries = header_entries(path)
        assert entries["degree"] == str(degree) and back.method == f"degree-{degree}"
        powers = range(degree, -1, -1)
        assert entries["columns"].split()[:degree + 1] == [f"a{p}_theta1" for p in powers]
        assert entries["units"].split()[:degree + 1] == (
            [f"rad/s^{p}" for p in range(degree, 1, -1)] + ["rad/s", "rad"])


@pytest.mark.parametrize("degree", [4, 5])
def test_reference_file_of_any_degree(tmp_path, degree):
    """Sampled within the documented precision; a changed digit of a bare file is caught."""
    traj = polynomial_trajectory(degree, n=4, seed=10 + degree, spacing=(0.3, 0.5))
    for bare in (False, True):
        ref = read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=bare))
        t = tick_times(traj)
        for got, want in ((ref.positions, exact(traj, t)), (ref.velocities, exact(traj, t, 1))):
            assert np.all(np.abs(got - want) <= REL * np.abs(want) + 1e-14)
    raw = bytearray((tmp_path / "r.txt").read_bytes())
    far = 300 * 160 + 4                              # line 301, θ1's third significant digit
    raw[far] = ord("0") + (raw[far] - ord("0") + 5) % 10
    (tmp_path / "r.txt").write_bytes(bytes(raw))
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(tmp_path / "r.txt")
    assert info.value.reason == "integration" and info.value.line == 301


@pytest.mark.parametrize("degree", [4, 5])
def test_joins_of_any_degree_are_checked(tmp_path, degree):
    traj = polynomial_trajectory(degree, n=5, seed=20 + degree)
    broken = traj.c.copy()
    broken[degree, 2, 1] += 1e-6                         # segment 3 starts off by 1 µrad
    bad = Trajectory.from_coefficients(broken, traj.x, "broken")
    for writer in (write_coefficient_file, write_reference_file):
        # (segment 3's start is off, so both its joins break: segment 3 is named)
        with pytest.raises(ValueError, match="segment 3 joins neither neighbour: segment 2 ends "
                                             "at theta2"):
            writer(tmp_path / "f.txt", bad)
    broken = traj.c.copy()
    broken[degree - 1, 2, 3] += 1e-6                     # …or with another velocity
    with pytest.raises(ValueError, match="segment 3 joins neither neighbour: segment 2 ends "
                                         "with theta4 velocity"):
        write_coefficient_file(tmp_path / "f.txt", Trajectory.from_coefficients(broken, traj.x,
                                                                                "broken"))
    # A changed digit of a bare file: refused by the joins, naming the segment.
    path = write_coefficient_file(tmp_path / "c.txt", traj, bare=True)
    lines = path.read_text().splitlines(keepends=True)
    width = 24
    field = (degree + 1) + degree                        # a0 of θ2 on line 2 (segment 2)
    line = lines[1]
    at = field * width + 4
    lines[1] = line[:at] + str((int(line[at]) + 3) % 10) + line[at + 1:]
    path.write_text("".join(lines))
    with pytest.raises(ControllerFileError) as info:
        read_coefficient_file(path)
    assert info.value.reason == "join" and info.value.line == 2


def test_lower_degrees_are_written_as_cubics(tmp_path):
    """A straight line or a parabola keeps the paper's 17 columns, leading zeros."""
    line = PPoly(np.array([[[0.5, -1.0, 0.1, 2.0]], [[0.2, 1.0, 0.05, 0.0]]]), [0.0, 2.0])
    parabola = PPoly(np.array([[[0.1, 0.2, -0.05, 0.3]], [[0.5, -1.0, 0.1, 2.0]],
                               [[0.2, 1.0, 0.05, 0.0]]]), [0.0, 1.5])
    for pp in (line, parabola):
        path = write_coefficient_file(tmp_path / "c.txt", pp)
        assert np.loadtxt(path, ndmin=2).shape == (1, 17)
        assert header_entries(path)["degree"] == "3"
        back = read_coefficient_file(path)
        assert back.c.shape == (4, 1, 4) and not back.c[:4 - pp.c.shape[0]].any()
        np.testing.assert_array_equal(back.c[4 - pp.c.shape[0]:], pp.c)
        assert back.method == "piecewise-cubic"
        ref = read_reference_file(write_reference_file(tmp_path / "r.txt", pp))
        np.testing.assert_allclose(ref.positions[-1], pp(pp.x[-1]), rtol=REL)


def test_degree_six_and_beyond_is_refused(tmp_path):
    c = np.zeros((7, 1, 4))
    c[-1] = 1.0
    with pytest.raises(ValueError, match="degree at most 5"):
        write_coefficient_file(tmp_path / "c.txt", PPoly(c, [0.0, 1.0]))
    assert not (tmp_path / "c.txt").exists()


def test_todays_cubic_files_read_exactly_as_before():
    """Files written before the degree key (0.1.0): same coefficients, bit for bit."""
    want = TRAJECTORIES["virtual"]
    back = read_coefficient_file(DATA / "coefficients-0.1.0.txt")
    assert "degree" not in header_entries(DATA / "coefficients-0.1.0.txt")
    np.testing.assert_array_equal(back.c, want.c)
    np.testing.assert_allclose(back.x, want.x, rtol=0, atol=1e-15)
    assert back.method == "virtual" and back.parameters == want.parameters
    bare = read_coefficient_file(DATA / "coefficients-bare-0.1.0.txt")
    np.testing.assert_array_equal(bare.c, as_cubic(TRAJECTORIES["trapezoidal"].c))
    assert bare.method == "piecewise-cubic"
    # Today's writer writes the same data lines, and its header only adds the degree.
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        new = write_coefficient_file(Path(folder) / "c.txt", want)
        assert data_block(new) == data_block(DATA / "coefficients-0.1.0.txt")
        old, now = header_entries(DATA / "coefficients-0.1.0.txt"), header_entries(new)
        assert {k: v for k, v in now.items() if k not in ("degree", "header_crc32")} == \
            {k: v for k, v in old.items() if k != "header_crc32"}


def test_a_cubic_file_without_its_degree_key_is_a_cubic_and_others_need_it(tmp_path):
    cubic = write_coefficient_file(tmp_path / "c.txt", TRAJECTORIES["natural"])
    cubic.write_bytes(rewrite_header(cubic.read_bytes(), {"degree": None}))
    np.testing.assert_array_equal(read_coefficient_file(cubic).c, TRAJECTORIES["natural"].c)
    quintic = write_coefficient_file(tmp_path / "q.txt", polynomial_trajectory(5))
    quintic.write_bytes(rewrite_header(quintic.read_bytes(), {"degree": None}))
    with pytest.raises(ControllerFileError, match="columns") as info:
        read_coefficient_file(quintic)                 # its 25 columns are not a cubic's 17
    assert info.value.reason == "header"
    for degree in ("2", "6", "03", "4.0", " 5"):
        q = write_coefficient_file(tmp_path / "q.txt", polynomial_trajectory(5))
        q.write_bytes(rewrite_header(q.read_bytes(), {"degree": degree}))
        with pytest.raises(ControllerFileError, match="degree") as info:
            read_coefficient_file(q)
        assert info.value.reason == "header"


def test_limits_of_a_quintic_file(tmp_path):
    """The minimum-jerk move q0 + D (10 s³ - 15 s⁴ + 6 s⁵), s = t/T, peaks at 15 D / (8 T)."""
    T = 1.0
    for ratio, refused in ((1.2, True), (0.8, False)):
        D = ratio * ROBOT.velocity_limits[1] * 8 * T / 15
        c = np.zeros((6, 1, 4))
        c[:, 0, 1] = D * np.array([6 / T**5, -15 / T**4, 10 / T**3, 0.0, 0.0, 0.0])
        c[5, 0] = [0.0, -D / 2, 0.1, 0.0]
        path = write_coefficient_file(tmp_path / "c.txt", Trajectory.from_coefficients(
            c, np.array([0.0, T]), "minimum-jerk"))
        if refused:
            with pytest.raises(ControllerFileError, match="theta2 velocity") as info:
                read_coefficient_file(path, robot=ROBOT)
            assert info.value.reason == "limits"
        else:
            read_coefficient_file(path, robot=ROBOT)


@pytest.mark.parametrize("line, field, named", [
    (4, 3, 4), (4, 2, 4),          # a0, a1 of θ1: both joins of segment 4 break
    (4, 0, 4), (3, 1, 3),          # a3, a2: only the join to the next segment breaks
    (1, 3, 1),                     # the first segment: no join before it
    (7, 3, 6), (6, 0, 6),          # into the last segment: ambiguous, both named
])
def test_a_damaged_coefficient_names_its_line(tmp_path, line, field, named):
    # Regression (issue 16): notebook 07 damaged a0 of θ1 on line 4 and the refusal named
    # line 3, the segment before the first join that failed.
    from scara_lab.course.helpers import change_digit
    from scara_lab import example_path, joint_path, scale_to_limits, virtual_point_spline

    robot = Scara()
    path = example_path()
    traj = scale_to_limits(virtual_point_spline(path.t, joint_path(path.t, path.poses, robot)),
                           robot)
    good = write_coefficient_file(tmp_path / "bare.coef", traj, bare=True)
    damage = change_digit(good, tmp_path / "damaged.coef", line, field=field, digit=4)
    assert damage.line == line and damage.before != damage.after
    with pytest.raises(ControllerFileError) as info:
        read_coefficient_file(tmp_path / "damaged.coef")
    assert info.value.reason == "join" and info.value.line == named
    if line == 7:
        assert "segment 6 or 7 is damaged" in info.value.detail
    elif field in (2, 3) and line > 1:
        assert f"segment {line} joins neither neighbour" in info.value.detail
