"""Minimum-time timing (issue 14): exact limits, same points and ends, never slower than scaling."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

import scara_lab as sl
from scara_lab import methods
from scara_lab.trajectories import fastest
from scara_lab.trajectories.fastest import (FastestTimingError, GeometricPath, active_limits,
                                            best_virtual_points, fastest_timing, limit_usage,
                                            retime_path)

ROBOT = sl.Scara()
PATH = sl.example_path()
Q = sl.joint_path(PATH.t, PATH.poses, ROBOT)
T_FAST = PATH.t / 4                      # the example squeezed: uniform scaling must stretch it
TEXTBOOK = (np.array([0.0, 2.0, 3.0, 5.0]), np.array([0.0, 2 * np.pi, np.pi / 2, np.pi]))


def random_path(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Reachable random points one second apart, in joints (the library's generator)."""
    return sl.random_path(n, seed, ROBOT)


def dense_peaks(traj: PPoly, order: int) -> np.ndarray:
    """max |d^order q / dt^order| per joint from scipy alone: a dense grid, every knot,
    and the roots of the next derivative (scipy's PPoly.roots, not the course's code)."""
    pp = PPoly(traj.c, traj.x)
    d = pp.derivative(order)
    dd = d.derivative()
    grid = [np.linspace(traj.x[0], traj.x[-1], 200_001), traj.x]
    for j in range(traj.c.shape[2]):
        r = PPoly(dd.c[:, :, j], dd.x).roots(extrapolate=False)
        grid.append(r[np.isfinite(r)])
    ts = np.unique(np.concatenate(grid))
    # Each side of a knot: the derivative may jump there (the jerk of a cubic).
    vals = np.abs(np.concatenate([d(ts), d(np.nextafter(ts, -np.inf))]))
    vals = vals[np.isfinite(vals).all(axis=1)]
    return vals.max(axis=0)


def assert_exactly_within(traj: PPoly, robot=ROBOT, jerk=None) -> None:
    """Never above any limit, on an independent dense sample; the binding one within 1e-9."""
    assert sl.check_limits(traj, robot, jerk_limits=jerk) == []
    used = []
    for order, limit in ((1, robot.velocity_limits), (2, robot.acceleration_limits),
                         (3, None if jerk is None else np.broadcast_to(jerk, (4,)))):
        if limit is None:
            continue
        peak = dense_peaks(traj, order)
        assert np.all(peak <= limit), (order, peak / limit)
        used.append(np.max(peak / limit))
    assert max(used) >= 1.0 - 1e-9, used
    lo, hi = robot.joint_limits[:, 0], robot.joint_limits[:, 1]
    ts = np.linspace(traj.x[0], traj.x[-1], 100_001)
    pos = PPoly(traj.c, traj.x)(ts)
    assert np.all(pos >= lo - 1e-12) and np.all(pos <= hi + 1e-12)


def point_times(traj) -> np.ndarray:
    """The path points' times in a result (the knots minus any virtual ones)."""
    tv = traj.virtual_times
    return traj.x if tv is None else traj.x[~np.isin(traj.x, tv)]


# ----------------------------------------------------------------------------- exactness
@pytest.mark.parametrize("method, kwargs", [
    ("virtual", {}),
    ("natural", {}),
    ("virtual", {"fix_virtual": True}),
    ("virtual", {"jerk_limits": [150.0, 250.0, 60.0, 400.0]}),
])
def test_example_path_is_exactly_within_the_limits(method, kwargs):
    traj = fastest_timing(T_FAST, Q, ROBOT, method=method, **kwargs)
    assert traj.method == method
    assert_exactly_within(traj, jerk=kwargs.get("jerk_limits"))


