"""The website's and the slides' tools: ``book/build_book.py`` and ``book/figures.py``.

* MathJax is taken from an npm tarball only when its SHA-512 is the pinned
  one, only the parts the site needs are extracted, and a tarball with an
  unsafe path is refused before anything is written;
* staging copies exactly the site's sources (the numbered notebooks, the
  released sheets, the Markdown of ``docs/``; never ``instructor/``), keeps
  their paths, and removes what is no longer a source;
* the build refuses a ``python3`` kernel of another Python;
* ``make figures`` writes every figure as a PNG of the size asked for and an
  SVG, atomically, and the errata figure holds exactly the entries the paper
  prints wrongly (stated here by hand, as in notebook 04).
"""

from __future__ import annotations

import base64
import hashlib
import importlib.util
import io
import sys
import tarfile
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(f"_book_{name}", ROOT / "book" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def bb(tmp_path, monkeypatch):
    """book/build_book.py with its build folders moved into a temporary folder."""
    module = _load("build_book")
    monkeypatch.setattr(module, "BUILD", tmp_path / "build")
    monkeypatch.setattr(module, "STAGE", tmp_path / "build" / "book-src")
    monkeypatch.setattr(module, "VENDOR", tmp_path / "build" / "vendor" / "mathjax-test")
    monkeypatch.setattr(module, "VENDOR_STATIC", tmp_path / "build" / "vendor" / "mathjax-test" / "static")
    return module


def _tarball(path: Path, members: dict[str, bytes]) -> tuple[Path, str]:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:
        for name, data in members.items():
            info = tarfile.TarInfo(name)
            info.size = len(data)
            tar.addfile(info, io.BytesIO(data))
    path.write_bytes(buf.getvalue())
    digest = "sha512-" + base64.b64encode(hashlib.sha512(buf.getvalue()).digest()).decode()
    return path, digest


PACKAGE = {
    "package/LICENSE": b"Apache-2.0",
    "package/package.json": b"{}",
    "package/es5/tex-svg.js": b"/* MathJax */",
    "package/es5/tex-chtml.js": b"/* not needed */",
    "package/es5/input/tex/extensions/ams.js": b"/* ams */",
    "package/es5/sre/mathmaps/en.json": b"{}",
    "package/es5/output/chtml/fonts/woff-v2/MathJax_Main-Regular.woff": b"font",
}


def test_mathjax_is_checked_then_only_what_the_site_needs_is_extracted(bb, tmp_path, monkeypatch):
    tgz, digest = _tarball(tmp_path / "mathjax.tgz", PACKAGE)
    monkeypatch.setattr(bb, "MATHJAX", ("mathjax", "0.0.0", digest))
    target = bb.vendor_mathjax(tgz)
    got = sorted(p.relative_to(target).as_posix() for p in target.rglob("*") if p.is_file())
    assert got == ["LICENSE", "input/tex/extensions/ams.js", "sre/mathmaps/en.json", "tex-svg.js"]
    assert (bb.VENDOR / "integrity").read_text().strip() == digest
    # Once there it is reused: a second call asks for nothing (no tarball, no npm).
    monkeypatch.setattr(bb.shutil, "which", lambda name: pytest.fail("npm was asked again"))
    assert bb.vendor_mathjax() == target


def test_mathjax_with_another_hash_is_refused_and_nothing_written(bb, tmp_path, monkeypatch):
    tgz, digest = _tarball(tmp_path / "mathjax.tgz", PACKAGE)
    monkeypatch.setattr(bb, "MATHJAX", ("mathjax", "0.0.0", "sha512-" + "A" * 86 + "=="))
    with pytest.raises(SystemExit, match=r"is not mathjax@0\.0\.0: its SHA-512 is sha512-"):
        bb.vendor_mathjax(tgz)
    assert not bb.VENDOR.exists()


def test_mathjax_tarball_with_an_unsafe_path_is_refused(bb, tmp_path, monkeypatch):
    tgz, digest = _tarball(tmp_path / "evil.tgz", {**PACKAGE, "package/../../escape.js": b"x"})
    monkeypatch.setattr(bb, "MATHJAX", ("mathjax", "0.0.0", digest))
    with pytest.raises(RuntimeError, match="unsafe path"):
        bb.vendor_mathjax(tgz)
    assert not bb.VENDOR.exists() and not (tmp_path / "escape.js").exists()


def test_the_pinned_mathjax_is_a_real_integrity():
    module = _load("build_book")
    name, version, integrity = module.MATHJAX
    assert name == "mathjax" and version.count(".") == 2
    assert integrity.startswith("sha512-") and len(base64.b64decode(integrity[7:])) == 64
    assert module.MATHJAX_SCRIPT == "mathjax/tex-svg.js" and "tex-svg.js" in module.MATHJAX_PARTS


def test_staging_copies_the_sites_sources_and_nothing_else(bb):
    stage = bb.stage()
    files = {p.relative_to(stage).as_posix() for p in stage.rglob("*") if p.is_file()}
    assert "index.md" in files
    lessons = {f"notebooks/{p.name}" for p in (ROOT / "notebooks").glob("[0-9]*.ipynb")}
    sheets = {f"notebooks/exercises/{p.name}" for p in (ROOT / "notebooks/exercises").glob("*.ipynb")}
    assert lessons | sheets <= files
    assert "docs/teaching/syllabus.md" in files and "docs/controller-files.md" in files
    assert not any(f.startswith("instructor") or ".ipynb_checkpoints" in f for f in files)
    assert (stage / "index.md").read_bytes() == (ROOT / "book" / "index.md").read_bytes()
    # Unchanged files keep their copy (and time); a file that is no longer a source goes.
    index = stage / "index.md"
    before = index.stat().st_mtime_ns
    stray = stage / "notebooks" / "99_gone.ipynb"
    stray.write_text("{}")
    bb.stage()
    assert index.stat().st_mtime_ns == before and not stray.exists()


def test_the_build_refuses_a_kernel_of_another_python(bb, monkeypatch):
    from jupyter_client import kernelspec

    class Spec:
        argv = ["/somewhere/else/bin/python", "-m", "ipykernel_launcher", "-f", "{connection_file}"]

    monkeypatch.setattr(kernelspec.KernelSpecManager, "get_kernel_spec", lambda self, name: Spec())
    with pytest.raises(SystemExit, match="the python3 kernel runs /somewhere/else/bin/python"):
        bb.check_kernel()
    Spec.argv = [sys.executable, "-m", "ipykernel_launcher"]
    bb.check_kernel()


# ---------------------------------------------------------------------- figures
@pytest.fixture(scope="module")
def figures():
    return _load("figures")


def test_figures_are_written_as_png_and_svg(figures, tmp_path):
    from PIL import Image

    written = figures.write_figures(tmp_path, ["natural_vs_virtual", "errata_table"], dpi=40)
    assert sorted(p.name for p in written) == ["errata_table.png", "errata_table.svg",
                                               "natural_vs_virtual.png", "natural_vs_virtual.svg"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in written)
    with Image.open(tmp_path / "natural_vs_virtual.png") as im:
        assert im.size == (9 * 40, 6 * 40)
    root = ET.parse(tmp_path / "errata_table.svg").getroot()
    assert root.tag.endswith("svg") and len(list(root.iter())) > 100
    with pytest.raises(ValueError, match="unknown figure"):
        figures.write_figures(tmp_path, ["figure9"])


def test_every_figure_draws(figures):
    for name, draw in figures.FIGURES.items():
        fig = draw()
        assert fig.axes, name


def test_errata_figure_holds_exactly_the_errata(figures):
    fig = figures.errata_table(5)
    shown = {t.get_text() for t in fig.axes[0].texts}
    errata = {"A[1,2]", "A[2,3]", "A[3,4]",      # the super-diagonal's indices
              "b[1]", "b[4]", "b[5]",            # q_1 for q̇_1; a sign; q_{n+2} for q̇_{n+2}
              "q[2]", "q[6]",                    # virtual positions for rest-to-rest only
              "eq(2)"}                           # (t - t_{k+1}) for (t - t_k)
    correct = {"A[1,1]", "A[2,2]", "A[2,1]", "A[4,5]", "b[2]", "b[3]"}
    assert errata <= shown and not correct & shown


def test_the_figures_command_line(tmp_path):
    import subprocess

    done = subprocess.run([sys.executable, str(ROOT / "book" / "figures.py"), "tracking",
                           "--out", str(tmp_path), "--dpi", "30"], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    assert {p.name for p in tmp_path.iterdir()} == {"tracking.png", "tracking.svg"}
    bad = subprocess.run([sys.executable, str(ROOT / "book" / "figures.py"), "nonsense",
                          "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "unknown figure(s) nonsense: valid figure2_workspace" in bad.stderr


# ---------------------------------------------------------------------- the build's execution
def _tiny_book(folder: Path, source: str, tags: list[str]) -> Path:
    import nbformat

    (folder / "notebooks").mkdir(parents=True)
    (folder / "index.md").write_text("# A tiny book\n\n```{toctree}\n:glob:\n\nnotebooks/[0-9]*\n```\n")
    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_markdown_cell("# 00 · A lesson"),
                nbformat.v4.new_code_cell(source, metadata={"tags": tags} if tags else {})]
    nbformat.write(nb, folder / "notebooks" / "00_lesson.ipynb")
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("tags, fails", [([], True), (["raises-exception"], False)],
                         ids=["a cell that raises", "tagged raises-exception"])
def test_a_cell_that_raises_fails_the_build(tmp_path, tags, fails):
    """With the book's own configuration, a notebook cell that raises stops the build."""
    import subprocess

    src = _tiny_book(tmp_path / "src", "1 / 0", tags)
    done = subprocess.run([sys.executable, "-m", "sphinx", "-b", "html", "-q", "-c",
                           str(ROOT / "book"), "-d", str(tmp_path / "doctrees"), str(src),
                           str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    if fails:
        out = done.stdout + done.stderr
        assert done.returncode != 0, out
        assert "ZeroDivisionError" in out and "a cell raised while the book was built" in out, out[-3000:]
        assert "report this error" not in out               # a message, not Sphinx's crash report
        assert "00_lesson.ipynb" in out
    else:
        assert done.returncode == 0, done.stderr[-2000:]
        page = (tmp_path / "out" / "notebooks" / "00_lesson.html").read_text(encoding="utf-8")
        assert "ZeroDivisionError" in page          # the error is shown, as in JupyterLab
