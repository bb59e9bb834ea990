"""The instructor's kit and the class configuration: Binder, the JupyterHub values, the documents.

* ``binder/`` parses as repo2docker reads it and installs exactly the pins of
  ``environment.txt`` (no more, no fewer, no other version), on the Python
  version the project requires, and its ``postBuild`` cannot change a pin.
* The JupyterHub values parse, and their memory per user covers what the
  benchmark measured (``docs/benchmarks.md``: the peak of a kernel that ran
  notebook 06), as the guide's numbers do.
* Every numbered notebook has its notes; every written question of the CSV
  has its section (same points) with a model answer and a rubric, belongs to a
  released sheet, and the README and the book link to the kit.
"""

from __future__ import annotations

import csv
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]
KIT = ROOT / "docs" / "teaching"


def _pins(path: Path, seen: set[Path] | None = None) -> dict[str, str]:
    """Name -> pinned version of a pip requirements file, following ``-r`` as pip does."""
    seen = set() if seen is None else seen
    path = path.resolve()
    assert path not in seen, f"{path}: -r loop"
    seen.add(path)
    pins: dict[str, str] = {}
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.split(" #")[0].strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith(("-r ", "--requirement ")):
            nested = path.parent / line.split(maxsplit=1)[1]     # relative to this file, as pip
            assert nested.is_file(), f"{path.name} line {number}: {nested} does not exist"
            for name, version in _pins(nested, seen).items():
                assert name not in pins, f"{path.name} line {number}: {name} pinned twice"
                pins[name] = version
            continue
        assert not line.startswith("-"), f"{path.name} line {number}: option {line!r} not expected"
        req = Requirement(line)
        specs = list(req.specifier)
        assert len(specs) == 1 and specs[0].operator == "==", \
            f"{path.name} line {number}: {line!r} is not an exact pin (name==version)"
        name = canonicalize_name(req.name)
        assert name not in pins, f"{path.name} line {number}: {req.name} pinned twice"
        pins[name] = specs[0].version
    return pins


# ---------------------------------------------------------------------- Binder
def test_binder_installs_exactly_the_pinned_environment():
    binder, environment = _pins(ROOT / "binder" / "requirements.txt"), _pins(ROOT / "environment.txt")
    assert len(environment) > 50
    missing = sorted(set(environment) - set(binder))
    extra = sorted(set(binder) - set(environment))
    different = sorted(n for n in set(binder) & set(environment) if binder[n] != environment[n])
    assert not (missing or extra or different), (missing, extra, different)


def test_binder_python_is_the_projects():
    text = (ROOT / "binder" / "runtime.txt").read_text(encoding="utf-8").strip()
    m = re.fullmatch(r"python-(\d+)\.(\d+)", text)
    assert m, f"binder/runtime.txt must read python-X.Y, not {text!r}"
    version = f"{m.group(1)}.{m.group(2)}"
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    requires = re.search(r'requires-python\s*=\s*"([^"]+)"', pyproject).group(1)
    assert SpecifierSet(requires).contains(version), (version, requires)
    # The course's own Python (the pins were resolved for it: "Python 3.11" in environment.txt).
    assert f"Python {version}" in (ROOT / "environment.txt").read_text(encoding="utf-8")


def test_binder_postbuild_installs_the_package_without_touching_a_pin():
    post = ROOT / "binder" / "postBuild"
    assert os.access(post, os.X_OK), "binder/postBuild must be executable"
    mode = subprocess.run(["git", "ls-files", "-s", "binder/postBuild"], cwd=ROOT,
                          capture_output=True, text=True).stdout.split()
    if mode:                                   # committed: the executable bit is in git too
        assert mode[0] == "100755", f"binder/postBuild is committed as {mode[0]}"
    syntax = subprocess.run(["bash", "-n", str(post)], capture_output=True, text=True)
    assert syntax.returncode == 0, syntax.stderr
    commands = [line.strip() for line in post.read_text(encoding="utf-8").splitlines()
                if line.strip() and not line.lstrip().startswith("#")]
    installs = [c for c in commands if "pip install" in c]
    assert installs and all("--no-deps" in c for c in installs), installs
    assert "set -euo pipefail" in commands


# ---------------------------------------------------------------------- JupyterHub
def _benchmark_peak_mb() -> float:
    text = (ROOT / "docs" / "benchmarks.md").read_text(encoding="utf-8")
    row = next(line for line in text.splitlines() if "kernel that ran notebook 06" in line)
    return float(re.search(r"peak (\d+(?:\.\d+)?) MB", row).group(1))


def _megabytes(size: str) -> float:
    m = re.fullmatch(r"(\d+(?:\.\d+)?)([KMG])i?", str(size))
    assert m, f"not a memory size: {size!r}"
    return float(m.group(1)) * {"K": 1e-3, "M": 1.0, "G": 1e3}[m.group(2)]


