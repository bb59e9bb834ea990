"""Helpers of the browser tests: a throw-away JupyterLab server and Playwright steps on its page.

Used by ``tests/test_browser.py`` only.  The server runs on 127.0.0.1 with a
token, on a temporary copy of ``notebooks/`` and with its own settings,
workspaces, config, data and runtime folders, so that a test run neither
reads nor writes the user's JupyterLab state nor dirties the repository.
The kernelspec and the widget extensions are still found: they live under
``sys.prefix/share/jupyter``, which Jupyter searches whatever
``JUPYTER_DATA_DIR`` says.

The page helpers wait on events (selectors, text, canvas contents), never on
fixed sleeps: a JupyterLab page answers in a few hundred milliseconds on an
idle machine and in seconds on a loaded one.
"""

from __future__ import annotations

import json
import os
import re
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SCREENSHOTS = ROOT / "build" / "screenshots"

#: Where the set-up (``make chromium``) puts Debian's Chromium.
CHROMIUM = Path("/usr/bin/chromium")
#: Flags this kind of machine needs (no sandbox as root in a container, no GPU,
#: nothing that phones home or updates itself while a test runs).
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]

#: User settings of the test server (JupyterLab extension id -> settings).
LAB_SETTINGS: dict[str, dict[str, Any]] = {
    # No "Jupyter news" toast over the bottom right, no update check.
    "@jupyterlab/apputils-extension:notification": {"fetchNews": "false",
                                                     "checkForUpdates": False},
    # Render every cell, also those scrolled out of view: the widgets must
    # exist in the page to be found, clicked and screenshotted.
    "@jupyterlab/notebook-extension:tracker": {"windowingMode": "none"},
}

#: How long the server may take to answer its first request [s].
SERVER_START_TIMEOUT = 90.0


# ---------------------------------------------------------------------- availability
def chromium_path() -> Path | None:
    """Debian's Chromium, or another ``chromium`` on PATH, or None."""
    if CHROMIUM.is_file() and os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return Path(found)
    return None


