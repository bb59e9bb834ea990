"""The course's interactive apps: the comparison of two methods and the teach-in.

Thin views over the pure-logic models :class:`scara_lab.course.compare.ComparisonModel`
and :class:`scara_lab.course.teach.TeachInModel`: widgets call the model, the model
recomputes, and the figures of :mod:`scara_lab.course.plots` update their artists
in place (never rebuilt).  Interactive figures come from ipympl: run
``%matplotlib widget`` first; each app creates its figures with
``plt.figure()`` under ``plt.ioff()`` and places ``fig.canvas`` in its layout.
Under a non-widget backend (Agg in the tests) the apps work the same, with
an :class:`ipywidgets.Output` in place of the canvas.

Display an app with ``display(app)`` or by ending a cell with it (``app.widget``
is the root box).  Indices of points are 0-based, as in the error messages.
``app.text(name)`` gives a readout as the student reads it, without HTML
(e.g. ``app.text("violations")``).

Layout and speed (issue 16): each app fits JupyterLab's notebook on a
1366x768 screen with the file browser open (an output area of about 930
px, some 650 px of notebook in view): the comparison's figure, readouts,
status line and sliders together; the teach-in's Figures 2 and 3 together.
Each update renders its figures at once with
:class:`~scara_lab.course.plots.FramePainter` (the moving artists blitted
over a cached picture, only the axes whose limits changed redrawn) and
sends the frame; pyplot's automatic redraws are switched off for the apps'
figures.

In the course's website (``make book``) a notebook runs without a widget
frontend, so an app displayed there shows a static picture instead: a line
saying how to run it live, its figures drawn from its GUI-free model
(:meth:`ComparisonApp.static_figures`, :meth:`TeachInApp.static_figures`) as
PNG images, and its readouts.  The build says so by setting
``SCARA_LAB_BOOK=1`` (:data:`BOOK_ENV`, :func:`static_mode`); the notebooks
themselves do not change.

CSS classes (for browser tests)
-------------------------------
Every widget carries a class that starts with ``scara-``.

:class:`ComparisonApp` (notebook 05):

==================================  ==========================================
``scara-compare-app``               the root box
``scara-compare-figure``            the ipympl canvas (Output under Agg)
``scara-compare-joint``             Dropdown: the joint (0 θ1, 1 θ2, 2 d3, 3 θ4)
``scara-compare-method-{k}``        Dropdown: the method of column k (0-based), any
                                    registered one; a change rebuilds the figure's
                                    columns and the readouts
``scara-compare-method``            on every method dropdown
``scara-compare-slider-t{i}``       FloatSlider: time of point i (0-based)
``scara-compare-slider-q{i}``       FloatSlider: the joint's position at point i
``scara-compare-slider-fa``, ``-fb``  FloatSlider: virtual points' placement
                                    (fraction of the first / last interval)
``scara-compare-slider-v0``, ``-vf``, ``-a0``, ``-af``
                                    FloatSlider: imposed end velocities and
                                    accelerations (every compared method that
                                    takes them: the virtual-point spline, the
                                    Hermite cubics, the quintics…)
``scara-compare-slider``            on every slider above
``scara-compare-readouts``          HTML: the readout table (beside the figure)
``scara-readout-{m}-{key}``         its cells, ``m`` a compared method (natural, virtual, …);
                                    ``key`` in v0, vf, a0, af (the joint's end
                                    velocities / accelerations), peak-v, peak-a
                                    (this joint's peak |q̇|, |q̈|), violations
                                    (all joints: the count), duration
``scara-readout``                   on every cell above
``scara-compare-violations``        HTML: the violated limits, per method, in a
                                    box of fixed height that scrolls
``scara-compare-fastest``           ToggleButton "minimum-time version": each
                                    method that can be retimed is shown with
                                    the times :func:`~scara_lab.fastest_timing`
                                    chooses
``scara-compare-revision``          HTML "update #N": N grows on each recompute
``scara-compare-status``            HTML, right above the sliders: why an edit
                                    was refused (else empty); also has
                                    ``scara-status-error`` while an error is
                                    shown
==================================  ==========================================

Other boxes and labels carry ``scara-compare-top`` (figure and readout box),
``scara-compare-readout-box``, ``scara-compare-summary`` (joint, toggle),
``scara-compare-methods``, ``scara-compare-line`` (status, revision),
``scara-compare-controls`` (the slider columns), ``scara-compare-group``,
``scara-compare-heading``; the table's label cells ``scara-readout-label``.

:class:`TeachInApp` (notebook 06):

==================================  ==========================================
``scara-teach-app``                 the root box
``scara-teach-figure``              Figure 2 canvas: click here (xy plane left,
                                    z panel right); ipympl's top <canvas>
                                    takes the clicks
``scara-teach-profiles``            Figure 3 canvas (joint profiles)
``scara-teach-mode``                ToggleButtons "click: add / move", "delete"
``scara-teach-method``              Dropdown: the registered methods
``scara-teach-elbow``               ToggleButtons "elbow right", "left"
``scara-teach-selected``            Dropdown: the selected point
``scara-teach-x``, ``-y``, ``-time``  FloatText of the selected point
``scara-teach-z``, ``-phi``         FloatSlider of the selected point
``scara-teach-impose-v``            Checkbox: impose the selected point's tool
                                    velocity (enabled where the method takes one:
                                    every point for hermite and quintic, the end
                                    points for virtual and heuristic); ticking it
                                    imposes the velocity the trajectory has there
``scara-teach-vx``, ``-vy``, ``-vz``, ``-vphi``
                                    FloatText: that velocity (m/s, rad/s); while
                                    unticked, the computed one, read-only
``scara-teach-impose-a``            Checkbox: impose the tool acceleration
                                    (quintic; the end points for virtual)
``scara-teach-ax``, ``-ay``, ``-az``, ``-aphi``
                                    FloatText: that acceleration (m/s², rad/s²)
``scara-teach-delete``              Button "delete point" (the selected one)
``scara-teach-fit``                 Button "fit times to limits"
``scara-teach-fastest``             Button "fastest timing" (the minimum-time times,
                                    :func:`~scara_lab.fastest_timing`)
``scara-teach-reset``               Button "reset"
``scara-teach-npoints``             HTML "<b>N</b> points"
``scara-teach-duration``            HTML "duration <b>T</b> s"
``scara-teach-revision``            HTML "trajectory #N (method)": N grows on
                                    each recompute
``scara-teach-peaks``               HTML table of peak |q̇|, |q̈| per joint
``scara-teach-violations``          HTML: "no limit exceeded" or the count and list
``scara-teach-status``              HTML: last action or why it was refused
                                    (plus ``scara-status-error`` on refusal)
==================================  ==========================================

Boxes: ``scara-teach-top`` (Figure 2 and the controls), ``scara-teach-main`` (Figure 2),
``scara-teach-line`` (summary and status, between the figures), ``scara-teach-summary``,
``scara-teach-controls``, ``scara-teach-row``, ``scara-teach-buttons``,
``scara-teach-point`` (its fields hidden while no point is selected), ``scara-teach-rates``
(a tick box and its fields), ``scara-teach-rate-fields``, ``scara-teach-readouts`` (under
Figure 3); ipympl's toolbars (hidden) carry
``scara-compare-figure-toolbar`` / ``scara-teach-figure-toolbar`` /
``scara-teach-profiles-toolbar``.

Mouse (teach-in): left click on empty space in the xy plane adds a point at
the end of the path; in the z panel (time across, height up) it inserts one
at that time and height.  Left press on a point selects it and a drag moves
it (in the z panel: its time and height).  Right click on a point, or a
click in "delete" mode, deletes it.  Unreachable points are refused with a
message in the status, never an exception.
"""

from __future__ import annotations

import html
import io
import math
import os
import re
import time
from functools import partial
from types import SimpleNamespace
from typing import Any, Callable

import ipywidgets as w
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import to_hex
from matplotlib.figure import Figure

from ..trajectories import methods as registry
from .compare import ComparisonModel, ComparisonResult
from ..robot.path import PathPoints
from .plots import (APP_FONTSIZE, METHOD_COLORS, ComparisonPlot, FramePainter, ProfilesPlot,
                    WorkspacePlot, _comparison_axes, _profile_axes, _workspace_axes,
                    comparison_figure, figure2, figure3)
from ..robot.scara import JOINT_UNITS, Scara, UnreachableError
from .teach import TeachInModel, TeachResult

__all__ = ["ComparisonApp", "TeachInApp", "figure_widget", "plain_text", "BOOK_ENV", "LIVE_NOTE",
           "static_mode"]

#: The environment variable the book's build sets to "1" (``book/conf.py``): the apps
#: then display static pictures, since no widget frontend runs them.
BOOK_ENV = "SCARA_LAB_BOOK"

