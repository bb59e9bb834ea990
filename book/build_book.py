"""Build the course's website into ``build/book/`` (``make book``).

1. **MathJax**, the one piece the Python packages do not ship, comes from the
   npm package ``mathjax`` at the version pinned in :data:`MATHJAX` (``npm
   pack``, the tarball checked against the pinned SHA-512 before anything is
   extracted), into ``build/vendor/``.  Done once; later builds reuse it.
2. **Staging**: ``build/book-src/`` gets copies of ``book/index.md`` (as
   ``index.md``), the numbered notebooks and the released sheets of
   ``notebooks/``, and the Markdown of ``docs/``, so that pages keep their
   repository paths (see ``book/conf.py``).
3. **Sphinx** (MyST-NB, sphinx-book-theme) executes every notebook and writes
   the HTML.  Warnings are errors (a broken link or reference fails the
   build), and so is a notebook cell that raises.

Run it with the course's Python (``.venv/bin/python book/build_book.py``): its
kernel runs the notebooks.  ``--jobs N`` reads (and executes) N documents in
parallel; the default is the number of cores.
"""

from __future__ import annotations

import argparse
import io
import base64
import hashlib
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path, PurePosixPath

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"
BUILD = ROOT / "build"
STAGE = BUILD / "book-src"
OUT = BUILD / "book"
DOCTREES = BUILD / "book-doctrees"

#: The environment variable the build sets for its kernels (read by scara_lab.course.widgets).
BOOK_ENV = "SCARA_LAB_BOOK"

#: npm package, version and the SHA-512 of its tarball (npm's "integrity").
MATHJAX = ("mathjax", "3.2.2",
           "sha512-Bt+SSVU8eBG27zChVewOicYs7Xsdt40qm4+UpHyX7k0/O9NliPc+x77k1/FEsPsjKPZGJvtRZM1vO+geW0OhGw==")
#: Where the package is kept: ``static/mathjax/`` (served as ``_static/mathjax/``) and ``integrity``.
VENDOR = BUILD / "vendor" / f"{MATHJAX[0]}-{MATHJAX[1]}"
#: The folder ``book/conf.py`` adds to ``html_static_path``.
VENDOR_STATIC = VENDOR / "static"
#: The script the pages load, relative to ``_static``: TeX input, SVG output (no web fonts).
MATHJAX_SCRIPT = "mathjax/tex-svg.js"
#: What of the package's ``es5/`` the site needs: the combined component, the TeX
#: extensions it may autoload, and the menu's accessibility parts (loaded on demand).
MATHJAX_PARTS = ("tex-svg.js", "input/tex/extensions/", "a11y/", "ui/", "sre/")

#: What is staged: (folder in the repository, glob patterns); the staged copy keeps the paths.
STAGED = (("book", ("index.md",)),
          ("notebooks", ("[0-9]*.ipynb", "exercises/*.ipynb")),
          ("docs", ("*.md", "teaching/**/*.md", "teaching/*.csv", "teaching/*.yaml")))


# ---------------------------------------------------------------------- MathJax
def _integrity(data: bytes) -> str:
    return "sha512-" + base64.b64encode(hashlib.sha512(data).digest()).decode("ascii")


def _mathjax_members(archive: tarfile.TarFile) -> list[tuple[tarfile.TarInfo, PurePosixPath]]:
    """The tarball's files that the site needs, with their path under ``mathjax/``."""
    chosen = []
    for member in archive.getmembers():
        path = PurePosixPath(member.name)
        if path.is_absolute() or ".." in path.parts:
            raise RuntimeError(f"unsafe path in the MathJax package: {member.name!r}")
        if not member.isfile():
            continue
        if path.parts[:2] == ("package", "es5"):
            rel = PurePosixPath(*path.parts[2:])
            if any(str(rel) == p or (p.endswith("/") and str(rel).startswith(p))
                   for p in MATHJAX_PARTS):
                chosen.append((member, rel))
        elif path.parts[:1] == ("package",) and path.name == "LICENSE":
            chosen.append((member, PurePosixPath("LICENSE")))
    return chosen


def vendor_mathjax(tarball: Path | None = None) -> Path:
    """``build/vendor/mathjax-<version>/static/mathjax``, fetched with ``npm pack`` unless already there.

    ``tarball`` (or the environment variable ``SCARA_LAB_MATHJAX_TGZ``): use
    this copy of the package instead of asking npm; it must match the pinned
    SHA-512 all the same.
    """
    name, version, integrity = MATHJAX
    target = VENDOR_STATIC / "mathjax"
    if (target / "tex-svg.js").is_file() and (VENDOR / "integrity").is_file() and \
            (VENDOR / "integrity").read_text().strip() == integrity:
        return target
    tarball = tarball or (Path(os.environ["SCARA_LAB_MATHJAX_TGZ"])
                          if os.environ.get("SCARA_LAB_MATHJAX_TGZ") else None)
    VENDOR.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=VENDOR.parent, prefix=".mathjax-") as tmp:
        tmp = Path(tmp)
        if tarball is None:
            npm = shutil.which("npm")
            if npm is None:
                raise SystemExit(f"book: npm is needed once, to fetch MathJax (the npm package "
                                 f"{name}@{version}); install Node.js and npm (Debian: "
                                 f"apt-get install npm), or give the package's tarball in "
                                 f"SCARA_LAB_MATHJAX_TGZ")
            print(f"book: fetching {name}@{version} with npm pack", flush=True)
            done = subprocess.run([npm, "pack", f"{name}@{version}", "--ignore-scripts",
                                   "--pack-destination", str(tmp), "--silent"],
                                  capture_output=True, text=True, timeout=300)
            packed = sorted(tmp.glob("*.tgz"))
            if done.returncode != 0 or len(packed) != 1:
                raise SystemExit(f"book: `npm pack {name}@{version}` failed "
                                 f"(exit status {done.returncode}): {done.stderr.strip()[-500:]}")
            tarball = packed[0]
        data = Path(tarball).read_bytes()
        got = _integrity(data)
        if got != integrity:
            raise SystemExit(f"book: {tarball} is not {name}@{version}: its SHA-512 is {got}, "
                             f"the pinned one {integrity}")
        staging = tmp / "out"
        with tarfile.open(fileobj=io.BytesIO(data), mode="r:gz") as archive:
            members = _mathjax_members(archive)
            if not any(str(rel) == "tex-svg.js" for _, rel in members):
                raise SystemExit(f"book: {name}@{version} has no es5/tex-svg.js")
            for member, rel in members:
                dest = staging / "static" / "mathjax" / rel
                dest.parent.mkdir(parents=True, exist_ok=True)
                with archive.extractfile(member) as src, open(dest, "wb") as out:
                    shutil.copyfileobj(src, out)
        (staging / "integrity").write_text(integrity + "\n")
        # Replace the old copy only once the new one is complete.
        if VENDOR.exists():
            shutil.rmtree(VENDOR)
        staging.rename(VENDOR)
    return target