def browser_unavailable_reason() -> str | None:
    """Why the browser tests cannot run here, or None when they can."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return ("Playwright for Python is not installed (it comes with the test extras: "
                "`make venv`)")
    try:
        import jupyterlab  # noqa: F401
    except ImportError:
        return "JupyterLab is not installed (it comes with the notebook extras: `make venv`)"
    if chromium_path() is None:
        how = ("`make chromium` installs Debian's chromium" if os.geteuid() == 0 else
               "installing it needs root: run `sudo make chromium` (or `apt-get install chromium`)")
        return f"no Chromium at {CHROMIUM} nor on PATH; {how}"
    return None


def running_in_ci() -> bool:
    """True under ``CI=true`` (then missing browsers are a failure, not a skip)."""
    return os.environ.get("CI", "").strip().lower() in ("1", "true", "yes")


# ---------------------------------------------------------------------- server
def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _lab_command() -> list[str]:
    exe = Path(sys.executable)
    for name in ("jupyter-lab", "jupyter-lab.exe"):
        candidate = exe.with_name(name)
        if candidate.is_file():
            return [str(candidate)]
    return [sys.executable, "-m", "jupyterlab"]


def _write_settings(settings_dir: Path) -> None:
    for plugin, values in LAB_SETTINGS.items():
        package, _, name = plugin.partition(":")
        path = settings_dir / package / f"{name}.jupyterlab-settings"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(values, indent=2), encoding="utf-8")


@dataclass
class LabServer:
    """A JupyterLab server on a temporary copy of the course's notebooks.

    Start it with :meth:`start`, stop it with :meth:`stop` (by its PID;
    the kernels it started go with it).
    """

    workdir: Path
    notebooks: Path = ROOT / "notebooks"
    port: int = 0
    token: str = field(default_factory=lambda: secrets.token_hex(16))
    process: subprocess.Popen | None = None
    log_path: Path | None = None
    _log: Any = None

    @property
    def root_dir(self) -> Path:
        """The server's root folder: the copy of the notebooks."""
        return self.workdir / "notebooks"

    @property
    def base_url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def url(self, path: str = "lab") -> str:
        """``path`` of the server with the token (the page then keeps it in a cookie)."""
        sep = "&" if "?" in path else "?"
        return f"{self.base_url}/{path}{sep}token={self.token}"

    def notebook_url(self, name: str) -> str:
        # ?reset: start from an empty workspace, not the last session's layout.
        return self.url(f"lab/tree/{name}?reset")

    def start(self) -> "LabServer":
        """Copy the notebooks, write the settings, launch the server and wait until it answers."""
        shutil.copytree(self.notebooks, self.root_dir,
                        ignore=shutil.ignore_patterns(".ipynb_checkpoints", "__pycache__"))
        dirs = {name: self.workdir / name for name in
                ("settings", "workspaces", "config", "data", "runtime")}
        for d in dirs.values():
            d.mkdir(parents=True, exist_ok=True)
        _write_settings(dirs["settings"])
        self.port = _free_port()
        env = dict(os.environ)
        env.update(JUPYTER_CONFIG_DIR=str(dirs["config"]), JUPYTER_DATA_DIR=str(dirs["data"]),
                   JUPYTER_RUNTIME_DIR=str(dirs["runtime"]), JUPYTER_PLATFORM_DIRS="1",
                   IPYTHONDIR=str(self.workdir / "ipython"), PYTHONDONTWRITEBYTECODE="1")
        # The notebooks choose ipympl themselves (%matplotlib widget); a backend
        # forced from outside (the Makefile exports Agg) must not reach the kernel.
        env.pop("MPLBACKEND", None)
        env.pop("SCARA_LAB_TEST", None)
        cmd = _lab_command() + [
            "--no-browser",
            "--ServerApp.ip=127.0.0.1",
            f"--ServerApp.port={self.port}",
            "--ServerApp.port_retries=0",
            f"--IdentityProvider.token={self.token}",
            f"--ServerApp.root_dir={self.root_dir}",
            f"--LabApp.user_settings_dir={dirs['settings']}",
            f"--LabApp.workspaces_dir={dirs['workspaces']}",
            "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
            "--LabApp.news_url=",
            "--ServerApp.terminals_enabled=False",
        ]
        if hasattr(os, "geteuid") and os.geteuid() == 0:
            cmd.append("--allow-root")
        self.log_path = self.workdir / "jupyterlab.log"
        self._log = open(self.log_path, "wb")
        # Own session: a Ctrl-C in the terminal reaches pytest, which then stops
        # the server itself in order (kernels first).
        self.process = subprocess.Popen(cmd, cwd=self.root_dir, env=env, stdin=subprocess.DEVNULL,
                                        stdout=self._log, stderr=subprocess.STDOUT,
                                        start_new_session=True)
        try:
            self._wait_until_up()
        except BaseException:
            self.stop()
            raise
        return self

    def _wait_until_up(self) -> None:
        deadline = time.monotonic() + SERVER_START_TIMEOUT
        url = f"{self.base_url}/api/status"
        request = urllib.request.Request(url, headers={"Authorization": f"token {self.token}"})
        delay = 0.05
        while True:
            if self.process.poll() is not None:
                raise RuntimeError(f"JupyterLab exited with code {self.process.returncode} before "
                                   f"answering; its log:\n{self.log_tail()}")
            try:
                with urllib.request.urlopen(request, timeout=5) as response:
                    if response.status == 200:
                        return
            except (urllib.error.URLError, ConnectionError, TimeoutError):
                pass
            if time.monotonic() > deadline:
                raise RuntimeError(f"JupyterLab did not answer on {url} within "
                                   f"{SERVER_START_TIMEOUT:.0f} s; its log:\n{self.log_tail()}")
            time.sleep(delay)            # polling a socket: short, growing steps
            delay = min(2 * delay, 0.5)

    def _api(self, method: str, path: str) -> Any:
        request = urllib.request.Request(f"{self.base_url}/api/{path}", method=method,
                                         headers={"Authorization": f"token {self.token}"})
        with urllib.request.urlopen(request, timeout=10) as response:
            body = response.read()
        return json.loads(body) if body else None

    def shutdown_kernels(self) -> None:
        """End every session and its kernel (frees memory once a test is done with its notebook)."""
        for session in self._api("GET", "sessions"):
            self._api("DELETE", f"sessions/{session['id']}")

    def log_tail(self, lines: int = 40) -> str:
        """The last lines of the server's log (for error messages)."""
        if self.log_path is None or not self.log_path.exists():
            return "(no log)"
        if self._log is not None:
            self._log.flush()
        text = self.log_path.read_text(encoding="utf-8", errors="replace")
        # Never print the token.
        text = text.replace(self.token, "<token>")
        return "\n".join(text.splitlines()[-lines:])

    def stop(self, timeout: float = 15.0) -> None:
        """Stop the server by its PID (SIGTERM, then SIGKILL), and any kernel it left behind."""
        proc, self.process = self.process, None
        if proc is not None:
            try:
                import psutil
                children = psutil.Process(proc.pid).children(recursive=True)
            except Exception:           # psutil missing or the server already gone
                children = []
            if proc.poll() is None:
                os.kill(proc.pid, signal.SIGTERM)
                try:
                    proc.wait(timeout)
                except subprocess.TimeoutExpired:
                    os.kill(proc.pid, signal.SIGKILL)
                    proc.wait(timeout)
            for child in children:
                try:
                    if child.is_running():
                        child.kill()
                except Exception:
                    pass
        if self._log is not None:
            self._log.close()
            self._log = None


