"""The comparison app and the teach-in, driven headless (Agg) as a user would drive them.

Widget values are set as the browser would set them, and mouse events are
fake objects with the attributes matplotlib's events have.  One test runs
the apps under ipympl in a subprocess, where the canvas is a widget.
"""

import matplotlib

matplotlib.use("Agg")

import subprocess  # noqa: E402
import sys  # noqa: E402
from types import SimpleNamespace  # noqa: E402

import ipywidgets as w  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.interpolate import CubicSpline  # noqa: E402

import scara_lab as sl  # noqa: E402
from scara_lab import Scara  # noqa: E402
from scara_lab.course.compare import ComparisonModel  # noqa: E402
from scara_lab.course.teach import TeachInModel  # noqa: E402
from scara_lab.course.widgets import ComparisonApp, TeachInApp  # noqa: E402


@pytest.fixture
def compare():
    app = ComparisonApp()
    yield app
    app.close()


@pytest.fixture
def teach():
    app = TeachInApp()
    # Count redraws instead of rendering two figures with Agg on every event (that is
    # matplotlib's work, and test_teach_renders_with_agg checks it happens).
    app.draws = []
    app._paint = app.draws.append
    yield app
    app.close()


def classes(app):
    return {c for node in app.walk_widgets() for c in node._dom_classes}


def readout_classes(app):
    import re
    return {c for group in re.findall(r'class="([^"]+)"', app.readout_table.value)
            for c in group.split()}


def every_widget_has_a_class(app):
    missing = [type(n).__name__ for n in app.walk_widgets()
               if not any(c.startswith("scara-") for c in n._dom_classes)]
    assert missing == []


# ---------------------------------------------------------------------- comparison
def test_compare_css_classes(compare):
    every_widget_has_a_class(compare)
    names = classes(compare)
    expected = {"scara-compare-app", "scara-compare-figure", "scara-compare-joint",
                "scara-compare-status", "scara-compare-revision", "scara-compare-fastest",
                "scara-compare-slider-fa", "scara-compare-slider-fb"}
    expected |= {f"scara-compare-slider-{k}{i}" for k in "tq" for i in range(6)}
    expected |= {f"scara-compare-slider-{k}" for k in ("v0", "vf", "a0", "af")}
    expected |= {"scara-compare-method", "scara-compare-method-0", "scara-compare-method-1",
                 "scara-compare-readouts", "scara-compare-violations"}
    assert expected <= names
    # The readouts are the cells of one table, each with its class.
    cells = readout_classes(compare)
    assert {f"scara-readout-{m}-{k}" for m in ("natural", "virtual")
            for k in ("v0", "vf", "a0", "af", "peak-v", "peak-a", "violations", "duration")} <= cells


def test_compare_headless_figure_stands_in_as_output(compare):
    assert isinstance(compare.figure_view, w.Output)
    assert "scara-compare-figure" in compare.figure_view._dom_classes


def test_compare_sliders_update_while_dragged(compare):
    # Issue 16: live while dragging (the frontend keeps one value in flight, the latest pending).
    sliders = (compare.time_sliders + compare.position_sliders
               + list(compare.fraction_sliders.values()) + list(compare.end_sliders.values()))
    assert all(s.continuous_update for s in sliders)


def test_compare_time_sliders_span_the_neighbours_interval(compare):
    # Issue 16: a 0-6 s track for every point made a short drag a big jump (and a refusal).
    t = compare.model.t
    ranges = [(s.min, s.max) for s in compare.time_sliders]
    assert ranges[0] == (0.0, t[1]) and ranges[-1] == (t[-2], t[-1] + 0.5 * (t[-1] - t[0]))
    for i in range(1, t.size - 1):
        assert ranges[i] == (t[i - 1], t[i + 1])
    assert max(hi - lo for lo, hi in ranges) <= 2.1          # it was 6 s for each


