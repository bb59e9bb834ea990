"""The course's widgets in a real browser: JupyterLab in headless Chromium, as a student uses them.

One JupyterLab server (on a temporary copy of ``notebooks/``) and one
Chromium serve the whole session.  The page is 1366x768, a common laptop,
with JupyterLab's file browser open (its default, as a student has it).
Each test opens a notebook, runs all its cells from the Run menu, waits
until the kernel is idle, then checks the layout (bounding boxes: what must
be on the screen together is inside the notebook's visible area, what must
not be cut off is inside the output area) and uses the app with the mouse:

* notebook 04: the errata tables fit the output area, every column visible;
* notebook 05: plots, sliders, readouts and status fit the screen together;
  dragging the ``vf`` slider updates the app *while* the mouse is still
  down, changes the virtual-point readouts to the slider's value and leaves
  the natural spline's end velocity alone (it cannot be told one: section
  2); a 35 px drag of ``t[4]`` is a small change; dragging ``t[4]`` onto
  ``t[5]`` is refused with the reason right above the sliders, and the list
  of violated limits that appears moves no slider; a joint change clears the
  refusal; the minimum-time toggle retimes both splines;
* notebook 06: Figures 2 and 3 fit the screen together (Figure 3's θ4
  column inside the output area); a click in the xy plane adds a point where
  the mouse was and recomputes the trajectory (readouts and both figures).

Screenshots go to ``build/screenshots/``: one of each notebook after the
interaction, and one at the moment of any failure.  How fast the apps
answer is measured in ``benchmarks/bench_browser.py``, not here.

Where no Chromium can be had these tests skip and say why; under
``CI=true`` they fail instead.  Set-up: ``make chromium`` (as root) installs
Debian's ``chromium``; never ``playwright install``, which downloads a browser.
"""

from __future__ import annotations

import contextlib
import re
from typing import Iterator

import pytest

import browser_support as bs

pytestmark = [pytest.mark.browser, pytest.mark.timeout(300)]

#: A point of the example path's workspace that no taught point is near:
#: notebook 06 adds it by code too (cell "A click in the plane adds a point").
CLICK_XY = (-0.25, 0.35)

#: The laptop screen of issue 16.
VIEWPORT = {"width": 1366, "height": 768}


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="session")
def chromium() -> str:
    """The Chromium executable, or a skip (a failure under CI=true) that says why not."""
    reason = bs.browser_unavailable_reason()
    if reason is not None:
        if bs.running_in_ci():
            pytest.fail(f"browser tests cannot run under CI=true: {reason}", pytrace=False)
        pytest.skip(f"browser tests skipped: {reason}")
    return str(bs.chromium_path())


@pytest.fixture(scope="session")
def lab_server(chromium: str, tmp_path_factory: pytest.TempPathFactory) -> Iterator[bs.LabServer]:
    """JupyterLab on 127.0.0.1, a token, temporary folders; stopped by its PID at the end."""
    server = bs.LabServer(tmp_path_factory.mktemp("jupyterlab"))
    server.start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="session")
def browser(chromium: str) -> Iterator[object]:
    """Headless Chromium, launched once."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=bs.CHROMIUM_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture
def page(browser, lab_server: bs.LabServer) -> Iterator[object]:
    """A fresh page (own context: cookies, storage) the size of a 1366x768 laptop screen."""
    context = browser.new_context(viewport=VIEWPORT, device_scale_factor=1)
    context.set_default_timeout(30_000)
    pg = context.new_page()
    try:
        yield pg
    finally:
        context.close()
        # The notebook's kernel is not needed any more; the server stays for the next test.
        with contextlib.suppress(Exception):
            lab_server.shutdown_kernels()


@contextlib.contextmanager
def screenshot_on_failure(page, name: str) -> Iterator[None]:
    """Save ``build/screenshots/FAILED-<name>.png`` when the block raises, then re-raise."""
    try:
        yield
    except pytest.skip.Exception:
        raise
    except BaseException:
        with contextlib.suppress(Exception):
            path = bs.save_screenshot(page, f"FAILED-{name}")
            print(f"screenshot at the failure: {path}")
        raise


def _number(text: str) -> float:
    m = re.search(r"[-+−]?\d+(?:\.\d+)?", text)
    assert m, f"no number in {text!r}"
    return float(m.group(0).replace("−", "-"))


def _readouts(page) -> dict[str, str]:
    """Text of every ``scara-readout-<method>-<key>`` readout of notebook 05's app."""
    return page.locator(".scara-compare-app .scara-readout").evaluate_all(
        """els => Object.fromEntries(els.map(e => [
               [...e.classList].find(c => /^scara-readout-(natural|virtual)-/.test(c)),
               e.innerText.trim()]))""")


