"""Matplotlib figures of the course: the paper's Figures 2 and 3 and the spline comparison.

Each figure is an object that owns its artists and updates them in place
(``set_data``, then new axis limits), so that the interactive apps of
:mod:`scara_lab.course.widgets` never rebuild a figure:

* :class:`WorkspacePlot` — Figure 2: the workspace in the xy plane (the
  reachable region of one elbow branch, :meth:`scara_lab.Scara.workspace_outline`,
  inside the annulus ``r_min ≤ r ≤ r_max``) and along z (the quill's stroke),
  with the path points and the end effector's path.
* :class:`ProfilesPlot` — Figure 3: position, velocity and acceleration of
  each joint, with the velocity and acceleration limits, and optionally the
  resulting Cartesian path.
* :class:`ComparisonPlot` — two or more methods (by default the natural and
  the virtual-point spline) of one joint side by side (q, q̇, q̈), for
  notebook 05.
* :func:`plot_tracking` — a controller run (section 4): references and
  measured positions above the following error, for notebook 08.

:func:`figure2`, :func:`figure3` and :func:`comparison_figure` build each one
on a new figure (``plt.figure()``) or on a given one.  Layouts are fixed
(``subplots_adjust``), never constrained or tight layouts, which would
re-run on every redraw; the margins are computed from the figure's size and
font size, so that the apps' small canvases (:data:`APP_FONTSIZE`) and the
larger static figures share one layout code.

Live figures (``live=True``, the apps) keep their axis limits while the data
stay inside and fill most of them (:func:`_held`), and :class:`FramePainter`
then redraws only the moving artists (the curves, the points) over a cached
picture of the rest: matplotlib's blitting.  The axes, ticks and labels, most
of a redraw's cost, are drawn again only when a limit changes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Iterable, Mapping
from typing import TYPE_CHECKING, Any, Iterator, Sequence

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from scipy.interpolate import PPoly

from .compare import ComparisonModel, ComparisonResult
from ..robot.path import PathPoints, example_path
from ..robot.scara import JOINT_UNITS, Scara, as_robot
from .._validate import as_choice, as_instance, as_int
from ..trajectories import Trajectory, methods
from ..trajectories.trajectory import check_trajectory

if TYPE_CHECKING:                      # the controller is imported when a run is drawn
    from ..robot_side.controller import RunRecord

__all__ = [
    "WorkspacePlot",
    "ProfilesPlot",
    "ComparisonPlot",
    "figure2",
    "figure3",
    "comparison_figure",
    "plot_tracking",
    "FramePainter",
    "JOINT_LABELS",
    "METHOD_COLORS",
    "APP_FONTSIZE",
]

#: Axis labels of the joints (θ1, θ2, d3, θ4).
JOINT_LABELS = ("θ1", "θ2", "d3", "θ4")


class _MethodColors(Mapping):
    """Method name → colour, read from the registry (so new methods have theirs)."""

    def __getitem__(self, name: str) -> str:
        if name not in methods.names():
            raise KeyError(name)
        return methods.get(name).color

    def __iter__(self) -> Iterator[str]:
        return iter(methods.names())

    def __len__(self) -> int:
        return len(methods.names())


#: One colour per method, the same in every figure (the registry's ``Method.color``).
METHOD_COLORS: Mapping[str, str] = _MethodColors()
_LIMIT_STYLE = dict(color="tab:red", lw=0.8, ls="--", alpha=0.8)
_DERIV = ("", "/s", "/s²")
_JOINT_TITLES = ("θ1 (shoulder)", "θ2 (elbow)", "d3 (quill)", "θ4 (wrist)")
_DERIV_NAME = ("position", "velocity", "acceleration")
_SYMBOL = ("q", "q̇", "q̈")


def _quantity_label(j: int, d: int) -> str:
    """Axis label of derivative ``d`` (0, 1, 2) of joint ``j``, e.g. "θ1 velocity [rad/s]"."""
    unit = JOINT_UNITS[j] + _DERIV[d]
    what = ("", " velocity", " accel.")[d]
    return f"{JOINT_LABELS[j]}{what} [{unit}]"


def _few_ticks(ax: Axes, nx: int = 5, ny: int = 4) -> None:
    # Fewer ticks: tick layout and labels are most of a redraw's cost.
    ax.xaxis.set_major_locator(MaxNLocator(nx))
    ax.yaxis.set_major_locator(MaxNLocator(ny))


def _span(lo: float, hi: float, margin: float = 0.08, floor: float = 1e-9) -> tuple[float, float]:
    """Axis limits around ``[lo, hi]`` with a margin; a flat curve gets a small band."""
    if not np.isfinite(lo) or not np.isfinite(hi):
        return -1.0, 1.0
    width = hi - lo
    pad = margin * width if width > floor else max(abs(hi), 1.0) * 0.05
    return lo - pad, hi + pad


def _fit_ylim(ax: Axes, values: Sequence[np.ndarray], limits: tuple[float, float] | None = None,
              near: float = 0.5) -> None:
    """Fit the y-range to the data; show a limit only when the data come near it.

    A limit is brought into view when the data come within ``near`` of the
    limits' half-range of it, so that a violation is seen as the curve
    crossing the dashed line while a far-away limit does not flatten the curve.
    """
    ax.set_ylim(*_fitted_ylim(values, limits, near))


def _fitted_ylim(values: Sequence[np.ndarray], limits: tuple[float, float] | None = None,
                 near: float = 0.5) -> tuple[float, float]:
    """The y-range :func:`_fit_ylim` gives ``values``."""
    lo = min(float(np.min(v)) for v in values)
    hi = max(float(np.max(v)) for v in values)
    if limits is not None:
        lmin, lmax = limits
        reach = near * 0.5 * (lmax - lmin)
        if hi >= lmax - reach:
            hi = max(hi, lmax)
        if lo <= lmin + reach:
            lo = min(lo, lmin)
    return _span(lo, hi)


def _show_limits_in_view(ax: Axes, lines: Sequence[Any]) -> None:
    """Hide the limit lines outside the y-range (an invisible artist costs nothing to draw)."""
    lo, hi = ax.get_ylim()
    for line in lines:
        line.set_visible(bool(lo <= line.get_ydata()[0] <= hi))


#: Base font size (points) of the apps' figures: canvases small enough that an app's plots,
#: sliders and messages fit a 1366x768 laptop screen with JupyterLab's file browser open.
APP_FONTSIZE = 8.0

_PT = 1.0 / 72.0                 # inches per point
_TICK_PT = 3.5 + 3.5             # tick length + tick-label pad (matplotlib's defaults)
#: Gap between rows of axes: more than twice a tick's length, so that the ticks of one row stay
#: on its side of the middle of the gap (the border of its cell, :func:`_cells`).
_ROW_GAP_PT = 10.0


def _held(current: tuple[float, float] | None, wanted: tuple[float, float], fill: float = 0.6,
          grow: float = 0.25, right_only: bool = False) -> tuple[float, float]:
    """Axis limits of a live figure, changed only when they must.

    ``current`` is kept while it contains ``wanted`` and ``wanted`` spans at
    least ``fill`` of it; otherwise the limits become ``wanted`` widened by
    ``grow`` of its span (on the right only for a time axis, where paths grow
    at the end), so that the next small change fits again.  ``current=None``
    (the first update): ``wanted`` itself.  A kept range means the next
    redraw blits the curves over the cached axes (:class:`FramePainter`).
    """
    lo, hi = float(wanted[0]), float(wanted[1])
    if current is None:
        return lo, hi
    clo, chi = float(current[0]), float(current[1])
    if clo <= lo and hi <= chi and (hi - lo) >= fill * (chi - clo):
        return clo, chi
    pad = grow * (hi - lo)
    return (lo, hi + pad) if right_only else (lo - 0.5 * pad, hi + 0.5 * pad)


def _label_coords(ax: Axes, fontsize: float, ychars: float = 4.5) -> None:
    """Fixed axis-label positions just outside the tick labels (axes fractions).

    Computed once from the axes' size in inches, so that matplotlib does not
    measure every tick label (and those of its shared siblings) on each
    redraw to place the labels.  ``ychars``: room for the y tick labels, in
    characters.
    """
    pos = ax.get_position()
    fig = ax.figure
    w_pt = max(pos.width * fig.get_figwidth() / _PT, 1.0)
    h_pt = max(pos.height * fig.get_figheight() / _PT, 1.0)
    ax.xaxis.set_label_coords(0.5, -(_TICK_PT + 1.3 * fontsize + 1.0) / h_pt)
    ax.yaxis.set_label_coords(-(_TICK_PT + ychars * 0.62 * fontsize + 1.5) / w_pt, 0.5)


def _margins(fig: Figure, left: float, right: float, bottom: float, top: float) -> dict:
    """``subplots_adjust``-style fractions for margins given in points."""
    w, h = fig.get_size_inches()
    return dict(left=left * _PT / w, right=1.0 - right * _PT / w,
                bottom=bottom * _PT / h, top=1.0 - top * _PT / h)


class FramePainter:
    """Puts a figure on its canvas fast: the moving artists blitted over a cached background.

    matplotlib's blitting (:meth:`~matplotlib.backend_bases.FigureCanvasBase.copy_from_bbox`,
    ``restore_region``, ``draw_artist``): the figure is rendered once without its
    moving artists (curves, points, labels) and that picture is kept; each
    :meth:`paint` restores it and draws the moving artists on top, a few
    milliseconds instead of a full redraw dominated by axes, ticks and text.

    When an update changes an axes' limits (``axes_keys()``, a summary per
    axes), only that axes is drawn again into the kept picture: its *cell*
    (the axes and, in the margins, its tick labels, axis labels and title:
    the figure split at the middle of the gaps between neighbouring axes) is
    cleared and the axes drawn there alone.  The whole figure is rendered
    again when ``background()`` (everything else) or the canvas size
    changes, and when anything else drew the canvas since (its
    ``draw_event``, e.g. the browser asking for a redraw).

    Under ipympl the frame is then sent to the browser at once (``blit``), one
    round trip sooner than ``draw_idle``, which waits for the browser to ask
    for it; it is sent whole (not as a difference to the previous frame),
    since the browser shows only the latest of frames that arrive faster
    than it decodes them.  A canvas that cannot blit (not Agg-based), or an
    ipympl canvas whose browser side has not started yet, gets
    ``draw_idle()``.

    Parameters
    ----------
    figure : Figure
    moving : callable
        Returns the artists an update moves (evaluated on each paint).
    background : callable
        Returns a hashable summary of what, besides the axes' own limits,
        an update may change.
    axes_keys : callable, optional
        Returns ``(axes, key)`` pairs: when only some keys change, only those
        axes are drawn again.  Default: none (any change renders everything).

    Attributes
    ----------
    counts : dict
        How many paints were ``"full"``, ``"partial"``, ``"blit"`` or ``"idle"``.
    """

    def __init__(self, figure: Figure, moving: Callable[[], Iterable[Artist]],
                 background: Callable[[], Hashable],
                 axes_keys: Callable[[], Iterable[tuple[Axes, Hashable]]] | None = None) -> None:
        self.figure = figure
        self._moving, self._background = moving, background
        self._axes_keys = axes_keys or (lambda: ())
        self._saved: Any = None
        self._key: Hashable = None
        self._keys: dict[Axes, Hashable] = {}
        self._own = False
        self.counts = {"full": 0, "partial": 0, "blit": 0, "idle": 0}
        self._cid = figure.canvas.mpl_connect("draw_event", self._drawn)

    def _drawn(self, event: Any) -> None:
        if not self._own:           # somebody else rendered: the saved background may be stale
            self._saved = None

    def invalidate(self) -> None:
        """Render the background again on the next paint (e.g. after the axes were rebuilt)."""
        self._saved = None

    def paint(self) -> str:
        """Render the figure into its canvas and show it; which of ``counts`` it was."""
        fig = self.figure
        canvas = fig.canvas
        # Not Agg-based, or an ipympl canvas whose browser side has not started yet (it then
        # sets up its canvas from the first frame it asks for): leave it to the backend.
        if not isinstance(canvas, FigureCanvasAgg) or getattr(canvas, "syncing_data_url", False):
            canvas.draw_idle()
            self.counts["idle"] += 1
            return "idle"
        moving = [a for a in self._moving() if a is not None]
        key = (self._background(), tuple(fig.bbox.bounds), fig.dpi)
        keys = dict(self._axes_keys())
        if self._saved is None or key != self._key or keys.keys() != self._keys.keys():
            kind = "full"
        else:
            changed = [ax for ax, k in keys.items() if k != self._keys[ax]]
            kind = ("blit" if not changed else "full" if len(changed) == len(keys)
                    else "partial")
        if kind != "blit":
            shown = [a.get_visible() for a in moving]
            for a in moving:
                a.set_visible(False)
            self._own = True
            try:
                if kind == "full":
                    # Agg's own draw: renders only (ipympl's draw would also send the frame).
                    FigureCanvasAgg.draw(canvas)
                else:
                    canvas.restore_region(self._saved)
                    self._redraw_cells(canvas, changed)
            finally:
                self._own = False
                for a, v in zip(moving, shown):
                    a.set_visible(v)
            self._saved = canvas.copy_from_bbox(fig.bbox)
            self._key, self._keys = key, keys
        else:
            canvas.restore_region(self._saved)
        for a in moving:
            if a.get_visible():
                fig.draw_artist(a)
        if hasattr(canvas, "_force_full"):
            # A whole frame, not a difference to the last one: frames sent unasked may arrive
            # faster than the browser decodes them, and it then shows only the latest.
            canvas._force_full = True
        canvas.blit(fig.bbox)       # ipympl: sends the frame; Agg: nothing to send
        fig.stale = False           # shown as it is: nothing left for pyplot's draw_all to do
        self.counts[kind] += 1
        return kind

    def _redraw_cells(self, canvas: FigureCanvasAgg, axes: list[Axes]) -> None:
        """Clear each axes' cell to the figure's colour and draw the axes alone there."""
        fig = self.figure
        renderer = canvas.get_renderer()
        pixels = np.asarray(renderer.buffer_rgba())
        height = pixels.shape[0]
        face = np.round(255 * np.asarray(matplotlib.colors.to_rgba(fig.get_facecolor())))
        cells = _cells(fig)
        for ax in axes:
            for x0, y0, x1, y1 in cells[ax]:
                # Display y grows upwards, the buffer's rows downwards.
                pixels[height - y1:height - y0, x0:x1] = face.astype(np.uint8)
        for ax in axes:
            ax.draw(renderer)

    def close(self) -> None:
        """Stop listening to the canvas."""
        self.figure.canvas.mpl_disconnect(self._cid)
        self._saved = None


def _cells(fig: Figure) -> dict[Axes, list[tuple[int, int, int, int]]]:
    """Each axes' cell in display pixels, as rectangles ``(x0, y0, x1, y1)``: the axes and its margins.

    The cells tile the figure.  Horizontally an axes owns the gap to its
    left (its y tick labels and label), from just right of the left
    neighbour's spine; below its bottom edge (the x tick labels) the border
    moves right by half a tick label, since the last x tick label of the
    left neighbour reaches that far into the gap.  Vertically a cell runs
    from the middle of the gap to the axes below to the middle of the gap to
    the axes above (the figure's edges for the bottom and top rows: x tick
    labels, titles).
    """
    W, H = int(round(fig.bbox.width)), int(round(fig.bbox.height))
    overhang = int(math.ceil(10.0 * fig.dpi / 72.0))        # half of a 4-character tick label
    boxes = {ax: ax.bbox for ax in fig.axes if ax.get_visible()}
    out = {}
    for ax, b in boxes.items():
        def side(test):
            return [o for a, o in boxes.items() if a is not ax and test(o)]
        left = side(lambda o: o.x1 <= b.x0 + 1 and o.y0 < b.y1 and b.y0 < o.y1)
        right = side(lambda o: o.x0 >= b.x1 - 1 and o.y0 < b.y1 and b.y0 < o.y1)
        below = side(lambda o: o.y1 <= b.y0 + 1 and o.x0 < b.x1 and b.x0 < o.x1)
        above = side(lambda o: o.y0 >= b.y1 - 1 and o.x0 < b.x1 and b.x0 < o.x1)
        lx = int(math.floor(max(o.x1 for o in left))) if left else None
        rx = int(math.ceil(b.x1))
        # (a spine's antialiased edge reaches one pixel beyond the axes' box)
        x0, x1 = (lx + 3 if left else 0), (rx + 2 if right else W)
        bx0, bx1 = (lx + overhang if left else 0), (rx + overhang if right else W)
        y0 = int(math.floor((b.y0 + max(o.y1 for o in below)) / 2)) if below else 0
        y1 = int(math.ceil((b.y1 + min(o.y0 for o in above)) / 2)) if above else H
        yb = int(math.floor(b.y0))
        out[ax] = [(max(x0, 0), max(yb, 0), min(x1, W), min(y1, H)),
                   (max(bx0, 0), max(y0, 0), min(bx1, W), min(yb, H))]
    return out


_robot = as_robot


def _trajectory(name: str, traj: Any) -> PPoly:
    return check_trajectory(traj, name, joints=4)


def _points(points: Any) -> PathPoints:
    return as_instance("points", points, PathPoints, "a PathPoints")


def _new_figure(fig: Figure | None, figsize: tuple[float, float]) -> Figure:
    if fig is not None:
        fig.clear()
        return fig
    return plt.figure(figsize=figsize)


# ---------------------------------------------------------------------- Figure 2
class WorkspacePlot:
    """The paper's Figure 2: the workspace in the xy plane (left) and along z (right).

    Parameters
    ----------
    ax_xy, ax_z : Axes
        Where to draw the plane and the z panel.  The z panel has time on
        its horizontal axis, so that each point shows its time and height and
        the path's z(t) is drawn through them.
    robot : Scara, optional
    elbow : {"right", "left"}
        The branch whose reachable region is shaded.
    live : bool
        An app's figure: the z panel's time range changes only when it must
        (:func:`_held`), so that most updates are blitted.
    fontsize : float
        Base font size in points (:data:`APP_FONTSIZE` in the apps).

    Attributes
    ----------
    points_xy, selected_xy, path_xy, points_z, selected_z, path_z : Line2D
        The artists that :meth:`update` changes.
    labels : list of Text
        The point numbers (0-based, as in the error messages).
    """

    def __init__(self, ax_xy: Axes, ax_z: Axes, robot: Scara | None = None,
                 elbow: str = "right", live: bool = False, fontsize: float = 10.0) -> None:
        self.robot = Scara() if robot is None else robot
        self.ax_xy, self.ax_z = ax_xy, ax_z
        self.figure = ax_xy.figure
        self.live = bool(live)
        self.fontsize = float(fontsize)
        r_min, r_max = self.robot.reach
        a = np.linspace(0.0, 2 * np.pi, 181)
        # The annulus r_min ≤ r ≤ r_max bounds what any branch reaches.
        for r in (r_min, r_max):
            ax_xy.plot(r * np.cos(a), r * np.sin(a), color="0.6", lw=0.8, ls=":")
        self.region = ax_xy.fill([0.0], [0.0], color="tab:green", alpha=0.12, lw=0)[0]
        self.outline = ax_xy.plot([], [], color="tab:green", lw=1.0)[0]
        self.set_elbow(elbow)
        ax_xy.plot([0.0], [0.0], marker="+", color="0.3", ms=10, ls="none")
        self.path_xy = ax_xy.plot([], [], color=METHOD_COLORS.get("virtual", "C1"), lw=1.5)[0]
        self.points_xy = ax_xy.plot([], [], "o", color="k", ms=6, zorder=4)[0]
        self.selected_xy = ax_xy.plot([], [], "o", mfc="none", mec="tab:red", ms=13, mew=2,
                                      zorder=5)[0]
        self.labels: list[Any] = []
        lim = 1.08 * r_max
        ax_xy.set_xlim(-lim, lim)
        ax_xy.set_ylim(-lim, lim)
        ax_xy.set_aspect("equal", adjustable="box")
        fs = self.fontsize
        ax_xy.set_xlabel("x [m]", fontsize=fs)
        ax_xy.set_ylabel("y [m]", fontsize=fs)
        ax_xy.set_title("workspace, xy plane", fontsize=fs, y=1.01)
        ax_xy.apply_aspect()            # the box the equal aspect gives, for the label positions
        _label_coords(ax_xy, fs, ychars=4.5)
        _few_ticks(ax_xy, 5, 5)

        z0, z1 = self.robot.z_stroke
        ax_z.axhspan(z0, z1, color="tab:green", alpha=0.12, lw=0)
        for z in (z0, z1):
            ax_z.axhline(z, color="tab:green", lw=1.0)
        self.path_z = ax_z.plot([], [], color=METHOD_COLORS.get("virtual", "C1"), lw=1.5)[0]
        self.points_z = ax_z.plot([], [], "o", color="k", ms=6, zorder=4)[0]
        self.selected_z = ax_z.plot([], [], "o", mfc="none", mec="tab:red", ms=13, mew=2,
                                    zorder=5)[0]
        pad = 0.1 * (z1 - z0)
        ax_z.set_ylim(z0 - pad, z1 + pad)
        ax_z.set_xlabel("t [s]", fontsize=fs)
        ax_z.set_ylabel("z [m]", fontsize=fs)
        ax_z.set_title("z axis (stroke)", fontsize=fs, y=1.01)
        _label_coords(ax_z, fs, ychars=4.5)
        _few_ticks(ax_z, 4, 5)
        for ax in (ax_xy, ax_z):
            ax.tick_params(labelsize=0.9 * fs)
        self._time_range: tuple[float, float] | None = None

    def set_elbow(self, elbow: str) -> None:
        """Shade the reachable region of one elbow branch."""
        xy = self.robot.workspace_outline(elbow)
        self.outline.set_data(xy[:, 0], xy[:, 1])
        self.region.set_xy(xy)
        self.elbow = elbow

    def moving_artists(self) -> list[Any]:
        """What :meth:`update` moves (blitted by :class:`FramePainter`)."""
        return [self.path_xy, self.points_xy, self.selected_xy, self.path_z, self.points_z,
                self.selected_z, *self.labels]

    def background_key(self) -> tuple:
        """What, besides the axes' limits, a setter may change: the shaded branch."""
        return (self.elbow,)

    def axes_keys(self) -> list[tuple[Axes, tuple]]:
        """Each panel and its limits (the z panel's time range follows the path)."""
        return [(ax, (ax.get_xlim(), ax.get_ylim())) for ax in (self.ax_xy, self.ax_z)]

    def update(self, t: np.ndarray, poses: np.ndarray, selected: int | None = None,
               path_t: np.ndarray | None = None, path: np.ndarray | None = None,
               color: str | None = None) -> None:
        """Show the points ``(t, poses)``, the selected one and the path ``path`` at ``path_t``."""
        t = np.asarray(t, dtype=float)
        poses = np.asarray(poses, dtype=float)
        self.points_xy.set_data(poses[:, 0], poses[:, 1])
        self.points_z.set_data(t, poses[:, 2])
        if selected is None:
            self.selected_xy.set_data([], [])
            self.selected_z.set_data([], [])
        else:
            self.selected_xy.set_data(poses[selected:selected + 1, 0], poses[selected:selected + 1, 1])
            self.selected_z.set_data(t[selected:selected + 1], poses[selected:selected + 1, 2])
        if path is not None:
            self.path_xy.set_data(path[:, 0], path[:, 1])
            self.path_z.set_data(path_t, path[:, 2])
        if color is not None:
            self.path_xy.set_color(color)
            self.path_z.set_color(color)
        # Point numbers: reuse the Text artists, add or remove only the difference.
        while len(self.labels) < len(t):
            self.labels.append(self.ax_xy.text(0, 0, "", fontsize=0.85 * self.fontsize,
                                               color="0.2", zorder=6, clip_on=True))
        while len(self.labels) > len(t):
            self.labels.pop().remove()
        offset = 0.018 * np.diff(self.ax_xy.get_xlim())[0]
        for i, (lab, p) in enumerate(zip(self.labels, poses)):
            lab.set_position((p[0] + offset, p[1] + offset))
            lab.set_text(str(i))
        # The z panel leaves one last interval of room to the right, to add a point there.
        step = t[-1] - t[-2] if t.size > 1 else 1.0
        wanted = (t[0] - 0.05 * (t[-1] - t[0] + step), t[-1] + step)
        if self.live:
            wanted = _held(self._time_range, wanted, right_only=True)
        self._time_range = wanted
        self.ax_z.set_xlim(*wanted)

    def data_to_canvas_fraction(self, ax: Axes, x: float, y: float) -> tuple[float, float]:
        """Where data point ``(x, y)`` of ``ax`` lies on the canvas, as fractions from its top left.

        For browser tests: the pixel to click is ``(left + fx * width,
        top + fy * height)`` of the figure's canvas element.
        """
        ax.apply_aspect()
        px, py = ax.transData.transform((x, y))
        w, h = self.figure.bbox.width, self.figure.bbox.height
        return float(px / w), float(1.0 - py / h)


