"""The course's website (``make book``) in a real browser: every page, offline.

``build/book/`` is served by a plain web server on 127.0.0.1 and every page of
it is opened in headless Chromium (Debian's, driven by Playwright exactly as
``tests/test_browser.py`` does).  Every request the pages make is routed
through the test: one to any host but 127.0.0.1 is refused and fails the
test, so the site is shown to need nothing from the internet (no CDN, no web
font, no analytics).  For every page:

* it loads (HTTP 200) with no console error, no uncaught exception and no
  failed request (status >= 400 or a network failure);
* its math is typeset by the vendored MathJax (one ``mjx-container`` per
  formula, no TeX error) and no raw ``$$``, ``\\(``, ``\\[`` or ``$\\cmd…$``
  is left in its text;
* every image has loaded (``naturalWidth > 0``);
* every link inside the site resolves to a file of the site, and its
  ``#anchor`` to an element of that page.

Besides: the pages the course must have are there (every numbered notebook,
every released sheet, the instructor's kit) and the sheets with solutions are
not; the search page finds "virtual" in the lessons; the apps of notebooks 05
and 06 are static figures with a line on how to run them live; a page opened
from the folder itself (``file://``) typesets its math too; no file of the
site names a script, style or font on another host.  Screenshots of the
landing page and of lessons go to ``build/screenshots/book-*.png``.

Without a built book these tests skip and say how to build it (``make
book``); under ``CI=true`` they fail instead, as the browser tests do when
Chromium is missing.
"""

from __future__ import annotations

import functools
import http.server
import os
import re
import threading
import urllib.parse
from pathlib import Path
from typing import Iterator

import pytest

import browser_support as bs

pytestmark = [pytest.mark.browser, pytest.mark.book, pytest.mark.timeout(600)]

ROOT = bs.ROOT
SITE = ROOT / "build" / "book"
#: Every HTML page of the site (none when the book is not built).
PAGES = sorted(p.relative_to(SITE).as_posix() for p in SITE.rglob("*.html")
               if not p.relative_to(SITE).parts[0].startswith("_")) if SITE.is_dir() else []
#: The sources whose pages must exist, found as the book's table of contents finds them.
LESSONS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9]*.ipynb"))
SHEETS = sorted(p.stem for p in (ROOT / "notebooks" / "exercises").glob("*.ipynb"))
KIT = sorted(p.relative_to(ROOT).with_suffix("").as_posix()
             for p in (ROOT / "docs" / "teaching").rglob("*.md"))
SOURCES = [*ROOT.glob("notebooks/**/*.ipynb"), *ROOT.glob("docs/**/*.md"), ROOT / "book/index.md"]


def _missing_reason() -> str | None:
    if not (SITE / "index.html").is_file():
        return f"the book is not built ({SITE.relative_to(ROOT)}/index.html is missing): run `make book`"
    if not bs.running_in_ci():
        built = (SITE / "index.html").stat().st_mtime
        newer = [p for p in SOURCES if ".ipynb_checkpoints" not in p.parts
                 and p.stat().st_mtime > built]
        if newer:
            return (f"the book is older than {len(newer)} of its sources (e.g. "
                    f"{newer[0].relative_to(ROOT)}): run `make book` again")
    return None


# ---------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def site() -> Path:
    """The built site, or a skip (a failure under CI=true) that says how to build it."""
    reason = _missing_reason()
    if reason is not None:
        if bs.running_in_ci():
            pytest.fail(f"the book test cannot run under CI=true: {reason}", pytrace=False)
        pytest.skip(reason)
    return SITE


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    """A plain static file server (what a class would put the folder on), without the log."""

    def log_message(self, format: str, *args: object) -> None:  # noqa: A002
        pass


@pytest.fixture(scope="module")
def server(site: Path) -> Iterator[str]:
    """``build/book/`` served on 127.0.0.1 (a free port); its base URL."""
    handler = functools.partial(_QuietHandler, directory=str(site))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()
        thread.join(10)


@pytest.fixture(scope="module")
def browser(site: Path) -> Iterator[object]:
    """Headless Debian Chromium, launched as tests/test_browser.py launches it."""
    reason = bs.browser_unavailable_reason()
    if reason is not None:
        if bs.running_in_ci():
            pytest.fail(f"browser tests cannot run under CI=true: {reason}", pytrace=False)
        pytest.skip(f"browser tests skipped: {reason}")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(bs.chromium_path()), args=bs.CHROMIUM_ARGS,
                              headless=True)
        try:
            yield b
        finally:
            b.close()