def _open_and_run(page, server: bs.LabServer, notebook: str) -> None:
    bs.open_notebook(page, server, notebook)
    # As a student has it: the file browser open beside the notebook.
    assert bs.file_browser_open(page), "JupyterLab's file browser is not open"
    bs.run_all_cells(page)
    bs.wait_all_cells_ran(page)


def _scroll_to_top(locator) -> None:
    locator.evaluate("el => el.scrollIntoView({block: 'start'})")


def _slider_value(slider) -> float:
    return _number(slider.locator(".widget-readout").inner_text())


# ---------------------------------------------------------------------- notebook 04
def test_errata_tables_fit_the_output_area(page, lab_server):
    with screenshot_on_failure(page, "04_virtual_points"):
        _open_and_run(page, lab_server, "04_virtual_points.ipynb")
        facts = page.evaluate("""() => [...document.querySelectorAll(
                '.jp-OutputArea-output table')].map(t => {
            const area = t.closest('.jp-OutputArea-output').getBoundingClientRect();
            const cut = [...t.querySelectorAll('th, td, mjx-container')]
                .filter(e => e.getBoundingClientRect().right > area.right + 1).length;
            return {heads: [...t.querySelectorAll('th')].map(h => h.innerText.trim()),
                    width: t.getBoundingClientRect().width, area: area.width, cut,
                    text: t.innerText};
        })""")
        errata = [f for f in facts if "agrees?" in f["heads"]]
        assert len(errata) >= 4, [f["heads"] for f in facts]
        for f in errata:
            assert f["heads"][:2] == ["entry", "agrees?"], f["heads"]
            assert "derived" in f["heads"]
            # Every column, "printed − derived" included, inside the output area.
            assert f["cut"] == 0 and f["width"] <= f["area"] + 1, (f["heads"], f["width"], f["area"])
            assert "✗" in f["text"] or "✓" in f["text"]
            assert "❌" not in f["text"] and "✅" not in f["text"]
        assert any("printed − derived" in f["heads"] for f in errata)
        table = page.locator(".jp-OutputArea-output table").first
        _scroll_to_top(table)
        bs.save_screenshot(page, "04_virtual_points-errata")