def figure2(points: PathPoints | None = None, robot: Scara | None = None, elbow: str = "right",
            trajectory: Trajectory | None = None, fig: Figure | None = None,
            samples: int = 241, fontsize: float = 10.0) -> WorkspacePlot:
    """Draw the paper's Figure 2 (with the path of ``trajectory`` when given).

    Parameters
    ----------
    points : PathPoints, optional
        Default: :func:`scara_lab.example_path`.
    robot : Scara, optional
    elbow : {"right", "left"}
    trajectory : Trajectory, optional
        A 4-joint trajectory through the points; its Cartesian path is drawn.
    fig : Figure, optional
        Drawn on (cleared first); default a new ``plt.figure()``.
    samples : int
        Samples of the drawn path.
    fontsize : float
        Base font size in points.

    Returns
    -------
    WorkspacePlot
        With ``.figure``, ``.ax_xy`` and ``.ax_z``.
    """
    robot = _robot(robot)
    points = example_path() if points is None else _points(points)
    as_choice("elbow", elbow, ("right", "left"))
    if trajectory is not None:
        _trajectory("trajectory", trajectory)
    fig = _new_figure(fig, (9.0, 4.6))
    ax_xy, ax_z = _workspace_axes(fig, fontsize)
    plot = WorkspacePlot(ax_xy, ax_z, robot, elbow, fontsize=fontsize)
    path_t = path = None
    if trajectory is not None:
        path_t = np.linspace(trajectory.x[0], trajectory.x[-1], samples)
        path = robot.fk(trajectory(path_t))
    plot.update(points.t, points.poses, path_t=path_t, path=path)
    return plot