class PageLog:
    """What a page did: console errors, uncaught errors, failed and refused requests."""

    def __init__(self) -> None:
        self.console_errors: list[str] = []
        self.page_errors: list[str] = []
        self.failed: list[str] = []
        self.refused: list[str] = []
        self.requests: list[str] = []

    def problems(self) -> list[str]:
        return ([f"console error: {m}" for m in self.console_errors]
                + [f"uncaught error: {m}" for m in self.page_errors]
                + [f"failed request: {m}" for m in self.failed]
                + [f"request to another host (refused): {m}" for m in self.refused])


def _local(url: str) -> bool:
    parsed = urllib.parse.urlsplit(url)
    if parsed.scheme in ("data", "blob", "about"):
        return True
    if parsed.scheme == "file":
        return True
    return parsed.scheme in ("http", "https") and parsed.hostname == "127.0.0.1"


@pytest.fixture
def page(browser) -> Iterator[tuple[object, PageLog]]:
    """A page in its own context (fresh storage) at a laptop's size, and its log."""
    context = browser.new_context(viewport={"width": 1366, "height": 768}, device_scale_factor=1)
    context.set_default_timeout(30_000)
    log = PageLog()

    def route(r) -> None:
        url = r.request.url
        log.requests.append(url)
        if _local(url):
            r.continue_()
        else:
            log.refused.append(url)
            r.abort("blockedbyclient")

    context.route("**/*", route)
    pg = context.new_page()
    pg.on("console", lambda m: log.console_errors.append(f"{m.text} ({m.location.get('url', '')})")
          if m.type == "error" else None)
    pg.on("pageerror", lambda e: log.page_errors.append(str(e)))
    pg.on("requestfailed", lambda r: log.failed.append(f"{r.url}: {r.failure}")
          if _local(r.url) else None)
    pg.on("response", lambda r: log.failed.append(f"{r.url}: HTTP {r.status}")
          if r.status >= 400 else None)
    try:
        yield pg, log
    finally:
        context.close()


def _wait_typeset(pg) -> None:
    """Wait until MathJax has typeset the page (pages without math do not load it)."""
    if not pg.evaluate("() => document.querySelector('.math') !== null"):
        return
    pg.wait_for_function("() => window.MathJax && window.MathJax.startup && "
                         "window.MathJax.startup.promise", timeout=60_000, polling=100)
    pg.evaluate("() => window.MathJax.startup.promise.then(() => true)")


def _open(pg, url: str) -> None:
    response = pg.goto(url, wait_until="load")
    assert response is not None and response.status == 200, f"{url}: HTTP {response and response.status}"
    _wait_typeset(pg)


# ---------------------------------------------------------------------- what the site holds
def test_site_is_built(site: Path):
    """The pages the course needs exist; the sheets with solutions and their folder do not."""
    pages = set(PAGES)
    assert "index.html" in pages and "search.html" in pages
    missing = [f"notebooks/{stem}.html" for stem in LESSONS if f"notebooks/{stem}.html" not in pages]
    missing += [f"notebooks/exercises/{stem}.html" for stem in SHEETS
                if f"notebooks/exercises/{stem}.html" not in pages]
    missing += [f"{doc}.html" for doc in KIT if f"{doc}.html" not in pages]
    assert not missing, f"pages missing from the book: {missing}"
    assert len(LESSONS) >= 9 and len(SHEETS) >= 4 and len(KIT) >= 5
    assert {"05_natural_vs_virtual", "06_teach_in"} <= set(APP_LESSONS)
    assert not any(p.startswith("instructor/") for p in pages), "the solutions are on the site"
    text = "".join(p.read_text(encoding="utf-8") for p in site.rglob("*.html"))
    assert "### BEGIN SOLUTION" not in text
    # No widget manager nor widget state: the apps are static pictures here.
    assert "widget-state+json" not in text and "embed-amd" not in text
    # The lessons were executed: notebook 00 prints its comparison, 03 shows its figures.
    lesson = (site / "notebooks" / "00_introduction.html").read_text(encoding="utf-8")
    assert "point-to-point:" in lesson and "stops at points" in lesson
    assert (site / "notebooks" / "03_cubic_splines.html").read_text(encoding="utf-8").count("<img") >= 3


def test_no_file_names_another_host(site: Path):
    """No page, style or script of the site loads anything from another host."""
    loads = re.compile(r"""<(?:script|link|img|iframe|source|audio|video)\b[^>]*\b(?:src|href)\s*=\s*["']"""
                       r"""((?:https?:)?//[^"']+)""", re.I)
    css_urls = re.compile(r"""(?:url\(\s*["']?|@import\s+["'])((?:https?:)?//[^"')]+)""", re.I)
    found = []
    for path in site.rglob("*"):
        if path.suffix == ".html":
            found += [(path, u) for u in loads.findall(path.read_text(encoding="utf-8"))]
        elif path.suffix == ".css":
            found += [(path, u) for u in css_urls.findall(path.read_text(encoding="utf-8",
                                                                         errors="replace"))]
    # <link rel="..."> that only names a place (canonical) would not load; none is expected anyway.
    assert not found, "external resources: " + ", ".join(f"{p.relative_to(site)}: {u}"
                                                         for p, u in found[:10])