# ---------------------------------------------------------------------- page helpers
#: JavaScript: a canvas' pixels as a data URL (ipympl draws into a same-origin canvas).
CANVAS_DATA_URL = "el => el.toDataURL('image/png')"


def figure_canvas(page: Any, css_class: str) -> Any:
    """ipympl's image canvas (the lower of its two stacked canvases) of a figure widget."""
    return page.locator(f".{css_class} canvas").first


def figure_top_canvas(page: Any, css_class: str) -> Any:
    """ipympl's top canvas of a figure widget: the one that takes the mouse."""
    return page.locator(f".{css_class} canvas").last


def open_notebook(page: Any, server: LabServer, name: str, timeout: float = 60_000) -> None:
    """Open notebook ``name`` and wait until its kernel is connected and idle."""
    page.goto(server.notebook_url(name))
    page.locator(".jp-Notebook .jp-Cell").first.wait_for(timeout=timeout)
    wait_kernel_idle(page, timeout)


def kernel_status(page: Any) -> str:
    """The kernel's state as the status bar shows it ("Idle", "Busy", ...), or ""."""
    text = page.locator("#jp-main-statusbar").inner_text()
    m = re.search(r"\|\s*(Idle|Busy|Connecting|Starting|Restarting|Unknown|Disconnected|"
                  r"Initializing|Dead|Terminating)", text)
    return m.group(1) if m else ""


def wait_kernel_idle(page: Any, timeout: float = 60_000) -> None:
    """Wait until the status bar says the kernel is "Idle".

    The status bar, not the notebook toolbar: the toolbar's indicator shows
    idle before the kernel has connected, and a "Run All" sent then is lost.
    """
    page.wait_for_function(
        """() => { const bar = document.querySelector('#jp-main-statusbar');
                   return bar !== null && /\\|\\s*Idle\\b/.test(bar.innerText); }""",
        timeout=timeout)


def run_all_cells(page: Any, started_timeout: float = 20_000) -> None:
    """Run all cells from the Run menu (the command palette if the menu fails); wait until they start.

    Should the command be lost all the same (no cell queued or run within
    ``started_timeout`` ms), it is given once more.
    """
    for attempt in range(2):
        _run_all_command(page)
        try:
            page.wait_for_function(
                """() => [...document.querySelectorAll('.jp-Notebook .jp-CodeCell .jp-InputPrompt')]
                          .some(p => /\\[(\\*|\\d+)\\]/.test(p.textContent))""",
                timeout=started_timeout, polling=100)
            return
        except Exception:
            if attempt:
                raise AssertionError("Run All Cells started no cell (twice)") from None


