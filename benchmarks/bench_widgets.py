"""The interactive apps: slider update speed and kernel memory (issue 8, items 5 and 6).

5. Notebook 05's slider update — the comparison app's slider moved, both
   splines recomputed for all joints, the readouts rewritten and the figure
   painted with Agg (issue 16: blitted, or only the axes whose limits changed
   redrawn) — against a bare redraw of the same figure (``fig.canvas.draw()``,
   of a twin app's, so as not to spoil the app's cached picture).  Goals: <= 1.5x, and the update under 50 ms.
   The update cycles through the kinds of slider a student moves: a
   position, a time, a virtual point's placement and an end velocity.
5b. Notebook 06's click (issue 16), kernel side: add a point in the plane, delete
   it with a right click, insert one in the z panel and delete it, each with
   the model's recompute, the readouts and the painting of both figures under
   Agg (:class:`~scara_lab.course.plots.FramePainter`: blits, or a redraw of
   the axes whose limits changed) against full redraws of both figures
   (``fig.canvas.draw()`` twice: what every click cost before).  Goal: <= 1x.
   The browser's side is ``bench_browser.py``.
6. The peak memory of a kernel that ran notebook 06 (the teach-in with its
   two interactive figures), run with nbclient in a fresh kernel; the kernel
   reports its own peak resident set (``resource.getrusage``) in a cell
   appended after the notebook's.  Goal: <= 300 MB, so that a class of 50
   shares one JupyterHub host.
"""

from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

from _common import Row, ratio_row

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_06 = ROOT / "notebooks" / "06_teach_in.ipynb"
UPDATE_BUDGET_S = 0.050
MEMORY_BUDGET_MB = 300.0


def _slider_cycle(app):
    """A callable that moves one slider per call, alternating between two valid values."""
    moves = [
        (app.position_sliders[2], 0.05),
        (app.time_sliders[3], 0.05),
        (app.fraction_sliders["fb"], -0.1),
        (app.end_sliders["vf"], 0.3),
    ]
    plan = []
    for slider, delta in moves:
        plan += [(slider, slider.value + delta), (slider, slider.value)]
    state = {"k": 0}

    def move() -> None:
        slider, value = plan[state["k"] % len(plan)]
        state["k"] += 1
        slider.value = value

    return move


def slider_rows(quick: bool = False) -> list[Row]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    from scara_lab.course.widgets import ComparisonApp

    app = ComparisonApp()
    # The bare redraw is of a twin figure: drawing the app's own would make the app's next
    # update render everything again (a draw by someone else invalidates its cached picture).
    twin = ComparisonApp()
    move = _slider_cycle(app)
    revision = app.result.revision
    repeat = 9 if quick else 25
    row = ratio_row("notebook 05 slider update (both splines + readouts + painting, Agg)",
                    "fig.canvas.draw() of the same figure", move, twin.figure.canvas.draw,
                    goal=1.5, repeat=repeat,
                    detail="position, time, virtual-point and end-velocity sliders in turn; "
                           "painting blits or redraws the axes whose limits changed")
    twin.close()
    # Every call recomputed (a slider that did not fire would make the update look free).
    assert app.result.revision - revision >= repeat + 1, "a slider move did not recompute"
    absolute = Row("notebook 05 slider update, absolute", f"{UPDATE_BUDGET_S * 1e3:.0f} ms budget",
                   row.ours_s / UPDATE_BUDGET_S, "<= 1x", row.ours_s <= UPDATE_BUDGET_S,
                   row.ours_s, UPDATE_BUDGET_S,
                   f"median {row.ours_s * 1e3:.1f} ms per update")
    app.close()
    return [row, absolute]


