"""The method registry, and a method registered at run time going through every consumer."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PPoly

import scara_lab
from scara_lab import (ComparisonModel, Scara, TeachInModel, check_limits, example_path,
                       joint_path, methods, plan_trajectory, read_coefficient_file,
                       read_reference_file, scale_to_limits, time_scaled, write_coefficient_file,
                       write_reference_file)
from scara_lab.__main__ import main
from scara_lab.robot_side.controller import execute

PATH = example_path()
ROBOT = Scara()
Q = joint_path(PATH.t, PATH.poses, ROBOT)


@pytest.fixture
def clamped():
    """A method made at run time: scipy's clamped cubic spline with end velocities v0, vf.

    Built with ``dataclasses.replace`` from the natural spline, as the issue asks; its
    build returns a bare scipy PPoly (the registry attaches the provenance).
    """
    def build(t, q, v0=0.0, vf=0.0):
        v0, vf = np.broadcast_to(v0, q.shape[1:]), np.broadcast_to(vf, q.shape[1:])
        cs = CubicSpline(t, q, bc_type=((1, v0), (1, vf)))
        return PPoly(cs.c, cs.x)

    method = dataclasses.replace(
        methods.get("natural"), name="clamped", label="clamped spline", build=build,
        color="C4", conditions=(methods.Condition("v0", "end", 0.0, "velocity", "start velocity"),
                                methods.Condition("vf", "end", 0.0, "velocity", "end velocity")))
    methods.register(method)
    yield method
    methods.unregister("clamped")


# ---------------------------------------------------------------------------- registry
def test_first_entries_in_registration_order():
    assert methods.names()[:3] == ("natural", "virtual", "trapezoidal")
    assert scara_lab.methods is methods
    import scara_lab.methods as direct
    assert direct is methods


def test_a_taken_name_is_refused_and_replace_allows_it():
    natural = methods.get("natural")
    with pytest.raises(ValueError, match="'natural' is already registered"):
        methods.register(natural)
    assert methods.register(natural, replace=True) is natural
    assert methods.names()[0] == "natural"


def test_an_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match="must be one of 'natural', 'virtual', 'trapezoidal'.*"
                                         "got 'cubic'"):
        methods.get("cubic")
    with pytest.raises(ValueError, match="must be one of"):
        methods.get(["natural"])


@pytest.mark.parametrize("bad, match", [
    (dict(name="two words"), "one word"),
    (dict(build="natural_spline"), "`build` must be callable"),
    (dict(conditions=("v0",)), "Condition objects"),
    (dict(parameter_quantities={"d": "minutes"}), "quantity 'minutes'"),
])
def test_a_malformed_method_is_refused(bad, match):
    with pytest.raises(ValueError, match=match):
        dataclasses.replace(methods.get("natural"), **bad)


def test_condition_shapes_and_quantities_are_checked():
    with pytest.raises(ValueError, match="`shape` of condition 'x'"):
        methods.Condition("x", "somewhere", 0.0, "velocity")
    with pytest.raises(ValueError, match="`quantity` of condition 'x'"):
        methods.Condition("x", "end", 0.0, "speed")
    c = methods.Condition("qd", "per_point", None, "velocity")
    out = c.check([[0.0] * 4, [np.nan] * 4, [1.0] * 4], 3, (4,))
    assert out.shape == (3, 4) and np.isnan(out[1]).all()
    with pytest.raises(ValueError, match="`qd` must have one row per time"):
        c.check(np.zeros((2, 4)), 3, (4,))


def test_virtual_method_declares_its_conditions():
    m = methods.get("virtual")
    assert m.condition_names == ("v0", "vf", "a0", "af", "t_virtual")
    assert m.condition("t_virtual").quantity == "time"
    assert methods.accepting("v0")[0] == "virtual"
    with pytest.raises(ValueError, match="the 'virtual' method .* takes `v0`"):
        m.condition("qd")


def test_time_scaling_follows_the_declared_quantities():
    traj = plan_trajectory(PATH.t, Q, "virtual", v0=[0.1, 0.0, 0.0, 0.2], a0=[1.0, 0, 0, 0])
    slow = time_scaled(traj, 2.0)
    assert slow.parameters["v0"] == pytest.approx([0.05, 0.0, 0.0, 0.1])
    assert slow.parameters["a0"] == pytest.approx([0.25, 0, 0, 0])
    t0 = PATH.t[0]
    assert slow.parameters["t_virtual"] == pytest.approx(
        (t0 + 2.0 * (np.array(traj.parameters["t_virtual"]) - t0)).tolist())
    # The scaled parameters rebuild the scaled trajectory: scaling is exact.
    again = plan_trajectory(t0 + 2.0 * (PATH.t - t0), Q, "virtual",
                            **{k: slow.parameters[k] for k in ("v0", "vf", "a0", "af",
                                                               "t_virtual")})
    t = np.linspace(slow.x[0], slow.x[-1], 777)
    np.testing.assert_allclose(again(t), slow(t), atol=1e-12)
    trap = time_scaled(plan_trajectory(PATH.t, Q, "trapezoidal"), 3.0)
    assert trap.parameters["durations"] == pytest.approx((3.0 * np.diff(PATH.t)).tolist())


def test_time_scaled_refuses_a_zero_or_negative_factor():
    traj = plan_trajectory(PATH.t, Q, "natural")
    for s in (0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="`s` must be"):
            time_scaled(traj, s)


# ---------------------------------------------------------------------------- provenance
def test_provenance_survives_derivatives():
    traj = plan_trajectory(PATH.t, Q, "virtual")
    d = traj.derivative()
    assert d.method == "virtual" and d.parameters == traj.parameters
    assert d.derivative_order == 1 and d.degree == 2
    assert d.virtual_positions is None and d.virtual_times is not None
    back = d.antiderivative()
    assert back.derivative_order == 0 and back.method == "virtual"
    # What scipy builds by itself is honest about not being the method's result.
    other = scara_lab.Trajectory.from_bernstein_basis(
        __import__("scipy").interpolate.BPoly.from_power_basis(traj))
    assert other.method == "piecewise-cubic" and other.parameters == {}
    assert "virtual, derivative 1" in repr(d)


def test_trajectories_are_built_through_validated_paths():
    with pytest.raises(ValueError):
        scara_lab.Trajectory(np.zeros((4, 2, 4)), [0.0, 2.0, 1.0])     # decreasing breaks
    with pytest.raises(ValueError):
        scara_lab.Trajectory(np.zeros((4, 2, 4)), [0.0, 1.0])          # wrong count


# ---------------------------------------------------------------------------- end to end
def test_a_method_registered_at_run_time_goes_end_to_end(clamped, tmp_path):
    v0 = np.array([0.2, -0.1, 0.0, 0.3])
    # plan
    traj = plan_trajectory(PATH.t, Q, "clamped", v0=v0)
    assert traj.method == "clamped" and traj.label == "clamped spline"
    assert traj.parameters["v0"] == pytest.approx(v0.tolist())
    np.testing.assert_allclose(traj(PATH.t[0], 1), v0, atol=1e-12)
    np.testing.assert_allclose(traj(PATH.t), Q, atol=1e-12)
    # limits and scaling
    scaled = scale_to_limits(traj, ROBOT)
    assert check_limits(scaled, ROBOT) == []
    assert scaled.parameters["v0"] == pytest.approx((v0 / scaled.parameters["time_scale"]).tolist())
    # both files, written and read back
    ref = read_reference_file(write_reference_file(tmp_path / "r.txt", scaled))
    assert ref.method == "clamped"
    coef = read_coefficient_file(write_coefficient_file(tmp_path / "c.txt", scaled))
    assert coef.method == "clamped" and coef.parameters == scaled.parameters
    # the simulated robot executes both files
    for path in (tmp_path / "r.txt", tmp_path / "c.txt"):
        run = execute(path)
        assert run.completed, run.events[-1]
    # the apps' models
    model = ComparisonModel(methods=("virtual", "clamped"), v0=v0)
    ro = model.result.readouts["clamped"]
    assert ro.v_start == pytest.approx(v0[0], abs=1e-12)
    assert model.takes("v0") == ("virtual", "clamped")
    teach = TeachInModel(method="clamped")
    assert teach.result.trajectory.method == "clamped"
    teach.set_method("natural")
    assert teach.method == "natural"


def test_the_command_line_sees_methods_registered_before_it_runs(clamped, tmp_path, capsys):
    status = main(["plan", "--method", "clamped", "--scale-to-limits", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "clamped method" in out
    assert read_coefficient_file(tmp_path / "coefficients.txt").method == "clamped"
    main(["plan", "--help"])
    assert "clamped" in capsys.readouterr().out


def test_comparison_of_three_methods(clamped):
    model = ComparisonModel(methods=("natural", "virtual", "clamped"))
    r = model.result
    assert r.methods == ("natural", "virtual", "clamped")
    assert set(r.trajectories) == set(r.readouts) == set(r.curves) == set(r.methods)
    assert r.virtual_method == "virtual"
    model.set_methods(("natural", "trapezoidal"))
    assert model.result.virtual_method is None and model.result.virtual_positions is None
    assert model.result.readouts["trapezoidal"].duration >= PATH.t[-1] - PATH.t[0]
    with pytest.raises(ValueError, match="two or more"):
        model.set_methods(("natural",))
    with pytest.raises(ValueError, match="must be one of"):
        model.set_methods(("natural", "cubic"))
    assert model.methods == ("natural", "trapezoidal")


@pytest.fixture
def minimum_jerk():
    """A quintic-degree method made at run time: rest-to-rest quintics through the points.

    Each segment is the minimum-jerk polynomial between two points with zero velocity and
    acceleration at both ends, built with scipy's BPoly.from_derivatives (a bare PPoly).
    """
    from scipy.interpolate import BPoly

    def build(t, q):
        zeros = np.zeros_like(q)
        bp = BPoly.from_derivatives(t, np.stack([q, zeros, zeros], axis=1))
        return PPoly.from_bernstein_basis(bp)

    method = methods.register(dataclasses.replace(
        methods.get("natural"), name="minimum_jerk", label="minimum-jerk quintics", build=build,
        color="C9"))
    yield method
    methods.unregister("minimum_jerk")


def test_a_quintic_method_registered_at_run_time_goes_through_the_files_and_execute(
        minimum_jerk, tmp_path, capsys):
    traj = scale_to_limits(plan_trajectory(PATH.t, Q, "minimum_jerk"), ROBOT)
    assert traj.degree == 5 and traj.method == "minimum_jerk"
    np.testing.assert_allclose(traj(traj.x[[0, -1]]), Q[[0, -1]], atol=1e-12)
    np.testing.assert_allclose(traj(traj.x, 1), 0.0, atol=1e-9)        # it stops at every point
    assert check_limits(traj, ROBOT) == []
    # The coefficient file grows to six coefficients per joint and reads back bit for bit.
    path = write_coefficient_file(tmp_path / "c.txt", traj)
    first = next(line for line in path.read_text().splitlines() if not line.startswith("#"))
    assert len(first.split()) == 6 * 4 + 1
    back = read_coefficient_file(path)
    np.testing.assert_array_equal(back.c, traj.c)
    assert back.method == "minimum_jerk" and back.degree == 5
    # The controller evaluates the six coefficients online and follows them.
    run = execute(path)
    assert run.completed, run.events[-1]
    during = (run.time >= run.trajectory_start - 1e-9) & (
        run.time <= run.trajectory_start + traj.duration + 1e-9)
    t_ref = run.time[during] - run.trajectory_start + traj.x[0]
    assert during.sum() == int(round(traj.duration * 1000)) + 1
    np.testing.assert_allclose(run.q_ref[during], traj(np.minimum(t_ref, traj.x[-1])),
                               atol=1e-9)
    # Both apps' models and the command line take it like any other.
    assert ComparisonModel(methods=("virtual", "minimum_jerk")).result.readouts[
        "minimum_jerk"].v_start == pytest.approx(0.0, abs=1e-12)
    assert TeachInModel(method="minimum_jerk").result.trajectory.degree == 5
    assert main(["plan", "--method", "minimum_jerk", "--scale-to-limits",
                 "--out", str(tmp_path / "cli")]) == 0
    assert read_coefficient_file(tmp_path / "cli" / "coefficients.txt").degree == 5
    capsys.readouterr()