# ---------------------------------------------------------------------- notebook 05
def test_comparison_fits_the_screen_and_updates_while_dragged(page, lab_server):
    with screenshot_on_failure(page, "05_natural_vs_virtual"):
        _open_and_run(page, lab_server, "05_natural_vs_virtual.ipynb")
        app = page.locator(".scara-compare-app")
        _scroll_to_top(app)
        canvas = bs.figure_canvas(page, "scara-compare-figure")
        bs.wait_canvas_drawn(page, canvas)
        bs.wait_kernel_idle(page)

        # Plots, readouts, status and every slider on the screen together.
        view = bs.notebook_viewport(page)
        sliders = page.locator(".scara-compare-slider")
        together = {"figure": canvas, "readouts": page.locator(".scara-compare-readouts"),
                    "violations": page.locator(".scara-compare-violations"),
                    "status": page.locator(".scara-compare-status"),
                    "methods": page.locator(".scara-compare-method").last,
                    "minimum-time": page.locator(".scara-compare-fastest")}
        together |= {f"slider {k}": sliders.nth(k) for k in range(sliders.count())}
        assert sliders.count() == 18
        bs.assert_inside(page, together, view, "the notebook's visible area")
        # ... and nothing of the side column past the output area's right edge (a method's
        # dropdown ran a few pixels beyond it, cutting its arrow off).
        output = app.locator("xpath=ancestor::div[contains(@class, 'jp-OutputArea-output')]")
        side = {f"method {k}": page.locator(".scara-compare-method").nth(k) for k in range(2)}
        side |= {"joint": page.locator(".scara-compare-joint"),
                 "minimum-time": page.locator(".scara-compare-fastest"),
                 "readouts": page.locator(".scara-compare-readouts")}
        bs.assert_inside(page, side, output.bounding_box(), "the output area")
        # Long enough tracks: a 35 px drag on t[4] is a fraction of its interval.
        t4, t5 = page.locator(".scara-compare-slider-t4"), page.locator(".scara-compare-slider-t5")
        assert bs.slider_track(t4)["width"] >= 150

        curves_before = bs.wait_canvas_drawn(page, canvas)
        readouts_before = _readouts(page)
        assert set(readouts_before) >= {"scara-readout-natural-vf", "scara-readout-virtual-vf",
                                        "scara-readout-virtual-peak-v"}, readouts_before
        revision = page.locator(".scara-compare-revision")
        revision_before = revision.inner_text().strip()

        # Drag vf: the app follows while the mouse is still down.
        slider = page.locator(".scara-compare-slider-vf")
        bs.drag_slider(page, slider, 0.2, release=False)
        try:
            revision_during = bs.wait_text_changed(revision, revision_before)
        finally:
            page.mouse.up()
        assert _number(revision_during) > _number(revision_before)
        # The value where the handle stopped is applied (the last one, after those in between).
        page.wait_for_function(
            """() => {
                const num = s => parseFloat(s.replace('−', '-'));
                const shown = num(document.querySelector(
                    '.scara-compare-slider-vf .widget-readout').innerText);
                const readout = num(document.querySelector(
                    '.scara-readout-virtual-vf').innerText);
                return Math.abs(shown - readout) < 2e-3;
            }""", timeout=15_000, polling=100)
        bs.wait_kernel_idle(page)
        readouts = _readouts(page)
        slider_value = _slider_value(slider)
        assert slider_value > 0.1, "the drag did not move the vf slider to the right"
        # The virtual-point spline ends with the velocity the slider imposes ...
        assert readouts["scara-readout-virtual-vf"] != readouts_before["scara-readout-virtual-vf"]
        assert abs(_number(readouts["scara-readout-virtual-vf"]) - slider_value) < 2e-3, readouts
        assert readouts["scara-readout-virtual-peak-v"] != readouts_before[
            "scara-readout-virtual-peak-v"]
        # ... and the natural spline cannot be told an end velocity.
        assert readouts["scara-readout-natural-vf"] == readouts_before["scara-readout-natural-vf"]
        status = page.locator(".scara-compare-status")
        assert page.locator(".scara-compare-status.scara-status-error").count() == 0
        assert status.inner_text().strip() == ""
        bs.wait_canvas_changed(page, canvas, curves_before)

        # A 35 px drag of t[4] (2.4 s, between 1.8 and 3.0 s) is a small, accepted change.
        t4_before = _slider_value(t4)
        bs.drag_slider(page, t4, pixels=35)
        bs.wait_kernel_idle(page)
        t4_after = _slider_value(t4)
        assert 0.05 < t4_after - t4_before <= 0.3, (t4_before, t4_after)
        assert page.locator(".scara-compare-status.scara-status-error").count() == 0

        # Dragged onto t[5]: refused, the slider springs back, the reason right above the
        # sliders, on the screen with them; the violations that appear move no slider.
        first_slider = sliders.first.bounding_box()
        bs.drag_slider(page, t4, fraction=1.5, steps=8)
        page.locator(".scara-compare-status.scara-status-error").wait_for()
        bs.wait_kernel_idle(page)
        assert "strictly increasing" in status.inner_text(), status.inner_text()
        assert _slider_value(t4) < _slider_value(t5)
        assert not bs.outside(status.bounding_box(), bs.notebook_viewport(page))
        gap = bs.slider_track(t4)["y"] - (status.bounding_box()["y"] + status.bounding_box()["height"])
        assert 0 <= gap < 250, f"the refusal is {gap:.0f} px away from the t[4] slider"
        assert "exceeded" in page.locator(".scara-readout-virtual-violations").inner_text()
        assert page.locator(".scara-compare-violations li").count() > 2
        assert sliders.first.bounding_box() == first_slider, "the violation list moved the sliders"
        # A joint change clears the refusal.
        page.locator(".scara-compare-joint select").select_option(label="d3 (quill)")
        page.wait_for_function("() => document.querySelector('.scara-compare-status')"
                               ".innerText.trim() === ''")
        assert page.locator(".scara-compare-status.scara-status-error").count() == 0
        assert readouts["scara-readout-virtual-vf"] != _readouts(page)["scara-readout-virtual-vf"]
        bs.wait_kernel_idle(page)

        # The minimum-time version: both splines with the times that take the least time.
        duration = page.locator(".scara-readout-virtual-duration")
        duration_before = duration.inner_text().strip()
        curves_before = bs.wait_canvas_drawn(page, canvas)
        page.locator(".scara-compare-fastest").click()
        duration_after = bs.wait_selector_text_changed(page, ".scara-readout-virtual-duration",
                                                       duration_before)
        # The readouts (the wider minimum-time ones too) stay inside their panel.
        bs.assert_inside(page, {"readouts": page.locator(".scara-compare-readouts table")},
                         page.locator(".scara-compare-readout-box").bounding_box(),
                         "the readout panel")
        assert "(minimum time)" in duration_after, duration_after
        assert _number(duration_after) < 0.8 * _number(duration_before)
        assert page.locator(".scara-compare-status.scara-status-error").count() == 0
        bs.wait_canvas_changed(page, canvas, curves_before)
        bs.save_screenshot(page, "05_natural_vs_virtual", element=app)


