"""The reference file: round trips within the documented precision, its header, bare files,
limits, and changed digits caught by the integration of the velocities."""

from __future__ import annotations

import zlib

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
from scara_lab.controller_files.layout import REFERENCE


@pytest.mark.parametrize("bare", [False, True])
@pytest.mark.parametrize("kind", KINDS)
def test_reference_round_trip_within_the_documented_precision(tmp_path, kind, bare):
    traj = TRAJECTORIES[kind]
    path = write_reference_file(tmp_path / "reference.txt", traj, bare=bare)
    ref = read_reference_file(path)
    t = tick_times(traj)
    assert ref.rows == t.size and ref.positions.shape == ref.velocities.shape == (t.size, 4)
    assert ref.dt == 1e-3 and ref.bare is bare
    for got, want in ((ref.positions, exact(traj, t)), (ref.velocities, exact(traj, t, 1))):
        assert np.all(np.abs(got - want) <= REL * np.abs(want) + 1e-14)
    # The final instant is the last row, even when it is not a whole tick.
    np.testing.assert_allclose(ref.positions[-1], exact(traj, traj.x[-1]), rtol=REL, atol=1e-14)
    assert ref.duration == pytest.approx(traj.duration, abs=1e-9)
    np.testing.assert_allclose(ref.times, t, atol=1e-9)
    if not bare:
        assert ref.method == traj.method and ref.t0 == traj.x[0]
        assert ref.robot == ROBOT.parameters()

def test_reference_text_is_exactly_numpy_savetxt_of_the_samples(tmp_path):
    traj = TRAJECTORIES["natural"]
    t = tick_times(traj)
    samples = np.hstack([exact(traj, t), exact(traj, t, 1)])
    samples = np.where(np.abs(samples) < 1e-99, 0.0, samples) + 0.0
    np.savetxt(tmp_path / "numpy.txt", samples, fmt="% .12e")
    ours = data_block(write_reference_file(tmp_path / "ours.txt", traj, bare=True))
    theirs = (tmp_path / "numpy.txt").read_bytes()
    # Same format; the samples may differ in the last float bit (scipy vs our Horner),
    # so compare the numbers, and the exact text where the values agree exactly.
    a, b = ours.splitlines(), theirs.splitlines()
    assert len(a) == len(b)
    mine = REFERENCE.parse_block(ours)[0]
    same = np.all(mine == np.loadtxt(tmp_path / "numpy.txt"), axis=1)
    assert same.mean() > 0.9
    assert all(x == y for x, y, s in zip(a, b, same) if s)

def test_header_describes_the_file_and_its_crcs(tmp_path):
    traj = TRAJECTORIES["virtual"]
    path = write_reference_file(tmp_path / "r.txt", traj)
    text = path.read_text()
    head = [line for line in text.splitlines() if line.startswith("#")]
    entries = dict(line[2:].split(": ", 1) for line in head)
    assert entries["format"] == "scara-reference/1"
    assert entries["columns"].split() == ["theta1", "theta2", "d3", "theta4", "theta1_dot",
                                          "theta2_dot", "d3_dot", "theta4_dot"]
    assert entries["units"].split() == ["rad", "rad", "m", "rad", "rad/s", "rad/s", "m/s", "rad/s"]
    assert float(entries["dt"]) == 1e-3 and int(entries["rows"]) == 3001
    assert entries["method"] == "virtual" and '"t_virtual": [0.3, 2.7]' in entries["parameters"]
    assert '"l1": 0.325' in entries["robot"]
    data = data_block(path)
    assert int(entries["data_crc32"], 16) == crc32_by_hand(data) == zlib.crc32(data)
    header_bytes = text.encode()[:text.encode().index(b"# header_crc32")]
    assert int(entries["header_crc32"], 16) == zlib.crc32(header_bytes)
    assert head[-1].startswith("# header_crc32: ")
    assert crc32_by_hand(b"123456789") == 0xCBF43926      # the standard check value