def _workspace_axes(fig: Figure, fontsize: float = 10.0) -> tuple[Axes, Axes]:
    """Fixed positions: the (square) plane on the left, the z panel filling the rest."""
    w, h = fig.get_size_inches() / _PT                      # in points
    ticks = _TICK_PT + 1.3 * fontsize
    left = _TICK_PT + 4.5 * 0.62 * fontsize + 1.3 * fontsize + 4.0    # tick labels, y label
    bottom, top, right = ticks + 1.3 * fontsize + 3.0, 1.4 * fontsize + 5.0, 6.0
    side = h - bottom - top                                  # the plane's square
    ax_xy = fig.add_axes((left / w, bottom / h, side / w, side / h))
    z_left = left + side + left
    ax_z = fig.add_axes((z_left / w, bottom / h, max(w - z_left - right, 0.2 * w) / w, side / h))
    return ax_xy, ax_z


# ---------------------------------------------------------------------- Figure 3
class ProfilesPlot:
    """The paper's Figure 3: joint position, velocity and acceleration profiles.

    Parameters
    ----------
    axes : array of Axes, shape (3, 4)
        Rows: q, q̇, q̈; columns: θ1, θ2, d3, θ4.
    robot : Scara, optional
        Its velocity and acceleration limits are drawn dashed (and its joint
        limits on the position row), each shown when the curve comes near.
    ax_path : Axes, optional
        Where to draw the resulting Cartesian path in the xy plane.
    color : str, optional
        The curves' colour (default: the virtual-point spline's).
    live : bool
        An app's figure: axis limits change only when they must
        (:func:`_held`), so that most updates are blitted.
    fontsize : float
        Base font size in points (:data:`APP_FONTSIZE` in the apps).

    Attributes
    ----------
    curves : ndarray of Line2D, shape (3, 4)
    limit_lines : list (3) of list (4) of [Line2D, Line2D]
        The dashed limits of each axes (hidden while out of its y-range).
    knots : list of Line2D
        The path points on the position row.
    path : Line2D or None
    """

    def __init__(self, axes: np.ndarray, robot: Scara | None = None,
                 ax_path: Axes | None = None, color: str | None = None, live: bool = False,
                 fontsize: float = 10.0) -> None:
        self.robot = _robot(robot)
        color = METHOD_COLORS.get("virtual", "C1") if color is None else color
        self.axes = np.asarray(axes)
        if self.axes.shape != (3, 4):
            raise ValueError(f"`axes` must be a (3, 4) array (q, q̇, q̈ × 4 joints), "
                             f"got shape {self.axes.shape}")
        self.figure = self.axes[0, 0].figure
        self.live = bool(live)
        fs = self.fontsize = float(fontsize)
        self.limits = np.empty((3, 4, 2))
        self.limits[0] = self.robot.joint_limits
        self.limits[1] = np.stack([-self.robot.velocity_limits, self.robot.velocity_limits], -1)
        self.limits[2] = np.stack([-self.robot.acceleration_limits,
                                   self.robot.acceleration_limits], -1)
        self.curves = np.empty((3, 4), dtype=object)
        self.limit_lines: list[list[list[Any]]] = [[[] for _ in range(4)] for _ in range(3)]
        self.knots = []
        for d in range(3):
            for j in range(4):
                ax = self.axes[d, j]
                self.limit_lines[d][j] = [ax.axhline(lim, **_LIMIT_STYLE)
                                          for lim in self.limits[d, j]]
                if d:
                    ax.axhline(0.0, color="0.7", lw=0.6)
                self.curves[d, j] = ax.plot([], [], color=color, lw=1.5)[0]
                # The joint is in the column's title: the axis says which derivative, and its unit.
                ax.set_ylabel(f"{_SYMBOL[d]} [{JOINT_UNITS[j]}{_DERIV[d]}]", fontsize=fs)
                _label_coords(ax, fs, ychars=4.2)
                ax.tick_params(labelsize=0.85 * fs)
                _few_ticks(ax, 4, 3 if self.live else 4)
                if d == 2:
                    ax.set_xlabel("t [s]", fontsize=fs)
                else:
                    ax.tick_params(labelbottom=False)
        for j in range(4):
            # A given y keeps matplotlib from re-placing the title on every redraw.
            self.axes[0, j].set_title(_JOINT_TITLES[j], fontsize=fs, y=1.02)
        for j in range(4):
            self.knots.append(self.axes[0, j].plot([], [], "o", color="k", ms=4, zorder=4)[0])
        self.ax_path = ax_path
        self.path = None
        self.path_points = None
        self._ranges: dict[tuple[int, int] | str, tuple[float, float]] = {}
        if ax_path is not None:
            xy = self.robot.workspace_outline("right")
            ax_path.plot(xy[:, 0], xy[:, 1], color="tab:green", lw=0.8)
            self.path = ax_path.plot([], [], color=color, lw=1.5)[0]
            self.path_points = ax_path.plot([], [], "o", color="k", ms=4)[0]
            r = 1.08 * self.robot.reach[1]
            ax_path.set_xlim(-r, r)
            ax_path.set_ylim(-r, r)
            ax_path.set_aspect("equal", adjustable="box")
            ax_path.set_xlabel("x [m]", fontsize=0.85 * fs)
            ax_path.set_ylabel("y [m]", fontsize=0.85 * fs)
            ax_path.set_title("Cartesian path", fontsize=fs, y=1.01)
            ax_path.tick_params(labelsize=0.85 * fs)
            _few_ticks(ax_path, 4, 4)

    def moving_artists(self) -> list[Any]:
        """What :meth:`update` moves (blitted by :class:`FramePainter`)."""
        return [*self.curves.ravel(), *self.knots, self.path, self.path_points]

    def background_key(self) -> tuple:
        """Nothing besides the axes' limits changes in an update."""
        return ()

    def axes_keys(self) -> list[tuple[Axes, tuple]]:
        """Each axes and its limits (the limit lines' visibility follows them)."""
        return [(ax, (ax.get_xlim(), ax.get_ylim())) for ax in self.axes.ravel()]

    def update(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
               t_points: np.ndarray | None = None, q_points: np.ndarray | None = None,
               cartesian: np.ndarray | None = None, poses: np.ndarray | None = None,
               color: str | None = None) -> None:
        """Show sampled profiles ``(N,)``, ``(N, 4)`` ×3, the path points and the Cartesian path."""
        t = np.asarray(t, dtype=float)
        xlim = (float(t[0]), float(t[-1])) if t[-1] > t[0] else (float(t[0]) - 1, float(t[0]) + 1)
        if self.live:
            xlim = _held(self._ranges.get("t"), xlim, right_only=True)
            self._ranges["t"] = xlim
        self.axes[0, 0].set_xlim(*xlim)                     # shared by every axes
        for d, data in enumerate((q, qd, qdd)):
            data = np.asarray(data, dtype=float)
            for j in range(4):
                ax = self.axes[d, j]
                line = self.curves[d, j]
                line.set_data(t, data[:, j])
                if color is not None:
                    line.set_color(color)
                extra = [data[:, j]]
                if d == 0 and q_points is not None:
                    extra.append(np.asarray(q_points)[:, j])
                wanted = _fitted_ylim(extra, tuple(self.limits[d, j]))
                if self.live:
                    wanted = _held(self._ranges.get((d, j)), wanted)
                    self._ranges[(d, j)] = wanted
                ax.set_ylim(*wanted)
                _show_limits_in_view(ax, self.limit_lines[d][j])
        if t_points is not None and q_points is not None:
            for j in range(4):
                self.knots[j].set_data(t_points, np.asarray(q_points)[:, j])
        if self.path is not None and cartesian is not None:
            self.path.set_data(cartesian[:, 0], cartesian[:, 1])
            if color is not None:
                self.path.set_color(color)
            if poses is not None:
                self.path_points.set_data(poses[:, 0], poses[:, 1])