# ---------------------------------------------------------------------- every page
_RAW_MATH = re.compile(r"\$\$|\\\(|\\\)|\\\[|\\\]|\\begin\{|\$[^$\n]{0,80}\\[A-Za-z]+[^$\n]{0,80}\$")

_PAGE_FACTS = """() => {
    const main = document.querySelector('main') || document.body;
    const copy = main.cloneNode(true);
    copy.querySelectorAll('pre, code, script, style, mjx-container, .highlight, textarea')
        .forEach(e => e.remove());
    const math = [...document.querySelectorAll('.math')];
    const typeset = math.filter(e => e.querySelector('mjx-container') ||
                                     (e.tagName.toLowerCase() === 'mjx-container'));
    return {
        text: copy.innerText,
        math: math.length,
        typeset: typeset.length,
        containers: document.querySelectorAll('mjx-container').length,
        errors: document.querySelectorAll('mjx-merror, [data-mjx-error]').length,
        // Display formulas wider than their column must scroll, not be cut off.
        clipped: [...document.querySelectorAll('mjx-container[display="true"]')].filter(e =>
            e.scrollWidth > e.clientWidth + 1 &&
            !['auto', 'scroll'].includes(getComputedStyle(e).overflowX)).length,
        // Wide tables, images and code must scroll inside the text column, not run off it.
        overflowing: (() => {
            const article = document.querySelector('article') || main;
            const right = article.getBoundingClientRect().right;
            const scrolls = el => { for (let e = el.parentElement; e && e !== article.parentElement;
                                         e = e.parentElement) {
                                        if (['auto', 'scroll'].includes(getComputedStyle(e).overflowX)
                                            && e.scrollWidth > e.clientWidth) return true; }
                                    return false; };
            return [...article.querySelectorAll('table, img, pre, mjx-container')]
                .filter(e => e.getBoundingClientRect().right > right + 1 && !scrolls(e))
                .map(e => e.tagName.toLowerCase() + ' ' + (e.innerText || e.getAttribute('src') || '')
                          .slice(0, 60));
        })(),
        images: [...document.querySelectorAll('img')].map(i => ({
            src: i.getAttribute('src'), complete: i.complete, width: i.naturalWidth})),
        links: [...document.querySelectorAll('a[href]')].map(a => a.href),
    };
}"""


def _anchor_ids(path: Path) -> set[str]:
    return set(re.findall(r"""\bid\s*=\s*["']([^"']+)["']""", path.read_text(encoding="utf-8")))


@pytest.mark.parametrize("name", PAGES)
def test_page(page, server: str, site: Path, name: str):
    pg, log = page
    url = f"{server}/{name}"
    _open(pg, url)
    # Images load when in view (the theme may lazy-load): bring each into view once.
    pg.evaluate("""async () => {
        for (const img of document.querySelectorAll('img')) {
            img.loading = 'eager';
            img.scrollIntoView();
            if (!img.complete) await new Promise(ok => { img.onload = img.onerror = ok; });
        }
        window.scrollTo(0, 0);
    }""")
    facts = pg.evaluate(_PAGE_FACTS)
    problems = log.problems()

    # Math: every formula typeset, none left raw, no TeX error.
    if facts["math"]:
        if facts["typeset"] < facts["math"]:
            problems.append(f"{facts['math'] - facts['typeset']} of {facts['math']} formulas "
                            f"not typeset")
    if facts["errors"]:
        problems.append(f"{facts['errors']} TeX errors in the typeset math")
    for what in facts["overflowing"]:
        problems.append(f"runs off the text column at 1366 px: {what!r}")
    if facts["clipped"]:
        problems.append(f"{facts['clipped']} display formulas cut off at the column's edge")
    raw = _RAW_MATH.search(facts["text"])
    if raw:
        start = max(raw.start() - 60, 0)
        problems.append(f"raw TeX in the text: …{facts['text'][start:raw.end() + 60]!r}…")

    # Images.
    for img in facts["images"]:
        if not img["complete"] or img["width"] == 0:
            problems.append(f"image not loaded: {img['src']}")

    # Internal links: a file of the site, and the anchor on its page.
    for href in facts["links"]:
        parsed = urllib.parse.urlsplit(href)
        if parsed.scheme not in ("http", "https") or parsed.netloc != urllib.parse.urlsplit(server).netloc:
            continue
        path = urllib.parse.unquote(parsed.path).lstrip("/")
        target = site / path
        if target.is_dir():
            target = target / "index.html"
        if not target.is_file():
            problems.append(f"broken link: {href}")
        elif parsed.fragment and target.suffix == ".html" and \
                urllib.parse.unquote(parsed.fragment) not in _anchor_ids(target):
            problems.append(f"broken anchor: {href}")

    assert not problems, f"{name}:\n  " + "\n  ".join(problems[:25])
    assert not log.refused and all(_local(u) for u in log.requests)


