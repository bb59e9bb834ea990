"""The lessons open with their title, then a setup cell that finds the package wherever it runs.

A student who opens a lesson sees its title and learning goals first (not a block of imports);
the setup cell comes next.  Its fallback, for a clone whose package is not installed, looks for
the clone from the kernel's working folder upwards, so that the lesson runs whether the kernel
starts in ``notebooks/`` (JupyterLab, nbval), at the clone's root (an editor whose notebook root
is the workspace) or deeper.
"""

import subprocess
import sys
import sysconfig
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
LESSONS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))

#: The import of every lesson's setup cell, verbatim.
FALLBACK = '''try:
    import scara_lab as sl
except ImportError:                 # not installed: the clone this notebook is in
    import sys
    from pathlib import Path
    for folder in (Path.cwd().resolve(), *Path.cwd().resolve().parents):
        if (folder / "scara_lab" / "__init__.py").is_file():
            sys.path.insert(0, str(folder))
            break
    import scara_lab as sl'''


@pytest.mark.parametrize("path", LESSONS, ids=lambda p: p.stem)
def test_title_and_goals_come_before_the_setup_cell(path):
    nb = nbformat.read(path, as_version=4)
    title, setup = nb.cells[0], nb.cells[1]
    assert title.cell_type == "markdown"
    assert title.source.startswith(f"# {path.name[:2]} · "), title.source[:60]
    assert "**Learning goals**" in title.source
    assert setup.cell_type == "code" and setup.source.startswith("# Setup"), setup.source[:60]
    assert FALLBACK in setup.source


@pytest.mark.parametrize("where", ["notebooks", ".", "notebooks/exercises"])
def test_the_fallback_finds_the_clone_without_an_installed_package(where):
    # -S: no site processing, so the editable install's path hook is not loaded and
    # `import scara_lab` fails at first; the site-packages folder itself stays reachable
    # for numpy and scipy.  The working folder is taken off the path as well (python -c puts
    # it first), so that at the clone's root the fallback, not the folder, finds the package.
    probe = ("import sys\n"
             "sys.path = [p for p in sys.path if p not in ('', '.')]\n"
             f"sys.path.append({sysconfig.get_paths()['purelib']!r})\n"
             "try:\n    import scara_lab\nexcept ImportError:\n    print('not installed')\n"
             "else:\n    raise SystemExit('the package is importable: the probe tests nothing')\n"
             f"{FALLBACK}\n"
             "print(sl.__file__)\n")
    done = subprocess.run([sys.executable, "-S", "-c", probe], cwd=ROOT / where,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == "not installed"
    assert Path(lines[1]) == ROOT / "scara_lab" / "__init__.py"