def figure3(trajectory: Trajectory, robot: Scara | None = None,
            points: PathPoints | None = None, cartesian: bool = True,
            fig: Figure | None = None, samples: int = 241,
            fontsize: float = 10.0) -> ProfilesPlot:
    """Draw the paper's Figure 3: joint profiles of ``trajectory`` and its Cartesian path.

    Parameters
    ----------
    trajectory : Trajectory
        A 4-joint trajectory.
    robot : Scara, optional
    points : PathPoints, optional
        The path points, marked on the position row (their joint positions
        are the trajectory's values at their times).
    cartesian : bool
        Add the xy path of the end effector on the right.
    fig : Figure, optional
    samples : int
        Samples per curve.
    fontsize : float
        Base font size in points.

    Returns
    -------
    ProfilesPlot
    """
    robot = _robot(robot)
    _trajectory("trajectory", trajectory)
    points = None if points is None else _points(points)
    fig = _new_figure(fig, (13.0 if cartesian else 11.0, 6.0))
    axes, ax_path = _profile_axes(fig, cartesian, fontsize)
    color = METHOD_COLORS.get(getattr(trajectory, "method", ""), "C7")
    plot = ProfilesPlot(axes, robot, ax_path, color=color, fontsize=fontsize)
    t = np.linspace(trajectory.x[0], trajectory.x[-1], samples)
    q = trajectory(t)
    t_points = q_points = poses = None
    if points is not None:
        t_points = points.t
        q_points = trajectory(points.t)
        poses = points.poses
    plot.update(t, q, trajectory(t, 1), trajectory(t, 2), t_points, q_points,
                robot.fk(q), poses)
    return plot