# ---------------------------------------------------------------------- search, apps, screenshots
def test_search_finds_virtual(page, server: str):
    pg, log = page
    _open(pg, f"{server}/search.html?q=virtual")
    results = pg.locator("#search-results ul.search li")
    results.first.wait_for(timeout=60_000)
    pg.wait_for_function("""() => { const p = document.querySelector('#search-results p');
                                    return p && /found|match/i.test(p.innerText); }""",
                         timeout=60_000)
    hrefs = results.locator("a").evaluate_all("els => els.map(a => a.getAttribute('href'))")
    assert len(hrefs) >= 5, hrefs
    for lesson in ("04_virtual_points", "05_natural_vs_virtual"):
        assert any(lesson in h for h in hrefs), f"search for 'virtual' misses {lesson}: {hrefs}"
    assert not log.problems(), log.problems()
    bs.save_screenshot(pg, "book-search")


#: The lessons that display an app (notebooks 05, 06, 09, ...): found in their sources.
APP_LESSONS = sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9]*.ipynb")
                     if re.search(r"\b(ComparisonApp|TeachInApp)\(", p.read_text(encoding="utf-8")))


@pytest.mark.parametrize("lesson", APP_LESSONS)
def test_apps_are_static_figures(page, server: str, lesson: str):
    """The apps appear as figures from their models, with the line on running them live."""
    pg, log = page
    _open(pg, f"{server}/notebooks/{lesson}.html")
    note = pg.locator(".scara-static-app")
    assert note.count() >= 1, f"{lesson}: no static picture of its app"
    for k in range(note.count()):
        assert "make lab" in note.nth(k).inner_text() and "JupyterLab" in note.nth(k).inner_text()
        # The figures follow the note in the same cell's output, and have loaded.
        cell = note.nth(k).locator("xpath=ancestor::div[contains(@class, 'cell_output')]")
        widths = cell.locator("img").evaluate_all("els => els.map(i => i.naturalWidth)")
        assert widths and min(widths) > 400, widths
    assert pg.locator(".scara-static-summary").count() == note.count()
    assert not log.problems(), log.problems()
    note.first.scroll_into_view_if_needed()
    bs.save_screenshot(pg, f"book-{lesson}", element=note.first)


def test_screenshots_of_the_landing_page_and_a_lesson(page, server: str):
    pg, log = page
    _open(pg, f"{server}/index.html")
    assert pg.locator("h1").first.inner_text().strip()
    syllabus = pg.locator("table").first
    assert syllabus.count() == 1, "the landing page has no syllabus table"
    assert "00 Introduction" in syllabus.inner_text() and "capstone" in syllabus.inner_text()
    bs.save_screenshot(pg, "book-index")
    bs.save_screenshot(pg, "book-index-syllabus", element=pg.locator("#syllabus"))
    _open(pg, f"{server}/notebooks/03_cubic_splines.html")
    bs.save_screenshot(pg, "book-03_cubic_splines")
    formula = pg.locator("div.math mjx-container").first
    formula.scroll_into_view_if_needed()
    bs.save_screenshot(pg, "book-03_cubic_splines-math", element=pg.locator("div.math").first)
    assert not log.problems(), log.problems()
    for name in ("book-index", "book-03_cubic_splines"):
        assert (bs.SCREENSHOTS / f"{name}.png").stat().st_size > 10_000


def test_works_from_the_folder(page, site: Path):
    """Opened as files (no server at all): math, figures and search work, with no error."""
    pg, log = page
    _open(pg, (site / "notebooks" / "04_virtual_points.html").as_uri())
    facts = pg.evaluate(_PAGE_FACTS)
    assert facts["math"] > 50 and facts["typeset"] == facts["math"], facts["math"]
    _open(pg, (site / "notebooks" / "05_natural_vs_virtual.html").as_uri())
    facts = pg.evaluate(_PAGE_FACTS)
    assert all(i["width"] > 0 for i in facts["images"]) and facts["images"]
    _open(pg, (site / "search.html").as_uri() + "?q=virtual")
    results = pg.locator("#search-results ul.search li")
    results.first.wait_for(timeout=60_000)
    pg.wait_for_function("""() => { const p = document.querySelector('#search-results p');
                                    return p && /found|match/i.test(p.innerText); }""",
                         timeout=60_000)
    assert results.count() >= 5
    assert not log.problems(), log.problems()
