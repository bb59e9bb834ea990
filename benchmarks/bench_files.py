"""Controller files (issues 3, 11): writing and reading + verifying the 60 s reference file.

Simplicity first (issue 11): the text is numpy's own (one ``%`` format string
per block of lines, parsed by numpy after a vectorised fixed-width check), so
the goals leave room for what numpy does not do (sampling, CRCs, the
self-check, the atomic rename, every check of the content).

1. ``write_reference_file`` of a 60 s trajectory (60 001 lines x 8 numbers, the
   sampling, the header, the CRCs, the self-check and the atomic rename
   included) against ``numpy.savetxt`` of the same (rows, 8) array with the
   same number format to the same kind of file.  Goal: <= 1.5x.
2. ``read_reference_file`` of that file (read, parse, CRC, every check of the
   content) against ``numpy.loadtxt`` of it.  Goal: <= 2.5x.
3. The same for the bare file (no CRC, so the last step is fitted too).
   Goal: <= 2.5x.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from _common import Row, ratio_row
from scara_lab import (example_path, joint_path, read_reference_file, sample,
                       virtual_point_spline, write_reference_file)


def _trajectory(seconds: float):
    """The example path, repeated: a virtual-point spline of ``seconds`` s."""
    path = example_path()
    q = joint_path(path.t, path.poses)
    n = int(round(seconds / 0.5)) + 1
    t = np.linspace(0.0, seconds, n)
    reps = int(np.ceil(n / len(q)))
    qq = np.concatenate([q if i % 2 == 0 else q[::-1] for i in range(reps)])[:n]
    return virtual_point_spline(t, qq)


def run(quick: bool = False) -> list[Row]:
    seconds = 20.0 if quick else 60.0
    repeat = 3 if quick else 7
    traj = _trajectory(seconds)
    _, q, qd, _ = sample(traj)
    samples = np.hstack([q, qd])
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as folder:
        ours, theirs = Path(folder) / "reference.txt", Path(folder) / "numpy.txt"
        size = f"{samples.shape[0]} lines"
        rows.append(ratio_row(
            f"write_reference_file, {seconds:g} s", "numpy.savetxt('% .12e')",
            lambda: write_reference_file(ours, traj),
            lambda: np.savetxt(theirs, samples, fmt="% .12e"),
            goal=1.5, repeat=repeat, detail=size))
        write_reference_file(ours, traj)
        rows.append(ratio_row(
            f"read_reference_file (read + verify), {seconds:g} s", "numpy.loadtxt",
            lambda: read_reference_file(ours), lambda: np.loadtxt(ours),
            goal=2.5, repeat=repeat, detail=size))
        bare = Path(folder) / "bare.txt"
        write_reference_file(bare, traj, bare=True)
        rows.append(ratio_row(
            f"read_reference_file, bare, {seconds:g} s", "numpy.loadtxt",
            lambda: read_reference_file(bare), lambda: np.loadtxt(bare),
            goal=2.5, repeat=repeat, detail=size))
    return rows


if __name__ == "__main__":
    for row in run():
        print(f"{row.name}: {row.ratio:.3f}x vs {row.baseline} (goal {row.goal}, "
              f"{'met' if row.ok else 'MISSED'}; {row.ours_s * 1e3:.1f} ms vs "
              f"{row.baseline_s * 1e3:.1f} ms)")
