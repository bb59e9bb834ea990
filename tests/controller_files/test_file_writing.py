"""What the writers refuse, and atomic writing: a failed or killed write keeps the old file."""

from __future__ import annotations

import os

import numpy as np
import pytest
from file_cases import (KINDS, PATH, Q, REL, ROBOT, TRAJECTORIES, crc32_by_hand, data_block, exact,
                        random_trajectory, tick_times, trajectory_args)
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicHermiteSpline, PPoly

from scara_lab import (ControllerFileError, Scara, Trajectory, natural_spline, read_coefficient_file,
                       read_reference_file, time_scaled, trapezoidal, virtual_point_spline,
                       write_coefficient_file, write_reference_file)
from file_cases import leftovers
from scara_lab.controller_files import io as file_io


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

@pytest.mark.parametrize("writer", [write_reference_file, write_coefficient_file])
@pytest.mark.parametrize("failing", ["fsync", "replace"])
def test_a_failed_write_keeps_the_previous_file(tmp_path, monkeypatch, writer, failing):
    target = tmp_path / "out.txt"
    writer(target, TRAJECTORIES["natural"])
    before = target.read_bytes()

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(file_io.os, failing, fail)
    with pytest.raises(OSError, match="No space"):
        writer(target, TRAJECTORIES["virtual"])
    monkeypatch.undo()
    assert target.read_bytes() == before
    assert leftovers(tmp_path) == []

def test_a_write_that_dies_midway_leaves_nothing_behind(tmp_path, monkeypatch):
    """Interrupted between two blocks of lines: the old file stays, no temporary is left."""
    from scara_lab.controller_files.layout import Layout
    target = tmp_path / "out.txt"
    target.write_bytes(b"previous")
    long = time_scaled(TRAJECTORIES["natural"], 12.0)     # 36 s: more than one block of lines
    calls = []
    original = Layout.format_block

    def dies_on_the_second_block(self, values):
        calls.append(values.shape[0])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return original(self, values)
    monkeypatch.setattr(Layout, "format_block", dies_on_the_second_block)
    with pytest.raises(KeyboardInterrupt):
        write_reference_file(target, long)
    assert len(calls) == 2 and calls[0] < 36001          # it died half-way, after writing a block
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


# ---------------------------------------------------------------------------- issue 12, item 6
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from file_cases import run_measured  # noqa: E402

from scara_lab import controller_files  # noqa: E402

_WRITER = r'''
import sys
from scara_lab import controller_files, natural_spline
from scara_lab.controller_files import io
io.USE_O_TMPFILE = sys.argv[2] == "1"
traj = natural_spline([0.0, 300.0, 600.0], [[0.1, 1.0, 0.05, 0.0], [0.3, 0.8, 0.1, 0.5],
                                              [0.2, 0.9, 0.08, 1.0]])
print("writing", flush=True)
controller_files.write_reference_file(sys.argv[1], traj)          # 600 001 lines, 96 MB
print("written", flush=True)
'''


def start_writer(target: Path, unnamed: bool) -> subprocess.Popen:
    """A writer of a 96 MB reference file, stopped once it is writing its temporary file."""
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), "1" if unnamed else "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:                   # until the temporary file holds data
        fds = Path(f"/proc/{proc.pid}/fd")
        sizes = []
        for fd in fds.iterdir() if fds.exists() else []:
            try:
                link = os.readlink(fd)
                if link.startswith(str(target.parent)) and ".scara-tmp" in link or (
                        unnamed and link.startswith(str(target.parent)) and "deleted" in link):
                    sizes.append(os.stat(fd).st_size)
            except OSError:
                continue
        if any(size > 1 << 20 for size in sizes):
            return proc
        time.sleep(0.02)
    proc.kill()
    raise AssertionError("the writer never started writing")