def _profile_axes(fig: Figure, cartesian: bool, fontsize: float = 10.0
                  ) -> tuple[np.ndarray, Axes | None]:
    """Fixed positions: a 3 × 4 grid (sharing the time axis), the Cartesian path on the right."""
    w, h = fig.get_size_inches() / _PT
    ylabels = _TICK_PT + 4.2 * 0.62 * fontsize + 1.3 * fontsize + 4.0   # y tick labels + label
    right = 0.27 * w if cartesian else 5.0
    margins = _margins(fig, left=ylabels, right=right,
                       bottom=_TICK_PT + 2.6 * fontsize + 3.0, top=1.5 * fontsize + 5.0)
    width = (w - ylabels - right - 3 * ylabels) / 4.0
    height = (h * (margins["top"] - margins["bottom"]) - 2 * _ROW_GAP_PT) / 3.0
    gs = fig.add_gridspec(3, 4, wspace=ylabels / width, hspace=_ROW_GAP_PT / height, **margins)
    axes = np.empty((3, 4), dtype=object)
    for d in range(3):
        for j in range(4):
            axes[d, j] = fig.add_subplot(gs[d, j], sharex=axes[0, 0] if d or j else None)
    ax_path = fig.add_axes((0.75, 0.2, 0.235, 0.6)) if cartesian else None
    return axes, ax_path