def test_crlf_line_endings_from_a_text_mode_transfer_are_accepted(tmp_path):
    for writer, reader in ((write_reference_file, read_reference_file),
                           (write_coefficient_file, read_coefficient_file)):
        path = writer(tmp_path / "lf.txt", TRAJECTORIES["virtual"])
        crlf = tmp_path / "crlf.txt"
        crlf.write_bytes(path.read_bytes().replace(b"\n", b"\r\n"))
        reader(crlf)

def test_sample_period_of_a_bare_file(tmp_path):
    traj = TRAJECTORIES["virtual"]
    path = write_reference_file(tmp_path / "r.txt", traj, dt=2e-3, bare=True)
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(path)                  # assumed 1 ms
    assert info.value.reason == "integration"
    ref = read_reference_file(path, dt=2e-3)
    assert ref.dt == 2e-3 and ref.rows == 1501
    with_header = write_reference_file(tmp_path / "h.txt", traj, dt=2e-3)
    assert read_reference_file(with_header).dt == 2e-3
    with pytest.raises(ControllerFileError, match="sample period"):
        read_reference_file(with_header, dt=1e-3)

def test_bare_file_with_a_short_last_step_recovers_the_duration(tmp_path):
    traj = TRAJECTORIES["point-to-point"]
    frac = traj.duration / 1e-3 - np.floor(traj.duration / 1e-3)
    assert 0.1 < frac < 0.9                        # really a short last step
    ref = read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=True))
    assert ref.duration == pytest.approx(traj.duration, abs=1e-9)

def test_readers_check_the_robots_limits_when_given_one(tmp_path):
    q = Q.copy()
    q[3, 1] = 2.7                                   # theta2 beyond its 2.6 rad limit
    beyond = virtual_point_spline(PATH.t, q)
    fast = time_scaled(TRAJECTORIES["virtual"], 0.25)
    for traj, what in ((beyond, "theta2"), (fast, "velocity|acceleration")):
        for writer, reader in ((write_reference_file, read_reference_file),
                               (write_coefficient_file, read_coefficient_file)):
            path = writer(tmp_path / "f.txt", traj)
            reader(path)                              # no robot: no limits
            with pytest.raises(ControllerFileError, match=what) as info:
                reader(path, robot=ROBOT)
            assert info.value.reason == "limits" and info.value.line is not None
    for kind in KINDS:
        read_reference_file(write_reference_file(tmp_path / "ok.txt", TRAJECTORIES[kind]),
                            robot=ROBOT)
        read_coefficient_file(write_coefficient_file(tmp_path / "ok.txt", TRAJECTORIES[kind]),
                              robot=ROBOT)

def test_reference_acceleration_limit_from_the_velocities(tmp_path):
    slow = Scara(acceleration_limits=[1.0, 1.0, 1.0, 1.0])
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"])
    with pytest.raises(ControllerFileError, match="acceleration"):
        read_reference_file(path, robot=slow)

def test_bare_files_need_the_first_and_last_tick_free_of_knots(tmp_path):
    """A bare file guards its end lines only if no knot lies inside the first or last tick."""
    move = trapezoidal(np.zeros(4), [1.0, 1e-4, 0.0, 0.0], ROBOT.velocity_limits,
                       ROBOT.acceleration_limits)
    assert 0 < move.x[1] < 1e-3                     # the small joint's switch: within tick 1
    write_reference_file(tmp_path / "h.txt", move)
    with pytest.raises(ValueError, match="with its header"):
        write_reference_file(tmp_path / "b.txt", move, bare=True)

@given(trajectory_args, st.booleans())
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_valid_files_are_always_accepted(tmp_path, args, bare):
    traj = random_trajectory(*args)
    ref = read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=bare))
    t = tick_times(traj)
    assert np.all(np.abs(ref.positions - exact(traj, t)) <= REL * np.abs(exact(traj, t)) + 1e-14)
    back = read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", traj, bare=bare))
    np.testing.assert_array_equal(back.c, as_cubic(traj.c))