def test_compare_setters_beyond_a_slider_range_go_to_the_model(compare):
    # A slider clips silently; the setters let the model decide and widen the range to show it.
    compare.set_time(5, 5.0)                     # beyond the slider's 4.5 s: accepted
    assert compare.model.t[5] == 5.0 and compare.time_sliders[5].value == 5.0
    assert compare.time_sliders[5].max == 5.0 and compare.status_text == ""
    compare.set_time(4, 5.5)                     # beyond, and after t[5]: refused, nothing moves
    assert compare.model.t[4] == 2.4 and compare.time_sliders[4].value == 2.4
    assert "strictly increasing" in compare.status_text
    compare.set_position(0, 4.0)                 # beyond θ1's joint limit: the model takes it
    assert compare.model.q[0, 0] == 4.0 and compare.position_sliders[0].value == 4.0
    assert compare.readout_text("natural", "violations") != "0: none"


def test_compare_readouts_match_scipy(compare):
    m = compare.model
    cs = CubicSpline(m.t, m.q[:, 0], bc_type="natural")
    assert compare.readout_text("natural", "vf") == f"{float(cs(m.t[-1], 1)):+.4f} rad/s"
    assert compare.readout_text("virtual", "v0") == "+0.0000 rad/s"
    peak = sl.peak_values(compare.result.trajectories["virtual"])["velocity"][0]
    assert compare.readout_text("virtual", "peak-v").startswith(f"{peak:.3f} rad/s")
    assert compare.readout_text("natural", "violations").startswith("0")


def test_compare_slider_recomputes_and_updates_artists(compare):
    line = compare.plot.curves["natural"][0]
    rev = compare.result.revision
    before = compare.readout_text("natural", "peak-v")
    compare.position_sliders[3].value = 0.6
    r = compare.result
    assert r.revision == rev + 1 and compare.model.q[3, 0] == 0.6
    assert compare.plot.curves["natural"][0] is line
    assert np.allclose(line.get_data()[1], r.curves["natural"][1])
    assert compare.readout_text("natural", "peak-v") != before
    assert compare.revision.value == f"update #{r.revision}"


def test_compare_refused_time_springs_back(compare):
    rev = compare.result.revision
    compare.set_time(2, 2.5)
    assert compare.time_sliders[2].value == pytest.approx(compare.model.t[2])
    assert compare.model.t[2] == 1.2 and compare.result.revision == rev
    assert "strictly increasing" in compare.status_text
    assert "scara-status-error" in compare.status._dom_classes
    compare.set_time(2, 1.1)
    assert compare.model.t[2] == 1.1 and compare.status_text == ""
    assert "scara-status-error" not in compare.status._dom_classes


def test_compare_end_conditions_and_fractions(compare):
    compare.set_end_conditions(vf=0.5, a0=-2.0)
    assert compare.readout_text("virtual", "vf") == "+0.5000 rad/s"
    assert compare.readout_text("virtual", "a0") == "-2.0000 rad/s²"
    compare.set_virtual_fractions(fa=0.3)
    assert compare.result.virtual_times[0] == pytest.approx(0.18)
    with pytest.raises(ValueError, match="unknown end condition"):
        compare.set_end_conditions(v1=0.0)


def test_compare_joint_switch_resets_slider_ranges_in_one_recompute(compare):
    rev = compare.result.revision
    compare.set_joint(2)
    assert compare.result.revision == rev + 1
    lo, hi = compare.robot.joint_limits[2]
    for i, s in enumerate(compare.position_sliders):
        assert (s.min, s.max) == (lo, hi) and s.value == pytest.approx(compare.model.q[i, 2])
    assert compare.end_sliders["v0"].max == compare.robot.velocity_limits[2]
    assert compare.end_sliders["af"].min == -compare.robot.acceleration_limits[2]
    assert compare.readout_text("virtual", "vf").endswith("m/s")