# ---------------------------------------------------------------------- comparison
class ComparisonPlot:
    """Two or more methods of one joint side by side (notebook 05).

    Parameters
    ----------
    axes : array of Axes, shape (3, len(methods))
        Rows q, q̇, q̈; one column per method (rows share their y-axis so
        that the methods can be compared by eye).
    robot : Scara, optional
        Its limits are drawn dashed when the curves come near them.
    methods : sequence of str
        The registered methods of the columns, in order (default: the
        natural and the virtual-point spline).
    live : bool
        An app's figure: axis limits change only when they must
        (:func:`_held`), so that most updates are blitted.
    fontsize : float
        Base font size in points (:data:`APP_FONTSIZE` in the apps).

    Attributes
    ----------
    curves : dict of str to list of Line2D
        Per method, the q, q̇, q̈ curves.
    points : dict of str to Line2D
        The path points on the position row.
    virtual_points : Line2D
        The two virtual points (position row of the first method that has them).
    ends : dict of str to Line2D
        The end velocities, on the velocity row.
    limit_lines : list (3) of list of Line2D
        Per row, the dashed limits of the chosen joint (hidden while out of view).
    """

    def __init__(self, axes: np.ndarray, robot: Scara | None = None,
                 methods: Sequence[str] = ("natural", "virtual"), live: bool = False,
                 fontsize: float = 10.0) -> None:
        self.robot = _robot(robot)
        self.methods = tuple(methods)
        self.live = bool(live)
        fs = self.fontsize = float(fontsize)
        self._ranges: dict[int | str, tuple[float, float]] = {}
        self.axes = np.asarray(axes)
        if self.axes.shape != (3, len(self.methods)):
            raise ValueError(f"`axes` must be a (3, {len(self.methods)}) array (q, q̇, q̈ × "
                             f"{', '.join(self.methods)}), got shape {self.axes.shape}")
        self.figure = self.axes[0, 0].figure
        self.curves: dict[str, list[Any]] = {}
        self.points: dict[str, Any] = {}
        self.ends: dict[str, Any] = {}
        self.limit_lines: list[list[Any]] = [[], [], []]
        for col, name in enumerate(self.methods):
            method = _method(name)
            self.curves[name] = []
            for d in range(3):
                ax = self.axes[d, col]
                for _ in range(2):
                    self.limit_lines[d].append(ax.axhline(0.0, **_LIMIT_STYLE))
                if d:
                    ax.axhline(0.0, color="0.7", lw=0.6)
                self.curves[name].append(ax.plot([], [], color=method.color, lw=1.6)[0])
                ax.tick_params(labelsize=0.85 * fs)
                _few_ticks(ax, 5, 3)
                _label_coords(ax, fs, ychars=4.2)
                if d < 2:
                    ax.tick_params(labelbottom=False)
                if col:
                    ax.tick_params(labelleft=False)
            self.points[name] = self.axes[0, col].plot([], [], "o", color="k", ms=5,
                                                       zorder=4)[0]
            self.ends[name] = self.axes[1, col].plot([], [], "D", color=method.color, mec="k",
                                                     ms=6, zorder=4)[0]
            self.axes[0, col].set_title(method.label, fontsize=fs, y=1.02)
            self.axes[2, col].set_xlabel("t [s]", fontsize=0.85 * fs)
        self.virtual_points = None
        self._joint: int | None = None

    def _set_joint(self, j: int) -> None:
        lim = [self.robot.joint_limits[j],
               (-self.robot.velocity_limits[j], self.robot.velocity_limits[j]),
               (-self.robot.acceleration_limits[j], self.robot.acceleration_limits[j])]
        self.limits = [tuple(map(float, v)) for v in lim]
        for d in range(3):
            for k, line in enumerate(self.limit_lines[d]):
                y = self.limits[d][k % 2]
                line.set_ydata([y, y])
            self.axes[d, 0].set_ylabel(_quantity_label(j, d), fontsize=0.85 * self.fontsize)
        self._joint = j
        self._ranges.clear()                  # another joint: fit its ranges afresh

    def moving_artists(self) -> list[Any]:
        """What :meth:`update` moves (blitted by :class:`FramePainter`)."""
        out = [a for name in self.methods for a in self.curves[name]]
        out += [self.points[n] for n in self.methods] + [self.ends[n] for n in self.methods]
        return out + [self.virtual_points]

    def background_key(self) -> tuple:
        """The joint: its labels and limit lines are on every axes."""
        return (self._joint,)

    def axes_keys(self) -> list[tuple[Axes, tuple]]:
        """Each axes and its (row's) limits; the limit lines' visibility follows them."""
        return [(ax, (ax.get_xlim(), ax.get_ylim())) for ax in self.axes.ravel()]

    def update(self, result: ComparisonResult) -> None:
        """Show a :class:`~scara_lab.course.compare.ComparisonResult` (artists only, no rebuild)."""
        if result.joint != self._joint:
            self._set_joint(result.joint)
        if tuple(result.methods) != self.methods:
            raise ValueError(f"the result compares {', '.join(result.methods)}; this plot "
                             f"draws {', '.join(self.methods)}")
        t_pts, q_pts = result.t_points, result.q_points
        for name in self.methods:
            t, *data = result.curves[name]
            for line, y in zip(self.curves[name], data):
                line.set_data(t, y)
            self.points[name].set_data(result.point_times.get(name, t_pts), q_pts)
            r = result.readouts[name]
            self.ends[name].set_data([t[0], t[-1]], [r.v_start, r.v_end])
        if result.virtual_method is not None:
            if self.virtual_points is None:     # created once, on the first result that has them
                col = self.methods.index(result.virtual_method)
                self.virtual_points = self.axes[0, col].plot(
                    [], [], "s", mfc="none", mec="tab:red", ms=7, mew=1.5, zorder=5)[0]
            self.virtual_points.set_data(result.virtual_times, result.virtual_positions)
        t0 = float(min(result.curves[m][0][0] for m in self.methods))
        t1 = float(max(result.curves[m][0][-1] for m in self.methods))
        pad = 0.02 * (t1 - t0)
        # One x-range for all (shared); each row's y-range fits every method.
        xlim = (t0 - pad, t1 + pad)
        if self.live:
            xlim = self._ranges["t"] = _held(self._ranges.get("t"), xlim, right_only=True)
        self.axes[0, 0].set_xlim(*xlim)
        for d in range(3):
            values = [result.curves[m][d + 1] for m in self.methods]
            if d == 0:
                values.append(q_pts)
                if result.virtual_positions is not None:
                    values.append(result.virtual_positions)
            wanted = _fitted_ylim(values, self.limits[d])
            if self.live:
                wanted = self._ranges[d] = _held(self._ranges.get(d), wanted)
            self.axes[d, 0].set_ylim(*wanted)
            _show_limits_in_view(self.axes[d, 0], self.limit_lines[d])