def test_random_paths_are_exactly_within_the_limits_and_beat_uniform_scaling():
    for n, seed in ((3, 0), (8, 1), (12, 2)):
        t, q = random_path(n, seed)
        for method in ("virtual", "natural"):
            traj = fastest_timing(t, q, ROBOT, method=method)
            assert_exactly_within(traj)
            guess = methods.get(method)(t, q)
            assert traj.duration <= sl.scale_to_limits(guess, ROBOT).duration
            # Uniform scaling onto the limits (stretching or squeezing the guess).
            peaks = sl.peak_values(guess)
            s = max(np.max(peaks["velocity"] / ROBOT.velocity_limits),
                    np.sqrt(np.max(peaks["acceleration"] / ROBOT.acceleration_limits)))
            assert traj.parameters["fastest"]["uniform_duration"] == pytest.approx(
                s * guess.duration, rel=1e-9)
            assert traj.duration <= s * guess.duration


def test_never_slower_than_uniform_scaling_and_much_faster_on_the_example():
    for method in ("virtual", "natural"):
        uniform = sl.scale_to_limits(methods.get(method)(T_FAST, Q), ROBOT)
        traj = fastest_timing(T_FAST, Q, ROBOT, method=method)
        assert traj.duration <= 0.8 * uniform.duration
    # A guess that is already the optimum's times cannot get worse.
    best = fastest_timing(T_FAST, Q, ROBOT)
    again = fastest_timing(point_times(best), Q, ROBOT,
                           t_virtual=best.virtual_times)
    assert again.duration <= best.duration * (1 + 1e-6)


def test_two_points_natural_is_the_straight_line_at_the_speed_limit():
    # n = 2, natural: a straight line; its shortest time is max_j |Δq_j| / v_j (closed form).
    q = np.array([[0.0, 0.0, 0.05, 0.0], [1.2, -0.5, 0.15, 3.0]])
    traj = fastest_timing([0.0, 5.0], q, ROBOT, method="natural")
    expected = np.max(np.abs(q[1] - q[0]) / ROBOT.velocity_limits)
    assert traj.duration == pytest.approx(expected, rel=1e-10)
    assert traj.duration >= expected


def test_locally_optimal_no_nearby_timing_is_shorter():
    # Independent of the solver: move the interval lengths in random directions, stretch
    # each candidate uniformly onto the limits (closed form for rest-to-rest), compare.
    t, q = random_path(6, 3)
    traj = fastest_timing(t, q, ROBOT, method="natural")
    h = np.diff(traj.x)
    rng = np.random.default_rng(0)
    for _ in range(30):
        d = rng.normal(size=h.size)
        cand = sl.natural_spline(traj.x[0] + np.r_[0, np.cumsum(h * np.exp(0.02 * d))], q)
        peaks = sl.peak_values(cand)
        s = max(np.max(peaks["velocity"] / ROBOT.velocity_limits),
                np.sqrt(np.max(peaks["acceleration"] / ROBOT.acceleration_limits)))
        assert s * cand.duration >= traj.duration * (1 - 1e-7)


# ----------------------------------------------------------------------------- same path
def test_same_points_in_the_same_order_and_start_time():
    t, q = random_path(7, 4)
    t = t + 2.5
    for method in ("virtual", "natural"):
        traj = fastest_timing(t, q, ROBOT, method=method)
        tp = point_times(traj)
        assert tp.size == t.size and tp[0] == t[0] and np.all(np.diff(tp) > 0)
        np.testing.assert_allclose(traj(tp), q, atol=1e-12)
        if method == "virtual":
            ta, tb = traj.virtual_times
            assert tp[0] < ta < tp[1] and tp[-2] < tb < tp[-1]


def test_rest_to_rest_ends_of_the_virtual_method():
    traj = fastest_timing(T_FAST, Q, ROBOT)
    for nu in (1, 2):
        np.testing.assert_allclose(traj(traj.x[[0, -1]], nu), 0.0, atol=1e-10)


def test_given_end_conditions_are_kept():
    v0 = np.array([0.8, -0.5, 0.1, 1.0])
    vf = np.array([-0.3, 0.2, 0.0, -0.5])
    a0 = np.array([2.0, -3.0, 0.5, 1.0])
    af = np.array([-1.0, 1.0, 0.0, 2.0])
    traj = fastest_timing(T_FAST, Q, ROBOT, v0=v0, vf=vf, a0=a0, af=af)
    assert_exactly_within(traj)
    end = traj.x[[0, -1]]
    np.testing.assert_allclose(traj(end, 1), np.stack([v0, vf]), atol=1e-9)
    np.testing.assert_allclose(traj(end, 2), np.stack([a0, af]), atol=1e-9)
    for key, value in (("v0", v0), ("vf", vf), ("a0", a0), ("af", af)):
        np.testing.assert_allclose(traj.parameters[key], value)