def test_compare_limit_violation_readout(compare):
    compare.set_time(4, 2.95)
    r = compare.result
    n = len(sl.check_limits(r.trajectories["virtual"], compare.robot))
    assert n > 0 and compare.readout_text("virtual", "violations").startswith(f"{n} exceeded")
    compare.set_time(4, 2.4)
    assert compare.readout_text("virtual", "violations").startswith("0")


def test_compare_minimum_time_toggle(compare):
    before = compare.result.readouts["virtual"].duration
    compare.fastest_toggle.value = True
    r = compare.result
    assert r.fastest == ("natural", "virtual") and compare.model.fastest
    assert r.readouts["virtual"].duration < 0.7 * before
    assert "minimum-time version of natural, virtual" in compare.status_text
    assert compare.readout_text("virtual", "duration") == \
        f"{r.readouts['virtual'].duration:.3f} s (minimum time)"
    # The plot shows the new times: the path points sit at them.
    for name in ("natural", "virtual"):
        np.testing.assert_array_equal(compare.plot.points[name].get_xdata(), r.point_times[name])
        assert compare.plot.curves[name][0].get_xdata()[-1] == pytest.approx(
            r.trajectories[name].x[-1])
    # An edit no timing can meet (θ1 starting at its speed limit) springs back and says why.
    compare.set_end_conditions(v0=3.0)
    assert "refused" in compare.status_text and "no timing can meet it" in compare.status_text
    assert compare.end_sliders["v0"].value == 0.0 and compare.model.end_conditions()["v0"] == 0.0
    compare.set_fastest(False)
    assert compare.result.fastest == () and not compare.fastest_toggle.value
    assert compare.result.readouts["virtual"].duration == pytest.approx(before)


def test_compare_update_draws_the_figure(compare, monkeypatch):
    drawn = []
    monkeypatch.setattr(compare, "_paint", drawn.append)
    compare.set_virtual_fractions(fb=0.4)
    compare.set_virtual_fractions(fb=0.5)
    assert drawn == [compare.figure, compare.figure]


def test_compare_choose_the_two_methods(compare):
    # Issue 13: e.g. virtual points against the Hermite cubics with computed velocities.
    assert [d.value for d in compare.method_dropdowns] == ["natural", "virtual"]
    assert set(sl.methods.names()) <= {v for _, v in compare.method_dropdowns[0].options}
    compare.set_method(0, "heuristic")
    r = compare.result
    assert r.methods == ("heuristic", "virtual") and compare.plot.methods == r.methods
    assert "comparing heuristic, virtual" in compare.status_text
    names = readout_classes(compare)
    assert {"scara-readout-heuristic-vf", "scara-readout-virtual-vf"} <= names
    assert not any(c.startswith("scara-readout-natural-") for c in names)
    every_widget_has_a_class(compare)
    # The readouts and curves are the new method's.
    ro = r.readouts["heuristic"]
    assert compare.readout_text("heuristic", "v0") == f"{ro.v_start:+.4f} rad/s"
    assert np.allclose(compare.plot.curves["heuristic"][1].get_data()[1], r.curves["heuristic"][2])
    assert "heuristic" in compare._ends_heading.value
    # The end sliders reach the new method too (it takes v0, vf).
    compare.set_end_conditions(vf=0.4)
    assert compare.readout_text("heuristic", "vf") == "+0.4000 rad/s"
    # The same method twice is refused, and the dropdown springs back.
    compare.set_method(1, "heuristic")
    assert compare.method_dropdowns[1].value == "virtual"
    assert "two or more different" in compare.status_text
    assert compare.result.methods == ("heuristic", "virtual")
    for name in ("quintic", "parabolic_blends", "hermite"):
        compare.set_method(1, name)
        assert compare.result.methods == ("heuristic", name)
        compare.figure.canvas.draw()                     # the rebuilt figure renders


