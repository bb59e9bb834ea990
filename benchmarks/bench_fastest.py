"""Minimum-time timing (issue 14) against toppra and against uniform scaling, same paths and limits.

1. Duration of ``fastest_timing(..., method="virtual")`` over toppra's rest-to-rest duration
   (TOPP-RA, constant-acceleration output, its default grid) on the same geometric path: the
   virtual-point spline through the points at their given times, handed to toppra as a path
   (``GeometricPath``), with the robot's joint velocity and acceleration limits.  Goal: at most
   1.10x, with zero limit violations for ours (``check_limits``) and toppra's overshoot, measured
   exactly from its output (``retime_path`` and ``peak_values``), printed beside it.  Per path,
   and their geometric mean.
2. The same duration over ``scale_to_limits`` of the virtual-point spline (expected <= 0.70x).
3. Solve time for 5, 10 and 20 points, against toppra's on the same path (information) and a
   3 s budget ("at most a few seconds for 20 points").

The paths: the README's example path squeezed to a quarter of its duration, and five random
8-point paths (seeds 0-4) of reachable Cartesian points inside the quill's stroke, one second
apart; for the solve times, random paths of 5, 10 and 20 points.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from _common import Row
import scara_lab as sl
from scara_lab.trajectories.fastest import GeometricPath, retime_path

GOAL_TOPPRA = 1.10
GOAL_UNIFORM = 0.70
BUDGET_S = 3.0


def random_path(n: int, seed: int, robot: sl.Scara) -> tuple[np.ndarray, np.ndarray]:
    """Reachable random points one second apart (the library's generator, as the tests use)."""
    return sl.random_path(n, seed, robot)


def toppra_timing(spline, robot: sl.Scara, parametrizer: str = "ParametrizeConstAccel"):
    """toppra on the spline's geometric path, rest to rest: (duration, exact output, its object)."""
    import toppra as ta
    logging.getLogger("toppra").setLevel(logging.ERROR)
    path = GeometricPath(spline)
    limits = [ta.constraint.JointVelocityConstraint(
                  np.c_[-robot.velocity_limits, robot.velocity_limits]),
              ta.constraint.JointAccelerationConstraint(
                  np.c_[-robot.acceleration_limits, robot.acceleration_limits])]
    instance = ta.algorithm.TOPPRA(limits, path, parametrizer=parametrizer)
    out = instance.compute_trajectory(0, 0)
    if out is None:
        raise RuntimeError(f"toppra failed: {instance.problem_data.return_code}")
    data = instance.problem_data
    exact = (retime_path(path, data.gridpoints, data.sd_vec)
             if parametrizer == "ParametrizeConstAccel" else out.cspl)
    return float(out.duration), exact, out


def overshoot(traj, robot: sl.Scara) -> tuple[float, float]:
    """Exact peak over limit, minus 1, of velocity and acceleration (the worst joint)."""
    peaks = sl.peak_values(traj)
    return (float(np.max(peaks["velocity"] / robot.velocity_limits)) - 1.0,
            float(np.max(peaks["acceleration"] / robot.acceleration_limits)) - 1.0)


def benchmark_paths(robot: sl.Scara):
    path = sl.example_path()
    yield "example path / 4", path.t / 4, sl.joint_path(path.t, path.poses, robot)
    for seed in range(5):
        yield (f"random 8 points, seed {seed}", *random_path(8, seed, robot))


def run(quick: bool = False) -> list[Row]:
    robot = sl.Scara()
    rows: list[Row] = []
    vs_toppra, vs_uniform, violations = [], [], 0
    for name, t, q in benchmark_paths(robot):
        ours = sl.fastest_timing(t, q, robot, method="virtual")
        bad = sl.check_limits(ours, robot)
        violations += len(bad)
        v_ours, a_ours = overshoot(ours, robot)
        spline = sl.virtual_point_spline(t, q)
        d_toppra, exact, _ = toppra_timing(spline, robot)
        v_t, a_t = overshoot(exact, robot)
        _, exact_spline, _ = toppra_timing(spline, robot, "ParametrizeSpline")
        v_s, a_s = overshoot(exact_spline, robot)
        # toppra's own output stretched uniformly until it is within its limits.
        feasible = d_toppra * max(1.0 + v_t, np.sqrt(1.0 + a_t), 1.0)
        ratio = ours.duration / d_toppra
        vs_toppra.append(ratio)
        rows.append(Row(
            f"duration: fastest_timing(virtual) / toppra, {name}", "toppra rest-to-rest, same path",
            ratio, f"<= {GOAL_TOPPRA:g}x", ratio <= GOAL_TOPPRA, ours.duration, d_toppra,
            f"ours: {len(bad)} violations, peak/limit - 1 = {max(v_ours, a_ours):+.1e}; "
            f"toppra overshoot (exact): const-accel output v {v_t:+.2%} a {a_t:+.2%}, "
            f"spline output v {v_s:+.2%} a {a_s:+.2%}; against toppra stretched onto its "
            f"limits ({feasible:.3f} s): {ours.duration / feasible:.3f}x"))
        uniform = sl.scale_to_limits(spline, robot)
        r = ours.duration / uniform.duration
        vs_uniform.append(r)
        rows.append(Row(f"duration: fastest_timing(virtual) / scale_to_limits, {name}",
                        "scale_to_limits(virtual_point_spline)", r, f"<= {GOAL_UNIFORM:g}x",
                        r <= GOAL_UNIFORM, ours.duration, uniform.duration))
    mean_t = float(np.exp(np.mean(np.log(vs_toppra))))
    rows.append(Row(f"duration: fastest_timing / toppra, geometric mean of {len(vs_toppra)} paths",
                    "toppra rest-to-rest, same path", mean_t, f"<= {GOAL_TOPPRA:g}x",
                    mean_t <= GOAL_TOPPRA,
                    detail=f"per path {min(vs_toppra):.3f}-{max(vs_toppra):.3f}x"))
    mean_u = float(np.exp(np.mean(np.log(vs_uniform))))
    rows.append(Row(f"duration: fastest_timing / scale_to_limits, geometric mean of "
                    f"{len(vs_uniform)} paths", "scale_to_limits(virtual_point_spline)", mean_u,
                    f"<= {GOAL_UNIFORM:g}x", mean_u <= GOAL_UNIFORM,
                    detail=f"per path {min(vs_uniform):.3f}-{max(vs_uniform):.3f}x"))
    rows.append(Row("limit violations of fastest_timing on every path above (check_limits)",
                    "none allowed", float(violations), "== 0", violations == 0))

    repeat = 1 if quick else 3
    for n in (5, 10, 20):
        t, q = random_path(n, 100 + n, robot)
        spline = sl.virtual_point_spline(t, q)
        ours_s, toppra_s = [], []
        for i in range(repeat):
            pair = [("ours", lambda: sl.fastest_timing(t, q, robot, method="virtual"), ours_s),
                    ("toppra", lambda: toppra_timing(spline, robot), toppra_s)]
            for _, fn, bucket in (pair if i % 2 == 0 else pair[::-1]):
                t0 = time.perf_counter()
                fn()
                bucket.append(time.perf_counter() - t0)
        mine, theirs = float(np.median(ours_s)), float(np.median(toppra_s))
        rows.append(Row(f"solve time: fastest_timing(virtual), n = {n} points",
                        f"{BUDGET_S:g} s budget", mine / BUDGET_S, "<= 1x", mine <= BUDGET_S,
                        mine, BUDGET_S, f"toppra on the same path: {theirs * 1e3:.0f} ms "
                                        f"({mine / theirs:.0f}x)"))
    return rows


if __name__ == "__main__":
    from run import table
    print(table(run()))