# ---------------------------------------------------------------------- notebook 06
def _click_fraction(x: float, y: float) -> tuple[float, float]:
    """Where data point ``(x, y)`` of the xy plane lies on the teach-in canvas (fractions).

    The app's figure has a fixed layout (``subplots_adjust``-style axes
    positions, fixed limits, equal aspect), so the same app built here under
    Agg maps data to the canvas as the one in the page does.
    """
    import matplotlib

    matplotlib.use("Agg")
    from scara_lab.course.widgets import TeachInApp

    app = TeachInApp()
    try:
        return app.canvas_fraction(x, y, panel="xy")
    finally:
        app.close()


def test_teach_in_fits_the_screen_and_a_click_adds_a_point(page, lab_server):
    with screenshot_on_failure(page, "06_teach_in"):
        _open_and_run(page, lab_server, "06_teach_in.ipynb")
        app = page.locator(".scara-teach-app")
        _scroll_to_top(app)
        workspace = bs.figure_canvas(page, "scara-teach-figure")
        profiles = bs.figure_canvas(page, "scara-teach-profiles")
        bs.wait_canvas_drawn(page, workspace)
        bs.wait_canvas_drawn(page, profiles)
        bs.wait_kernel_idle(page)

        # Figure 3 (its θ4 column at the right) inside the output area; both figures, the
        # controls and the status on the screen together.
        output = app.locator("xpath=ancestor::div[contains(@class, 'jp-OutputArea-output')]")
        bs.assert_inside(page, {"Figure 3": profiles, "Figure 2": workspace,
                                "controls": page.locator(".scara-teach-controls")},
                         output.bounding_box(), "the output area")
        bs.assert_inside(page, {"Figure 2": workspace, "Figure 3": profiles,
                                "controls": page.locator(".scara-teach-controls"),
                                "status": page.locator(".scara-teach-status"),
                                "points": page.locator(".scara-teach-npoints")},
                         bs.notebook_viewport(page), "the notebook's visible area")

        workspace_before = bs.wait_canvas_drawn(page, workspace)
        profiles_before = bs.wait_canvas_drawn(page, profiles)
        npoints = page.locator(".scara-teach-npoints")
        revision = page.locator(".scara-teach-revision")
        duration = page.locator(".scara-teach-duration")
        status = page.locator(".scara-teach-status")
        # The notebook's last cell resets the app to the example path.
        npoints_before = npoints.inner_text().strip()
        n_before = int(_number(npoints_before))
        assert n_before == 6, npoints_before
        revision_before = revision.inner_text().strip()
        duration_before = _number(duration.inner_text())

        # Click the top canvas (the one that takes the mouse) at CLICK_XY.
        top = bs.figure_top_canvas(page, "scara-teach-figure")
        box = top.bounding_box()
        fx, fy = _click_fraction(*CLICK_XY)
        assert 0 < fx < 1 and 0 < fy < 1
        top.click(position={"x": fx * box["width"], "y": fy * box["height"]})

        npoints_after = bs.wait_text_changed(npoints, npoints_before)
        assert int(_number(npoints_after)) == n_before + 1, npoints_after
        # The point went where the mouse was (to within a pixel or two).
        m = re.search(r"added point (\d+) at x = ([-\d.]+) m, y = ([-\d.]+) m", status.inner_text())
        assert m, f"status after the click: {status.inner_text()!r}"
        assert int(m.group(1)) == n_before
        assert abs(float(m.group(2)) - CLICK_XY[0]) < 0.01
        assert abs(float(m.group(3)) - CLICK_XY[1]) < 0.01
        # The trajectory was recomputed: a new revision, one interval longer, redrawn.
        revision_after = bs.wait_text_changed(revision, revision_before)
        assert _number(revision_after) > _number(revision_before)
        assert _number(duration.inner_text()) > duration_before
        assert page.locator(".scara-teach-status.scara-status-error").count() == 0
        bs.wait_canvas_changed(page, workspace, workspace_before)
        bs.wait_canvas_changed(page, profiles, profiles_before)

        # "fastest timing": every interval its own length, the least time within the limits.
        duration_clicked = _number(duration.inner_text())
        revision_before = revision.inner_text().strip()
        profiles_before = bs.wait_canvas_drawn(page, profiles)
        page.locator(".scara-teach-fastest").click()
        bs.wait_text_changed(revision, revision_before)
        bs.wait_canvas_changed(page, profiles, profiles_before)
        assert "fastest timing:" in status.inner_text(), status.inner_text()
        assert _number(duration.inner_text()) < 0.8 * duration_clicked
        assert page.locator(".scara-teach-status.scara-status-error").count() == 0
        assert "no limit exceeded" in page.locator(".scara-teach-violations").inner_text()
        bs.save_screenshot(page, "06_teach_in", element=app)