def test_natural_ends_keep_zero_acceleration():
    traj = fastest_timing(T_FAST, Q, ROBOT, method="natural")
    np.testing.assert_allclose(traj(traj.x[[0, -1]], 2), 0.0, atol=1e-10)


def test_fixed_virtual_points_stay_at_their_fractions():
    traj = fastest_timing(T_FAST, Q, ROBOT, fix_virtual=True, t_virtual=[0.05, 0.70])
    tp, tv = point_times(traj), traj.virtual_times
    fa = (tv[0] - tp[0]) / (tp[1] - tp[0])
    fb = (tv[1] - tp[-2]) / (tp[-1] - tp[-2])
    assert fa == pytest.approx(0.05 / 0.15, rel=1e-9)
    assert fb == pytest.approx((0.70 - 0.6) / 0.15, rel=1e-9)
    np.testing.assert_allclose(traj.parameters["fastest"]["virtual_fractions"], [fa, fb])


def test_free_virtual_points_respect_their_bounds_and_jerk_moves_them_inside():
    free = fastest_timing(T_FAST, Q, ROBOT)
    fa, fb = free.parameters["fastest"]["virtual_fractions"]
    assert 0.05 - 1e-12 <= fa <= 0.95 + 1e-12 and 0.05 - 1e-12 <= fb <= 0.95 + 1e-12
    wider = fastest_timing(T_FAST, Q, ROBOT, virtual_bounds=(0.01, 0.99))
    assert wider.duration <= free.duration
    jerk = fastest_timing(T_FAST, Q, ROBOT, jerk_limits=200.0)
    fa, fb = jerk.parameters["fastest"]["virtual_fractions"]
    assert 0.06 < fa < 0.94 and 0.06 < fb < 0.94
    assert jerk.duration > free.duration


def test_two_points_virtual_keeps_both_virtual_points_in_order():
    q = np.array([[0.0, 0.5, 0.05, 0.0], [1.0, -0.5, 0.15, 2.0]])
    traj = fastest_timing([0.0, 1.0], q, ROBOT)
    assert_exactly_within(traj)
    x = traj.x
    assert x.size == 4 and np.all(np.diff(x) > 0)
    np.testing.assert_allclose(traj(x[[0, -1]]), q, atol=1e-12)


# ----------------------------------------------------------------------------- provenance
def test_provenance_says_which_limit_is_active_where():
    traj = fastest_timing(T_FAST, Q, ROBOT)
    info = traj.parameters["fastest"]
    assert info["solver"] == "SLSQP" and info["converged"] is True
    active = info["active"]
    assert active and all(set(a) == {"segment", "joint", "limit"} for a in active)
    usage = limit_usage(traj, ROBOT)
    for a in active:
        j = sl.JOINT_NAMES.index(a["joint"])
        if a["limit"] != "position":
            assert usage[a["limit"]][a["segment"], j] >= 1 - fastest.ACTIVE_RTOL
    # Every segment-joint pair at a limit is listed, and nothing else.
    listed = {(a["segment"], sl.JOINT_NAMES.index(a["joint"]), a["limit"]) for a in active}
    for name, u in usage.items():
        for s, j in zip(*np.nonzero(u >= 1 - 1e-6)):
            assert (s, j, name) in listed
        for s, j in zip(*np.nonzero(u < 0.999)):
            assert (s, j, name) not in listed
    # The method's own parameters are kept, and the whole header survives a file.
    assert traj.parameters["v0"] == [0.0] * 4 and len(traj.parameters["t_virtual"]) == 2