def teach_click_rows(quick: bool = False) -> list[Row]:
    import matplotlib

    matplotlib.use("Agg", force=True)
    from scara_lab.course.widgets import TeachInApp

    ours, before = TeachInApp(), TeachInApp()
    # The baseline: the same app, each figure it redraws redrawn in full (as every click was).
    before._paint = lambda fig: fig.canvas.draw()
    clicks = [((-0.25, 0.35), "xy", 1), ((-0.25, 0.35), "xy", 3),
              ((1.5, 0.06), "z", 1), ((1.5, 0.06), "z", 3)]

    def clicker(app):
        state = {"k": 0}

        def click() -> None:
            (x, y), panel, button = clicks[state["k"] % len(clicks)]
            state["k"] += 1
            app.click(x, y, panel=panel, button=button)
        return click

    n0 = ours.n_points
    repeat = 9 if quick else 25
    row = ratio_row("notebook 06 click, kernel side (model + readouts + both figures, Agg)",
                    "the same clicks, each figure redrawn in full", clicker(ours),
                    clicker(before), goal=1.0, repeat=repeat,
                    detail="add, right-click delete, z-panel insert, delete in turn")
    assert ours.n_points in (n0, n0 + 1), "a click did not add or delete its point"
    assert ours._painters[ours.profiles_figure].counts["partial"] > 0
    ours.close()
    before.close()
    return [row]


def kernel_peak_rss_mb(notebook: Path = NOTEBOOK_06, timeout: int = 120) -> dict[str, float]:
    """Run ``notebook`` in a fresh kernel; the kernel's peak and final RSS in MB and the run time."""
    import nbclient
    import nbformat

    nb = nbformat.read(notebook, as_version=4)
    # The kernel's own high-water mark: VmHWM of /proc/self/status belongs to the process's
    # memory since its exec. (getrusage's ru_maxrss does not: Linux keeps in it the size of
    # the process before exec, here this benchmark's own process, forked to start the kernel.)
    nb.cells.append(nbformat.v4.new_code_cell(
        "import resource, psutil, os\n"
        "try:\n"
        "    peak = next(int(line.split()[1]) * 1024 for line in open('/proc/self/status')\n"
        "                if line.startswith('VmHWM:'))\n"
        "except (OSError, StopIteration):\n"
        "    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024\n"
        "print('SCARA_RSS', peak, psutil.Process(os.getpid()).memory_info().rss)"))
    env_before = os.environ.get("SCARA_LAB_TEST")
    os.environ["SCARA_LAB_TEST"] = "1"          # as under `make test`
    try:
        t0 = time.perf_counter()
        client = nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                         resources={"metadata": {"path": str(notebook.parent)}})
        client.execute()
        elapsed = time.perf_counter() - t0
    finally:
        if env_before is None:
            os.environ.pop("SCARA_LAB_TEST", None)
        else:
            os.environ["SCARA_LAB_TEST"] = env_before
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.get("name") == "stdout")
    _, peak, final = text.split()
    return {"peak_mb": int(peak) / 2**20, "final_mb": int(final) / 2**20, "run_s": elapsed}


def memory_rows(quick: bool = False) -> list[Row]:
    runs = [kernel_peak_rss_mb() for _ in range(1 if quick else 3)]
    peak = statistics.median(r["peak_mb"] for r in runs)
    final = statistics.median(r["final_mb"] for r in runs)
    run_s = statistics.median(r["run_s"] for r in runs)
    return [Row("peak RSS of a kernel that ran notebook 06", f"{MEMORY_BUDGET_MB:.0f} MB budget",
                peak / MEMORY_BUDGET_MB, "<= 1x", peak <= MEMORY_BUDGET_MB, run_s, float("nan"),
                f"peak {peak:.0f} MB, {final:.0f} MB at the end (median of {len(runs)} fresh "
                f"kernels); ours (s) = the notebook's run time",
                {"peak_mb": peak, "final_mb": final})]


def run(quick: bool = False) -> list[Row]:
    return slider_rows(quick) + teach_click_rows(quick) + memory_rows(quick)


if __name__ == "__main__":
    for r in run():
        print(f"{r.name}: {r.ratio:.3g}x (goal {r.goal}, {'met' if r.ok else 'MISSED'}) "
              f"ours {r.ours_s:.4g} s, baseline {r.baseline_s:.4g} s. {r.detail}")