# ---------------------------------------------------------------------- teach-in
def press(app, x, y, panel="xy", button=1):
    ax = app.workspace.ax_xy if panel == "xy" else app.workspace.ax_z
    return SimpleNamespace(inaxes=ax, xdata=x, ydata=y, button=button)


def test_teach_css_classes(teach):
    every_widget_has_a_class(teach)
    expected = {"scara-teach-app", "scara-teach-figure", "scara-teach-profiles",
                "scara-teach-status", "scara-teach-npoints", "scara-teach-duration",
                "scara-teach-revision", "scara-teach-peaks", "scara-teach-violations",
                "scara-teach-mode", "scara-teach-method", "scara-teach-elbow",
                "scara-teach-selected", "scara-teach-x", "scara-teach-y", "scara-teach-time",
                "scara-teach-z", "scara-teach-phi", "scara-teach-delete", "scara-teach-fit",
                "scara-teach-fastest", "scara-teach-reset", "scara-teach-impose-v", "scara-teach-impose-a"}
    expected |= {f"scara-teach-{p}{k}" for p in "va" for k in ("x", "y", "z", "phi")}
    assert expected <= classes(teach)


def test_teach_starts_from_the_example_path(teach):
    assert teach.n_points == 6 and teach.npoints.value == "<b>6</b> points"
    assert teach.duration.value == "duration <b>3.000</b> s"
    assert np.allclose(teach.workspace.points_xy.get_data()[0], sl.example_path().poses[:, 0])


def test_teach_click_adds_a_point_and_recomputes(teach):
    rev = teach.result.revision
    teach.on_press(press(teach, -0.25, 0.35))
    teach.on_release(press(teach, -0.25, 0.35))
    assert teach.n_points == 7 and teach.result.revision == rev + 1
    assert teach.npoints.value == "<b>7</b> points"
    assert teach.duration.value == "duration <b>3.600</b> s"
    assert teach.model.selected == 6 and teach.selected.value == 6
    assert np.allclose(teach.workspace.points_xy.get_data()[0][-1], -0.25)
    # The profiles follow: θ1's curve now spans the new duration.
    assert teach.profiles.curves[0, 0].get_data()[0][-1] == pytest.approx(3.6)


def test_teach_unreachable_click_is_refused_in_the_status(teach):
    rev = teach.result.revision
    teach.click(0.62, 0.1)                       # no exception
    assert teach.n_points == 6 and teach.result.revision == rev
    assert "outside the reachable annulus" in teach.status_text
    assert "scara-status-error" in teach.status._dom_classes
    teach.click(-0.25, 0.35)
    assert "scara-status-error" not in teach.status._dom_classes


def test_teach_right_click_and_delete_mode(teach):
    x, y = teach.model.poses[2, :2]
    teach.click(x + 0.01, y, button=3)
    assert teach.n_points == 5
    teach.click(0.0, -0.5, button=3)             # nothing there
    assert teach.n_points == 5 and "no point there" in teach.status_text
    teach.mode.value = "delete"
    x, y = teach.model.poses[0, :2]
    teach.click(x, y)
    assert teach.n_points == 4
    teach.mode.value = "add"
    teach.select(1)
    teach.delete_button.click()
    assert teach.n_points == 3 and teach.model.selected == 1
    teach.select(None)
    assert not teach.delete_selected() and "no point selected" in teach.status_text
    teach.delete_point(0)
    assert not teach.delete_point(0) and "at least 2 points" in teach.status_text


def test_teach_drag_moves_a_point_and_refuses_unreachable_steps(teach):
    x0, y0 = teach.model.poses[3, :2]
    teach.on_press(press(teach, x0, y0))
    assert teach.model.selected == 3
    teach.on_motion(press(teach, 0.25, 0.25))
    assert np.allclose(teach.model.poses[3, :2], (0.25, 0.25))
    teach.on_motion(press(teach, 0.7, 0.7))      # out of reach: the last good position stays
    assert np.allclose(teach.model.poses[3, :2], (0.25, 0.25)) and "refused" in teach.status_text
    teach.on_motion(SimpleNamespace(inaxes=None, xdata=None, ydata=None, button=1))
    teach.on_release(press(teach, 0.7, 0.7))
    teach.on_motion(press(teach, 0.3, 0.3))      # released: no more dragging
    assert np.allclose(teach.model.poses[3, :2], (0.25, 0.25))


