"""Issue 12, item 2: ``plan`` writes the two files as a pair or not at all, and each names the other.

Was: when the coefficient file failed to write after the reference file had
been written, ``plan`` exited 1 but left the new reference file beside the old
coefficient file, and ``verify`` called both good.
"""

from __future__ import annotations

import errno
import json
import shutil

import numpy as np
import pytest
from file_cases import (TRAJECTORIES, crc32_by_hand, data_block, header_entries, leftovers,
                        polynomial_trajectory)

from scara_lab import ControllerFileError, read_coefficient_file, read_reference_file
from scara_lab import controller_files
from scara_lab.__main__ import main
from scara_lab.controller_files import io as file_io
from scara_lab.controller_files.io import AtomicFile

NAMES = ("reference.txt", "coefficients.txt")


def plan(capsys, out, *extra) -> tuple[int, str, str]:
    status = main(["plan", "--out", str(out), *extra])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def verify(capsys, *args) -> tuple[int, str, str]:
    status = main(["verify", *map(str, args)])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and "internal error" not in captured.err
    return status, captured.out, captured.err


def snapshot(folder) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


# ---------------------------------------------------------------------------- the partner lines
def test_each_file_of_a_pair_names_the_other_and_its_data_crc(tmp_path):
    traj = TRAJECTORIES["virtual"]
    written = controller_files.write_controller_files(tmp_path, traj)
    assert (written.reference, written.coefficients) == (tmp_path / NAMES[0], tmp_path / NAMES[1])
    assert written.reference_rows == 3001 and written.segments == traj.c.shape[1]
    ref, coef = header_entries(written.reference), header_entries(written.coefficients)
    assert json.loads(ref["partner"]) == "coefficients.txt"
    assert json.loads(coef["partner"]) == "reference.txt"
    assert int(ref["partner_data_crc32"], 16) == crc32_by_hand(data_block(written.coefficients))
    assert int(coef["partner_data_crc32"], 16) == crc32_by_hand(data_block(written.reference))
    got_ref, got_traj = controller_files.read_controller_files(tmp_path)
    assert got_ref.rows == 3001 and np.array_equal(got_traj.c, traj.c)
    # Each is still a file its own reader reads alone.
    read_reference_file(written.reference)
    read_coefficient_file(written.coefficients)
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("bare", [False, True])
def test_the_command_line_writes_and_verifies_a_pair(tmp_path, capsys, bare):
    status, out, err = plan(capsys, tmp_path, *(["--bare"] if bare else []))
    assert status == 0, err
    for args in ((tmp_path,), (tmp_path / NAMES[0], tmp_path / NAMES[1]),
                 (tmp_path / NAMES[1], tmp_path / NAMES[0])):
        status, out, err = verify(capsys, *args, "--robot-limits")
        assert status == 0 and err == "", err
        assert "good" in out and "the two files belong together" in out
        assert ("reference samples are the coefficient file's trajectory" if bare else
                "each names the CRC-32 of the other's data") in out


# ---------------------------------------------------------------------------- both or neither
def test_a_failure_writing_the_coefficient_file_keeps_the_old_pair(tmp_path, capsys, monkeypatch):
    assert plan(capsys, tmp_path, "--method", "natural")[0] == 0
    before = snapshot(tmp_path)
    original = AtomicFile.write

    def disk_full_for_the_coefficients(self, data, offset=None):
        if self.target.name == "coefficients.txt":
            raise OSError(errno.ENOSPC, "No space left on device")
        return original(self, data, offset)
    monkeypatch.setattr(AtomicFile, "write", disk_full_for_the_coefficients)
    status, out, err = plan(capsys, tmp_path, "--method", "virtual")
    assert status == 1 and "No space left" in err and len(err.strip().splitlines()) == 1
    monkeypatch.undo()
    assert snapshot(tmp_path) == before                   # the old pair, untouched
    status, out, err = verify(capsys, tmp_path)
    assert status == 0 and "(natural)" in out


def test_a_failed_rename_rolls_back_the_first(tmp_path, monkeypatch):
    controller_files.write_controller_files(tmp_path, TRAJECTORIES["natural"])
    before = snapshot(tmp_path)
    real_replace = file_io.os.replace
    calls = []

    def second_rename_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "Input/output error")
        return real_replace(src, dst)
    monkeypatch.setattr(file_io.os, "replace", second_rename_fails)
    with pytest.raises(OSError, match="Input/output"):
        controller_files.write_controller_files(tmp_path, TRAJECTORIES["virtual"])
    monkeypatch.undo()
    assert len(calls) >= 3                                # two renames, then the roll-back
    assert snapshot(tmp_path) == before and leftovers(tmp_path) == []
    controller_files.read_controller_files(tmp_path)