def comparison_figure(model: ComparisonModel | ComparisonResult | None = None,
                      robot: Scara | None = None, fig: Figure | None = None,
                      fontsize: float = 10.0) -> ComparisonPlot:
    """Draw the comparison of the model's methods for one joint.

    Parameters
    ----------
    model : ComparisonModel or ComparisonResult, optional
        Default: a new :class:`~scara_lab.course.compare.ComparisonModel` on the
        example path.
    robot : Scara, optional
        Default: the model's robot.
    fig : Figure, optional
    fontsize : float
        Base font size in points.

    Returns
    -------
    ComparisonPlot
    """
    if model is None:
        model = ComparisonModel(robot=robot)
    if isinstance(model, ComparisonModel):
        robot = model.robot if robot is None else robot
        result = model.result
    elif isinstance(model, ComparisonResult):
        result = model
    else:
        raise ValueError(f"`model` must be a ComparisonModel or a ComparisonResult, "
                         f"got {type(model).__name__}")
    robot = _robot(robot)
    fig = _new_figure(fig, (9.0 if len(result.methods) <= 2 else 4.5 * len(result.methods), 6.0))
    axes = _comparison_axes(fig, len(result.methods), fontsize)
    plot = ComparisonPlot(axes, robot, result.methods, fontsize=fontsize)
    plot.update(result)
    return plot