#: What a static picture of an app says about running it live.
LIVE_NOTE = ("This is a static picture of the app, as the notebook leaves it here: a web page "
             "cannot run it, since the app needs a Python kernel. To use it live, open this "
             "notebook in JupyterLab (<code>make lab</code> in a clone of the course, or on your "
             "class's JupyterHub), run all cells and use the mouse on the app.")


def static_mode() -> bool:
    """True when the notebook runs for the book (``SCARA_LAB_BOOK=1``): apps display statically."""
    return os.environ.get(BOOK_ENV, "").strip() == "1"


_JOINT_OPTIONS = [("θ1 (shoulder)", 0), ("θ2 (elbow)", 1), ("d3 (quill)", 2), ("θ4 (wrist)", 3)]
#: The comparison's readout rows: key and label (the grid and the static picture).
_READOUT_ROWS = (("v0", "start q̇(t<sub>1</sub>)"), ("vf", "end q̇(t<sub>n</sub>)"),
                 ("a0", "start q̈(t<sub>1</sub>)"), ("af", "end q̈(t<sub>n</sub>)"),
                 ("peak-v", "peak |q̇|"), ("peak-a", "peak |q̈|"),
                 ("violations", "limits exceeded"), ("duration", "duration"))


def _css(widget: w.DOMWidget, *classes: str) -> Any:
    for c in classes:
        widget.add_class(c)
    return widget


def figure_widget(fig: Any, css_class: str) -> tuple[w.DOMWidget, bool]:
    """The widget that shows ``fig`` in a layout, and whether it is a static stand-in.

    With ipympl the figure's canvas *is* a widget: its header, footer and
    toolbar are hidden (the toolbar's pan/zoom modes would swallow clicks)
    and it gets ``css_class``.  Under any other backend an empty
    :class:`ipywidgets.Output` with that class stands in (the apps then show
    a static image there when running in a kernel).
    """
    canvas = fig.canvas
    if isinstance(canvas, w.DOMWidget):
        canvas.header_visible = False
        canvas.footer_visible = False
        canvas.toolbar_visible = False
        canvas.resizable = False
        canvas.capture_scroll = False
        canvas.add_class(css_class)
        toolbar = getattr(canvas, "toolbar", None)
        if isinstance(toolbar, w.DOMWidget):
            toolbar.add_class(css_class + "-toolbar")
        return canvas, False
    return _css(w.Output(), css_class), True


class _App:
    """What both apps share: figures, a status line, static fallback, display."""

    widget: w.Box
    status: w.HTML
    _figures: list[Any]
    _static: list[tuple[Any, w.Output]]
    _painters: dict[Any, FramePainter]
    _prefix: str

    def _make_figure(self, figsize: tuple[float, float], css_class: str) -> tuple[Any, w.DOMWidget]:
        with plt.ioff():
            fig = plt.figure(figsize=figsize)
        # The app draws its figures itself (FramePainter); pyplot's interactive mode would also
        # ask the browser for a full redraw after every change of an artist.
        fig.stale_callback = None
        view, static = figure_widget(fig, css_class)
        self._figures.append(fig)
        if static:
            self._static.append((fig, view))
        return fig, view

    def _painter(self, fig: Figure, plot: Callable[[], Any]) -> FramePainter:
        """Blit ``fig``'s moving artists (those of ``plot()``, the current plot object)."""
        painter = FramePainter(fig, lambda: plot().moving_artists(),
                               lambda: plot().background_key(), lambda: plot().axes_keys())
        self._painters[fig] = painter
        return painter

    def _paint(self, fig: Figure) -> None:
        """Render ``fig`` and show it (blitted when only its curves and points moved)."""
        self._painters[fig].paint()

    def _redraw(self, draw: bool = True, figures: list[Figure] | None = None) -> None:
        """Redraw the figures (default all); ``draw=False`` (construction) only refreshes static images.

        A new ipympl canvas draws itself when the browser shows it; after
        that each update renders here and sends the frame at once
        (:class:`~scara_lab.course.plots.FramePainter`).
        """
        if draw:
            for fig in (self._figures if figures is None else figures):
                self._paint(fig)
        if self._static and _in_kernel():
            from IPython.display import display

            for fig, out in self._static:
                if figures is not None and fig not in figures:
                    continue
                with out:
                    out.clear_output(wait=True)
                    display(fig)

    def _set_status(self, message: str, error: bool = False) -> None:
        text = _code_spans(html.escape(message))
        _set_html(self.status, f'<span style="color:#b00">{text}</span>' if error else text)
        if error:
            self.status.add_class("scara-status-error")
        else:
            self.status.remove_class("scara-status-error")

    @property
    def status_text(self) -> str:
        """The status line as plain text."""
        return self.text("status")

    def text(self, name: str) -> str:
        """The plain text of one of the app's HTML readouts, e.g. ``app.text("violations")``.

        What a student reads on the screen, without the HTML markup: list
        items on lines of their own, table rows on lines of their own.

        Raises
        ------
        ValueError
            ``name`` is not one of :attr:`text_names`.
        """
        names = self.text_names
        if name not in names:
            raise ValueError(f"`name` must be one of the app's readouts ({', '.join(names)}), "
                             f"got {name!r}")
        return plain_text(getattr(self, name).value)

    @property
    def text_names(self) -> tuple[str, ...]:
        """The names :meth:`text` accepts: the app's HTML attributes."""
        return tuple(sorted(k for k, v in vars(self).items() if isinstance(v, w.HTML)))

    def close(self) -> None:
        """Close the figures and the widgets (frees their memory)."""
        for painter in self._painters.values():
            painter.close()
        for node in self.walk_widgets():
            node.close()
        for fig in self._figures:
            plt.close(fig)

    def _ipython_display_(self) -> None:
        from IPython.display import display

        if static_mode():
            display(*self.static_outputs())
        else:
            display(self.widget)

    # ------------------------------------------------------------------ the book's static picture
    def static_figures(self) -> list[Figure]:
        """The figures of the app's static picture.

        This generic version gives the app's own figures; the apps override it
        to draw new figures from their GUI-free models with
        :mod:`scara_lab.course.plots`.
        """
        return list(self._figures)

    def static_summary(self) -> str:
        """HTML of the readouts that the app shows beside its figures ("" if none)."""
        return ""

    def static_outputs(self, dpi: float = 100.0) -> list[Any]:
        """What the app displays in the book: the live note, its figures as PNG, its readouts.

        Returns
        -------
        list
            :class:`IPython.display.HTML` (the note, class ``scara-static-app``),
            one :class:`IPython.display.Image` per figure of
            :meth:`static_figures`, and the HTML of :meth:`static_summary`
            when there is one.
        """
        from IPython.display import HTML, Image

        outputs: list[Any] = [HTML(f'<p class="scara-static-app">{LIVE_NOTE}</p>')]
        for fig in self.static_figures():
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=dpi)
            outputs.append(Image(data=buf.getvalue(), format="png"))
        summary = self.static_summary()
        if summary:
            outputs.append(HTML(f'<div class="scara-static-summary">{summary}</div>'))
        return outputs

    def walk_widgets(self) -> list[w.Widget]:
        """Every widget of the app's layout (depth first), for checks of their CSS classes."""
        out: list[w.Widget] = []
        stack: list[Any] = [self.widget]
        while stack:
            node = stack.pop()
            out.append(node)
            stack.extend(reversed(list(getattr(node, "children", ()))))
        return out