@pytest.mark.parametrize("unnamed", [True, False])
def test_sigterm_during_a_write_leaves_the_old_file_and_no_temporary(tmp_path, unnamed):
    target = tmp_path / "reference.txt"
    target.write_bytes(b"previous")
    proc = start_writer(target, unnamed)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(30) == -signal.SIGTERM                # it still ends as SIGTERM ends it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.txt"]
    assert target.read_bytes() == b"previous"


def test_sigkill_during_a_write(tmp_path):
    """Unnamed temporary (O_TMPFILE): nothing is left.  Named: a later write removes it."""
    target = tmp_path / "reference.txt"
    target.write_bytes(b"previous")
    proc = start_writer(target, unnamed=True)
    proc.kill()
    proc.wait(30)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.txt"]
    proc = start_writer(target, unnamed=False)
    proc.kill()
    proc.wait(30)
    stale = leftovers(tmp_path)
    assert len(stale) == 1 and stale[0].endswith(".scara-tmp") and f".{proc.pid}." in stale[0]
    assert target.read_bytes() == b"previous"
    write_reference_file(tmp_path / "other.txt", TRAJECTORIES["natural"])
    assert leftovers(tmp_path) == stale                 # a dead writer's, but only seconds old
    old = time.time() - 120
    os.utime(tmp_path / stale[0], (old, old))
    write_reference_file(tmp_path / "other.txt", TRAJECTORIES["natural"])
    assert leftovers(tmp_path) == []                    # stale now: removed by the next write
    assert target.read_bytes() == b"previous"


def test_temporaries_of_running_writers_are_kept(tmp_path):
    mine = tmp_path / f".reference.txt.{os.getpid()}.0123abcd.scara-tmp"
    mine.write_bytes(b"in progress")
    old = time.time() - 3600
    os.utime(mine, (old, old))
    write_reference_file(tmp_path / "reference.txt", TRAJECTORIES["natural"])
    assert mine.exists()
    unrelated = tmp_path / ".notes.txt.99999999.0123abcd.tmp"     # not ours: never touched
    unrelated.write_bytes(b"x")
    os.utime(unrelated, (old, old))
    write_reference_file(tmp_path / "reference.txt", TRAJECTORIES["natural"])
    assert unrelated.exists()


@pytest.mark.parametrize("unnamed", [True, False])
@pytest.mark.parametrize("length", [240, 245, 250, 255])
def test_long_target_names(tmp_path, monkeypatch, length, unnamed):
    """Names of 240-250 characters failed with ENAMETOOLONG: the temporary's name was longer."""
    monkeypatch.setattr(file_io, "USE_O_TMPFILE", unnamed)
    name = "r" * (length - 4) + ".txt"
    path = write_reference_file(tmp_path / name, TRAJECTORIES["natural"])
    assert read_reference_file(path).rows == 3001
    path = write_coefficient_file(tmp_path / ("c" * (length - 4) + ".txt"), TRAJECTORIES["natural"])
    read_coefficient_file(path)
    controller_files.write_controller_files(tmp_path, TRAJECTORIES["virtual"],
                                            reference_name="a" * (length - 4) + ".ref",
                                            coefficient_name="b" * (length - 4) + ".cof")
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("unnamed", [True, False])
@pytest.mark.parametrize("mode", [0o600, 0o640, 0o444])
def test_an_existing_files_mode_is_kept(tmp_path, monkeypatch, mode, unnamed):
    """A 0600 file became 0644."""
    monkeypatch.setattr(file_io, "USE_O_TMPFILE", unnamed)
    for writer in (write_reference_file, write_coefficient_file):
        target = tmp_path / f"{writer.__name__}.txt"
        target.write_text("old")
        target.chmod(mode)
        writer(target, TRAJECTORIES["natural"])
        assert target.stat().st_mode & 0o7777 == mode