def test_hub_values_parse_and_cover_the_measured_memory():
    values = yaml.safe_load((KIT / "jupyterhub-values.yaml").read_text(encoding="utf-8"))
    user = values["singleuser"]
    guarantee, limit = _megabytes(user["memory"]["guarantee"]), _megabytes(user["memory"]["limit"])
    peak = _benchmark_peak_mb()
    server = 90.0                               # an idle JupyterLab server (the guide's figure)
    # A student with two notebooks open fits in the guarantee, ten open kernels do not fit the limit.
    assert guarantee >= server + 2 * peak, (guarantee, peak)
    assert guarantee < limit < server + 10 * peak, (limit, peak)
    assert user["defaultUrl"].endswith("notebooks/00_introduction.ipynb")
    assert (ROOT / user["defaultUrl"].split("/tree/", 1)[1]).is_file()
    culling = user["extraFiles"]["kernel-culling"]["data"]["MappingKernelManager"]
    assert culling["cull_idle_timeout"] > 0 and values["cull"]["enabled"] is True


def test_hub_guide_uses_the_benchmarks_numbers():
    guide = (KIT / "jupyterhub.md").read_text(encoding="utf-8")
    peak = _benchmark_peak_mb()
    assert f"{peak:.0f} MB" in guide, "the guide's kernel peak is not the benchmark's"
    per_user = float(re.search(r"a memory \*\*guarantee of (\d+) MB\*\*", guide).group(1))
    values = yaml.safe_load((KIT / "jupyterhub-values.yaml").read_text(encoding="utf-8"))
    assert per_user == _megabytes(values["singleuser"]["memory"]["guarantee"])
    # The class sizes: students x guarantee + 4 GB for the hub and the system.
    for students in (50, 200):
        m = re.search(rf"{students} × 0\.5 \+ 4 ≈ \*\*(\d+) GB\*\*", guide)
        assert m and int(m.group(1)) == round(students * round(per_user / 1024, 1) + 4), students


# ---------------------------------------------------------------------- the kit's documents
def test_every_numbered_notebook_has_its_notes():
    notebooks = sorted(p.name[:2] for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    notes = {p.name[:2]: p for p in (KIT / "notes").glob("[0-9][0-9]_*.md")}
    assert len(notebooks) >= 9
    missing = [n for n in notebooks if n not in notes]
    assert not missing, f"no notes in docs/teaching/notes/ for notebooks {missing}"
    for number, path in notes.items():
        text = path.read_text(encoding="utf-8")
        assert text.startswith(f"# Notes on {number} ·"), path.name
        for heading in ("## Goals", "## Talking points", "## Misconceptions"):
            assert heading in text, f"{path.name} has no {heading!r}"


def _questions() -> list[dict[str, str]]:
    with open(KIT / "written_questions.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert rows and list(rows[0]) == ["id", "lesson", "sheet", "max_points", "title"]
    return rows


def test_written_questions_match_their_document():
    text = (KIT / "questions.md").read_text(encoding="utf-8")
    headings = {m.group(1): (m.group(2), int(m.group(3)), m.start()) for m in
                re.finditer(r"^### (w\d\d\.\d) · (.+) \((\d+) points?\)$", text, re.M)}
    rows = _questions()
    assert [r["id"] for r in rows] == list(headings), "the CSV and questions.md list other questions"
    sheets = {p.stem for p in (ROOT / "notebooks" / "exercises").glob("*.ipynb")}
    lessons = {p.stem for p in (ROOT / "notebooks").glob("[0-9]*.ipynb")}
    starts = sorted(h[2] for h in headings.values()) + [len(text)]
    for row in rows:
        title, points, start = headings[row["id"]]
        assert title == row["title"] and points == int(row["max_points"]), row
        body = text[start:starts[starts.index(start) + 1]]
        assert "**Model answer.**" in body and "**Rubric.**" in body, row["id"]
        # The rubric's items add up to the question's points ("1: ...").
        items = [int(x) for x in re.findall(r"(?:^|[.)]|\*\*)\s+(\d):\s", body.split("**Rubric.**")[1])]
        assert sum(items) == points, (row["id"], items)
        assert row["id"][1:3] == row["lesson"][:2], row
        assert not row["sheet"] or row["sheet"] in sheets, f"{row['id']}: no sheet {row['sheet']}"
        assert row["lesson"] in lessons or len(row["lesson"]) == 2, f"{row['id']}: no lesson {row['lesson']}"
    assert all(r["sheet"] for r in rows if r["lesson"] in lessons), "a lesson's question has no sheet"


def test_syllabus_points_agree_with_the_questions_and_the_sheets():
    syllabus = (KIT / "syllabus.md").read_text(encoding="utf-8")
    total = sum(int(r["max_points"]) for r in _questions())
    assert f"the written questions ({total} points)" in syllabus
    sys.path.insert(0, str(ROOT))
    from scara_lab.exercises._registry import EXERCISES, NOTEBOOKS

    sheets = sum(e.max_points for e in EXERCISES.values())
    count = {4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}[len(NOTEBOOKS)]
    assert f"the {count} exercise sheets ({sheets} points)" in syllabus


def test_the_kit_is_linked_from_the_readme_and_the_book():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for doc in ("README.md", "syllabus.md", "questions.md", "capstone.md", "jupyterhub.md"):
        assert f"docs/teaching/{doc}" in readme, f"README does not link docs/teaching/{doc}"
    index = (ROOT / "book" / "index.md").read_text(encoding="utf-8")
    for doc in ("README", "syllabus", "questions", "capstone", "jupyterhub"):
        assert f"docs/teaching/{doc}" in index
    assert "docs/teaching/notes/*" in index and "notebooks/[0-9]*" in index