# ---------------------------------------------------------------------- comparison
class ComparisonApp(_App):
    """Sliders over two (or more) methods of one joint, by default the natural and the
    virtual-point spline (notebooks 05 and 09).

    Parameters
    ----------
    model : ComparisonModel, optional
        Default: the example path (:func:`scara_lab.example_path`), joint 0.
    robot : Scara, optional
        Used when no model is given.
    joint : int
        The joint shown first, when no model is given.
    methods : sequence of str, optional
        The compared methods, when no model is given (default: natural and
        virtual); the dropdowns beside the figure change them.

    Attributes
    ----------
    model : ComparisonModel
    plot : ComparisonPlot
    figure : Figure
    widget : ipywidgets.Box
        The root of the layout (display this).
    time_sliders, position_sliders : list of FloatSlider
        One per path point.
    fraction_sliders : dict
        ``"fa"``, ``"fb"``.
    end_sliders : dict
        ``"v0"``, ``"vf"``, ``"a0"``, ``"af"``.
    method_dropdowns : list of Dropdown
        One per column: which registered method it shows.
    readouts : dict of (method, key) to HTML
    joint_dropdown : Dropdown
    status, revision, violations : HTML

    Notes
    -----
    Layout (fits JupyterLab's notebook on a 1366x768 screen with the file
    browser open): the figure with, beside it, what it shows (joint,
    methods, minimum-time toggle) and the readouts; under them the status
    line, then the sliders in three columns.  The list of violated limits
    scrolls in a box of fixed height, so that nothing below it moves.

    The sliders update *while dragged* (``continuous_update=True``).
    Nothing queues up: the widget frontend keeps at most one value message
    of a slider in flight and, while the kernel is busy, replaces the
    pending one by the latest (a trailing-edge throttle: the value where
    the handle stops is always applied), and each update draws and sends
    its frame before the kernel goes idle (:class:`~scara_lab.course.plots.FramePainter`,
    usually a blit of the curves alone).

    Each time slider spans the interval between its neighbours' starting
    times (the last one up to half the path's duration beyond its end), so
    that a short drag is a small change.  An edit the model refuses (e.g. a
    time that reaches its neighbour) puts the slider back at the last
    accepted value and says why in the status line just above the sliders;
    the next accepted edit, or a change of joint, clears it.  The setters
    (:meth:`set_time`, ...) take values beyond a slider's range too: the
    model decides, and the range grows to show the value.
    """

    def __init__(self, model: ComparisonModel | None = None, robot: Scara | None = None,
                 joint: int = 0, methods: Any = None) -> None:
        if model is not None:
            if not isinstance(model, ComparisonModel):
                raise ValueError(f"`model` must be a scara_lab.course.compare.ComparisonModel, "
                                 f"got {type(model).__name__}")
            if robot is not None or methods is not None:
                raise ValueError("give `model` or `robot`/`methods`, not both: the model has its "
                                 "robot and methods")
        self.model = (ComparisonModel(robot=robot, joint=joint,
                                      **({} if methods is None else {"methods": methods}))
                      if model is None else model)
        self.robot = self.model.robot
        names = self.model.methods
        self._figures, self._static, self._painters, self._syncing = [], [], {}, False
        self._sent: dict[int, list[float]] = {}
        self.figure, self.figure_view = self._make_figure(_comparison_size(len(names)),
                                                          "scara-compare-figure")
        self.plot = self._new_plot(names)
        self._painter(self.figure, lambda: self.plot)

        m = self.model
        n = m.n_points
        full = {"width": "100%"}
        slider = partial(w.FloatSlider, continuous_update=True, readout_format=".3f",
                         style={"description_width": "2.6em"}, layout=w.Layout(**full))
        self.joint_dropdown = _css(w.Dropdown(options=_JOINT_OPTIONS, value=m.joint,
                                              description="joint", layout=w.Layout(width="45%"),
                                              style={"description_width": "2.6em"}),
                                   "scara-compare-joint")
        self.time_sliders = [
            _css(slider(value=float(m.t[i]), min=lo, max=hi, step=0.01, description=f"t[{i}]",
                        tooltip=f"time of point {i} [s]"),
                 "scara-compare-slider", f"scara-compare-slider-t{i}")
            for i, (lo, hi) in enumerate(_time_ranges(m.t))
        ]
        self.position_sliders = [
            _css(slider(value=0.0, min=-1.0, max=1.0, description=f"q[{i}]"),
                 "scara-compare-slider", f"scara-compare-slider-q{i}")
            for i in range(n)
        ]
        fa, fb = m.virtual_fractions
        self.fraction_sliders = {
            key: _css(slider(value=v, min=0.02, max=0.98, step=0.01, description=key,
                             readout_format=".2f"),
                      "scara-compare-slider", f"scara-compare-slider-{key}")
            for key, v in (("fa", fa), ("fb", fb))
        }
        self.end_sliders = {
            key: _css(slider(value=0.0, min=-1.0, max=1.0, description=key),
                      "scara-compare-slider", f"scara-compare-slider-{key}")
            for key in ("v0", "vf", "a0", "af")
        }
        self._sync_joint_sliders()
        for s in self.time_sliders + list(self.fraction_sliders.values()):
            self._show(s, s.value)

        for i, s in enumerate(self.time_sliders):
            s.observe(partial(self._on_slider, s, *self._time_edit(i)), names="value")
        for i, s in enumerate(self.position_sliders):
            s.observe(partial(self._on_slider, s, *self._position_edit(i)), names="value")
        for key, s in self.fraction_sliders.items():
            s.observe(partial(self._on_slider, s, *self._fraction_edit(key)), names="value")
        for key, s in self.end_sliders.items():
            s.observe(partial(self._on_slider, s, *self._end_edit(key)), names="value")
        self.joint_dropdown.observe(self._on_joint, names="value")

        self.method_dropdowns = [
            _css(w.Dropdown(options=[(m.label, m.name) for m in registry.all_methods()],
                            value=name, tooltip=f"the method of column {k + 1}",
                            # (equal shares of the row, margins included: a width of
                            # 100/k % each plus the widgets' margins ran past the output area)
                            layout=w.Layout(width="auto", flex="1 1 0%", min_width="0")),
                 "scara-compare-method", f"scara-compare-method-{k}")
            for k, name in enumerate(names)
        ]
        for k, d in enumerate(self.method_dropdowns):
            d.observe(partial(self._on_method, k), names="value")
        # One HTML table for all readouts: one message and one layout per update, and compact
        # rows (a widget per cell would be a 28 px row each).
        self.readouts: dict[tuple[str, str], str] = {}
        self.readout_table = _css(w.HTML(""), "scara-compare-readouts")
        self.revision = _css(w.HTML(""), "scara-compare-revision")
        self.status = _css(w.HTML("", layout=w.Layout(height="2.6em", overflow="auto",
                                                      flex="1 1 auto")),
                           "scara-compare-status")
        # The list of violated limits: a box of fixed height that scrolls, so that it never
        # pushes the sliders down however many limits are exceeded.
        self.violations = _css(w.HTML("", layout=w.Layout(height="4.4em", overflow="auto",
                                                          width="100%")),
                               "scara-compare-violations")
        self.fastest_toggle = _css(w.ToggleButton(
            value=self.model.fastest, description="minimum-time version", icon="bolt",
            tooltip="show each method that can be retimed with the times that take the least "
                    "time within the robot's limits", layout=w.Layout(width="55%")),
            "scara-compare-fastest")
        self.fastest_toggle.observe(self._on_fastest, names="value")

        def group(title: str, items: list[w.Widget], heading: w.HTML | None = None) -> w.VBox:
            head = heading or _css(w.HTML(f"<b>{title}</b>"), "scara-compare-heading")
            return _css(w.VBox([head] + items, layout=w.Layout(flex="1 1 17em", min_width="15em",
                                                               margin="0 0.4em 0 0")),
                        "scara-compare-group")

        self._ends_heading = _css(w.HTML(""), "scara-compare-heading")
        sliders = _css(w.HBox([
            group("times of the points [s]", self.time_sliders),
            group("positions of the points (the chosen joint)", self.position_sliders),
            group("", list(self.fraction_sliders.values()) + list(self.end_sliders.values()),
                  heading=self._ends_heading),
        ], layout=w.Layout(flex_flow="row wrap", width="100%")), "scara-compare-controls")
        self._set_ends_heading()
        side = _css(w.VBox([
            _css(w.HBox([self.joint_dropdown, self.fastest_toggle]), "scara-compare-summary"),
            _css(w.HBox(self.method_dropdowns), "scara-compare-methods"),
            self.readout_table, self.violations,
        ], layout=w.Layout(flex="1 1 24em", min_width="22em", max_width="36em",
                           margin="0 0 0 0.4em")), "scara-compare-readout-box")
        # The figure with what it shows beside it; under them the status line, right above the
        # sliders it speaks about, then the sliders (their columns wrap in a narrow notebook).
        self.widget = _css(w.VBox([
            _css(w.HBox([self.figure_view, side],
                        layout=w.Layout(flex_flow="row wrap", align_items="flex-start")),
                 "scara-compare-top"),
            _css(w.HBox([self.status, self.revision], layout=w.Layout(align_items="flex-start")),
                 "scara-compare-line"),
            sliders,
        ]), "scara-compare-app")
        self._refresh(self.model.result, draw=False)

    def _new_plot(self, names: tuple[str, ...]) -> ComparisonPlot:
        return ComparisonPlot(_comparison_axes(self.figure, len(names), APP_FONTSIZE), self.robot,
                              names, live=True, fontsize=APP_FONTSIZE)

    # ------------------------------------------------------------------ programmatic use
    def _set_slider(self, slider: w.FloatSlider, value: float,
                    edit: tuple[Callable[[float], Any], Callable[[], float]]) -> None:
        """Set what ``slider`` sets, as a user would: the model decides, the slider follows.

        Values beyond the slider's range too (a slider would clip them
        silently): a refused one is said in the status line, an accepted one
        widens the range to show it.
        """
        action, _ = edit
        value = float(value)
        if self._edit(lambda: action(value), lambda: None):
            self._show(slider, value)

    def set_time(self, i: int, t: float) -> None:
        """Set the time of point ``i`` (as its slider would)."""
        self._set_slider(self.time_sliders[i], t, self._time_edit(i))

    def set_position(self, i: int, q: float) -> None:
        """Set the position of point ``i`` of the chosen joint (as its slider would)."""
        self._set_slider(self.position_sliders[i], q, self._position_edit(i))

    def set_end_conditions(self, **values: float) -> None:
        """Set end conditions as their sliders would, e.g. ``set_end_conditions(v0=0.5, af=-1)``."""
        for key, v in values.items():
            if key not in self.end_sliders:
                raise ValueError(f"unknown end condition {key!r}: valid v0, vf, a0, af")
            self._set_slider(self.end_sliders[key], v, self._end_edit(key))

    def set_virtual_fractions(self, fa: float | None = None, fb: float | None = None) -> None:
        """Place the virtual points as their sliders would."""
        for key, v in (("fa", fa), ("fb", fb)):
            if v is not None:
                self._set_slider(self.fraction_sliders[key], v, self._fraction_edit(key))

    # What each slider edits in the model, and the model's value it shows.
    def _time_edit(self, i: int) -> tuple[Callable[[float], Any], Callable[[], float]]:
        return (lambda v: self.model.set_time(i, v)), (lambda: float(self.model.t[i]))

    def _position_edit(self, i: int) -> tuple[Callable[[float], Any], Callable[[], float]]:
        return ((lambda v: self.model.set_position(i, v)),
                (lambda: float(self.model.q[i, self.model.joint])))

    def _fraction_edit(self, key: str) -> tuple[Callable[[float], Any], Callable[[], float]]:
        k = 0 if key == "fa" else 1
        return ((lambda v: self.model.set_virtual_fractions(**{key: v})),
                (lambda: float(self.model.virtual_fractions[k])))

    def _end_edit(self, key: str) -> tuple[Callable[[float], Any], Callable[[], float]]:
        return ((lambda v: self.model.set_end_conditions(**{key: v})),
                (lambda: float(self.model.end_conditions()[key])))

    def _show(self, slider: w.FloatSlider, value: float, lo: float | None = None,
              hi: float | None = None, step: float | None = None) -> None:
        """Put a value (and range) on a slider from here, without an edit, remembering it.

        The browser snaps a value to the slider's step and, since the
        slider updates while dragged, sends the snapped value back, possibly
        after later changes: :meth:`_from_user` recognises those.
        """
        value = float(value)
        lo = min(slider.min if lo is None else lo, value)
        hi = max(slider.max if hi is None else hi, value)
        sent = self._sent.setdefault(id(slider), [])
        sent.append(value)
        del sent[:-8]
        self._syncing = True
        try:
            _set_range(slider, lo, hi, slider.step if step is None else step, value)
        finally:
            self._syncing = False

    def _from_user(self, slider: w.FloatSlider, value: float) -> bool:
        """False for a value the browser only sent back: one set here, snapped to the step."""
        sent = self._sent.get(id(slider), ())
        if any(abs(value - v) <= 0.5 * slider.step * (1 + 1e-9) for v in sent):
            return False
        self._sent.pop(id(slider), None)
        return True

    def set_joint(self, joint: int) -> None:
        """Choose the joint (the dropdown)."""
        self.joint_dropdown.value = int(joint)

    def set_fastest(self, on: bool = True) -> None:
        """Show the minimum-time versions (the toggle)."""
        self.fastest_toggle.value = bool(on)

    def set_method(self, column: int, method: str) -> None:
        """Compare ``method`` in ``column`` (0-based), as the column's dropdown does."""
        self.method_dropdowns[column].value = method

    def _readout_html(self, result: ComparisonResult) -> str:
        """The readout table: a row per quantity, a column per method (cells carry
        ``scara-readout-{method}-{key}``)."""
        j = result.joint
        u = JOINT_UNITS[j]
        vlim, alim = self.robot.velocity_limits[j], self.robot.acceleration_limits[j]
        labels = dict(_READOUT_ROWS)
        labels["peak-v"] += f" <small>≤ {vlim:g}</small>"
        labels["peak-a"] += f" <small>≤ {alim:g}</small>"
        labels["violations"] += " <small>(all joints)</small>"
        cell = 'style="padding:0 0.5em 0 0"'
        head = "".join(f'<th style="padding:0 0.5em 0 0;line-height:1.1;vertical-align:bottom">'
                       f'<b style="color:{to_hex(registry.get(n).color)}">'
                       f'{html.escape(registry.get(n).label)}</b></th>' for n in result.methods)
        rows = []
        for key, _ in _READOUT_ROWS:
            tds = "".join(f'<td class="scara-readout scara-readout-{n}-{key}" {cell}>'
                          f'{self.readouts[(n, key)]}</td>' for n in result.methods)
            rows.append(f'<tr><td class="scara-readout-label" style="padding:0 0.5em 0 0;'
                        f'white-space:nowrap">{labels[key]}</td>{tds}</tr>')
        return (f'<table style="border-collapse:collapse;line-height:1.3;text-align:left;'
                f'font-size:90%"><tr><th {cell}></th>{head}</tr>{"".join(rows)}</table>')

    def _set_ends_heading(self) -> None:
        takers = self.model.takes("v0")
        _set_html(self._ends_heading, f"<b>virtual points, ends</b> <small>(v0 … af: "
                                      f"{', '.join(takers) or 'no method takes them'})</small>")

    @property
    def result(self) -> ComparisonResult:
        """The model's latest result."""
        return self.model.result

    def readout_text(self, method: str, key: str) -> str:
        """A readout as plain text, e.g. ``readout_text("natural", "vf")``."""
        return plain_text(self.readouts[(method, key)])

    def static_figures(self) -> list[Figure]:
        """The comparison drawn from the model (:func:`~scara_lab.course.plots.comparison_figure`)."""
        fig = Figure(figsize=self.figure.get_size_inches())
        comparison_figure(self.model, fig=fig, fontsize=APP_FONTSIZE)
        return [fig]

    def static_summary(self) -> str:
        """The readout grid (end values, peaks, limits) as an HTML table, as the app shows it."""
        return self.readout_table.value + self.violations.value

    # ------------------------------------------------------------------ handlers
    def _edit(self, action: Callable[[], Any], revert: Callable[[], None]) -> bool:
        """Apply an edit; a refused one is reverted and its reason shown.  True when applied."""
        if self._syncing:
            return False
        try:
            result = action()
        except ValueError as exc:
            self._set_status(f"refused: {exc}", error=True)
            syncing, self._syncing = self._syncing, True
            try:
                revert()
            finally:
                self._syncing = syncing
            return False
        self._set_status("")
        self._refresh(result)
        return True

    def _on_slider(self, slider: w.FloatSlider, action: Callable[[float], Any],
                   shown: Callable[[], float], change: dict) -> None:
        """A slider moved in the browser: edit the model; a refusal puts the slider back."""
        if self._syncing:
            return
        value = float(change["new"])
        if not self._from_user(slider, value):
            # Only the browser's copy of a value set here: the model stays; the slider shows
            # the model again if it has moved on since.
            if abs(value - shown()) > 0.5 * slider.step * (1 + 1e-9):
                self._show(slider, shown())
            return
        self._edit(lambda: action(value), lambda: self._show(slider, shown()))

    def _on_fastest(self, change: dict) -> None:
        self._edit(lambda: self.model.set_fastest(bool(change["new"])),
                   lambda: setattr(self.fastest_toggle, "value", self.model.fastest))
        if self.model.fastest and self.model.fastest == change["new"]:
            shown = self.model.result.fastest
            others = [m for m in self.model.methods if m not in shown]
            self._set_status(f"minimum-time version of {', '.join(shown) or 'no method'}"
                             + (f"; {', '.join(others)} times itself" if others else ""))

    def _on_method(self, column: int, change: dict) -> None:
        if self._syncing:
            return
        names = list(self.model.methods)
        names[column] = change["new"]
        try:
            result = self.model.set_methods(names)
        except ValueError as exc:
            self._set_status(f"refused: {exc}", error=True)
            self._syncing = True
            try:
                self.method_dropdowns[column].value = self.model.methods[column]
            finally:
                self._syncing = False
            return
        # New columns: the plot and the readouts are rebuilt (only here; edits update artists).
        self.figure.clear()
        self.plot = self._new_plot(result.methods)
        self._painters[self.figure].invalidate()
        self._set_ends_heading()
        self._set_status(f"comparing {', '.join(result.methods)}")
        self._refresh(result)

    def _on_joint(self, change: dict) -> None:
        if self._syncing:
            return
        result = self.model.set_joint(change["new"])
        self._sync_joint_sliders()
        self._set_status("")          # a refusal spoke of the other joint's sliders
        self._refresh(result)

    def _sync_joint_sliders(self) -> None:
        """Ranges and values of the joint-dependent sliders, without triggering recomputes."""
        m, r = self.model, self.robot
        j = m.joint
        lo, hi = (float(v) for v in r.joint_limits[j])
        vlim, alim = float(r.velocity_limits[j]), float(r.acceleration_limits[j])
        ends = m.end_conditions()
        for i, s in enumerate(self.position_sliders):
            self._show(s, float(m.q[i, j]), lo, hi, _nice_step((hi - lo) / 1000.0))
            s.tooltip = f"{_JOINT_OPTIONS[j][0]} at point {i} [{JOINT_UNITS[j]}]"
        for key, s in self.end_sliders.items():
            lim = vlim if key[0] == "v" else alim
            self._show(s, ends[key], -lim, lim, _nice_step(lim / 200.0))

    def _refresh(self, result: ComparisonResult, draw: bool = True) -> None:
        self.plot.update(result)
        j = result.joint
        u = JOINT_UNITS[j]
        vlim, alim = self.robot.velocity_limits[j], self.robot.acceleration_limits[j]
        self.readouts = {}
        for method in result.methods:
            r = result.readouts[method]
            vals = {"v0": (r.v_start, u + "/s"), "vf": (r.v_end, u + "/s"),
                    "a0": (r.a_start, u + "/s²"), "af": (r.a_end, u + "/s²")}
            for key, (v, unit) in vals.items():
                self.readouts[(method, key)] = f"{_num(v)}\u00a0{unit}"
            pv, pa = r.peak_velocity[j], r.peak_acceleration[j]
            # (a no-break space between number and unit: the table may wrap, never inside)
            self.readouts[(method, "peak-v")] = _flag(f"{pv:.3f}\u00a0{u}/s",
                                                      pv > vlim * (1 + 1e-9))
            self.readouts[(method, "peak-a")] = _flag(f"{pa:.3f}\u00a0{u}/s²",
                                                      pa > alim * (1 + 1e-9))
            count = len(r.violations)
            self.readouts[(method, "violations")] = (_flag(f"{count} exceeded", True) if count
                                                     else "0: none")
            fast = " (minimum time)" if method in result.fastest else ""
            self.readouts[(method, "duration")] = f"{r.duration:.3f}\u00a0s{fast}"
        _set_html(self.readout_table, self._readout_html(result))
        _set_html(self.violations, _violations_by_method(result))
        _set_html(self.revision, f"update #{result.revision}")
        self._redraw(draw)