def test_teach_drag_redraws_the_profiles_at_most_every_interval_and_on_release(teach):
    teach.drag_profiles_interval = 1e9          # Figure 3 never redrawn during this drag
    x0, y0 = teach.model.poses[5, :2]
    teach.on_press(press(teach, x0, y0))
    teach.on_motion(press(teach, -0.12, 0.44))
    first = teach.profiles.curves[0, 0].get_data()[1].copy()
    teach.draws.clear()
    for k in range(1, 5):
        teach.on_motion(press(teach, -0.12 - 0.02 * k, 0.44))
    assert teach.profiles_figure not in teach.draws and teach.figure in teach.draws
    assert np.array_equal(teach.profiles.curves[0, 0].get_data()[1], first)   # not yet
    assert np.allclose(teach.workspace.points_xy.get_data()[0][5], -0.2)      # Figure 2 live
    teach.on_release(press(teach, -0.2, 0.44))
    assert teach.profiles_figure in teach.draws
    q = teach.result.samples[1][:, 0]
    assert np.allclose(teach.profiles.curves[0, 0].get_data()[1], q)


def test_teach_z_panel_insert_and_drag(teach):
    expected = teach.robot.fk(teach.result.trajectory(1.5))
    teach.click(1.5, 0.06, panel="z")
    k = 3
    assert teach.model.t[k] == 1.5
    assert np.allclose(teach.model.poses[k], [expected[0], expected[1], 0.06, expected[3]])
    teach.drag(k, 1.4, 0.08, panel="z")
    assert teach.model.t[k] == pytest.approx(1.4) and teach.model.poses[k, 2] == pytest.approx(0.08)
    # Dragged past a neighbour in time: the height follows, the time stays.
    teach.drag(k, 2.0, 0.1, panel="z")
    # Steps at t = 1.55, 1.7 move both; 1.85 and 2.0 would pass point 4 (t = 1.8): z only.
    assert teach.model.t[k] == pytest.approx(1.7)
    assert teach.model.poses[k, 2] == pytest.approx(0.1)
    assert np.all(np.diff(teach.model.t) > 0)


def test_teach_point_widgets_edit_the_selected_point(teach):
    assert teach.x_text.disabled
    teach.select(2)
    assert not teach.x_text.disabled and teach.time_text.value == 1.2
    teach.time_text.value = 1.0
    assert teach.model.t[2] == 1.0
    teach.phi_slider.value = 0.9
    assert teach.model.poses[2, 3] == pytest.approx(0.9)
    teach.z_slider.value = 0.05
    assert teach.model.poses[2, 2] == pytest.approx(0.05)
    teach.x_text.value = 0.3
    teach.y_text.value = 0.1
    assert np.allclose(teach.model.poses[2, :2], (0.3, 0.1))
    teach.time_text.value = 2.0                  # overtakes point 3: refused, put back
    assert teach.model.t[2] == 1.0 and teach.time_text.value == 1.0
    assert "stay in order" in teach.status_text
    teach.x_text.value = 0.9                     # out of reach: refused, put back
    assert teach.x_text.value == 0.3
    teach.selected.value = 4
    assert teach.model.selected == 4 and teach.time_text.value == 2.4