def test_the_result_goes_through_the_coefficient_file(tmp_path):
    traj = fastest_timing(T_FAST, Q, ROBOT)
    path = sl.write_coefficient_file(tmp_path / "c.txt", traj, robot=ROBOT)
    back = sl.read_coefficient_file(path, robot=ROBOT)
    np.testing.assert_array_equal(back.c, traj.c)
    assert back.parameters["fastest"]["active"] == traj.parameters["fastest"]["active"]


def test_position_limit_reached_between_points_is_reported():
    # The quill stays low (1 cm above its lowest position) over three points: timed fast,
    # the spline would dip below the stroke between them; the joint limit binds instead.
    q = np.zeros((5, 4))
    q[:, 0] = [0.0, 0.5, 1.0, 1.5, 2.0]
    q[:, 2] = [0.15, 0.01, 0.01, 0.01, 0.15]
    q[:, 3] = [0.0, 1.0, 2.0, 1.0, 0.0]
    traj = fastest_timing(np.arange(5.0), q, ROBOT)
    assert_exactly_within(traj)
    act = active_limits(traj, ROBOT)
    low = [s for s, j, what in act if what == "position"]
    assert low and all(j == 2 for s, j, what in act if what == "position")
    peaks = sl.peak_values(traj, per_segment=True)
    np.testing.assert_allclose(peaks["position_min"][low, 2], 0.0, atol=1e-8)
    assert {"segment": low[0], "joint": "d3", "limit": "position"} in \
        traj.parameters["fastest"]["active"]
    # Without the stroke's end the same path is faster and dips below it.
    loose = sl.Scara(joint_limits=[[-2.5, 2.5], [-2.6, 2.6], [-1.0, 1.0], [-6.0, 6.0]])
    free = fastest_timing(np.arange(5.0), q, loose)
    assert free.duration < traj.duration and sl.peak_values(free)["position_min"][2] < -1e-4


def test_a_guess_that_leaves_the_joint_limits_is_still_retimed():
    # The quill dips 1 m below its stroke between two low points held 2.8 s apart: no uniform
    # scale fixes positions, but other times do.
    q = np.zeros((4, 4))
    q[:, 0] = [0.0, 0.3, 0.6, 0.9]
    q[:, 2] = [0.15, 0.002, 0.002, 0.15]
    t = np.array([0.0, 0.2, 3.0, 3.2])
    guess = sl.virtual_point_spline(t, q)
    assert any(v.quantity == "position" for v in sl.check_limits(guess, ROBOT))
    traj = fastest_timing(t, q, ROBOT)
    assert_exactly_within(traj)
    assert traj.parameters["fastest"]["uniform_duration"] is None
    np.testing.assert_allclose(traj(point_times(traj)), q, atol=1e-12)


def test_deterministic():
    a = fastest_timing(T_FAST, Q, ROBOT)
    b = fastest_timing(T_FAST, Q, ROBOT)
    np.testing.assert_array_equal(a.c, b.c)
    np.testing.assert_array_equal(a.x, b.x)


# ----------------------------------------------------------------------------- the registry
def test_works_for_a_method_registered_at_run_time():
    def build(t, q, v0=0.0, vf=0.0):
        cs = CubicSpline(t, q, bc_type=((1, np.broadcast_to(v0, q.shape[1:])),
                                         (1, np.broadcast_to(vf, q.shape[1:]))))
        return PPoly(cs.c, cs.x)

    clamped = dataclasses.replace(
        methods.get("natural"), name="clamped-fastest", label="clamped", build=build,
        conditions=(methods.Condition("v0", "end", 0.0, "velocity", "start velocity"),
                    methods.Condition("vf", "end", 0.0, "velocity", "end velocity")))
    methods.register(clamped)
    try:
        assert "clamped-fastest" in fastest.retimable_methods()
        traj = fastest_timing(T_FAST, Q, ROBOT, method="clamped-fastest")
        assert traj.method == "clamped-fastest"
        assert_exactly_within(traj)
        np.testing.assert_allclose(traj(traj.x[[0, -1]], 1), 0.0, atol=1e-10)
        assert traj.duration <= sl.scale_to_limits(clamped(T_FAST, Q), ROBOT).duration
    finally:
        methods.unregister("clamped-fastest")