#: The teach-in's canvases (inches at 100 dpi): Figure 2 beside its controls, Figure 3 under
#: both, together 934 px wide and within the 647 px of notebook a 1366x768 screen shows.
_WORKSPACE_SIZE = (5.3, 2.85)
_PROFILES_SIZE = (9.2, 3.0)


def _comparison_size(columns: int) -> tuple[float, float]:
    """The comparison's canvas (inches at 100 dpi: px / 100): two columns beside the readouts."""
    return (5.3 if columns <= 2 else 2.65 * columns, 3.36)


def _time_ranges(t: np.ndarray) -> list[tuple[float, float]]:
    """Each time slider's range: between its neighbours' times; the last up to T/2 beyond."""
    t = np.asarray(t, dtype=float)
    span = float(t[-1] - t[0])
    out = []
    for i in range(t.size):
        lo = float(t[i - 1]) if i else min(0.0, float(t[0]))
        hi = float(t[i + 1]) if i + 1 < t.size else float(t[-1]) + 0.5 * span
        out.append((lo, hi))
    return out


def _violations_by_method(result: ComparisonResult) -> str:
    """The violated limits, one line each, under each method's name (or that there are none)."""
    parts = []
    for name in result.methods:
        found = result.readouts[name].violations
        if not found:
            continue
        m = registry.get(name)
        items = "".join(f"<li>{html.escape(str(v))}</li>" for v in found)
        parts.append(f'<b style="color:{to_hex(m.color)}">{html.escape(m.label)}</b>: '
                     f'{len(found)} exceeded<ul style="margin:0 0 0.2em 0;padding-left:1.2em">'
                     f'{items}</ul>')
    if not parts:
        return '<span style="color:#555">limits: none exceeded</span>'
    return f'<div style="font-size:90%;line-height:1.25">{"".join(parts)}</div>'


