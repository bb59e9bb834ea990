"""Issue 12, items 3-5: readers that no header value can fool, and that refuse before reading too much.

Every file here is crafted as an attacker would: the header edited and both
CRCs recomputed (``rewrite_header``), so that only the readers' own rules
stand between the file and the robot.
"""

from __future__ import annotations

import os
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from file_cases import TRAJECTORIES, rewrite_header, run_measured

from scara_lab import (ControllerFileError, read_coefficient_file, read_reference_file,
                       write_coefficient_file, write_reference_file)
from scara_lab import controller_files
from scara_lab.__main__ import main
from scara_lab.controller_files.layout import MAX_REFERENCE_ROWS

READERS = {"reference": (write_reference_file, read_reference_file),
           "coefficient": (write_coefficient_file, read_coefficient_file)}


def refusal(reader, path, **kwargs) -> ControllerFileError:
    with pytest.raises(ControllerFileError) as info:
        reader(path, **kwargs)
    err = info.value
    assert type(err) is ControllerFileError and err.path == path and "\n" not in str(err)
    return err


def glitch_reference(raw: bytes, line: int, delta: float) -> bytes:
    """θ1 of data line ``line`` (0-based) moved by ``delta`` rad, still in the layout."""
    lines = raw.splitlines(keepends=True)
    first = sum(x.startswith(b"#") for x in lines)
    row = lines[first + line]
    value = float(row[:19]) + delta
    lines[first + line] = f"{value: .12e}".encode() + row[19:]
    return b"".join(lines)


# ---------------------------------------------------------------------------- item 3: t0
def test_a_large_t0_cannot_hide_a_glitch_in_a_reference_file(tmp_path):
    """t0 = 1e10 let a 1e-4 rad glitch pass; times are now relative and t0 bounded."""
    good = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"]).read_bytes()
    bad = tmp_path / "bad.txt"
    for t0 in ("0.0", "100000.0", "-999000.0"):      # within the bound: the glitch is refused
        bad.write_bytes(rewrite_header(glitch_reference(good, 1500, 1e-4), {"t0": t0}))
        err = refusal(read_reference_file, bad)
        assert err.reason == "integration", t0
    bad.write_bytes(rewrite_header(good, {"t0": "100000.0"}))      # no glitch: a good file
    assert read_reference_file(bad).t0 == 1e5
    for t0 in ("10000000000.0", "1e+16", "1e+17", "-1e+17"):
        bad.write_bytes(rewrite_header(glitch_reference(good, 1500, 1e-4), {"t0": t0}))
        err = refusal(read_reference_file, bad)
        assert err.reason == "header" and "t0" in err.detail and err.line == 8, t0


def test_a_large_t0_cannot_hide_a_broken_join(tmp_path):
    """t0 = 1e12 let a join broken by 1e-3 pass; with t0 = 1e17 every breakpoint collapsed."""
    good = write_coefficient_file(tmp_path / "c.txt", TRAJECTORIES["natural"]).read_bytes()
    lines = good.splitlines(keepends=True)
    first = sum(x.startswith(b"#") for x in lines)
    row = lines[first + 2]
    lines[first + 2] = f"{float(row[72:95]) + 1e-3: .16e}".encode().join([row[:72], row[95:]])
    broken = b"".join(lines)                             # a0 of θ1, segment 3, moved by 1e-3
    bad = tmp_path / "bad.txt"
    for t0 in ("0.0", "900000.0"):
        bad.write_bytes(rewrite_header(broken, {"t0": t0}))
        err = refusal(read_coefficient_file, bad)
        assert err.reason == "join" and err.line in (first + 2, first + 3), t0
    for t0 in ("1000000000000.0", "1e+17"):
        bad.write_bytes(rewrite_header(good, {"t0": t0}))
        err = refusal(read_coefficient_file, bad)
        assert err.reason == "header" and "t0" in err.detail, t0
    bad.write_bytes(rewrite_header(good, {"t0": "900000.0"}))
    back = read_coefficient_file(bad)
    assert back.x[0] == 9e5 and np.all(np.diff(back.x) > 0)


def test_a_segment_too_short_for_its_time_is_refused(tmp_path):
    """Durations that float64 cannot add to t0 would make breakpoints coincide."""
    good = write_coefficient_file(tmp_path / "c.txt", TRAJECTORIES["natural"], bare=True)
    lines = good.read_bytes().splitlines(keepends=True)
    row = lines[1]
    lines[1] = row[:-24] + b" 1.0000000000000000e-30\n"          # segment 2 lasts 1e-30 s
    good.write_bytes(b"".join(lines))
    err = refusal(read_coefficient_file, good)
    assert err.reason in ("duration", "join") and err.line in (1, 2)