@given(trajectory_args, st.integers(0, 10**9), st.integers(0, 7), st.integers(0, 11),
       st.integers(1, 9))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_a_changed_digit_is_caught_even_in_a_bare_file(tmp_path, args, pick, col, digit, add):
    """Away from the knots: any position change above 1e-11 and velocity change above 1e-7.

    (docs/controller-files.md: in units of the file, for positions within ±10 and motions up to
    100 s; that is every digit but the last of a position, the leading 7 of a velocity of 1.)
    """
    traj = random_trajectory(*args)
    path = write_reference_file(tmp_path / "r.txt", traj, bare=True)
    raw = bytearray(path.read_bytes())
    t = tick_times(traj)
    far = np.min(np.abs(t[:, None] - traj.x[None, :]), axis=1) > 4.5e-3
    rows = np.flatnonzero(far)
    assume(rows.size > 0)
    row = int(rows[pick % rows.size])
    at = row * 160 + col * 20 + (1 if digit == 0 else 2 + digit)
    old_text = bytes(raw[row * 160 + col * 20:row * 160 + col * 20 + 19])
    raw[at] = ord("0") + (raw[at] - ord("0") + add) % 10
    change = abs(float(bytes(raw[row * 160 + col * 20:row * 160 + col * 20 + 19]))
                 - float(old_text))
    assume(change > (1e-11 if col < 4 else 1e-7))
    path.write_bytes(bytes(raw))
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(path)
    assert info.value.reason == "integration"
    assert abs(info.value.line - (row + 1)) <= 1

@given(trajectory_args, st.integers(0, 10**9), st.integers(0, 3), st.integers(0, 2),
       st.integers(1, 9))
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_a_changed_leading_digit_is_caught_anywhere(tmp_path, args, pick, col, digit, add):
    """Anywhere, knots included: position changes above 1e-3 (the leading digits)."""
    traj = random_trajectory(*args)
    path = write_reference_file(tmp_path / "r.txt", traj, bare=True)
    raw = bytearray(path.read_bytes())
    n = len(raw) // 160
    row = pick % n
    at = row * 160 + col * 20 + (1 if digit == 0 else 2 + digit)
    before = float(bytes(raw[row * 160 + col * 20:row * 160 + col * 20 + 19]))
    raw[at] = ord("0") + (raw[at] - ord("0") + add) % 10
    after = float(bytes(raw[row * 160 + col * 20:row * 160 + col * 20 + 19]))
    assume(abs(after - before) > 1e-3)
    path.write_bytes(bytes(raw))
    with pytest.raises(ControllerFileError):
        read_reference_file(path)

def test_random_hermite_trajectories_with_short_segments_round_trip(tmp_path):
    """C1 trajectories that are not splines: knots everywhere, every 2-50 ticks."""
    rng = np.random.default_rng(7)
    for _ in range(8):
        t = np.cumsum(np.r_[0.0, rng.uniform(2e-3, 5e-2, 30)])
        h = CubicHermiteSpline(t, rng.normal(size=(31, 4)), rng.normal(size=(31, 4)))
        traj = Trajectory.from_coefficients(h.c, h.x, "hermite")
        for bare in (False, True):
            read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=bare))


def test_todays_reference_file_is_written_and_read_as_before(tmp_path):
    """The 4 ms example of docs/controller-files.md, written by 0.1.0: the same bytes today."""
    from pathlib import Path
    old = Path(__file__).parent / "data" / "reference-0.1.0.txt"
    q = np.array([[0.5, 1.2, 0.05, -0.3], [0.5012, 1.199, 0.0502, -0.2995]])
    new = write_reference_file(tmp_path / "r.txt", virtual_point_spline([0.0, 0.004], q))
    assert new.read_bytes() == old.read_bytes()
    ref = read_reference_file(old)
    assert ref.rows == 5 and ref.method == "virtual"
    np.testing.assert_array_equal(np.hstack([ref.positions, ref.velocities]), np.loadtxt(old))
