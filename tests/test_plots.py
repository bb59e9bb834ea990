"""Figures 2 and 3 and the comparison axes: artists hold the right data and update in place."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import scara_lab as sl  # noqa: E402
from scara_lab.course import plots  # noqa: E402
from scara_lab.course.compare import ComparisonModel  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture
def path():
    p = sl.example_path()
    q = sl.joint_path(p.t, p.poses)
    return p, q, sl.virtual_point_spline(p.t, q)


def fk_by_hand(q, l1=0.325, l2=0.275):
    t1, t2 = q[:, 0], q[:, 1]
    return np.stack([l1 * np.cos(t1) + l2 * np.cos(t1 + t2),
                     l1 * np.sin(t1) + l2 * np.sin(t1 + t2)], axis=-1)


def xy(line):
    x, y = line.get_data()
    return np.column_stack([x, y])


def test_figure2_workspace_points_and_path(path):
    p, q, traj = path
    robot = sl.Scara()
    w = plots.figure2(p, robot, trajectory=traj)
    assert np.allclose(xy(w.outline), robot.workspace_outline("right"))
    assert np.allclose(xy(w.points_xy), p.poses[:, :2])
    assert np.allclose(xy(w.points_z), np.column_stack([p.t, p.poses[:, 2]]))
    # The path is the forward kinematics of the trajectory (by hand), in order.
    x, _ = w.path_xy.get_data()
    t = np.linspace(traj.x[0], traj.x[-1], len(x))
    assert np.allclose(xy(w.path_xy), fk_by_hand(traj(t)))
    assert np.allclose(w.path_z.get_data()[1], traj(t)[:, 2])
    assert [lab.get_text() for lab in w.labels] == [str(i) for i in range(6)]
    assert w.ax_xy.get_aspect() == 1.0
    # The z panel shows the stroke and leaves room for one more point at the end.
    assert w.ax_z.get_ylim()[0] < 0.0 and w.ax_z.get_ylim()[1] > 0.2
    assert w.ax_z.get_xlim()[1] == pytest.approx(3.6)


def test_figure2_update_in_place_and_elbow(path):
    p, _, _ = path
    w = plots.figure2(p)
    n_lines = len(w.ax_xy.lines)
    w.update(p.t[:3], p.poses[:3], selected=1)
    assert len(w.labels) == 3 and len(w.ax_xy.texts) == 3 and len(w.ax_xy.lines) == n_lines
    assert np.allclose(xy(w.selected_xy), p.poses[1:2, :2])
    w.update(p.t, p.poses, selected=None)
    assert len(w.selected_xy.get_data()[0]) == 0 and len(w.labels) == 6
    w.set_elbow("left")
    assert np.allclose(xy(w.outline), sl.Scara().workspace_outline("left"))


def test_canvas_fraction_maps_data_to_the_canvas(path):
    w = plots.figure2(path[0])
    fx, fy = w.data_to_canvas_fraction(w.ax_xy, 0.3, -0.3)
    assert 0 < fx < 1 and 0 < fy < 1
    # Back through the inverse transform: display pixels (origin bottom left) -> data.
    W, H = w.figure.bbox.width, w.figure.bbox.height
    back = w.ax_xy.transData.inverted().transform((fx * W, (1 - fy) * H))
    assert np.allclose(back, (0.3, -0.3))
    # The origin is left of and above the point (0.3, -0.3) on the canvas.
    ox, oy = w.data_to_canvas_fraction(w.ax_xy, 0.0, 0.0)
    assert ox < fx and oy < fy


def test_figure3_profiles(path):
    p, q, traj = path
    robot = sl.Scara()
    f = plots.figure3(traj, robot, points=p)
    t, y = f.curves[1, 0].get_data()
    assert np.allclose(y, traj(t, 1)[:, 0])
    t, y = f.curves[2, 3].get_data()
    assert np.allclose(y, traj(t, 2)[:, 3])
    assert np.allclose(f.knots[2].get_data()[1], q[:, 2])
    assert np.allclose(xy(f.path), fk_by_hand(traj(np.linspace(traj.x[0], traj.x[-1],
                                                                 len(f.path.get_data()[0])))))
    for d in range(3):
        for j in range(4):
            lo, hi = f.axes[d, j].get_ylim()
            data = f.curves[d, j].get_data()[1]
            assert lo <= data.min() and data.max() <= hi
    # θ2 comes within half of its half-range of the limit: the limit is in view; θ1's is not.
    assert f.axes[0, 1].get_ylim()[1] >= robot.joint_limits[1, 1]
    assert f.axes[0, 0].get_ylim()[1] < robot.joint_limits[0, 1]
    assert f.curves[0, 0].get_color() == plots.METHOD_COLORS["virtual"]


def test_figure3_needs_four_joints():
    with pytest.raises(ValueError, match="4 joints"):
        plots.figure3(sl.natural_spline([0, 1, 2], [0.0, 1.0, 0.0]))
    fig = plt.figure()
    with pytest.raises(ValueError, match=r"\(3, 4\)"):
        plots.ProfilesPlot(np.array(fig.subplots(2, 2)))


def test_comparison_plot_shows_the_result_and_updates_in_place():
    m = ComparisonModel()
    cp = plots.comparison_figure(m)
    r = m.result
    for method in ("natural", "virtual"):
        for d, line in enumerate(cp.curves[method]):
            assert np.allclose(line.get_data()[1], r.curves[method][d + 1])
    assert np.allclose(xy(cp.virtual_points), np.column_stack([r.virtual_times,
                                                               r.virtual_positions]))
    assert np.allclose(cp.ends["natural"].get_data()[1],
                       [r.readouts["natural"].v_start, r.readouts["natural"].v_end])
    artists = [len(ax.get_children()) for ax in cp.axes.flat]
    lines = [ln for ln in cp.curves["virtual"]]
    r2 = m.set_position(2, 0.5)
    cp.update(r2)
    assert [len(ax.get_children()) for ax in cp.axes.flat] == artists     # nothing rebuilt
    assert cp.curves["virtual"] == lines
    assert np.allclose(cp.curves["virtual"][0].get_data()[1], r2.curves["virtual"][1])
    # Each row's range holds both splines.
    for d in range(3):
        lo, hi = cp.axes[d, 1].get_ylim()
        for method in ("natural", "virtual"):
            y = r2.curves[method][d + 1]
            assert lo <= y.min() and y.max() <= hi


def test_comparison_plot_follows_the_joint():
    m = ComparisonModel()
    cp = plots.comparison_figure(m)
    assert "rad" in cp.axes[1, 0].get_ylabel()
    cp.update(m.set_joint(2))
    assert cp.axes[1, 0].get_ylabel() == "d3 velocity [m/s]"
    vlim = m.robot.velocity_limits[2]
    assert sorted({ln.get_ydata()[0] for ln in cp.limit_lines[1]}) == [-vlim, vlim]


def test_fit_ylim_shows_a_limit_only_when_near():
    fig, ax = plt.subplots()
    plots._fit_ylim(ax, [np.array([0.0, 0.5])], (-3.0, 3.0))
    assert ax.get_ylim()[1] < 3.0
    plots._fit_ylim(ax, [np.array([0.0, 2.0])], (-3.0, 3.0))
    assert ax.get_ylim()[1] > 3.0 and ax.get_ylim()[0] > -3.0
    plots._fit_ylim(ax, [np.array([1.0, 1.0])])          # a flat curve still gets a band
    lo, hi = ax.get_ylim()
    assert lo < 1.0 < hi


def test_figures_use_fixed_layouts(path):
    # No constrained or tight layout: they would re-run on every redraw of a live app.
    for fig in (plots.figure2(path[0]).figure, plots.figure3(path[2]).figure,
                plots.comparison_figure().figure):
        assert fig.get_layout_engine() is None


@pytest.mark.parametrize("call, match", [
    # Regressions: each was an AttributeError from inside the drawing code.
    (lambda: plots.figure2(points="points"), "`points` must be a PathPoints"),
    (lambda: plots.figure2(robot="scara"), "`robot` must be a scara_lab.Scara"),
    (lambda: plots.figure2(elbow="up"), '`elbow` must be "right" or "left"'),
    (lambda: plots.figure3("spline"), r"`trajectory` must be a trajectory \(a scipy PPoly"),
    (lambda: plots.comparison_figure("model"), "`model` must be a ComparisonModel or a ComparisonResult"),
])
def test_bad_figure_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()
    plt.close("all")


# ---------------------------------------------------------------------- live figures (issue 16)
def test_held_limits_change_only_when_they_must():
    assert plots._held(None, (0.0, 1.0)) == (0.0, 1.0)
    assert plots._held((0.0, 1.0), (0.1, 0.9)) == (0.0, 1.0)            # inside, fills 80 %
    lo, hi = plots._held((0.0, 1.0), (0.0, 1.2))                         # leaves: grows
    assert lo < 0.0 and hi > 1.2 and hi - lo == pytest.approx(1.5)
    assert plots._held((0.0, 1.0), (0.0, 1.2), right_only=True) == pytest.approx((0.0, 1.5))
    assert plots._held((0.0, 1.0), (0.4, 0.6)) == pytest.approx((0.375, 0.625))  # too small


def _rgba(fig):
    return np.asarray(fig.canvas.buffer_rgba()).copy()


def test_frame_painter_blits_and_redraws_only_changed_axes_exactly():
    # Whatever the path (blit, some axes, everything), a frame is the same picture as the
    # painter's full render of the same state: the partial redraws leave nothing stale.
    from scara_lab.course.widgets import TeachInApp

    app = TeachInApp()
    try:
        profiles = app._painters[app.profiles_figure]
        kinds = []
        for x, y, panel, button in [(-0.25, 0.35, "xy", 1), (-0.25, 0.35, "xy", 3),
                                    (1.5, 0.06, "z", 1), (1.5, 0.06, "z", 3),
                                    (0.3, -0.3, "xy", 1), (-0.25, 0.35, "xy", 1)]:
            before = dict(profiles.counts)
            app.click(x, y, panel=panel, button=button)
            kinds.append(next(k for k, v in profiles.counts.items() if v > before[k]))
            for fig, painter in app._painters.items():
                frame = _rgba(fig)
                painter.invalidate()
                assert painter.paint() == "full"
                np.testing.assert_array_equal(_rgba(fig), frame)
        # The painter did not just render everything every time.
        assert "partial" in kinds
        app.select(2)                                    # only the selection ring moves
        assert app._painters[app.figure].paint() == "blit"
    finally:
        app.close()


def test_frame_painter_redraws_everything_after_another_draw():
    from scara_lab.course.widgets import ComparisonApp

    app = ComparisonApp()
    try:
        painter = app._painters[app.figure]
        assert painter.paint() == "full"
        assert painter.paint() == "blit"
        app.figure.canvas.draw()                         # e.g. the browser asked for a redraw
        assert painter.paint() == "full"
        app.set_end_conditions(vf=0.1)                   # the curves move, the ranges hold
        assert painter.counts["blit"] >= 2
    finally:
        app.close()
