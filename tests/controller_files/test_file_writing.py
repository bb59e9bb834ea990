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