def test_teach_rate_fields_of_the_selected_point(teach):
    m = teach.model
    v, a = teach.rate_checks["velocity"], teach.rate_checks["acceleration"]
    assert v.disabled and a.disabled                    # no point selected
    teach.select(2)
    assert v.disabled and a.disabled                    # virtual: interior points take none
    teach.select(5)
    assert not v.disabled and not v.value and not a.disabled
    assert all(t.disabled for t in teach.rate_texts["velocity"].values())
    teach.set_method("hermite")
    teach.select(2)
    assert not v.disabled and a.disabled
    # Unticked: the fields show the velocity the method computed there.
    shown = [t.value for t in teach.rate_texts["velocity"].values()]
    np.testing.assert_allclose(shown, m.tool_rates(2)[0], atol=5e-4)   # shown to 3 decimals
    # Ticking imposes exactly that: nothing moves.
    before = teach.result.trajectory(teach.result.samples[0])
    v.value = True
    assert m.velocity(2) is not None
    assert np.allclose(teach.result.trajectory(teach.result.samples[0]), before, atol=1e-9)
    assert not any(t.disabled for t in teach.rate_texts["velocity"].values())
    # Typing a field changes the imposed velocity, as the model says.
    teach.rate_texts["velocity"]["y"].value = 0.25
    assert m.velocity(2)[1] == 0.25
    np.testing.assert_allclose(m.tool_rates(2)[0][1], 0.25, atol=1e-12)
    assert "point 2: velocity" in teach.status_text
    # Unticking frees it again.
    v.value = False
    assert m.velocity(2) is None
    # The quintic takes accelerations; a refused value puts the fields back.
    teach.set_method("quintic")
    teach.select(3)
    assert not a.disabled
    a.value = True
    teach.rate_texts["acceleration"]["x"].value = 0.5
    assert m.acceleration(3)[0] == 0.5
    np.testing.assert_allclose(m.tool_rates(3)[1][0], 0.5, atol=1e-10)
    assert teach.set_point_rate("velocity", [0.1, 0.2]) is False
    assert "four numbers" in teach.status_text and m.velocity(3) is None
    assert not teach.rate_checks["velocity"].value


def test_teach_method_elbow_fit_reset(teach):
    teach.set_method("natural")
    assert teach.result.method == "natural" and "natural" in teach.revision.value
    assert teach.workspace.path_xy.get_color() == "C0"
    teach.set_method("virtual")
    teach.set_elbow("left")
    assert teach.result.elbow == "left" and np.all(teach.result.q[:, 1] < 0)
    assert np.allclose(teach.workspace.outline.get_data()[0],
                       teach.robot.workspace_outline("left")[:, 0])
    teach.set_elbow("right")
    teach.set_time(5, 2.55)
    assert "exceeded" in teach.violations.value
    teach.fit_button.click()
    assert "stretched" in teach.status_text
    assert not [v for v in teach.result.violations if v.quantity != "position"]
    teach.reset_button.click()
    assert teach.n_points == 6 and teach.result.duration == 3.0


def test_teach_fastest_timing_button(teach):
    teach.fastest_button.click()
    r = teach.result
    assert r.feasible and r.duration < 0.7 * 1.914      # uniform scaling: 1.914 s
    assert "fastest timing: " in teach.status_text
    assert "uniform scaling: 1.914 s" in teach.status_text
    assert "a limit is reached on" in teach.status_text
    assert f"duration <b>{r.duration:.3f}</b> s" in teach.duration.value
    assert teach.draws                                   # the figures were redrawn
    teach.set_method("trapezoidal")
    duration = teach.result.duration
    assert teach.fastest_times() is None
    assert "refused" in teach.status_text and "trapezoidal" in teach.status_text
    assert teach.result.duration == duration


def test_teach_refused_elbow_springs_back(teach):
    # (−0.45, 0.2): the right branch reaches it; the left would need θ1 beyond its limit.
    robot = teach.robot
    pose = np.array([-0.45, 0.2, 0.03, 1.6])
    assert robot.is_reachable(pose, "right") and not robot.is_reachable(pose, "left")
    assert teach.add_point(-0.45, 0.2) == 6
    teach.set_elbow("left")
    assert teach.model.elbow == "right" and teach.elbow.value == "right"
    assert "refused" in teach.status_text


