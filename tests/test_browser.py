"""The course's widgets in a real browser: JupyterLab in headless Chromium, as a student uses them.

One JupyterLab server (on a temporary copy of ``notebooks/``) and one
Chromium serve the whole session.  Each test opens a notebook, runs all its
cells from the Run menu, waits until the kernel is idle, then uses the app
with the mouse and checks what the page shows:

* notebook 05: dragging the ``vf`` slider (the end velocity imposed on the
  virtual-point spline) changes the virtual-point readouts to the slider's
  value, leaves the natural spline's end velocity alone (it cannot be told
  one: section 2) and redraws the curves;
* notebook 06: a click in the xy plane of Figure 2 adds a point where the
  mouse was and recomputes the trajectory (readouts and both figures).

Screenshots go to ``build/screenshots/``: one of each notebook after the
interaction, and one at the moment of any failure.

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
    """A fresh page (own context: cookies, storage) wide enough for the apps' figures."""
    context = browser.new_context(viewport={"width": 1700, "height": 1400}, device_scale_factor=1)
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
    bs.run_all_cells(page)
    bs.wait_all_cells_ran(page)


# ---------------------------------------------------------------------- notebook 05
def test_comparison_slider_changes_readouts_and_curves(page, lab_server):
    with screenshot_on_failure(page, "05_natural_vs_virtual"):
        _open_and_run(page, lab_server, "05_natural_vs_virtual.ipynb")
        app = page.locator(".scara-compare-app")
        app.scroll_into_view_if_needed()
        canvas = bs.figure_canvas(page, "scara-compare-figure")
        bs.wait_canvas_drawn(page, canvas)
        bs.wait_kernel_idle(page)
        curves_before = bs.wait_canvas_drawn(page, canvas)
        readouts_before = _readouts(page)
        assert set(readouts_before) >= {"scara-readout-natural-vf", "scara-readout-virtual-vf",
                                        "scara-readout-virtual-peak-v"}, readouts_before
        revision = page.locator(".scara-compare-revision")
        revision_before = revision.inner_text().strip()

        slider = page.locator(".scara-compare-slider-vf")
        bs.drag_slider(page, slider, 0.2)

        revision_after = bs.wait_text_changed(revision, revision_before)
        assert _number(revision_after) > _number(revision_before)
        readouts = _readouts(page)
        slider_value = _number(slider.locator(".widget-readout").inner_text())
        assert slider_value > 0.1, "the drag did not move the vf slider to the right"
        # The virtual-point spline ends with the velocity the slider imposes ...
        assert readouts["scara-readout-virtual-vf"] != readouts_before["scara-readout-virtual-vf"]
        assert abs(_number(readouts["scara-readout-virtual-vf"]) - slider_value) < 2e-3, readouts
        assert readouts["scara-readout-virtual-peak-v"] != readouts_before[
            "scara-readout-virtual-peak-v"]
        # ... and the natural spline cannot be told an end velocity.
        assert readouts["scara-readout-natural-vf"] == readouts_before["scara-readout-natural-vf"]
        assert page.locator(".scara-compare-status.scara-status-error").count() == 0
        assert page.locator(".scara-compare-status").inner_text().strip() == ""
        # The curves were redrawn.
        bs.wait_canvas_changed(page, canvas, curves_before)
        # The minimum-time version: both splines with the times that take the least time.
        duration = page.locator(".scara-readout-virtual-duration")
        duration_before = duration.inner_text().strip()
        curves_before = bs.wait_canvas_drawn(page, canvas)
        page.locator(".scara-compare-fastest").click()
        duration_after = bs.wait_text_changed(duration, duration_before)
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


def test_teach_in_click_adds_point_and_recomputes(page, lab_server):
    with screenshot_on_failure(page, "06_teach_in"):
        _open_and_run(page, lab_server, "06_teach_in.ipynb")
        app = page.locator(".scara-teach-app")
        app.scroll_into_view_if_needed()
        workspace = bs.figure_canvas(page, "scara-teach-figure")
        profiles = bs.figure_canvas(page, "scara-teach-profiles")
        bs.wait_canvas_drawn(page, workspace)
        bs.wait_canvas_drawn(page, profiles)
        bs.wait_kernel_idle(page)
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
        top.scroll_into_view_if_needed()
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
        page.locator(".scara-teach-fastest").click()
        bs.wait_text_changed(revision, revision_before)
        assert "fastest timing:" in status.inner_text(), status.inner_text()
        assert _number(duration.inner_text()) < 0.8 * duration_clicked
        assert page.locator(".scara-teach-status.scara-status-error").count() == 0
        assert "no limit exceeded" in page.locator(".scara-teach-violations").inner_text()
        bs.save_screenshot(page, "06_teach_in", element=app)
