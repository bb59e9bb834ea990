"""The apps as a student feels them: input event to changed canvas pixels, in the browser (issue 16).

JupyterLab in headless Chromium at 1366x768 with the file browser open, the
harness of the browser tests (``tests/browser_support.py``).  Each figure is
timed in the page itself: a probe notes ``performance.now()`` at every input
event and at every drawing on the figure's canvas that changes its pixels;
a latency is the time from the input event to the first such drawing
(:func:`browser_support.input_to_pixels`).  Medians of at least 10.

* Notebook 05, the comparison: the mouse holds the ``vf`` slider's handle
  and moves it by 12 px at a time, right and left; each move is timed to the
  redrawn curves (the app updates while dragged).  Goal: median <= 150 ms.
  Then a continuous drag, a move every 16 ms for half a second: the time from
  the last move to the frame that shows the final value (nothing may queue
  up: at most the update in flight and the last one, <= 2.5 drag steps).
* Notebook 06, the teach-in: a click in the xy plane adds a point, a
  right click deletes it, a click in the z panel inserts one and a right
  click deletes it; each timed to the redrawn profiles (Figure 3).  Goal:
  median <= 250 ms each.

The same-run baseline is the same app, the same inputs, with the painting
of before issue 16: every update a full redraw that the browser asks for
(``draw_idle``), instead of a blit of the moving artists (or a redraw of the
axes whose limits changed) sent at once
(:class:`scara_lab.course.plots.FramePainter`).  Ours and the baseline
alternate, measurement by measurement, so that the machine's load slows both
alike.  Where no Chromium can be had, the module says why and gives no rows.
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from _common import Row

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import browser_support as bs  # noqa: E402

DRAG_BUDGET_MS = 150.0
CLICK_BUDGET_MS = 250.0
VIEWPORT = {"width": 1366, "height": 768}
#: A point of the workspace no taught point is near (as the browser test and notebook 06).
CLICK_XY = (-0.25, 0.35)
CLICK_TZ = (1.5, 0.06)

#: Kernel code that switches the app's painting: ours, or the baseline (full redraws asked
#: for by the browser, as before issue 16).
_MODE = {
    "ours": "app.__dict__.pop('_paint', None)",
    "baseline": "app._paint = lambda fig: fig.canvas.draw_idle()",
}


def _median_ms(values: list[float]) -> float:
    return statistics.median(values)


def _settle(page, canvas) -> None:
    bs.wait_canvas_drawn(page, canvas, settle_ms=250)
    bs.wait_kernel_idle(page)


def _open(page, server, notebook: str, css: str) -> None:
    bs.open_notebook(page, server, notebook)
    if not bs.file_browser_open(page):
        raise RuntimeError("JupyterLab's file browser is not open")
    bs.run_all_cells(page)
    bs.wait_all_cells_ran(page)
    page.locator(css).first.evaluate("el => el.scrollIntoView({block: 'start'})")


def _comparison(page, server, repeat: int) -> dict[str, list[float]]:
    _open(page, server, "05_natural_vs_virtual.ipynb", ".scara-compare-app")
    canvas = bs.figure_canvas(page, "scara-compare-figure")
    _settle(page, canvas)
    bs.install_probes(page, canvas)
    slider = page.locator(".scara-compare-slider-vf")
    times: dict[str, list[float]] = {"ours": [], "baseline": []}
    x, y = bs.slider_handle_centre(slider)
    for k in range(2 * repeat + 2):
        # ours, baseline, baseline, ours, ...: neither always first; moves right, left, ...
        mode = (("ours", "baseline") if (k // 2) % 2 == 0 else ("baseline", "ours"))[k % 2]
        bs.kernel_execute(server, _MODE[mode])
        page.mouse.move(x, y)
        page.mouse.down()
        step = 12.0 if k % 2 == 0 else -12.0

        def move(x=x + step, y=y) -> None:
            page.mouse.move(x, y)

        try:
            ms = bs.input_to_pixels(page, canvas, move, since="pointermove")
        finally:
            page.mouse.up()
        x += step
        _settle(page, canvas)
        if k >= 2:                                 # the first of each mode warms up
            times[mode].append(ms)
    bs.kernel_execute(server, _MODE["ours"])
    # A continuous drag: the time from its last move to the frame with the final value.
    lags = []
    for k in range(3):
        x0, y0 = bs.slider_handle_centre(slider)
        page.mouse.move(x0, y0)
        page.mouse.down()
        direction = 1.0 if k % 2 == 0 else -1.0
        for i in range(1, 31):
            page.mouse.move(x0 + direction * 2.0 * i, y0)
            time.sleep(0.016)
        page.mouse.up()
        last = page.evaluate("Math.max(...window.__scaraInputs.filter(e => e[0] === "
                             "'pointermove').map(e => e[1]))")
        _wait_value_applied(page)
        _settle(page, canvas)
        frames = canvas.evaluate("el => el.__scaraFrames.map(f => f[0])")
        lags.append(max(frames) - last)
    times["final"] = lags
    return times


def _wait_value_applied(page) -> None:
    page.wait_for_function(
        """() => {
            const num = s => parseFloat(s.replace('−', '-'));
            const shown = num(document.querySelector(
                '.scara-compare-slider-vf .widget-readout').innerText);
            const readout = num(document.querySelector('.scara-readout-virtual-vf').innerText);
            return Math.abs(shown - readout) < 2e-3;
        }""", timeout=30_000, polling=50)


def _teach_in(page, server, repeat: int) -> dict[str, dict[str, list[float]]]:
    import matplotlib

    matplotlib.use("Agg")
    from scara_lab.course.widgets import TeachInApp

    agg = TeachInApp()
    where = {"xy": agg.canvas_fraction(*CLICK_XY, panel="xy"),
             "z": agg.canvas_fraction(*CLICK_TZ, panel="z")}
    agg.close()
    _open(page, server, "06_teach_in.ipynb", ".scara-teach-app")
    profiles = bs.figure_canvas(page, "scara-teach-profiles")
    workspace = bs.figure_canvas(page, "scara-teach-figure")
    _settle(page, profiles)
    bs.install_probes(page, profiles, workspace)
    top = bs.figure_top_canvas(page, "scara-teach-figure")
    actions = (("click adds a point", "xy", "left"), ("right click deletes it", "xy", "right"),
               ("click in the z panel inserts one", "z", "left"),
               ("right click deletes that", "z", "right"))
    times = {name: {"ours": [], "baseline": []} for name, _, _ in actions}
    for k in range(repeat + 1):
        for mode in (("ours", "baseline") if k % 2 == 0 else ("baseline", "ours")):
            bs.kernel_execute(server, _MODE[mode])
            for name, panel, button in actions:
                box = top.bounding_box()
                fx, fy = where[panel]
                px, py = box["x"] + fx * box["width"], box["y"] + fy * box["height"]
                ms = bs.input_to_pixels(page, profiles,
                                        lambda: page.mouse.click(px, py, button=button),
                                        since="pointerdown")
                _settle(page, profiles)
                if k:                              # the first round warms up
                    times[name][mode].append(ms)
    bs.kernel_execute(server, _MODE["ours"])
    return times


def measure(repeat: int = 10) -> dict:
    """All latencies (ms), ours and baseline; raises RuntimeError when no browser can run."""
    reason = bs.browser_unavailable_reason()
    if reason is not None:
        raise RuntimeError(reason)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="scara_bench_browser_") as work:
        server = bs.LabServer(Path(work)).start()
        try:
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=str(bs.chromium_path()),
                                            args=bs.CHROMIUM_ARGS, headless=True)
                try:
                    out = {}
                    for name, run in (("05", _comparison), ("06", _teach_in)):
                        context = browser.new_context(viewport=VIEWPORT, device_scale_factor=1)
                        context.set_default_timeout(60_000)
                        try:
                            out[name] = run(context.new_page(), server, repeat)
                        finally:
                            context.close()
                            server.shutdown_kernels()
                    return out
                finally:
                    browser.close()
        finally:
            server.stop()


def _rows(m: dict) -> list[Row]:
    rows = []
    ours, base = _median_ms(m["05"]["ours"]), _median_ms(m["05"]["baseline"])
    n = len(m["05"]["ours"])
    rows.append(Row("notebook 05 slider drag step, in the browser (input → changed pixels)",
                    f"{DRAG_BUDGET_MS:.0f} ms goal", ours / DRAG_BUDGET_MS, "<= 1x",
                    ours <= DRAG_BUDGET_MS, ours / 1e3, DRAG_BUDGET_MS / 1e3,
                    f"median of {n} moves of 12 px while the mouse holds vf; same-run full "
                    f"redraws (pre-issue-16 painting) {base:.0f} ms"))
    rows.append(Row("notebook 05 slider drag step vs full redraws, in the browser",
                    "same app, every update a full redraw asked for by the browser",
                    ours / base, "(info)", True, ours / 1e3, base / 1e3,
                    f"medians of {n} each, interleaved"))
    lag = max(m["05"]["final"])
    rows.append(Row("notebook 05 continuous drag: last move → final frame, in the browser",
                    "2.5 drag steps", lag / (2.5 * ours), "<= 1x", lag <= 2.5 * ours,
                    lag / 1e3, 2.5 * ours / 1e3,
                    f"worst of {len(m['05']['final'])} drags of 30 moves at 16 ms; the final "
                    f"value always applied"))
    for name, t in m["06"].items():
        ours, base = _median_ms(t["ours"]), _median_ms(t["baseline"])
        rows.append(Row(f"notebook 06 {name}, in the browser (input → Figure 3 pixels)",
                        f"{CLICK_BUDGET_MS:.0f} ms goal", ours / CLICK_BUDGET_MS, "<= 1x",
                        ours <= CLICK_BUDGET_MS, ours / 1e3, CLICK_BUDGET_MS / 1e3,
                        f"median of {len(t['ours'])}; same-run full redraws (pre-issue-16 "
                        f"painting) {base:.0f} ms, ratio {ours / base:.2f}"))
    return rows


def run(quick: bool = False) -> list[Row]:
    try:
        m = measure(repeat=10 if quick else 14)
    except RuntimeError as exc:
        print(f"bench_browser: no rows, the browser cannot run here: {exc}", file=sys.stderr)
        return []
    return _rows(m)


if __name__ == "__main__":
    for r in run():
        print(f"{r.name}: {r.ratio:.3g}x (goal {r.goal}, {'met' if r.ok else 'MISSED'}) "
              f"ours {r.ours_s * 1e3:.0f} ms, baseline {r.baseline_s * 1e3:.0f} ms. {r.detail}")