# ---------------------------------------------------------------------- staging, kernel
def staged_files() -> dict[Path, Path]:
    """Staged path (in ``build/book-src/``) -> the repository's file, for every file of the site."""
    files = {}
    for folder, patterns in STAGED:
        base = ROOT / folder
        for pattern in patterns:
            for source in base.glob(pattern):
                if source.is_file() and ".ipynb_checkpoints" not in source.parts:
                    rel = source.relative_to(base)
                    # book/index.md is the site's root page; everything else keeps its path.
                    files[STAGE / (rel if folder == "book" else Path(folder) / rel)] = source
    return files


def stage() -> Path:
    """Copy the site's sources into ``build/book-src/``, keeping their repository paths.

    Copies, not links: Sphinx resolves links to their targets, and the pages' relative
    links (``../../notebooks/...``) must resolve inside the staging folder.  Only new or
    changed files are copied (with their times), so Sphinx rebuilds only what changed;
    files whose source is gone are removed.
    """
    wanted = staged_files()
    STAGE.mkdir(parents=True, exist_ok=True)
    for path in sorted(STAGE.rglob("*"), reverse=True):
        if path.is_file() or path.is_symlink():
            if path not in wanted:
                path.unlink()
        elif path.is_dir() and not any(path.iterdir()):
            path.rmdir()
    for dest, source in wanted.items():
        st = source.stat()
        if dest.is_file() and not dest.is_symlink():
            dt = dest.stat()
            if dt.st_size == st.st_size and int(dt.st_mtime) == int(st.st_mtime):
                continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".{dest.name}.tmp")
        shutil.copy2(source, tmp)
        os.replace(tmp, dest)
    return STAGE


def check_kernel() -> None:
    """Refuse to build unless the ``python3`` kernel is this very Python (the course's venv).

    The notebooks say ``"kernelspec": {"name": "python3"}``; a user-wide
    kernelspec of that name could otherwise run them in another environment.
    """
    from jupyter_client.kernelspec import KernelSpecManager

    spec = KernelSpecManager().get_kernel_spec("python3")
    argv0 = spec.argv[0]
    if argv0 in ("python", "python3", "{python}"):
        return                              # ipykernel's built-in spec: sys.executable itself
    exe = Path(os.path.abspath(argv0))
    if exe != Path(os.path.abspath(sys.executable)):
        raise SystemExit(f"book: the python3 kernel runs {exe}, not this Python "
                         f"({sys.executable}); run `make venv` (it installs the kernel into "
                         f".venv) and build with .venv/bin/python")


# ---------------------------------------------------------------------- build
def build(jobs: int | None = None, clean: bool = False) -> float:
    """Vendor MathJax, stage, run Sphinx; the seconds it took."""
    from sphinx.cmd.build import build_main

    start = time.perf_counter()
    vendor_mathjax()
    stage()
    if clean:
        for path in (OUT, DOCTREES):
            if path.exists():
                shutil.rmtree(path)
    jobs = jobs or os.cpu_count() or 1
    args = ["-b", "html", "-W", "--keep-going", "-j", str(jobs), "-q",
            "-d", str(DOCTREES), "-c", str(BOOK), str(STAGE), str(OUT)]
    print(f"book: executing the notebooks and writing {OUT.relative_to(ROOT)}/ "
          f"({jobs} at a time; a minute or two from nothing)", flush=True)
    status = build_main(args)
    seconds = time.perf_counter() - start
    if status:
        raise SystemExit(f"book: Sphinx failed (exit status {status}) after {seconds:.0f} s; "
                         f"its messages are above")
    print(f"book: built {OUT.relative_to(ROOT)}/ in {seconds:.0f} s "
          f"(open {(OUT / 'index.html').relative_to(ROOT)})")
    return seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", "-j", type=int, default=None,
                        help="documents read and executed in parallel (default: the cores)")
    parser.add_argument("--clean", action="store_true",
                        help="start from nothing: every notebook is executed again")
    parser.add_argument("--vendor-only", action="store_true",
                        help="only fetch MathJax into build/vendor/")
    args = parser.parse_args(argv)
    if args.vendor_only:
        print(vendor_mathjax())
        return 0
    build(args.jobs, args.clean)
    return 0


if __name__ == "__main__":
    sys.exit(main())
