"""The apps' static pictures, shown in the course's website (``SCARA_LAB_BOOK=1``).

A notebook executed for the book has no widget frontend, so an app displayed
there shows: the line on running it live, its figures drawn from its model
(not from its widgets), and its readouts.  These tests check that the picture
is the model's state (an edit changes it, the readouts are the model's
numbers), that nothing else changes when the variable is unset, and that an
app displayed in an IPython shell under the variable emits exactly those
outputs.
"""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from IPython.display import HTML, Image  # noqa: E402
from PIL import Image as PILImage  # noqa: E402

from scara_lab.course import widgets  # noqa: E402
from scara_lab.course.widgets import BOOK_ENV, ComparisonApp, TeachInApp, static_mode  # noqa: E402


def _pictures(outputs) -> list[np.ndarray]:
    return [np.asarray(PILImage.open(io.BytesIO(o.data)).convert("RGB"))
            for o in outputs if isinstance(o, Image)]


@pytest.fixture
def comparison():
    app = ComparisonApp(joint=0)
    yield app
    app.close()


@pytest.fixture
def teach():
    app = TeachInApp(method="virtual")
    yield app
    app.close()


def test_static_mode_follows_the_environment(monkeypatch):
    monkeypatch.delenv(BOOK_ENV, raising=False)
    assert not static_mode()
    for value, expected in (("1", True), (" 1 ", True), ("0", False), ("", False), ("yes", False)):
        monkeypatch.setenv(BOOK_ENV, value)
        assert static_mode() is expected, value


def test_comparison_picture_is_the_models_state(comparison):
    outputs = comparison.static_outputs(dpi=50)
    note, *images, summary = outputs
    assert isinstance(note, HTML) and "scara-static-app" in note.data
    assert "make lab" in note.data and "JupyterLab" in note.data
    (before,) = _pictures(images)
    w, h = comparison.figure.get_size_inches() * 50
    assert before.shape[:2] == (round(h), round(w))
    # The readouts are the model's numbers, as the app formats them.
    r = comparison.result.readouts
    assert isinstance(summary, HTML)
    text = widgets.plain_text(summary.data)                    # (number and unit: no-break space)
    assert f"{r['natural'].v_end:+.4f} rad/s" in text
    assert "+0.0000 rad/s" in text                             # the virtual spline ends at rest
    # An edit changes the picture and the readouts: the picture follows the model.
    comparison.set_end_conditions(vf=0.5)
    after_outputs = comparison.static_outputs(dpi=50)
    (after,) = _pictures(after_outputs)
    assert np.abs(after.astype(int) - before.astype(int)).sum() > 0
    assert "+0.5000 rad/s" in widgets.plain_text(after_outputs[-1].data)


def test_teach_in_picture_has_figures_2_and_3(teach):
    outputs = teach.static_outputs(dpi=40)
    fig2, fig3 = _pictures(outputs)
    for picture, fig in ((fig2, teach.figure), (fig3, teach.profiles_figure)):
        w, h = fig.get_size_inches() * 40
        assert picture.shape[:2] == (round(h), round(w))
    summary = outputs[-1].data
    assert "<b>6</b> points" in summary and "3.000" in summary and "virtual" in summary
    # A point added in the app is in the next picture (Figure 2 changes, and the count).
    teach.click(-0.25, 0.35)
    again = teach.static_outputs(dpi=40)
    assert np.abs(_pictures(again)[0].astype(int) - fig2.astype(int)).sum() > 0
    assert "<b>7</b> points" in again[-1].data


def test_static_figures_are_drawn_from_the_models_not_the_widgets(comparison, teach):
    # New figures every time, none of them the app's own (which are widgets under ipympl).
    for app in (comparison, teach):
        figures = app.static_figures()
        assert figures and not any(f is g for f in figures for g in app._figures)
        assert all(type(f.canvas).__name__ in ("FigureCanvasBase", "FigureCanvasAgg")
                   for f in figures)


def _displayed(app) -> list[dict]:
    """What ``display(app)`` sends to the frontend in an IPython shell (mime bundles)."""
    from IPython.core.interactiveshell import InteractiveShell
    from IPython.utils.capture import capture_output

    InteractiveShell.instance()
    with capture_output() as captured:
        app._ipython_display_()
    return [o.data for o in captured.outputs]


def test_display_is_static_only_for_the_book(comparison, monkeypatch):
    monkeypatch.setenv(BOOK_ENV, "1")
    bundles = _displayed(comparison)
    kinds = [("image/png" in b) for b in bundles]
    assert kinds == [False, True, False], [list(b) for b in bundles]
    assert "scara-static-app" in bundles[0]["text/html"]
    assert not any("application/vnd.jupyter.widget-view+json" in b for b in bundles)
    monkeypatch.delenv(BOOK_ENV)
    bundles = _displayed(comparison)
    assert len(bundles) == 1 and "application/vnd.jupyter.widget-view+json" in bundles[0]


def test_an_app_without_its_own_picture_shows_its_figures(comparison):
    # The generic picture of an app (e.g. a new lesson's) is its own figures, as they are.
    figures = widgets._App.static_figures(comparison)
    assert figures == comparison._figures
    assert widgets._App.static_summary(comparison) == ""