PER_POINT = ("hermite", "heuristic", "quintic")


def test_every_spline_method_of_the_registry_can_be_retimed():
    assert set(fastest.retimable_methods()) >= {"natural", "virtual", *PER_POINT}
    assert {"trapezoidal", "parabolic_blends"}.isdisjoint(fastest.retimable_methods())


@pytest.mark.parametrize("method", PER_POINT)
def test_per_point_methods_are_exactly_within_the_limits(method):
    for t, q in ((T_FAST, Q), random_path(8, 1)):
        traj = fastest_timing(t, q, ROBOT, method=method)
        assert traj.method == method and traj.degree == (5 if method == "quintic" else 3)
        assert_exactly_within(traj)
        np.testing.assert_allclose(traj(traj.x), q, atol=1e-12)        # through every point
        np.testing.assert_allclose(traj(traj.x[[0, -1]], 1), 0.0, atol=1e-10)   # at rest
        guess = methods.get(method)(t, q)
        assert traj.duration <= sl.scale_to_limits(guess, ROBOT).duration


def test_imposed_velocities_and_accelerations_at_the_points_are_kept():
    qd = np.full_like(Q, np.nan)
    qd[[0, -1]] = 0.0
    qd[2] = [0.5, -0.3, 0.05, 0.4]
    qdd = np.full_like(Q, np.nan)
    qdd[2] = [1.0, -2.0, 0.1, 3.0]
    hermite = fastest_timing(T_FAST, Q, ROBOT, method="hermite", qd=qd)
    quintic = fastest_timing(T_FAST, Q, ROBOT, method="quintic", qd=qd, qdd=qdd)
    for traj in (hermite, quintic):
        assert_exactly_within(traj)
        np.testing.assert_allclose(traj(traj.x[2], 1), qd[2], atol=1e-10)
    np.testing.assert_allclose(quintic(quintic.x[2], 2), qdd[2], atol=1e-9)
    # An imposed velocity beyond a limit is refused by name, with the point.
    qd[3] = [0.0, 5.5, 0.0, 0.0]
    with pytest.raises(FastestTimingError, match=r"`qd\[3, 1\]` = 5.5 is not below theta2's "
                                                 r"velocity limit 5"):
        fastest_timing(T_FAST, Q, ROBOT, method="hermite", qd=qd)


def test_methods_it_does_not_apply_to_are_refused_by_name():
    with pytest.raises(ValueError, match="'trapezoidal' method.*times itself from the robot"):
        fastest_timing(T_FAST, Q, ROBOT, method="trapezoidal")
    with pytest.raises(ValueError, match="'parabolic_blends' method.*times itself from the robot"):
        fastest_timing(T_FAST, Q, ROBOT, method="parabolic_blends")
    near = dataclasses.replace(methods.get("natural"), name="near-points", interpolates=False)
    told = dataclasses.replace(methods.get("natural"), name="told-not", retimable=False)
    methods.register(near)
    methods.register(told)
    try:
        with pytest.raises(ValueError, match="'near-points'.*does not pass through the points"):
            fastest_timing(T_FAST, Q, ROBOT, method="near-points")
        with pytest.raises(ValueError, match="'told-not'.*retimable=False"):
            fastest_timing(T_FAST, Q, ROBOT, method="told-not")
        assert {"near-points", "told-not", "trapezoidal"}.isdisjoint(fastest.retimable_methods())
    finally:
        methods.unregister("near-points")
        methods.unregister("told-not")
    with pytest.raises(ValueError, match="`retimable` must be True, False or None"):
        dataclasses.replace(methods.get("natural"), retimable="yes")


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, match", [
    (dict(jerk_limits=[1.0, 2.0, -1.0, 3.0]), r"`jerk_limits` must be positive.*`jerk_limits\[2\]`"),
    (dict(jerk_limits=[1.0, 2.0]), "`jerk_limits` must be a scalar or have one value per joint"),
    (dict(virtual_bounds=(0.5, 0.2)), "`virtual_bounds` must be two fractions"),
    (dict(fix_virtual="no"), "`fix_virtual` must be True or False"),
    (dict(method="cubic"), "`method` must be one of"),
    (dict(t_virtual=[0.5, 0.6]), r"`t_virtual\[0\]` = 0.5 must lie strictly inside"),
    (dict(qd=[0.0]), "`qd`: the 'virtual' method"),
    (dict(robot="scara"), "`robot` must be a scara_lab.Scara"),
])
def test_bad_arguments_are_named(kwargs, match):
    kwargs = {"robot": ROBOT, **kwargs}
    with pytest.raises(ValueError, match=match):
        fastest_timing(T_FAST, Q, **kwargs)