def test_a_first_pair_that_fails_leaves_no_file(tmp_path, monkeypatch):
    real_replace = file_io.os.replace
    calls = []

    def second_rename_fails(src, dst):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(errno.EIO, "Input/output error")
        return real_replace(src, dst)
    monkeypatch.setattr(file_io.os, "replace", second_rename_fails)
    with pytest.raises(OSError):
        controller_files.write_controller_files(tmp_path, TRAJECTORIES["virtual"])
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_a_trajectory_the_reference_file_cannot_hold_writes_neither(tmp_path):
    from scara_lab import trapezoidal
    from file_cases import ROBOT
    blip = trapezoidal(np.zeros(4), np.full(4, 1e-9), ROBOT.velocity_limits,
                       ROBOT.acceleration_limits)                     # within one tick
    controller_files.write_controller_files(tmp_path, TRAJECTORIES["natural"])
    before = snapshot(tmp_path)
    with pytest.raises(ValueError, match="coefficient file"):
        controller_files.write_controller_files(tmp_path, blip)
    assert snapshot(tmp_path) == before


# ---------------------------------------------------------------------------- belonging together
def test_verify_says_when_the_two_files_do_not_belong_together(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    assert plan(capsys, a, "--method", "natural")[0] == 0
    assert plan(capsys, b, "--method", "virtual")[0] == 0
    shutil.copy(b / NAMES[1], a / NAMES[1])        # a new coefficient file beside the old reference
    for args in ((a,), (a / NAMES[0], a / NAMES[1]), (a / NAMES[1], a / NAMES[0])):
        status, out, err = verify(capsys, *args)
        assert status == 1 and len(err.strip().splitlines()) == 1
        assert "does not belong with" in err and "data CRC-32" in err
    with pytest.raises(ControllerFileError) as info:
        controller_files.read_controller_files(a)
    err = info.value
    assert err.reason == "pair" and err.path == a / NAMES[0]
    assert err.line == 1 + [line.startswith("# partner_data_crc32") for line in
                            (a / NAMES[0]).read_text().splitlines()].index(True)
    # Each file alone is still good: only the pair is not.
    assert verify(capsys, a / NAMES[0])[0] == verify(capsys, a / NAMES[1])[0] == 0


def test_a_writer_stopped_between_the_two_renames_is_caught(tmp_path, capsys):
    """What a writer killed after its first rename leaves: the new reference, the old coefficients."""
    old, new = tmp_path / "old", tmp_path / "new"
    old.mkdir()
    new.mkdir()
    controller_files.write_controller_files(old, TRAJECTORIES["natural"])
    controller_files.write_controller_files(new, TRAJECTORIES["virtual"])
    shutil.copy(new / NAMES[0], old / NAMES[0])
    status, out, err = verify(capsys, old)
    assert status == 1 and "does not belong with coefficients.txt" in err


def test_files_written_one_by_one_are_not_a_pair(tmp_path, capsys):
    controller_files.write_reference_file(tmp_path / NAMES[0], TRAJECTORIES["virtual"])
    controller_files.write_coefficient_file(tmp_path / NAMES[1], TRAJECTORIES["virtual"])
    status, out, err = verify(capsys, tmp_path)
    assert status == 1 and "not written as one of a pair" in err


def test_bare_pairs_are_compared_by_their_motion(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    for folder, method in ((a, "natural"), (b, "virtual")):
        folder.mkdir()
        assert plan(capsys, folder, "--bare", "--method", method)[0] == 0
    assert verify(capsys, a)[0] == 0
    shutil.copy(b / NAMES[1], a / NAMES[1])
    status, out, err = verify(capsys, a)
    assert status == 1 and "do not belong together" in err
    with pytest.raises(ControllerFileError) as info:
        controller_files.read_controller_files(a)
    assert info.value.reason == "pair" and info.value.line is not None
    # A bare file and one with a header are not a pair either.
    controller_files.write_coefficient_file(a / NAMES[1], TRAJECTORIES["natural"])
    status, out, err = verify(capsys, a)
    assert status == 1 and "has no header" in err


def test_a_pair_of_any_degree(tmp_path):
    traj = polynomial_trajectory(5, n=4, seed=1)
    written = controller_files.write_controller_files(tmp_path, traj)
    ref, back = controller_files.read_controller_files(written.reference, written.coefficients)
    assert back.c.shape[0] == 6 and np.array_equal(back.c, traj.c)
    controller_files.write_controller_files(tmp_path, traj, bare=True)
    controller_files.read_controller_files(tmp_path)


def test_what_is_not_a_pair(tmp_path, capsys):
    controller_files.write_controller_files(tmp_path, TRAJECTORIES["virtual"])
    with pytest.raises(ControllerFileError, match="both") as info:
        controller_files.read_controller_files(tmp_path / NAMES[0], tmp_path / NAMES[0])
    assert info.value.reason == "pair"
    status, out, err = verify(capsys, tmp_path / NAMES[0], tmp_path / NAMES[1], tmp_path)
    assert status == 2 and "--help" in err
    empty = tmp_path / "empty"
    empty.mkdir()
    status, out, err = verify(capsys, empty)
    assert status == 1 and "folder" in err and "no such file" in err
    for names in ({"reference_name": "a/b.txt"}, {"coefficient_name": ""},
                  {"reference_name": "x.txt", "coefficient_name": "x.txt"}):
        with pytest.raises(ValueError):
            controller_files.write_controller_files(tmp_path, TRAJECTORIES["virtual"], **names)
