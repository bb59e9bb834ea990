"""The simulated controller against real time (issue 4).

A 10 s trajectory (the virtual-point spline through the example path,
stretched to 10 s) runs through :func:`scara_lab.robot_side.controller.execute` at
1 kHz: the every-event task, the supervisor, the PD servo and the
rigid-body robot, 10 000 ticks plus the stop.  The arm starts at the
trajectory's start, so no approach move is added.

Ratio: **simulated seconds per wall-clock second** (how many times faster
than real time), the median of several runs.  Goal: >= 50x, for a
coefficient file (cubics evaluated online every tick), for a reference
file (one row per tick, read from disk), and for a quintic trajectory run
from its PPoly (6 coefficients per joint evaluated online every tick; the
same knots, velocities and accelerations as the spline).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from scipy.interpolate import BPoly, PPoly

from _common import Row
from scara_lab import example_path, joint_path, time_scaled, virtual_point_spline
from scara_lab.robot_side.controller import execute
from scara_lab.controller_files.files import write_coefficient_file, write_reference_file

GOAL = 50.0


def _trajectory(duration: float = 10.0):
    path = example_path()
    q = joint_path(path.t, path.poses)
    traj = virtual_point_spline(path.t, q)
    return time_scaled(traj, duration / traj.duration)


def _quintic(traj) -> PPoly:
    """The quintic through the spline's knots with its velocities and accelerations there."""
    t = traj.x
    y = np.stack([traj(t), traj(t, 1), traj(t, 2)], axis=1)
    return PPoly.from_bernstein_basis(BPoly.from_derivatives(t, y))


def _measure(source, q0, repeat: int) -> tuple[float, float, object]:
    execute(source, q_initial=q0)                      # warm-up
    walls, sims = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run = execute(source, q_initial=q0)
        walls.append(time.perf_counter() - t0)
        sims.append(float(run.time[-1] + 1e-3))
    return statistics.median(walls), statistics.median(sims), run


def run(quick: bool = False) -> list[Row]:
    traj = _trajectory()
    q0 = traj(traj.x[0])
    repeat = 3 if quick else 7
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        coef = Path(tmp, "bench.coef")
        ref = Path(tmp, "bench.ref")
        write_coefficient_file(coef, traj)
        write_reference_file(ref, traj)
        for label, source in (("coefficient file (cubics online)", coef),
                              ("reference file (10 001 rows)", ref),
                              ("quintic PPoly (6 coefficients online)", _quintic(traj))):
            wall, sim, record = _measure(source, q0, repeat)
            ratio = sim / wall
            rows.append(Row(
                name=f"execute, 10 s at 1 kHz, {label}",
                baseline="real time: ratio = simulated s / wall s",
                ratio=ratio, goal=f">= {GOAL:g}x", ok=ratio >= GOAL and record.completed,
                ours_s=wall, baseline_s=sim,
                detail=f"{record.time.size} ticks, {1e6 * wall / record.time.size:.1f} us/tick, "
                       f"completed={record.completed}"))
    return rows


if __name__ == "__main__":          # pragma: no cover
    for row in run(quick=True):
        print(row)