def test_bad_paths_are_named():
    with pytest.raises(ValueError, match="`q` must have shape \\(n, 4\\)"):
        fastest_timing([0, 1, 2], [0.0, 1.0, 2.0], ROBOT)
    with pytest.raises(ValueError, match="`t` must be strictly increasing"):
        fastest_timing([0, 2, 1], Q[:3], ROBOT)
    with pytest.raises(ValueError, match="`q` does not move"):
        fastest_timing([0, 1, 2], np.tile(Q[0], (3, 1)), ROBOT)
    q = Q.copy()
    q[2, 1] = 3.0
    with pytest.raises(sl.UnreachableError, match="point 2: theta2"):
        fastest_timing(PATH.t, q, ROBOT)


def test_infeasible_limits_are_reported_never_returned():
    # An end velocity beyond the limit: no timing can keep it.
    with pytest.raises(FastestTimingError, match=r"`v0\[0\]` = 4 is not below theta1's velocity "
                                                 r"limit 3: no timing can meet it"):
        fastest_timing(T_FAST, Q, ROBOT, v0=[4.0, 0.0, 0.0, 0.0])
    assert issubclass(FastestTimingError, ValueError)
    # The quill rests at its lowest position, stays there for the next point and then rises:
    # a natural spline dips below the stroke between the first two points, however timed.
    q = np.zeros((3, 4))
    q[:, 0] = [0.0, 0.5, 1.0]
    q[:, 2] = [0.0, 0.0, 0.1]
    with pytest.raises(FastestTimingError, match="no timing of the 'natural' method.*d3 position"):
        fastest_timing([0.0, 1.0, 2.0], q, ROBOT, method="natural")


# ----------------------------------------------------------------------------- virtual points
def test_textbook_virtual_points():
    t, q = TEXTBOOK
    mid = sl.virtual_point_spline(t, q)
    book = sl.virtual_point_spline(t, q, t_virtual=[0.5, 4.5])
    # The textbook's numbers, on a dense sample (scipy only).
    assert dense_peaks(PPoly(mid.c[:, :, None], mid.x), 2)[0] == pytest.approx(20.1, abs=0.05)
    assert dense_peaks(PPoly(book.c[:, :, None], book.x), 2)[0] == pytest.approx(15.7, abs=0.05)
    best = best_virtual_points(t, q)
    peak = dense_peaks(PPoly(best.c[:, :, None], best.x), 2)[0]
    assert peak <= dense_peaks(PPoly(book.c[:, :, None], book.x), 2)[0]
    assert best.parameters["best_virtual_points"]["value"] == pytest.approx(peak, rel=1e-6)
    np.testing.assert_array_equal(point_times(best), t)
    np.testing.assert_allclose(best(t), q, atol=1e-12)


def test_best_virtual_points_for_the_shortest_scaled_duration():
    best = best_virtual_points(T_FAST, Q, "duration", ROBOT)
    np.testing.assert_array_equal(point_times(best), T_FAST)
    value = best.parameters["best_virtual_points"]["value"]
    scaled = sl.scale_to_limits(best, ROBOT)
    assert scaled.duration == pytest.approx(value, rel=1e-9)
    assert value <= sl.scale_to_limits(sl.virtual_point_spline(T_FAST, Q), ROBOT).duration
    assert fastest_timing(T_FAST, Q, ROBOT).duration <= value