def _run_all_command(page: Any) -> None:
    # Focus the notebook (its margin, not a cell's editor): the command acts on the active one.
    page.locator(".jp-Notebook").first.click(position={"x": 5, "y": 5})
    try:
        page.locator(".lm-MenuBar-item", has_text=re.compile(r"^\s*Run\s*$")).click(timeout=10_000)
        page.locator('.lm-Menu-item[data-command="notebook:run-all-cells"]').click(timeout=10_000)
        return
    except Exception:
        page.keyboard.press("Escape")
    # The command palette (Ctrl+Shift+C), as a keyboard user would.
    page.keyboard.press("Control+Shift+C")
    page.locator(".lm-CommandPalette-input").first.fill("Run All Cells")
    page.locator('.lm-CommandPalette-item[data-command="notebook:run-all-cells"]').first.click()


def wait_all_cells_ran(page: Any, timeout: float = 120_000) -> None:
    """After :func:`run_all_cells`: wait until no cell is queued or running and the kernel is idle.

    Raises AssertionError, with the cell's stderr (its traceback), when a
    cell raised: "Run All" then stops and the cells after it stay unnumbered.
    """
    page.wait_for_function(
        """() => {
            const prompts = [...document.querySelectorAll('.jp-Notebook .jp-CodeCell .jp-InputPrompt')];
            const bar = document.querySelector('#jp-main-statusbar');
            return prompts.length > 0
                && !prompts.some(p => /\\[\\*\\]/.test(p.textContent))
                && bar !== null && /\\|\\s*Idle\\b/.test(bar.innerText);
        }""",
        timeout=timeout, polling=100)
    prompts = page.locator(".jp-Notebook .jp-CodeCell .jp-InputPrompt").all_inner_texts()
    unrun = [i for i, text in enumerate(prompts) if not re.search(r"\[\d+\]", text)]
    if unrun:
        stderr = page.locator('.jp-Notebook [data-mime-type="application/vnd.jupyter.stderr"]')
        text = "\n".join(stderr.all_inner_texts())[-3000:] or "(no stderr output)"
        raise AssertionError(f"Run All stopped: code cells {unrun} (0-based, code cells only) "
                             f"did not run; stderr of the notebook:\n{text}")


def wait_canvas_drawn(page: Any, canvas: Any, timeout: float = 30_000,
                      settle_ms: int = 400) -> str:
    """Wait until ``canvas`` shows a drawn figure that has stopped changing; its data URL.

    ipympl draws in rounds (the kernel asks the page to redraw, the page asks
    the kernel for the image), so "drawn" is: not blank and unchanged for
    ``settle_ms``.
    """
    handle = canvas.element_handle(timeout=timeout)
    page.wait_for_function(
        """([el, settle]) => {
            const w = el.width, h = el.height;
            if (!w || !h) return false;
            const url = el.toDataURL('image/png');
            const now = performance.now();
            if (el.__scaraUrl !== url) { el.__scaraUrl = url; el.__scaraSince = now; return false; }
            if (now - el.__scaraSince < settle) return false;
            // Not blank: some pixel differs from white.
            const ctx = el.getContext('2d');
            const d = ctx.getImageData(0, 0, w, h).data;
            for (let i = 0; i < d.length; i += 4 * 7) {
                if (d[i] < 250 || d[i + 1] < 250 || d[i + 2] < 250) return true;
            }
            return false;
        }""",
        arg=[handle, settle_ms], timeout=timeout, polling=100)
    return canvas.evaluate(CANVAS_DATA_URL)


def wait_canvas_changed(page: Any, canvas: Any, before: str, timeout: float = 30_000) -> str:
    """Wait until ``canvas`` differs from ``before`` and has settled again; its data URL."""
    handle = canvas.element_handle(timeout=timeout)
    page.wait_for_function("([el, before]) => el.toDataURL('image/png') !== before",
                           arg=[handle, before], timeout=timeout, polling=100)
    return wait_canvas_drawn(page, canvas, timeout)


def wait_text_changed(locator: Any, before: str, timeout: float = 30_000) -> str:
    """Wait until the text of ``locator`` is not ``before``; the new text."""
    handle = locator.element_handle(timeout=timeout)
    locator.page.wait_for_function("([el, before]) => el.innerText.trim() !== before",
                                   arg=[handle, before.strip()], timeout=timeout, polling=100)
    return locator.inner_text().strip()