# ---------------------------------------------------------------------- teach-in
class TeachInApp(_App):
    """The paper's Figure 2 interface with live Figure 3 profiles (notebook 06).

    Parameters
    ----------
    model : TeachInModel, optional
        Default: :func:`scara_lab.example_path` on the right elbow, virtual points.
    points : PathPoints, optional
        Starting points, when no model is given.
    robot : Scara, optional
    method : str
        A registered method (:func:`scara_lab.methods.names`).
    elbow : {"right", "left"}

    Attributes
    ----------
    model : TeachInModel
    workspace : WorkspacePlot
        Figure 2 (``.ax_xy``, ``.ax_z``) on :attr:`figure`.
    profiles : ProfilesPlot
        Figure 3 on :attr:`profiles_figure`.
    widget : ipywidgets.Box
        The root of the layout (display this).

    Notes
    -----
    Everything a mouse does goes through :meth:`on_press`, :meth:`on_motion`
    and :meth:`on_release`, which take matplotlib mouse events (or any object
    with ``inaxes``, ``xdata``, ``ydata`` and ``button``): tests and
    notebooks call them, or :meth:`click` and :meth:`drag`, directly.
    """

    #: Hit radius as a fraction of the axes' span.
    hit_fraction = 0.035
    #: During a drag, Figure 3 is redrawn at most this often (s); Figure 2 on every move.
    drag_profiles_interval = 0.25

    def __init__(self, model: TeachInModel | None = None, points: PathPoints | None = None,
                 robot: Scara | None = None, method: str = "virtual",
                 elbow: str = "right") -> None:
        if model is not None:
            if not isinstance(model, TeachInModel):
                raise ValueError(f"`model` must be a scara_lab.course.teach.TeachInModel, "
                                 f"got {type(model).__name__}")
            if points is not None or robot is not None:
                raise ValueError("give `model` or `points`/`robot`, not both: the model has "
                                 "its points and robot")
        self.model = (TeachInModel(points, robot, elbow=elbow, method=method)
                      if model is None else model)
        self.robot = self.model.robot
        self._figures, self._static, self._painters, self._syncing = [], [], {}, False
        self._drag: tuple[str, int] | None = None
        self._profiles_drawn, self._profiles_stale, self._profiles_revision = -np.inf, False, 0
        fs = APP_FONTSIZE
        self.figure, self.figure_view = self._make_figure(_WORKSPACE_SIZE, "scara-teach-figure")
        self.workspace = WorkspacePlot(*_workspace_axes(self.figure, fs), self.robot,
                                       self.model.elbow, live=True, fontsize=fs)
        self.profiles_figure, self.profiles_view = self._make_figure(_PROFILES_SIZE,
                                                                     "scara-teach-profiles")
        axes, _ = _profile_axes(self.profiles_figure, cartesian=False, fontsize=fs)
        self.profiles = ProfilesPlot(axes, self.robot, live=True, fontsize=fs)
        self._painter(self.figure, lambda: self.workspace)
        self._painter(self.profiles_figure, lambda: self.profiles)
        canvas = self.figure.canvas
        self._cids = [canvas.mpl_connect("button_press_event", self.on_press),
                      canvas.mpl_connect("motion_notify_event", self.on_motion),
                      canvas.mpl_connect("button_release_event", self.on_release)]

        self.mode = _css(w.ToggleButtons(options=[("click: add / move", "add"),
                                                  ("delete", "delete")],
                                         value="add", style={"button_width": "auto"},
                                         tooltips=["a click adds a point, a drag moves one",
                                                   "a click deletes a point"]),
                         "scara-teach-mode")
        self.method = _css(w.Dropdown(options=[(m.label, m.name) for m in registry.all_methods()],
                                      value=self.model.method, description="method",
                                      layout=w.Layout(width="98%"),
                                      style={"description_width": "4.2em"}), "scara-teach-method")
        self.elbow = _css(w.ToggleButtons(options=[("elbow right", "right"), ("left", "left")],
                                          value=self.model.elbow, style={"button_width": "auto"},
                                          tooltips=["the right-elbow branch of the inverse "
                                                    "kinematics", "the left-elbow branch"]),
                          "scara-teach-elbow")
        self.selected = _css(w.Dropdown(options=[("—", -1)], value=-1, description="point",
                                        layout=w.Layout(width="9em"),
                                        style={"description_width": "3.6em"}),
                             "scara-teach-selected")
        text = partial(w.FloatText, layout=w.Layout(width="8.7em"),
                       style={"description_width": "2.9em"})
        self.x_text = _css(text(description="x [m]", step=0.01), "scara-teach-x")
        self.y_text = _css(text(description="y [m]", step=0.01), "scara-teach-y")
        self.time_text = _css(text(description="t [s]", step=0.05), "scara-teach-time")
        z0, z1 = self.robot.z_stroke
        point_slider = partial(w.FloatSlider, continuous_update=False,
                               layout=w.Layout(width="98%"), style={"description_width": "3.5em"})
        self.z_slider = _css(point_slider(min=z0, max=z1, step=(z1 - z0) / 200,
                                          description="z [m]", readout_format=".3f"),
                             "scara-teach-z")
        self.phi_slider = _css(point_slider(min=-2 * np.pi, max=2 * np.pi, step=0.01,
                                            description="φ [rad]", readout_format=".2f"),
                               "scara-teach-phi")
        # Section 3: velocity and/or acceleration at the selected point, for the methods that
        # take them there; unticked, the fields show what the method computed (read-only).
        small = partial(w.FloatText, layout=w.Layout(width="6.3em"),
                        style={"description_width": "0.9em"}, step=0.01)
        self.rate_checks: dict[str, w.Checkbox] = {}
        self.rate_texts: dict[str, dict[str, w.FloatText]] = {}
        self._rate_boxes = []
        for quantity, prefix, unit in (("velocity", "v", "/s"), ("acceleration", "a", "/s²")):
            check = _css(w.Checkbox(value=False, description=prefix, indent=False,
                                    layout=w.Layout(width="2.6em"),
                                    tooltip=f"impose the tool's {quantity} at this point "
                                            f"(m{unit}, rad{unit}); unticked: what the method "
                                            f"computed"),
                         f"scara-teach-impose-{prefix}")
            texts = {}
            for axis, base in (("x", "m"), ("y", "m"), ("z", "m"), ("phi", "rad")):
                label = "φ" if axis == "phi" else axis
                texts[axis] = _css(small(description=label,
                                         tooltip=f"{prefix}{label} [{base}{unit}]"),
                                   f"scara-teach-{prefix}{axis}")
            check.observe(partial(self._on_rate_check, quantity), names="value")
            for text in texts.values():
                text.observe(partial(self._on_rate_text, quantity), names="value")
            self.rate_checks[quantity], self.rate_texts[quantity] = check, texts
            self._rate_boxes.append(_css(w.HBox([check, _css(w.HBox(list(texts.values())),
                                                             "scara-teach-rate-fields")]),
                                         "scara-teach-rates"))
        self.delete_button = _css(w.Button(description="delete point", icon="trash",
                                           tooltip="delete the selected point",
                                           layout=w.Layout(width="9.5em")), "scara-teach-delete")
        self.fit_button = _css(w.Button(description="fit times to limits",
                                        layout=w.Layout(width="10.5em")), "scara-teach-fit")
        self.fastest_button = _css(w.Button(description="fastest timing", icon="bolt",
                                            tooltip="the times (and virtual points) that take "
                                                    "the least time within the limits",
                                            layout=w.Layout(width="9.5em")),
                                   "scara-teach-fastest")
        self.reset_button = _css(w.Button(description="reset", layout=w.Layout(width="5em")),
                                 "scara-teach-reset")
        self.npoints = _css(w.HTML(""), "scara-teach-npoints")
        self.duration = _css(w.HTML(""), "scara-teach-duration")
        self.revision = _css(w.HTML(""), "scara-teach-revision")
        self.peaks = _css(w.HTML(""), "scara-teach-peaks")
        self.violations = _css(w.HTML("", layout=w.Layout(max_height="6.5em", overflow="auto")),
                               "scara-teach-violations")
        self.status = _css(w.HTML("", layout=w.Layout(height="2.7em", overflow="auto",
                                                      flex="1 1 20em")),
                           "scara-teach-status")

        self.method.observe(self._on_method, names="value")
        self.elbow.observe(self._on_elbow, names="value")
        self.selected.observe(self._on_selected, names="value")
        for widget, setter in ((self.x_text, "x"), (self.y_text, "y"), (self.time_text, "t"),
                               (self.z_slider, "z"), (self.phi_slider, "phi")):
            widget.observe(partial(self._on_point_widget, setter), names="value")
        self.delete_button.on_click(lambda _: self.delete_selected())
        self.fit_button.on_click(lambda _: self.fit_times())
        self.fastest_button.on_click(lambda _: self.fastest_times())
        self.reset_button.on_click(lambda _: self.reset())

        def row(children: list[w.Widget]) -> w.HBox:
            return _css(w.HBox(children, layout=w.Layout(flex_flow="row wrap",
                                                         align_items="center")), "scara-teach-row")

        self._point_fields = [self.x_text, self.y_text, self.time_text, self.z_slider,
                              self.phi_slider, *self._rate_boxes]
        point_box = _css(w.VBox([
            row([self.selected, self.delete_button]),
            row([self.x_text, self.y_text, self.time_text]),
            self.z_slider, self.phi_slider,
            *self._rate_boxes,
        ]), "scara-teach-point")
        summary = _css(w.HBox([self.npoints, self.duration, self.revision],
                              layout=w.Layout(grid_gap="0 1.5em", flex="0 0 auto")),
                       "scara-teach-summary")
        side = _css(w.VBox([row([self.mode, self.elbow]), self.method,
                            _css(row([self.fit_button, self.fastest_button, self.reset_button]),
                                 "scara-teach-buttons"), point_box],
                           layout=w.Layout(flex="1 1 25em", min_width="24em", max_width="34em",
                                           margin="0 0 0 0.5em")),
                    "scara-teach-controls")
        # Figure 2 with the controls beside it, what a click changed under it, then Figure 3:
        # both figures on the screen together, so that a click shows at once what the joints
        # must do.  The peaks and the violated limits follow below.
        self.widget = _css(w.VBox([
            _css(w.HBox([_css(w.VBox([self.figure_view]), "scara-teach-main"), side],
                        layout=w.Layout(flex_flow="row wrap", align_items="flex-start")),
                 "scara-teach-top"),
            _css(w.HBox([summary, self.status], layout=w.Layout(grid_gap="0 1.5em",
                                                                align_items="flex-start")),
                 "scara-teach-line"),
            self.profiles_view,
            _css(w.VBox([self.peaks, self.violations]), "scara-teach-readouts"),
        ]), "scara-teach-app")
        self._set_status("click in the workspace to add a point; drag a point to move it")
        self._refresh(draw=False)

    # ------------------------------------------------------------------ state
    @property
    def result(self) -> TeachResult:
        """The model's latest result."""
        return self.model.result

    @property
    def n_points(self) -> int:
        """Number of path points."""
        return self.model.n_points

    def static_figures(self) -> list[Figure]:
        """Figures 2 and 3 drawn from the model (:func:`~scara_lab.course.plots.figure2`, ``figure3``)."""
        r, points = self.model.result, self.model.points()
        fig2 = Figure(figsize=self.figure.get_size_inches())
        figure2(points, self.robot, r.elbow, trajectory=r.trajectory, fig=fig2,
                fontsize=APP_FONTSIZE)
        fig3 = Figure(figsize=self.profiles_figure.get_size_inches())
        figure3(r.trajectory, self.robot, points=points, cartesian=False, fig=fig3,
                fontsize=APP_FONTSIZE)
        return [fig2, fig3]

    def static_summary(self) -> str:
        """Points, duration, peaks against the limits and violations, as the app shows them."""
        return (f"<p>{self.npoints.value} · {self.duration.value} · {html.escape(self.result.method)}"
                f"</p>{self.peaks.value}<p>limits: {self.violations.value}</p>")

    # ------------------------------------------------------------------ programmatic use
    def add_point(self, x: float, y: float, z: float | None = None, phi: float | None = None,
                  t: float | None = None) -> int | None:
        """Add a point (as a click does); its index, or None when refused (see the status)."""
        i = self._try(lambda: self.model.add_point(x, y, z, phi, t))
        if i is not None:
            self._set_status(f"added point {i} at x = {x:.3f} m, y = {y:.3f} m, "
                             f"t = {self.model.t[i]:.3f} s")
            self._refresh()
        return i

    def insert_at_time(self, t: float, z: float) -> int | None:
        """Insert a point at time ``t`` and height ``z`` (a click in the z panel)."""
        i = self._try(lambda: self.model.insert_at_time(t, z))
        if i is not None:
            self._set_status(f"inserted point {i} at t = {t:.3f} s, z = {z:.3f} m")
            self._refresh()
        return i

    def move_point(self, i: int, x: float, y: float) -> bool:
        """Move point ``i`` in the plane; False when refused."""
        return self._apply(lambda: self.model.move_point(i, x, y),
                           f"moved point {i} to x = {x:.3f} m, y = {y:.3f} m")

    def delete_point(self, i: int) -> bool:
        """Delete point ``i``; False when refused (fewer than 2 would remain)."""
        return self._apply(lambda: self.model.delete_point(i), f"deleted point {i}")

    def delete_selected(self) -> bool:
        """Delete the selected point (the button)."""
        if self.model.selected is None:
            self._set_status("no point selected: click one first", error=True)
            return False
        return self.delete_point(self.model.selected)

    def set_time(self, i: int, t: float) -> bool:
        """Set the time of point ``i``; False when refused."""
        return self._apply(lambda: self.model.set_time(i, t), f"point {i}: t = {t:.3f} s")

    def set_z(self, i: int, z: float) -> bool:
        """Set the height of point ``i``; False when refused."""
        return self._apply(lambda: self.model.set_z(i, z), f"point {i}: z = {z:.3f} m")

    def set_orientation(self, i: int, phi: float) -> bool:
        """Set the tool angle of point ``i``; False when refused."""
        return self._apply(lambda: self.model.set_orientation(i, phi),
                           f"point {i}: φ = {phi:.3f} rad")

    def select(self, i: int | None) -> None:
        """Select point ``i`` (None: nothing)."""
        self.model.select(i)
        self._refresh(redraw_profiles=False)

    def set_method(self, method: str) -> None:
        """Choose the spline (the toggle)."""
        self.method.value = method

    def set_elbow(self, elbow: str) -> None:
        """Choose the elbow branch (the toggle); refused when the path leaves its reach."""
        self.elbow.value = elbow

    def fit_times(self) -> float:
        """Stretch the times until no velocity/acceleration limit is exceeded."""
        s = self.model.fit_times_to_limits()
        self._set_status("times already within the limits" if s == 1.0 else
                         f"times stretched by {s:.3f}")
        self._refresh()
        return s

    def fastest_times(self) -> float | None:
        """Give the points the times that take the least time within the limits (the button).

        Returns the new duration, or None when refused (the status says why:
        e.g. the trapezoidal moves time themselves).
        """
        fast = self._try(lambda: self.model.fastest_timing())
        if fast is None:
            return None
        info = fast.parameters["fastest"]
        segments = len({a["segment"] for a in info["active"]})
        uniform = info["uniform_duration"]
        against = ("uniform scaling cannot meet the limits" if uniform is None
                   else f"uniform scaling: {uniform:.3f} s")
        self._set_status(f"fastest timing: {fast.duration:.3f} s ({against}); a limit is reached "
                         f"on {segments} of {fast.c.shape[1]} segments")
        self._refresh()
        return fast.duration

    def reset(self) -> None:
        """Back to the starting points."""
        self.model.reset()
        self._set_status("reset to the starting points")
        self._refresh()

    def click(self, x: float, y: float, panel: str = "xy", button: int = 1) -> None:
        """A full mouse click (press and release) at data point ``(x, y)`` of a panel.

        ``panel="xy"``: ``(x, y)`` in m in the plane; ``panel="z"``: ``x`` is
        the time in s and ``y`` the height in m.
        """
        ev = self._event(panel, x, y, button)
        self.on_press(ev)
        self.on_release(ev)

    def drag(self, i: int, x: float, y: float, panel: str = "xy", steps: int = 4) -> None:
        """Press on point ``i``, move in ``steps`` steps to ``(x, y)`` and release."""
        if panel == "xy":
            x0, y0 = self.model.poses[i, :2]
        else:
            x0, y0 = self.model.t[i], self.model.poses[i, 2]
        self.on_press(self._event(panel, x0, y0, 1))
        for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
            self.on_motion(self._event(panel, x0 + s * (x - x0), y0 + s * (y - y0), 1))
        self.on_release(self._event(panel, x, y, 1))

    def canvas_fraction(self, x: float, y: float, panel: str = "xy") -> tuple[float, float]:
        """Where data point ``(x, y)`` of a panel lies on the figure canvas.

        Fractions of the canvas width and height from its top-left corner:
        a browser test clicks at ``(box.x + fx * box.width, box.y + fy * box.height)``
        of the ``scara-teach-figure`` canvas.
        """
        ax = self.workspace.ax_xy if panel == "xy" else self.workspace.ax_z
        return self.workspace.data_to_canvas_fraction(ax, x, y)

    # ------------------------------------------------------------------ mouse
    def on_press(self, event: Any) -> None:
        """Mouse press: add, select-and-start-drag, or delete a point."""
        panel = self._panel(event)
        if panel is None or event.xdata is None or event.ydata is None:
            return
        x, y = float(event.xdata), float(event.ydata)
        hit = self._hit(panel, x, y)
        button = int(getattr(event, "button", 1) or 1)
        if button == 3 or self.mode.value == "delete":
            if hit is None:
                self._set_status("no point there to delete", error=True)
            else:
                self.delete_point(hit)
            return
        if button != 1:
            return
        if hit is not None:
            self._drag = (panel, hit)
            self.select(hit)
            self._set_status(f"selected point {hit}; drag to move it")
        elif panel == "xy":
            self.add_point(x, y)
        else:
            self.insert_at_time(x, y)

    def on_motion(self, event: Any) -> None:
        """Mouse move: drag the pressed point (refused moves keep the last good position)."""
        if self._drag is None:
            return
        panel, i = self._drag
        if self._panel(event) != panel or event.xdata is None or event.ydata is None:
            return
        x, y = float(event.xdata), float(event.ydata)
        # Figure 2 follows every move; Figure 3 (twelve axes, the slow one to draw) at most
        # every `drag_profiles_interval` s, and once more on release.
        profiles = time.perf_counter() - self._profiles_drawn >= self.drag_profiles_interval
        if panel == "xy":
            self._apply(lambda: self.model.move_point(i, x, y),
                        lambda: f"point {i}: x = {x:.3f} m, y = {y:.3f} m", profiles)
        else:
            def move() -> None:
                try:
                    self.model.move_point_tz(i, x, y)
                except UnreachableError:
                    raise
                except ValueError:
                    # The time would overtake a neighbour: keep the time, move the height.
                    self.model.set_z(i, y)
            self._apply(move, lambda: f"point {i}: t = {self.model.t[i]:.3f} s, z = {y:.3f} m",
                        profiles)

    def on_release(self, event: Any) -> None:
        """Mouse release: end a drag (and bring Figure 3 up to date)."""
        self._drag = None
        if self._profiles_stale:
            self._refresh()

    # ------------------------------------------------------------------ internals
    def _event(self, panel: str, x: float, y: float, button: int) -> SimpleNamespace:
        ax = self.workspace.ax_xy if panel == "xy" else self.workspace.ax_z
        return SimpleNamespace(inaxes=ax, xdata=float(x), ydata=float(y), button=button,
                               dblclick=False)

    def _panel(self, event: Any) -> str | None:
        if event.inaxes is self.workspace.ax_xy:
            return "xy"
        if event.inaxes is self.workspace.ax_z:
            return "z"
        return None

    def _hit(self, panel: str, x: float, y: float) -> int | None:
        f = self.hit_fraction
        if panel == "xy":
            span = np.diff(self.workspace.ax_xy.get_xlim())[0]
            return self.model.nearest_point(x, y, f * span)
        ax = self.workspace.ax_z
        return self.model.nearest_point_tz(x, y, f * np.diff(ax.get_xlim())[0],
                                           1.5 * f * np.diff(ax.get_ylim())[0])

    def _try(self, action: Callable[[], Any]) -> Any:
        try:
            return action()
        except ValueError as exc:   # UnreachableError is a ValueError
            self._set_status(f"refused: {exc}", error=True)
            return None

    def _apply(self, action: Callable[[], Any], message: str | Callable[[], str],
               profiles: bool = True) -> bool:
        ok = self._try(lambda: (action(), True)[1])
        if ok:
            self._set_status(message if isinstance(message, str) else message())
            self._refresh(redraw_profiles=profiles)
        return bool(ok)

    def _on_method(self, change: dict) -> None:
        if self._syncing:
            return
        if not self._apply(lambda: self.model.set_method(change["new"]),
                           f"method: {registry.get(change['new']).label}"):
            self._syncing = True
            try:
                self.method.value = self.model.method
            finally:
                self._syncing = False

    def _on_elbow(self, change: dict) -> None:
        if self._syncing:
            return
        if self._apply(lambda: self.model.set_elbow(change["new"]), f"elbow: {change['new']}"):
            self.workspace.set_elbow(self.model.elbow)
            self._redraw()
        else:
            self._syncing = True
            try:
                self.elbow.value = self.model.elbow
            finally:
                self._syncing = False

    def _on_selected(self, change: dict) -> None:
        if self._syncing:
            return
        self.select(None if change["new"] < 0 else change["new"])

    def _on_point_widget(self, what: str, change: dict) -> None:
        if self._syncing:
            return
        i = self.model.selected
        if i is None:
            return
        v = float(change["new"])
        actions = {
            "x": (lambda: self.model.set_pose(i, x=v), f"point {i}: x = {v:.3f} m"),
            "y": (lambda: self.model.set_pose(i, y=v), f"point {i}: y = {v:.3f} m"),
            "t": (lambda: self.model.set_time(i, v), f"point {i}: t = {v:.3f} s"),
            "z": (lambda: self.model.set_z(i, v), f"point {i}: z = {v:.3f} m"),
            "phi": (lambda: self.model.set_orientation(i, v), f"point {i}: φ = {v:.3f} rad"),
        }
        action, message = actions[what]
        if not self._apply(action, message):
            self._sync_point_widgets()      # put the refused value back

    def set_point_rate(self, quantity: str, values: Any) -> bool:
        """Impose (four numbers) or free (None) the selected point's velocity / acceleration.

        As ticking the box and typing the four fields; False when refused.
        """
        i = self.model.selected
        if i is None:
            self._set_status("no point selected: click one first", error=True)
            return False
        setter = self.model.set_velocity if quantity == "velocity" else self.model.set_acceleration
        shown = "free" if values is None else ", ".join(f"{float(v):.3f}" for v in values)
        ok = self._apply(lambda: setter(i, values), f"point {i}: {quantity} {shown}")
        if not ok:
            self._sync_point_widgets()
        return ok

    def _on_rate_check(self, quantity: str, change: dict) -> None:
        if self._syncing or self.model.selected is None:
            return
        i = self.model.selected
        # Ticking imposes what the trajectory already does there, so nothing jumps.
        current = self.model.tool_rates(i)[0 if quantity == "velocity" else 1]
        self.set_point_rate(quantity, current if change["new"] else None)

    def _on_rate_text(self, quantity: str, change: dict) -> None:
        if self._syncing or self.model.selected is None:
            return
        values = [float(t.value) for t in self.rate_texts[quantity].values()]
        self.set_point_rate(quantity, values)

    def _sync_rate_widgets(self, i: int | None) -> None:
        """Tick boxes and fields of the selected point (called while syncing)."""
        m = self.model
        for quantity, check in self.rate_checks.items():
            takes = i is not None and m.takes(quantity, i)
            imposed = None if i is None else (m.velocity(i) if quantity == "velocity"
                                              else m.acceleration(i))
            check.disabled = not takes
            check.value = takes and imposed is not None
            shown = (imposed if imposed is not None
                     else m.tool_rates(i)[0 if quantity == "velocity" else 1]
                     if i is not None else np.zeros(4))
            for text, v in zip(self.rate_texts[quantity].values(), shown):
                text.disabled = not check.value
                text.value = round(float(v), 3)
            check.tooltip = ("" if takes else
                             f"the {m.method} method takes no {quantity} at this point")

    def _sync_point_widgets(self) -> None:
        m = self.model
        i = m.selected
        self._syncing = True
        try:
            options = [("—", -1)] + [(str(k), k) for k in range(m.n_points)]
            if list(self.selected.options) != options:
                self.selected.options = options
            self.selected.value = -1 if i is None else i
            for widget in (self.x_text, self.y_text, self.time_text, self.z_slider,
                           self.phi_slider, self.delete_button):
                widget.disabled = i is None
            # No point selected ("—"): no fields, rather than a deleted point's old values.
            shown = "hidden" if i is None else "visible"
            for widget in self._point_fields:
                if widget.layout.visibility != shown:
                    widget.layout.visibility = shown
            if i is not None:
                x, y, z, phi = m.poses[i]
                self.x_text.value = round(float(x), 4)
                self.y_text.value = round(float(y), 4)
                self.time_text.value = round(float(m.t[i]), 4)
                self.z_slider.value = float(z)
                self.phi_slider.value = float(phi)
            self._sync_rate_widgets(i)
        finally:
            self._syncing = False

    def _refresh(self, redraw_profiles: bool = True, draw: bool = True) -> None:
        r = self.model.result
        color = METHOD_COLORS.get(r.method, "C7")
        ts, qs, qds, qdds = r.samples
        self.workspace.update(r.t, r.poses, self.model.selected, ts, r.cartesian, color=color)
        if redraw_profiles:
            self.profiles.update(ts, qs, qds, qdds, r.t, r.q, color=color)
            self._profiles_drawn = time.perf_counter()
            self._profiles_stale = False
        elif r.revision != self._profiles_revision:
            self._profiles_stale = True
        if redraw_profiles:
            self._profiles_revision = r.revision
        self._sync_point_widgets()
        _set_html(self.npoints, f"<b>{r.n_points}</b> points")
        _set_html(self.duration, f"duration <b>{r.duration:.3f}</b> s")
        _set_html(self.revision, f"trajectory #{r.revision} ({r.method})")
        _set_html(self.peaks, _peaks_html(r, self.robot))
        _set_html(self.violations, _violations_html(r.violations))
        self._redraw(draw, figures=None if redraw_profiles else [self.figure])