def test_writers_refuse_trajectories_beyond_the_time_bound(tmp_path):
    from scara_lab import Trajectory
    traj = TRAJECTORIES["natural"]
    far = Trajectory.from_coefficients(traj.c, traj.x + 1e7, "natural")
    for writer in (write_reference_file, write_coefficient_file):
        with pytest.raises(ValueError, match=r"within ±1e\+06 s"):
            writer(tmp_path / "f.txt", far)
    assert not (tmp_path / "f.txt").exists()
    near = Trajectory.from_coefficients(traj.c, traj.x + 5e5, "natural")
    assert read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", near)).x[0] == 5e5
    assert read_reference_file(write_reference_file(tmp_path / "r.txt", near)).t0 == 5e5


# ---------------------------------------------------------------------------- item 3: strict numbers
@pytest.mark.parametrize("value", ["0.00_1", " 0.001", "0.001 ", "1e-3", "0.0010", "+0.001",
                                   "\u0660.\u0660\u0660\u0661", "0x1p-10", "inf", "nan", "1E-3",
                                   ".001", "0.001\u00a0"])
def test_header_numbers_are_written_exactly_as_the_writer_writes_them(tmp_path, value):
    good = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"]).read_bytes()
    bad = tmp_path / "bad.txt"
    bad.write_bytes(rewrite_header(good, {"dt": value}))
    err = refusal(read_reference_file, bad)
    assert err.reason == "header" and err.line == 6        # the dt line


@pytest.mark.parametrize("key,value", [("rows", "03001"), ("rows", "3001.0"), ("rows", "+3001"),
                                       ("rows", "3_001"), ("t0", "0"), ("duration", "3"),
                                       ("duration", "3.00"), ("data_crc32", "ABCDEF12")])
def test_other_header_values_are_strict_too(tmp_path, key, value):
    good = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"]).read_bytes()
    bad = tmp_path / "bad.txt"
    bad.write_bytes(rewrite_header(good, {key: value}))
    assert refusal(read_reference_file, bad).reason == "header"


# ---------------------------------------------------------------------------- item 4: exception types
@pytest.mark.parametrize("layout", ["reference", "coefficient"])
@pytest.mark.parametrize("edits", [
    {"duration": "1e+308"}, {"dt": "5e-324"}, {"t0": "1e+16"}, {"t0": "1e+308"},
    {"duration": "1e+16", "rows": "10000000000000000001"}, {"rows": "9" * 5000},
    {"parameters": "[" * 100_000 + "]" * 100_000},
    {"parameters": "{\"a\": " * 5000 + "1" + "}" * 5000},
    {"parameters": '{"a": NaN}'}, {"parameters": '{"a": 1e999}'}, {"parameters": '{"a": ' + "1" * 5000 + "}"},
    {"robot": '{"l1": Infinity}'}, {"parameters": '"just a string"'}, {"partner": "5"},
    {"partner": '"x"'},
])
def test_every_refusal_is_a_controller_file_error(tmp_path, layout, edits):
    """OverflowError, RecursionError and LinAlgError used to escape ("internal error")."""
    writer, reader = READERS[layout]
    if layout == "coefficient" and "dt" in edits:
        pytest.skip("a coefficient file has no dt")
    good = writer(tmp_path / "f.txt", TRAJECTORIES["virtual"]).read_bytes()
    bad = tmp_path / "bad.txt"
    bad.write_bytes(rewrite_header(good, edits))
    err = refusal(reader, bad)
    assert err.reason == "header" and err.line is not None
    assert main(["verify", str(bad)]) == 1                # one line, no "internal error"


def test_a_cli_refusal_is_never_an_internal_error(tmp_path, capsys):
    good = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"]).read_bytes()
    for edits in ({"duration": "1e+308"}, {"dt": "5e-324"}, {"t0": "1e+16"},
                  {"parameters": "[" * 100_000 + "]" * 100_000}):
        (tmp_path / "bad.txt").write_bytes(rewrite_header(good, edits))
        assert main(["verify", str(tmp_path / "bad.txt"), "--robot-limits"]) == 1
        err = capsys.readouterr().err
        assert "internal error" not in err and len(err.strip().splitlines()) == 1, err


# ---------------------------------------------------------------------------- item 5: what is read
@pytest.mark.timeout(20)
def test_a_fifo_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "reference.txt"
    os.mkfifo(fifo)
    for read in (read_reference_file, read_coefficient_file, controller_files.detect_layout):
        start = time.monotonic()
        err = refusal(read, fifo)
        assert err.reason == "unreadable" and "regular file" in err.detail
        assert time.monotonic() - start < 1.0
    assert main(["verify", str(fifo)]) == 1
    assert "regular file" in capsys.readouterr().err
    assert main(["verify", str(tmp_path)]) == 1             # the folder's reference.txt: the FIFO
    assert "regular file" in capsys.readouterr().err


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/null", "/dev/urandom"])
def test_devices_are_refused_at_once(device):
    if not os.path.exists(device):
        pytest.skip(f"no {device}")
    for read in (read_reference_file, read_coefficient_file, controller_files.detect_layout):
        start = time.monotonic()
        err = refusal(read, Path(device))
        assert err.reason == "unreadable" and time.monotonic() - start < 1.0