def _method(name: str) -> "methods.Method":
    return methods.get(name)


def _comparison_axes(fig: Figure, columns: int = 2, fontsize: float = 10.0) -> np.ndarray:
    """Fixed positions: 3 rows (q, q̇, q̈) sharing their y-axis, one column per method."""
    ylabels = _TICK_PT + 4.2 * 0.62 * fontsize + 1.2 * fontsize + 4.0
    margins = _margins(fig, left=ylabels, right=6.0, bottom=_TICK_PT + 2.4 * fontsize + 3.0,
                       top=1.5 * fontsize + 5.0)
    height = (fig.get_figheight() / _PT * (margins["top"] - margins["bottom"])
              - 2 * _ROW_GAP_PT) / 3.0
    return fig.subplots(3, columns, sharex=True, sharey="row", squeeze=False,
                        gridspec_kw=dict(wspace=0.05, hspace=_ROW_GAP_PT / height, **margins))



# ---------------------------------------------------------------------- a controller run
def plot_tracking(run: "RunRecord", ax: Sequence[Axes] | None = None,
                  joints: Sequence[int] = (0, 1, 2, 3)) -> tuple[Axes, Axes]:
    """Tracking (reference dashed, measured solid) and following error of a run.

    Parameters
    ----------
    run : RunRecord
        What :func:`scara_lab.robot_side.controller.execute` returned.
    ax : pair of matplotlib Axes, optional
        Where to draw the tracking (first) and the following error (second);
        default: a new figure with two stacked axes sharing the time axis.
    joints : sequence of int
        Which joints to draw.

    Returns
    -------
    (Axes, Axes)
        The tracking and following-error axes.

    Raises
    ------
    ValueError
        ``run`` is not a run record, ``ax`` not a pair of axes, or a joint
        index outside 0..3.

    Notes
    -----
    The following error is drawn in mrad for the revolute joints and mm
    for the quill.  Dotted vertical lines mark the trajectory's start (after
    the approach move) and the stop; a fault's time is drawn in red.
    """
    from ..robot_side.controller import RunRecord

    as_instance("run", run, RunRecord, "a RunRecord from execute()")
    joints = [as_int(f"joints[{k}]", j, minimum=0, maximum=3, what="a joint index 0..3")
              for k, j in enumerate(joints)]
    if ax is None:
        fig = _new_figure(None, (8.0, 6.0))
        ax = fig.subplots(2, 1, sharex=True)
        fig.subplots_adjust(left=0.1, right=0.97, bottom=0.09, top=0.93, hspace=0.15)
    try:
        ax_q, ax_e = ax
    except (TypeError, ValueError):
        raise ValueError("`ax` must be a pair of Axes (tracking, following error)") from None
    t = run.time
    for j in joints:
        c = f"C{j}"
        ax_q.plot(t, run.q_ref[:, j], "--", color=c, lw=1.0)
        ax_q.plot(t, run.q[:, j], "-", color=c, lw=1.2,
                  label=f"{JOINT_LABELS[j]} [{JOINT_UNITS[j]}]")
        unit = "mm" if JOINT_UNITS[j] == "m" else "mrad"
        ax_e.plot(t, 1e3 * run.following_error[:, j], color=c, lw=1.0,
                  label=f"{JOINT_LABELS[j]} [{unit}]")
    ax_q.set_ylabel("joint position")
    ax_q.set_title("tracking: reference (dashed) and measured (solid)"
                   + ("" if run.completed else " — stopped by the supervisor"))
    ax_q.legend(loc="best", fontsize="small")
    ax_e.set_ylabel("following error  q_ref - q")
    ax_e.set_xlabel("time [s]")
    ax_e.axhline(0.0, color="0.6", lw=0.6)
    ax_e.legend(loc="best", fontsize="small")
    for a in (ax_q, ax_e):
        if not math.isnan(run.trajectory_start):
            a.axvline(run.trajectory_start, color="0.4", ls=":", lw=0.8)
        if run.stopped_at is not None:
            a.axvline(run.stopped_at, color="C3" if run.fault else "0.4", ls=":", lw=0.8)
    if run.fault is not None:
        ax_e.annotate(run.fault.message, (run.fault.time, 0.0), xytext=(4, 4),
                      textcoords="offset points", color="C3", fontsize="small")
    if np.isfinite(run.following_error).any():
        ax_e.set_xlim(t[0], t[-1])
    return ax_q, ax_e