# ---------------------------------------------------------------------- helpers
def _set_range(s: w.FloatSlider, lo: float, hi: float, step: float, value: float) -> None:
    with s.hold_trait_notifications():
        # Widen first so that no intermediate state has min > max.
        s.max = max(hi, s.max)
        s.min = min(lo, s.min)
        s.value = value
        s.min, s.max = lo, hi
        s.step = step
        s.value = value


def _nice_step(step: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``step``: slider values stay round numbers."""
    k = math.floor(math.log10(step))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0 ** k <= step * (1 + 1e-12):
            return float(f"{m * 10.0 ** k:.12g}")
    return float(f"{10.0 ** k:.12g}")


def _set_html(widget: w.HTML, value: str) -> None:
    # Only a changed value is sent to the browser.
    if widget.value != value:
        widget.value = value


def _num(v: float) -> str:
    return f"{0.0 if abs(v) < 5e-13 else v:+.4f}"


def _flag(text: str, bad: bool) -> str:
    return f'<span style="color:#b00"><b>{html.escape(text)}</b></span>' if bad else \
        html.escape(text)


def _violations_html(violations: tuple) -> str:
    if not violations:
        return "0: no limit exceeded"
    items = "".join(f"<li>{html.escape(str(v))}</li>" for v in violations[:4])
    more = f"<li>… and {len(violations) - 4} more</li>" if len(violations) > 4 else ""
    return (f'<span style="color:#b00"><b>{len(violations)}</b> exceeded</span>'
            f'<ul style="margin:0;padding-left:1.2em;font-size:90%">{items}{more}</ul>')


def _peaks_html(r: TeachResult, robot: Scara) -> str:
    head = "".join(f"<th>{name}</th>" for name, _ in _JOINT_OPTIONS)
    rows = []
    for label, peaks, lims, suffix in (("peak |q̇|", r.peak_velocity, robot.velocity_limits, "/s"),
                                       ("peak |q̈|", r.peak_acceleration,
                                        robot.acceleration_limits, "/s²")):
        cells = "".join(
            f"<td>{_flag(f'{p:.3f} {JOINT_UNITS[j]}{suffix}', p > lim * (1 + 1e-9))}"
            f" <small>/ {lim:g}</small></td>"
            for j, (p, lim) in enumerate(zip(peaks, lims)))
        rows.append(f"<tr><th>{label}</th>{cells}</tr>")
    return (f'<table style="border-spacing:0.8em 0"><tr><th></th>{head}</tr>'
            f'{"".join(rows)}</table>')


def _strip_tags(s: str) -> str:
    return re.sub(r"<[^>]+>", " ", s).replace("  ", " ").strip()


def _code_spans(escaped: str) -> str:
    """`name` (as the core's messages quote arguments) as <code>name</code>, in escaped HTML."""
    return re.sub(r"`([^`<>]+)`", r"<code>\1</code>", escaped)


def plain_text(markup: str) -> str:
    """The text an HTML readout shows, without its markup.

    List items and table rows go on lines of their own (an item starts with
    "• "), table cells are separated by two spaces, and entities are decoded:
    ``plain_text("<b>6</b> points") == "6 points"``.
    """
    s = re.sub(r"(?i)<li[^>]*>", "\n• ", markup)
    s = re.sub(r"(?i)<br\s*/?>|</tr>|</p>|</div>", "\n", s)
    s = re.sub(r"(?i)</t[dh]>", "  ", s)
    s = re.sub(r"<[^>]+>", "", s)
    lines = [re.sub(r"[ \t\u00a0]+", " ", html.unescape(line)).strip() for line in s.split("\n")]
    return "\n".join(line for line in lines if line)


def _in_kernel() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover - IPython ships with ipywidgets
        return False
    ip = get_ipython()
    return ip is not None and getattr(ip, "kernel", None) is not None