def test_teach_redraws_on_every_change(teach):
    teach.click(-0.25, 0.35)
    assert teach.draws == [teach.figure, teach.profiles_figure]
    teach.draws.clear()
    teach.select(2)                              # only the selection ring moves
    assert teach.draws == [teach.figure]


def test_teach_renders_with_agg():
    app = TeachInApp()
    app.click(-0.25, 0.35)
    app.figure.canvas.draw()
    app.profiles_figure.canvas.draw()
    assert app.figure.canvas.buffer_rgba().shape[:2] == (285, 530)
    app.close()


def test_teach_ignores_clicks_outside_the_panels(teach):
    rev = teach.result.revision
    teach.on_press(SimpleNamespace(inaxes=None, xdata=None, ydata=None, button=1))
    teach.on_press(SimpleNamespace(inaxes=teach.workspace.ax_xy, xdata=0.3, ydata=-0.3, button=2))
    assert teach.result.revision == rev and teach.n_points == 6


def test_teach_canvas_fraction(teach):
    fx, fy = teach.canvas_fraction(0.3, -0.3)
    W, H = teach.figure.bbox.width, teach.figure.bbox.height
    ev_xy = teach.workspace.ax_xy.transData.inverted().transform((fx * W, (1 - fy) * H))
    assert np.allclose(ev_xy, (0.3, -0.3))
    fx, fy = teach.canvas_fraction(1.5, 0.1, panel="z")
    assert 0.6 < fx < 1 and 0 < fy < 1