def wait_selector_text_changed(page: Any, selector: str, before: str,
                               timeout: float = 30_000) -> str:
    """Wait until the text of the first element matching ``selector`` is not ``before``.

    By selector, not by element: an HTML readout's cells are new elements
    after each update.
    """
    page.wait_for_function(
        "([sel, before]) => { const el = document.querySelector(sel);"
        " return el !== null && el.innerText.trim() !== before; }",
        arg=[selector, before.strip()], timeout=timeout, polling=100)
    return page.locator(selector).first.inner_text().strip()


def slider_handle_centre(slider: Any) -> tuple[float, float]:
    """Where the handle of an ipywidgets slider is, in page pixels."""
    hb = slider.locator(".noUi-handle").first.bounding_box()
    return hb["x"] + hb["width"] / 2, hb["y"] + hb["height"] / 2


def slider_track(slider: Any) -> dict:
    """The bounding box of a slider's track."""
    return slider.locator(".noUi-target, .slider-container").first.bounding_box()


def drag_slider(page: Any, slider: Any, fraction: float | None = None, pixels: float | None = None,
                steps: int = 5, release: bool = True) -> tuple[float, float]:
    """Drag an ipywidgets slider's handle by ``fraction`` of its track (or by ``pixels``).

    The course's sliders update while dragged (each move may send a
    value).  With ``release=False`` the mouse stays down at the end (the
    caller releases it); returns where the mouse is.
    """
    slider.scroll_into_view_if_needed()
    x0, y0 = slider_handle_centre(slider)
    tb = slider_track(slider)
    dx = pixels if pixels is not None else fraction * tb["width"]
    x1 = x0 + dx
    page.mouse.move(x0, y0)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(x0 + k * (x1 - x0) / steps, y0)
    if release:
        page.mouse.up()
    return x1, y0


def notebook_viewport(page: Any) -> dict:
    """What of the notebook the window shows: the notebook panel's scrolling area (page pixels)."""
    return page.locator(".jp-NotebookPanel-notebook").first.bounding_box()


def outside(box: dict | None, area: dict, tolerance: float = 1.0) -> list[str]:
    """How ``box`` sticks out of ``area`` ("left", "right", "top", "bottom"); [] when inside."""
    if box is None:
        return ["not rendered"]
    out = []
    if box["x"] < area["x"] - tolerance:
        out.append("left")
    if box["x"] + box["width"] > area["x"] + area["width"] + tolerance:
        out.append("right")
    if box["y"] < area["y"] - tolerance:
        out.append("top")
    if box["y"] + box["height"] > area["y"] + area["height"] + tolerance:
        out.append("bottom")
    return out


def assert_inside(page: Any, items: dict[str, Any], area: dict, what: str) -> None:
    """Every locator of ``items`` (name -> locator) lies inside ``area``, or an error naming them."""
    bad = {}
    for name, loc in items.items():
        sides = outside(loc.bounding_box(), area)
        if sides:
            bad[name] = (sides, loc.bounding_box())
    assert not bad, f"outside {what} {area}: {bad}"


def file_browser_open(page: Any) -> bool:
    """True when JupyterLab's left sidebar shows the file browser (as a student has it)."""
    return page.locator(".jp-FileBrowser").first.is_visible()


def save_screenshot(page: Any, name: str, element: Any | None = None) -> Path:
    """A screenshot of the page under ``build/screenshots/<name>.png``.

    With ``element``, the notebook is first scrolled so that the element's
    top is at the top of the notebook panel.
    """
    SCREENSHOTS.mkdir(parents=True, exist_ok=True)
    path = SCREENSHOTS / f"{name}.png"
    if element is not None:
        element.evaluate("el => el.scrollIntoView({block: 'start'})", timeout=5_000)
    page.screenshot(path=str(path), timeout=15_000)
    return path


