"""Controller files (section 4): round trips, the damaged-file corpus, atomic writes.

Independent references: scipy's ``PPoly`` evaluation for the samples,
``numpy.savetxt``/``numpy.loadtxt`` for the text, a pure-Python CRC-32 for the
checksums and the trajectories' own breakpoints for where the knots are.
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PPoly

from scara_lab import (ControllerFileError, Scara, Trajectory, example_path, joint_path,
                       natural_spline, read_coefficient_file, read_reference_file,
                       time_scaled, trapezoidal, virtual_point_spline, write_coefficient_file,
                       write_reference_file)
from scara_lab.controller_files import files
from scara_lab import trapezoidal_path

ROBOT = Scara()
PATH = example_path()
Q = joint_path(PATH.t, PATH.poses, ROBOT)
TRAJECTORIES = {
    "natural": natural_spline(PATH.t, Q),
    "virtual": virtual_point_spline(PATH.t, Q),
    "trapezoidal": trapezoidal_path(PATH.t, Q, ROBOT),
    # Full-acceleration move: its duration is not a whole number of ticks.
    "point-to-point": trapezoidal(Q[0], Q[-1], ROBOT.velocity_limits, ROBOT.acceleration_limits),
}
KINDS = sorted(TRAJECTORIES)
REL = 5.0000001e-13          # documented: half a unit of the 13th significant digit


def exact(traj, t, nu=0):
    """scipy's own evaluation, not scara_lab's sampling."""
    return PPoly.__call__(traj, t, nu)


def tick_times(traj, dt=1e-3):
    n = int(np.ceil(traj.duration / dt - 1e-9)) + 1
    t = traj.x[0] + dt * np.arange(n)
    t[-1] = traj.x[-1]
    return t


def data_block(path: Path) -> bytes:
    raw = path.read_bytes()
    if not raw.startswith(b"#"):
        return raw
    return raw[raw.index(b"\n", raw.index(b"# header_crc32:")) + 1:]


def crc32_by_hand(data: bytes) -> int:
    """CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), bit by bit."""
    crc = 0xFFFFFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc ^ 0xFFFFFFFF


# ---------------------------------------------------------------------------- round trips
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


@pytest.mark.parametrize("bare", [False, True])
@pytest.mark.parametrize("kind", KINDS)
def test_coefficient_round_trip_is_bit_for_bit(tmp_path, kind, bare):
    traj = TRAJECTORIES[kind]
    path = write_coefficient_file(tmp_path / "coefficients.txt", traj, bare=bare)
    back = read_coefficient_file(path)
    assert isinstance(back, PPoly) and isinstance(back, Trajectory)
    # A piecewise quadratic (the trapezoid) goes to the paper's cubic layout with a3 = 0.
    padded = np.concatenate([np.zeros((4 - traj.c.shape[0],) + traj.c.shape[1:]), traj.c])
    np.testing.assert_array_equal(back.c, padded if traj.c.shape[0] < 4 else traj.c)
    np.testing.assert_allclose(back.x, traj.x, rtol=0, atol=16 * np.finfo(float).eps * 4)
    t = np.linspace(traj.x[0], traj.x[-1], 1001)
    np.testing.assert_allclose(exact(back, t), exact(traj, t), rtol=1e-15, atol=1e-15)
    assert back.method == ("piecewise-polynomial" if bare else traj.method)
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


@pytest.mark.parametrize("writer", ["reference", "coefficient"])
@pytest.mark.parametrize("bare", [False, True])
def test_numpy_loadtxt_reads_the_data_of_both_layouts(tmp_path, writer, bare):
    traj = TRAJECTORIES["virtual"]
    if writer == "reference":
        path = write_reference_file(tmp_path / "f.txt", traj, bare=bare)
        ref = read_reference_file(path)
        mine = np.hstack([ref.positions, ref.velocities])
    else:
        path = write_coefficient_file(tmp_path / "f.txt", traj, bare=bare)
        mine = np.loadtxt(path)                    # layout test above compares with traj
    loaded = np.loadtxt(path)
    np.testing.assert_array_equal(loaded, mine)      # our parser: bit for bit strtod's values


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
    mine = files._parse_reference(ours, 0, len(a))[0]
    same = np.all(mine == np.loadtxt(tmp_path / "numpy.txt"), axis=1)
    assert same.mean() > 0.9
    assert all(x == y for x, y, s in zip(a, b, same) if s)


@given(st.lists(st.floats(min_value=-1e20, max_value=1e20, allow_nan=False), min_size=8,
                max_size=64),
       st.integers(-30, 30))
@settings(max_examples=200, deadline=None)
def test_fast_formatting_is_byte_for_byte_pythons(values, shift):
    a = np.array(values[:len(values) // 8 * 8]).reshape(-1, 8) * 10.0**shift
    a = files._prepare_values(np.clip(a, -9e99, 9e99), "a")
    assert files._format_fast(a, files._REFERENCE) == files._format_python(a, files._REFERENCE)


def test_fast_formatting_edge_values():
    edge = np.array([[0.0, -0.0, 1e-99, 9.9999999999995e-3, 9.99999999999949e-3, 0.5, -1.5, 1e22],
                     [1e23, 9.9e99, -1e-10, 1e-11, 123456789012.5, 2.5e-13, 1.0, 99.99999999999995]])
    edge = files._prepare_values(edge, "edge")
    assert files._format_fast(edge, files._REFERENCE) == files._format_python(edge,
                                                                                files._REFERENCE)


# ---------------------------------------------------------------------------- header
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


# ---------------------------------------------------------------------------- damaged corpus
def damage(text: str, kind: str, rng: np.random.Generator, bare: bool) -> str:
    lines = text.splitlines(keepends=True)
    first = 0 if bare else next(i for i, x in enumerate(lines) if not x.startswith("#"))
    mid = first + (len(lines) - first) // 2
    if kind == "truncated inside a line":
        cut = len("".join(lines[:mid])) + 37
        return text[:cut]
    if kind == "truncated at a line end":
        return "".join(lines[:mid])
    if kind == "line lost":
        return "".join(lines[:mid] + lines[mid + 1:])
    if kind == "line doubled":
        return "".join(lines[:mid + 1] + lines[mid:])
    if kind == "column added":
        lines[mid] = lines[mid].rstrip("\n") + "  1.000000000000e+00\n"
        return "".join(lines)
    if kind == "NaN":
        lines[mid] = lines[mid].replace(lines[mid].split()[2], "nan", 1)
        return "".join(lines)
    if kind == "numbers swapped":                # two fixed-width fields of one line
        w = 20 if len(lines[mid]) == 160 else 24
        line = lines[mid]
        fields = [line[i:i + w - 1] for i in range(0, len(line) - 1, w)]
        a = next(i for i in range(len(fields) - 1) if fields[i] != fields[i + 1])
        fields[a], fields[a + 1] = fields[a + 1], fields[a]
        lines[mid] = " ".join(fields) + "\n"
        return "".join(lines)
    if kind == "digit changed":                  # (not on the last line: see the docs)
        row = int(rng.integers(first, len(lines) - 1))
        line = lines[row]
        # the third significant digit of the first number: always far beyond the tolerances
        pos = 4
        new = str((int(line[pos]) + 5) % 10)
        lines[row] = line[:pos] + new + line[pos + 1:]
        return "".join(lines)
    if kind == "header edited":
        i = next(i for i, x in enumerate(lines) if x.startswith("# rows:"))
        lines[i] = "# rows: 12\n"
        return "".join(lines)
    if kind == "header line lost":
        i = next(i for i, x in enumerate(lines) if x.startswith("# method:"))
        return "".join(lines[:i] + lines[i + 1:])
    raise AssertionError(kind)


# damage -> expected reason: (with header, bare reference, bare coefficients)
CORPUS = {
    "truncated inside a line": ("truncated", "truncated", "truncated"),
    "truncated at a line end": ("rows", None, None),
    "line lost": ("rows", "integration", "join"),
    "line doubled": ("rows", "integration", "join"),
    "column added": ("columns", "columns", "columns"),
    "NaN": ("not-finite", "not-finite", "not-finite"),
    "numbers swapped": ("crc", "integration", "join"),
    "digit changed": ("crc", "integration", "join"),
    "header edited": ("header", None, None),
    "header line lost": ("header", None, None),
}


def _corpus_cases():
    """(damage, layout, bare, reason); a bare file has no header to edit, and a cut at a line
    end is what it cannot catch (docs/controller-files.md)."""
    for damage_kind, reasons in sorted(CORPUS.items()):
        for layout in ("reference", "coefficient"):
            for bare in (False, True):
                expected = reasons[0 if not bare else (1 if layout == "reference" else 2)]
                if expected is not None:
                    yield damage_kind, layout, bare, expected


@pytest.mark.parametrize("damage_kind,layout,bare,expected", list(_corpus_cases()))
def test_damaged_files_are_refused_with_the_right_reason(tmp_path, damage_kind, layout, bare,
                                                         expected):
    writer, reader = ((write_reference_file, read_reference_file) if layout == "reference"
                      else (write_coefficient_file, read_coefficient_file))
    rng = np.random.default_rng(abs(hash((damage_kind, layout, bare))) % 2**32)
    for kind in KINDS:
        good = writer(tmp_path / f"{kind}.txt", TRAJECTORIES[kind], bare=bare).read_text()
        for trial in range(3 if damage_kind == "digit changed" else 1):
            bad = tmp_path / f"bad-{kind}-{trial}.txt"
            bad.write_text(damage(good, damage_kind, rng, bare))
            with pytest.raises(ControllerFileError) as info:
                reader(bad)
            err = info.value
            assert err.reason == expected, (kind, str(err))
            assert err.path == bad and str(bad) in str(err)
            if expected not in ("header", "crc"):      # a CRC mismatch names a line when
                assert err.line is not None             # another check can locate it
            if err.line is not None:
                assert f"line {err.line}" in str(err)
            assert "\n" not in str(err)


def test_refusal_names_the_damaged_line(tmp_path):
    traj = TRAJECTORIES["virtual"]
    for bare in (False, True):
        path = write_reference_file(tmp_path / "r.txt", traj, bare=bare)
        lines = path.read_text().splitlines(keepends=True)
        target = len(lines) - 1000                 # a line in the middle of the motion
        lines[target] = lines[target][:5] + str((int(lines[target][5]) + 3) % 10) + \
            lines[target][6:]
        path.write_text("".join(lines))
        with pytest.raises(ControllerFileError) as info:
            read_reference_file(path)
        assert info.value.line == target + 1
        assert info.value.reason == ("integration" if bare else "crc")


def test_a_bare_file_cut_at_a_line_end_reads_as_a_shorter_motion(tmp_path):
    """The documented limit: without a header nothing tells a clean cut from a short file."""
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["natural"], bare=True)
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:2000]))
    assert read_reference_file(path).rows == 2000


def test_a_file_of_the_other_layout_is_refused(tmp_path):
    ref = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"])
    coef = write_coefficient_file(tmp_path / "c.txt", TRAJECTORIES["virtual"])
    with pytest.raises(ControllerFileError, match="reference file") as info:
        read_coefficient_file(ref)
    assert info.value.reason == "layout"
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(coef)
    assert info.value.reason == "layout"
    bare = write_coefficient_file(tmp_path / "cb.txt", TRAJECTORIES["virtual"], bare=True)
    with pytest.raises(ControllerFileError, match="17 numbers.*coefficient file") as info:
        read_reference_file(bare)
    assert info.value.reason == "columns"
    assert files.detect_layout(ref) == files.detect_layout(
        write_reference_file(tmp_path / "rb.txt", TRAJECTORIES["virtual"], bare=True)) == "reference"
    assert files.detect_layout(coef) == files.detect_layout(bare) == "coefficient"


@pytest.mark.parametrize("content,reason", [
    (None, "unreadable"), (b"", "rows"), (b"# format: something-else/1\n", "header"),
    (b"# hello\n", "header"), (b"1 2 3\n", "columns"),
    (b" 1.000000000000e+00" * 8 + b"\n", "format"),         # no space between the numbers
])
def test_unreadable_and_malformed_files(tmp_path, content, reason):
    path = tmp_path / "f.txt"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ControllerFileError) as info:
        read_reference_file(path)
    assert info.value.reason == reason
    with pytest.raises(ControllerFileError):
        read_coefficient_file(path)
    if content is None:
        with pytest.raises(ControllerFileError):
            read_reference_file(tmp_path)         # a folder


def test_the_number_format_is_checked_and_explained(tmp_path):
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"], bare=True)
    lines = path.read_text().splitlines(keepends=True)
    lines[10] = lines[10].replace(lines[10][:19], f"{float(lines[10][:19]): .6e}      ")
    path.write_text("".join(lines))
    with pytest.raises(ControllerFileError, match=r"% \.12e") as info:
        read_reference_file(path)
    assert info.value.reason == "format" and info.value.line == 11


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


# ---------------------------------------------------------------------------- limits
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


# ---------------------------------------------------------------------------- what writers refuse
def test_writers_refuse_what_their_readers_would(tmp_path):
    target = tmp_path / "f.txt"
    with pytest.raises(ValueError, match="PPoly"):
        write_reference_file(target, [1, 2, 3])
    with pytest.raises(ValueError, match="4 joints"):
        write_coefficient_file(target, natural_spline([0, 1], [0.0, 1.0]))
    jump = Trajectory.from_coefficients(
        np.concatenate([natural_spline([0, 1], np.zeros((2, 4))).c,
                        natural_spline([1, 2], np.ones((2, 4))).c], axis=1),
        np.array([0.0, 1.0, 2.0]), "broken")
    for writer in (write_reference_file, write_coefficient_file):
        with pytest.raises(ValueError, match="do not join in position"):
            writer(target, jump)
    nan = natural_spline([0, 1], np.zeros((2, 4)))
    nan.c[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        write_coefficient_file(target, nan)
    # A whole move inside one tick: a 1 ms file cannot show it.
    blip = trapezoidal(np.zeros(4), np.full(4, 1e-9), ROBOT.velocity_limits,
                       ROBOT.acceleration_limits)
    assert blip.duration < 1e-3
    with pytest.raises(ValueError, match="coefficient file"):
        write_reference_file(target, blip)
    write_coefficient_file(target, blip)
    assert not target.with_name("f.txt").exists() or read_coefficient_file(target)


def test_bare_files_need_the_first_and_last_tick_free_of_knots(tmp_path):
    """A bare file guards its end lines only if no knot lies inside the first or last tick."""
    move = trapezoidal(np.zeros(4), [1.0, 1e-4, 0.0, 0.0], ROBOT.velocity_limits,
                       ROBOT.acceleration_limits)
    assert 0 < move.x[1] < 1e-3                     # the small joint's switch: within tick 1
    write_reference_file(tmp_path / "h.txt", move)
    with pytest.raises(ValueError, match="with its header"):
        write_reference_file(tmp_path / "b.txt", move, bare=True)


# ---------------------------------------------------------------------------- atomic writes
def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


@pytest.mark.parametrize("writer", [write_reference_file, write_coefficient_file])
@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_a_failed_write_keeps_the_previous_file(tmp_path, monkeypatch, writer, failing):
    target = tmp_path / "out.txt"
    writer(target, TRAJECTORIES["natural"])
    before = target.read_bytes()

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(files.os, failing, fail)
    with pytest.raises(OSError, match="No space"):
        writer(target, TRAJECTORIES["virtual"])
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert leftovers(tmp_path) == []


def test_a_write_that_dies_midway_leaves_nothing_behind(tmp_path):
    target = tmp_path / "out.txt"
    target.write_bytes(b"previous")

    def chunks():
        yield b"half a file"
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        files._atomic_write(target, chunks())
    assert target.read_bytes() == b"previous" and leftovers(tmp_path) == []


def test_a_bad_trajectory_or_folder_writes_nothing(tmp_path):
    target = tmp_path / "out.txt"
    write_reference_file(target, TRAJECTORIES["natural"])
    before = target.read_bytes()
    with pytest.raises(ValueError):
        write_reference_file(target, TRAJECTORIES["natural"], dt=-1.0)
    assert target.read_bytes() == before and leftovers(tmp_path) == []
    with pytest.raises(OSError):
        write_reference_file(tmp_path / "missing" / "r.txt", TRAJECTORIES["natural"])
    assert not (tmp_path / "missing").exists()


def test_written_file_has_the_usual_permissions(tmp_path):
    path = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["natural"])
    mask = os.umask(0)
    os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~mask


# ---------------------------------------------------------------------------- hypothesis
def random_trajectory(draw_kind, n, spacing, scale, seed):
    rng = np.random.default_rng(seed)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(*spacing, n - 1))])
    q = np.cumsum(rng.normal(scale=scale, size=(n, 4)), axis=0)
    if draw_kind == "natural":
        return natural_spline(t, q)
    if draw_kind == "virtual":
        return virtual_point_spline(t, q)
    return trapezoidal_path(t, q, Scara(velocity_limits=[50.0] * 4,
                                        acceleration_limits=[500.0] * 4))


trajectory_args = st.tuples(st.sampled_from(["natural", "virtual", "trapezoidal"]),
                            st.integers(2, 6), st.sampled_from([(0.05, 0.3), (0.2, 1.0)]),
                            st.sampled_from([0.01, 0.3, 1.0]), st.integers(0, 2**32 - 1))


@given(trajectory_args, st.booleans())
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_valid_files_are_always_accepted(tmp_path, args, bare):
    traj = random_trajectory(*args)
    ref = read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=bare))
    t = tick_times(traj)
    assert np.all(np.abs(ref.positions - exact(traj, t)) <= REL * np.abs(exact(traj, t)) + 1e-14)
    back = read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", traj, bare=bare))
    np.testing.assert_array_equal(back.c[-traj.c.shape[0]:], traj.c)
    assert not back.c[:-traj.c.shape[0]].any()       # a quadratic comes back with a3 = 0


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
    assert info.value.line in (row, row + 1)      # the join before or after the line


def test_random_hermite_trajectories_with_short_segments_round_trip(tmp_path):
    """C1 trajectories that are not splines: knots everywhere, every 2-50 ticks."""
    rng = np.random.default_rng(7)
    for _ in range(8):
        t = np.cumsum(np.r_[0.0, rng.uniform(2e-3, 5e-2, 30)])
        h = CubicHermiteSpline(t, rng.normal(size=(31, 4)), rng.normal(size=(31, 4)))
        traj = Trajectory.from_coefficients(h.c, h.x, "hermite")
        for bare in (False, True):
            read_reference_file(write_reference_file(tmp_path / "r.txt", traj, bare=bare))