def test_apps_under_ipympl_place_the_canvas_widget():
    code = r"""
import matplotlib
matplotlib.use("module://ipympl.backend_nbagg")
import ipywidgets as w
from ipympl.backend_nbagg import Canvas
from scara_lab.course.widgets import ComparisonApp, TeachInApp
for app, css in ((ComparisonApp(), "scara-compare-figure"), (TeachInApp(), "scara-teach-figure")):
    c = app.figure.canvas
    assert isinstance(c, Canvas) and c is app.figure_view, type(c)
    assert css in c._dom_classes and not c.header_visible and not c.footer_visible
    assert not c.toolbar_visible and not c.resizable
    assert any(n is c for n in app.walk_widgets())
    missing = [type(n).__name__ for n in app.walk_widgets()
               if not any(k.startswith("scara-") for k in n._dom_classes)]
    assert not missing, missing
t = TeachInApp()
assert "scara-teach-profiles" in t.profiles_figure.canvas._dom_classes
t.click(-0.25, 0.35)
assert t.n_points == 7
print("ok")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().endswith("ok")


def test_close_frees_the_figures():
    app = TeachInApp()
    nums = set(plt.get_fignums())
    assert app.figure.number in nums and app.profiles_figure.number in nums
    app.close()
    assert app.figure.number not in plt.get_fignums()


def test_apps_name_a_wrong_model():
    # Regression: a wrong model raised AttributeError, and a robot given with a model was ignored.
    with pytest.raises(ValueError, match="`model` must be a scara_lab.course.compare.ComparisonModel"):
        ComparisonApp(model="example")
    with pytest.raises(ValueError, match="not both"):
        ComparisonApp(model=ComparisonModel(), robot=Scara())
    with pytest.raises(ValueError, match="`model` must be a scara_lab.course.teach.TeachInModel"):
        TeachInApp(model=ComparisonModel())
    with pytest.raises(ValueError, match="not both"):
        TeachInApp(model=TeachInModel(), robot=Scara())


# ---------------------------------------------------------------------- issue 16
def test_compare_browser_copies_of_set_values_do_not_undo_later_edits(compare):
    # A slider that updates while dragged sends back the values set here, snapped to its step,
    # possibly late: vf = 0.5 snapped to 0.495 arriving after vf = 0.0 must not undo it.
    s = compare.end_sliders["vf"]
    assert s.step == 0.01 and compare.position_sliders[0].step == 0.005     # round steps
    compare.set_end_conditions(vf=0.5)
    compare.set_end_conditions(vf=0.0)
    rev = compare.result.revision
    s.value = 0.5 - 0.4 * s.step                   # the browser's late, snapped copy of 0.5
    assert compare.model.end_conditions()["vf"] == 0.0 and compare.result.revision == rev
    assert s.value == 0.0                           # and the slider shows the model again
    s.value = 0.0 + 0.3 * s.step                    # the snapped copy of the current value
    assert compare.model.end_conditions()["vf"] == 0.0 and compare.result.revision == rev
    s.value = 0.3                                   # a drag: applied
    assert compare.model.end_conditions()["vf"] == 0.3 and compare.result.revision == rev + 1
    s.value = 0.5                                   # the user moved on: 0.5 is a value again
    assert compare.model.end_conditions()["vf"] == 0.5


def test_compare_status_renders_quoted_names_and_a_joint_change_clears_it(compare):
    compare.set_time(4, 3.2)
    assert "<code>t</code>" in compare.status.value and "`" not in compare.status.value
    assert "`" not in compare.status_text and "strictly increasing" in compare.status_text
    compare.set_joint(1)
    assert compare.status_text == "" and "scara-status-error" not in compare.status._dom_classes


def test_compare_readouts_use_the_course_notation(compare):
    table = compare.readout_table.value
    assert "q̇(t<sub>1</sub>)" in table and "q̇(t<sub>n</sub>)" in table
    assert "t₀" not in table and "tₙ" not in table


def test_compare_violation_list_scrolls_in_a_box_of_fixed_height(compare):
    assert compare.violations.layout.height and compare.violations.layout.overflow == "auto"
    compare.set_time(4, 2.95)
    n = len(compare.result.readouts["virtual"].violations)
    text = compare.text("violations")
    assert text.count("• ") == n + len(compare.result.readouts["natural"].violations)
    assert compare.readout_text("virtual", "violations") == f"{n} exceeded"


def test_plain_text_of_the_readouts():
    from scara_lab.course.widgets import plain_text

    assert plain_text("<b>6</b> points") == "6 points"
    assert plain_text('<span style="color:#b00"><b>2</b> exceeded</span><ul><li>a &lt; b</li>'
                      "<li>c</li></ul>") == "2 exceeded\n• a < b\n• c"
    assert plain_text("<table><tr><th>x</th><td>1</td></tr><tr><th>y</th><td>2</td></tr>"
                      "</table>") == "x 1\ny 2"


def test_apps_give_their_readouts_as_plain_text(teach):
    assert teach.text("npoints") == "6 points"
    assert teach.text("duration") == "duration 3.000 s"
    teach.set_time(5, 2.55)
    text = teach.text("violations")
    assert text.startswith(f"{len(teach.result.violations)} exceeded") and "<" not in text
    assert "npoints" in teach.text_names and "violations" in teach.text_names
    with pytest.raises(ValueError, match="`name` must be one of the app's readouts"):
        teach.text("figure")


def test_teach_reset_leaves_no_deleted_point_in_the_fields(teach):
    # Issue 16: after reset the fields kept a deleted point's values while "point" showed "—".
    teach.add_point(-0.25, 0.35)
    teach.select(6)
    assert teach.x_text.layout.visibility == "visible" and teach.x_text.value == -0.25
    teach.reset()
    assert teach.selected.value == -1 and teach.model.selected is None
    for widget in teach._point_fields:
        assert widget.layout.visibility == "hidden"
    teach.select(2)
    assert teach.x_text.layout.visibility == "visible"
    assert teach.x_text.value == pytest.approx(round(float(teach.model.poses[2, 0]), 4))