def test_best_virtual_points_refuses_a_method_without_them():
    with pytest.raises(ValueError, match="'natural' method.*has no virtual points"):
        best_virtual_points(*TEXTBOOK, method="natural")
    with pytest.raises(ValueError, match='`objective` must be "peak_acceleration" or "duration"'):
        best_virtual_points(*TEXTBOOK, objective="jerk")
    with pytest.raises(ValueError, match="shape \\(n, 4\\) for objective=\"duration\""):
        best_virtual_points(*TEXTBOOK, objective="duration")


# ----------------------------------------------------------------------------- TOPP bridge
def test_retime_path_matches_an_independent_composition():
    # A hand-made constant-acceleration profile on the virtual-point spline.
    spline = sl.virtual_point_spline(PATH.t, Q)
    s = np.linspace(0.0, 3.0, 41)
    sd = 0.5 + 0.4 * np.sin(s)
    sd[0] = 0.0
    timed = retime_path(GeometricPath(spline), s, sd)
    assert timed.c.shape[0] - 1 == 6
    # Independently: t(s) from the trapezoid rule in 1/ṡ, then s(t) by bisection.
    dt = 2 * np.diff(s) / (sd[:-1] + sd[1:])
    tk = np.r_[0, np.cumsum(dt)]
    assert timed.x[-1] == pytest.approx(tk[-1], rel=1e-14)
    rng = np.random.default_rng(1)
    for tt in rng.uniform(0, tk[-1], 50):
        k = min(np.searchsorted(tk, tt, side="right") - 1, s.size - 2)
        u = (sd[k + 1] ** 2 - sd[k] ** 2) / (2 * (s[k + 1] - s[k]))
        tau = tt - tk[k]
        ss = s[k] + sd[k] * tau + 0.5 * u * tau ** 2
        np.testing.assert_allclose(timed(tt), spline(ss), atol=1e-12)
        np.testing.assert_allclose(timed(tt, 1), spline(ss, 1) * (sd[k] + u * tau), atol=1e-10)


def test_retime_path_refuses_bad_profiles():
    spline = sl.virtual_point_spline(PATH.t, Q)
    with pytest.raises(ValueError, match="`sd` must not be negative"):
        retime_path(spline, [0, 1.5, 3], [0, -1, 0])
    with pytest.raises(ValueError, match=r"`sd\[0\]` and `sd\[1\]` are both zero"):
        retime_path(spline, [0, 1.5, 3], [0, 0, 1])
    with pytest.raises(ValueError, match="must run from the path's start"):
        retime_path(spline, [0, 1.5], [0, 1])


def test_toppra_output_measured_exactly():
    ta = pytest.importorskip("toppra")
    spline = sl.virtual_point_spline(T_FAST, Q)
    path = GeometricPath(spline)
    vl = np.c_[-ROBOT.velocity_limits, ROBOT.velocity_limits]
    al = np.c_[-ROBOT.acceleration_limits, ROBOT.acceleration_limits]
    inst = ta.algorithm.TOPPRA([ta.constraint.JointVelocityConstraint(vl),
                                ta.constraint.JointAccelerationConstraint(al)], path,
                               parametrizer="ParametrizeConstAccel")
    out = inst.compute_trajectory(0, 0)
    data = inst.problem_data
    timed = retime_path(path, data.gridpoints, data.sd_vec)
    assert timed.x[-1] == pytest.approx(out.duration, rel=1e-12)
    ts = np.linspace(0, out.duration, 4001)
    for order in (0, 1, 2):
        np.testing.assert_allclose(timed(ts, order), out(ts, order), atol=1e-8)
    # toppra's own output overshoots the acceleration limits; the exact peak is the true one.
    peaks = sl.peak_values(timed)
    sampled = np.abs(out(np.linspace(0, out.duration, 200_001), 2)).max(axis=0)
    assert np.all(peaks["acceleration"] >= sampled * (1 - 1e-12))
    np.testing.assert_allclose(peaks["acceleration"], sampled, rtol=1e-4)
    assert np.max(peaks["acceleration"] / ROBOT.acceleration_limits) > 1.0
    ours = fastest_timing(T_FAST, Q, ROBOT)
    assert ours.duration < 1.2 * out.duration