# ---------------------------------------------------------------------- latency probes
#: JavaScript: record every input event of the page (type, performance.now()), once per page.
INPUT_PROBE = """() => {
    if (window.__scaraInputs) return;
    window.__scaraInputs = [];
    for (const type of ['pointerdown', 'pointermove', 'pointerup', 'keydown', 'contextmenu']) {
        window.addEventListener(type, () => window.__scaraInputs.push([type, performance.now()]),
                                {capture: true, passive: true});
    }
    // A cheap fingerprint of a canvas' pixels (every 5th pixel, position-weighted).
    window.__scaraChecksum = el => {
        const d = el.getContext('2d').getImageData(0, 0, el.width, el.height).data;
        let s = 0;
        for (let i = 0; i < d.length; i += 20) s = (s * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) | 0;
        return s;
    };
}"""

#: JavaScript: from now on, note when ``el`` (a canvas) is drawn on and its fingerprint after it.
DRAW_PROBE = """el => {
    if (el.__scaraFrames) return;
    const ctx = el.getContext('2d');
    const draw = ctx.drawImage;
    el.__scaraFrames = [];
    ctx.drawImage = function (...args) {
        const out = draw.apply(this, args);
        el.__scaraFrames.push([performance.now(), window.__scaraChecksum(el)]);
        return out;
    };
}"""


def install_probes(page: Any, *canvases: Any) -> None:
    """Record the page's input events and every draw on ``canvases`` (for :func:`input_to_pixels`)."""
    page.evaluate(INPUT_PROBE)
    for canvas in canvases:
        canvas.evaluate(DRAW_PROBE)


def input_to_pixels(page: Any, canvas: Any, act: Any, since: str = "pointerdown",
                    timeout: float = 15_000) -> float:
    """Milliseconds from an input event to the first draw that changes ``canvas``' pixels.

    ``act()`` performs the input (Playwright mouse or keyboard calls); the
    clock starts at the first event of type ``since`` it produces
    (``"pointerdown"``, ``"pointermove"``, ``"pointerup"``, ``"keydown"``)
    and stops at the first drawing on the canvas, after that event, whose
    pixels differ from those before ``act()``.  Both times are the page's
    ``performance.now()``, taken in the page itself: the test process'
    polling does not enter the figure.  Needs :func:`install_probes` first.
    """
    handle = canvas.element_handle(timeout=timeout)
    n_frames, checksum, n_inputs = handle.evaluate(
        "el => [el.__scaraFrames.length, window.__scaraChecksum(el), window.__scaraInputs.length]")
    act()
    found = page.wait_for_function(
        """([el, n, sum, k, since]) => {
            const start = window.__scaraInputs.slice(k).find(e => e[0] === since);
            if (!start) return false;
            const frame = el.__scaraFrames.slice(n).find(f => f[0] >= start[1] && f[1] !== sum);
            return frame ? frame[0] - start[1] : false;
        }""",
        arg=[handle, n_frames, checksum, n_inputs, since], timeout=timeout, polling="raf")
    return float(found.json_value())


# ---------------------------------------------------------------------- the notebook's kernel
def kernel_execute(server: LabServer, code: str, timeout: float = 60.0) -> str:
    """Run ``code`` in the kernel the server started last (the open notebook's); its stdout.

    For benchmarks that switch an app's mode between measurements; the
    kernel's connection file is in the server's own runtime folder.
    Raises RuntimeError with the traceback when the code raises.
    """
    from jupyter_client import BlockingKernelClient

    files = sorted((server.workdir / "runtime").glob("kernel-*.json"),
                   key=lambda p: p.stat().st_mtime)
    if not files:
        raise RuntimeError("no kernel is running on the server")
    client = BlockingKernelClient(connection_file=str(files[-1]))
    client.load_connection_file()
    client.start_channels()
    try:
        msg_id = client.execute(code, store_history=False)
        out, error = [], None
        deadline = time.monotonic() + timeout
        while True:
            msg = client.get_iopub_msg(timeout=max(deadline - time.monotonic(), 0.1))
            if msg["parent_header"].get("msg_id") != msg_id:
                continue
            kind = msg["msg_type"]
            if kind == "stream":
                out.append(msg["content"]["text"])
            elif kind == "error":
                error = "\n".join(msg["content"]["traceback"])
            elif kind == "status" and msg["content"]["execution_state"] == "idle":
                break
        if error is not None:
            raise RuntimeError(f"the kernel refused {code!r}:\n{error}")
        return "".join(out)
    finally:
        client.stop_channels()