@pytest.mark.parametrize("relative", [True, False])
def test_writing_to_a_symlink_writes_through_to_its_target(tmp_path, relative):
    """Was: the link replaced by a plain file."""
    real_folder = tmp_path / "store"
    real_folder.mkdir()
    real = real_folder / "reference.txt"
    real.write_text("old")
    link = tmp_path / "current.txt"
    link.symlink_to(os.path.relpath(real, tmp_path) if relative else real)
    write_reference_file(link, TRAJECTORIES["natural"])
    assert link.is_symlink() and os.readlink(link) == (os.path.relpath(real, tmp_path)
                                                        if relative else str(real))
    assert read_reference_file(real).rows == 3001 and read_reference_file(link).rows == 3001
    assert leftovers(tmp_path) == [] and leftovers(real_folder) == []
    dangling = tmp_path / "next.txt"
    dangling.symlink_to(real_folder / "new.txt")               # a link to a file not yet there
    write_coefficient_file(dangling, TRAJECTORIES["natural"])
    assert dangling.is_symlink() and read_coefficient_file(real_folder / "new.txt")


# ---------------------------------------------------------------------------- issue 12, item 5
@pytest.mark.slow
def test_a_one_hour_reference_file_is_written_in_chunks(tmp_path):
    """A two-point path of 3600 s needed 4.3 GB to write its 576 MB reference file."""
    csv = tmp_path / "two.csv"
    csv.write_text("t,x,y,z,phi\n0,0.45,-0.2,0.02,0\n3600,0.35,0.12,0.16,0.7\n")
    out = tmp_path / "out"
    try:
        written, read, size_mb = _plan_and_read_one_hour(csv, out)
    finally:                                             # (pytest keeps its last temporary folders)
        for name in ("reference.txt", "coefficients.txt"):
            (out / name).unlink(missing_ok=True)
    assert written["result"] == 0 and size_mb > 540
    # Held: the parsed samples (72 bytes a line, 45 % of the file); the text goes out in blocks.
    assert written["extra_mb"] < 0.5 * size_mb + 60, written
    assert read["result"] == 3_600_001 and read["extra_mb"] < 0.5 * size_mb + 60, read
    print(f"\n3600 s: {size_mb:.0f} MiB file; writing +{written['extra_mb']:.0f} MiB in "
          f"{written['seconds']:.1f} s, reading +{read['extra_mb']:.0f} MiB in "
          f"{read['seconds']:.1f} s")


def _plan_and_read_one_hour(csv: Path, out: Path) -> tuple[dict, dict, float]:
    written = run_measured(f"""
        from scara_lab.__main__ import main
        result = main(["plan", {str(csv)!r}, "--out", {str(out)!r}])
        """)
    size_mb = (out / "reference.txt").stat().st_size / 2**20
    read = run_measured(f"""
        ref = controller_files.read_reference_file({str(out / 'reference.txt')!r})
        result = ref.rows
        """)
    return written, read, size_mb


def test_the_trajectory_check_names_what_is_wrong():
    """scara_lab._validate.as_trajectory: the one check of a trajectory argument."""
    from scipy.interpolate import PPoly as _PPoly

    from scara_lab._validate import as_trajectory
    good = TRAJECTORIES["natural"]
    assert as_trajectory("traj", good, joints=4, max_degree=5) is good
    cases = [([1, 2], "`traj` must be a trajectory \\(a scipy PPoly\\), got list"),
             (natural_spline([0, 1], [0.0, 1.0]), "of 4 joints .* got shape \\(4, 1\\)"),
             (_PPoly(np.zeros((7, 1, 4)), [0.0, 1.0]), "degree at most 5"),
             (_PPoly(np.full((4, 1, 4), np.nan), [0.0, 1.0]), "`traj.c` must hold finite"),
             (_PPoly.construct_fast(np.zeros((4, 2, 4)), np.array([0.0, 1.0, 1.0])),
              "`traj.x` must be strictly increasing, but `traj.x\\[2\\]`")]
    for value, match in cases:
        with pytest.raises(ValueError, match=match):
            as_trajectory("traj", value, joints=4, max_degree=5)