def _peak_bytes(fn) -> tuple[int, float]:
    tracemalloc.start()
    start = time.perf_counter()
    try:
        fn()
    finally:
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    return peak, elapsed


def test_200_mb_of_comment_lines_are_refused_fast_and_small(tmp_path):
    """Was: 58 s and 5.9 GB.  The header is read line by line and at most 16 MiB."""
    big = tmp_path / "comments.txt"
    with open(big, "wb") as f:
        block = b"#\n" * (1 << 20)
        for _ in range(100):                            # 200 MB
            f.write(block)
    for read in (read_reference_file, read_coefficient_file):
        peak, elapsed = _peak_bytes(lambda: refusal(read, big))
        assert peak < 2 * 2**20 and elapsed < 1.0, (peak, elapsed)
    # A header line that goes on and on: refused when it passes 16 MiB, not at the end.
    with open(big, "wb") as f:
        f.write(b"# format: scara-reference/1\n# parameters: ")
        for _ in range(100):
            f.write(b"x" * (2 << 20))
    peak, elapsed = _peak_bytes(lambda: refusal(read_reference_file, big))
    assert peak < 80 * 2**20 and elapsed < 2.0, (peak, elapsed)


def test_oversized_data_are_refused_from_the_size_alone(tmp_path):
    """Sparse files: gigabytes on paper, refused before a byte of data is read."""
    good = write_reference_file(tmp_path / "r.txt", TRAJECTORIES["virtual"])
    grown = tmp_path / "grown.txt"
    grown.write_bytes(good.read_bytes())
    with open(grown, "r+b") as f:
        f.truncate(good.stat().st_size + (2 << 30))        # 2 GiB more than the header announces
    peak, elapsed = _peak_bytes(lambda: refusal(read_reference_file, grown))
    assert peak < 2 * 2**20 and elapsed < 0.5
    err = refusal(read_reference_file, grown)
    assert err.reason == "rows" and err.line == 15 + 3001 and "announces 3001" in err.detail
    bare = tmp_path / "bare.txt"
    with open(bare, "wb") as f:
        f.write(b" 1.000000000000e+00" * 8)
        f.truncate(MAX_REFERENCE_ROWS * 161 + 1)            # more than any reference file
    peak, elapsed = _peak_bytes(lambda: refusal(read_reference_file, bare))
    assert peak < 2 * 2**20 and elapsed < 0.5
    assert refusal(read_reference_file, bare).reason == "rows"


def test_a_file_of_zeros_or_garbage_is_refused_at_its_first_line(tmp_path):
    junk = tmp_path / "junk.txt"
    with open(junk, "wb") as f:
        f.truncate(200 << 20)                                # 200 MB of NUL bytes, no LF
    for read in (read_reference_file, read_coefficient_file):
        start = time.perf_counter()
        err = refusal(read, junk)
        assert err.line == 1 and err.reason in ("columns", "format")
        assert time.perf_counter() - start < 1.0
    assert refusal(controller_files.detect_layout, junk).reason == "columns"
    measured = run_measured(f"""
        try:
            controller_files.read_reference_file({str(junk)!r})
        except controller_files.ControllerFileError as exc:
            result = exc.reason
        """)
    assert measured["result"] in ("columns", "format") and measured["extra_mb"] < 50, measured


def test_a_long_path_is_refused_clearly_rather_than_running_out_of_memory(tmp_path, capsys):
    """A 3-hour path needs more lines than a reference file may hold: say so, suggest the other."""
    from scara_lab import time_scaled
    long = time_scaled(TRAJECTORIES["natural"], 3 * 3600 / 3.0)
    with pytest.raises(ValueError, match="coefficient file") as info:
        write_reference_file(tmp_path / "r.txt", long)
    assert "10000001" in str(info.value)
    assert read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", long)).duration == \
        pytest.approx(3 * 3600)
    csv = tmp_path / "long.csv"
    csv.write_text("t,x,y,z,phi\n0,0.45,-0.2,0.02,0\n10800,0.35,0.12,0.16,0.7\n")
    assert main(["plan", str(csv), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "internal error" not in err and "coefficient file" in err
    assert not (tmp_path / "out" / "coefficients.txt").exists()     # a pair or nothing
