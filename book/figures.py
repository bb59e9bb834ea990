"""The course's key figures as PNG and SVG for slides (``make figures``).

Writes into ``build/figures/`` (or ``--out DIR``), each as ``NAME.png`` (200
dpi) and ``NAME.svg`` (text as paths: no font needed to show it):

================================  ===================================================
``figure2_workspace``             the paper's Figure 2: the workspace in the xy plane
                                  and along z, with the example path and the
                                  virtual-point trajectory's Cartesian path
``figure3_profiles``              the paper's Figure 3: position, velocity and
                                  acceleration of each joint, and the tool's path
``natural_vs_virtual``            notebook 05's comparison of the two splines (θ1)
``tracking``                      notebook 08: the virtual-point spline run on the
                                  simulated robot, references and following errors
``errata_table``                  notebook 04's errata of section 2 (n = 5, general
                                  end conditions): printed, derived and their difference
================================  ===================================================

Every figure is drawn by the package, from the same functions the lessons use
(:mod:`scara_lab.course.plots`, :mod:`scara_lab.course.symbolic`,
:func:`scara_lab.execute`): nothing here computes a number.  Files are written
atomically (a temporary file in the same folder, renamed when complete).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable

import matplotlib

matplotlib.use("Agg")

import sympy as sp  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import scara_lab as sl  # noqa: E402
from scara_lab.course import plots  # noqa: E402
from scara_lab.course import symbolic as sy  # noqa: E402
from scara_lab.course.compare import ComparisonModel  # noqa: E402

#: The default output folder.
OUT = ROOT / "build" / "figures"
#: The formats written for every figure.
FORMATS = ("png", "svg")
_UMASK = os.umask(0)
os.umask(_UMASK)


def _example():
    robot = sl.Scara()
    path = sl.example_path()
    q = sl.joint_path(path.t, path.poses, robot)
    return robot, path, sl.virtual_point_spline(path.t, q)


def figure2_workspace() -> Figure:
    """The paper's Figure 2 for the example path (virtual-point spline)."""
    robot, path, traj = _example()
    fig = Figure(figsize=(9.0, 4.6))
    plots.figure2(path, robot, "right", trajectory=traj, fig=fig)
    fig.suptitle("Figure 2: the workspace in the xy plane and along z, with the path points")
    return fig


def figure3_profiles() -> Figure:
    """The paper's Figure 3 for the example path (virtual-point spline)."""
    robot, path, traj = _example()
    fig = Figure(figsize=(13.0, 6.0))
    plots.figure3(traj, robot, points=path, fig=fig)
    return fig


def natural_vs_virtual() -> Figure:
    """Notebook 05's comparison of the natural and the virtual-point spline, joint θ1."""
    fig = Figure(figsize=(9.0, 6.0))
    plots.comparison_figure(ComparisonModel(joint=0), fig=fig)
    return fig


def tracking() -> Figure:
    """Notebook 08: the virtual-point spline on the simulated robot (independent-joint PD)."""
    robot, _, traj = _example()
    with tempfile.TemporaryDirectory(prefix="scara_figures_") as tmp:
        run = sl.execute(sl.write_coefficient_file(Path(tmp) / "pick.coef", traj), robot)
    fig = Figure(figsize=(10.0, 6.0))
    axes = fig.subplots(2, 1, sharex=True)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.09, top=0.93, hspace=0.15)
    plots.plot_tracking(run, ax=axes)
    return fig


def _tex(expr) -> str:
    """An expression as matplotlib mathtext (large fractions, as on a slide)."""
    return "$" + sy.latex(expr).replace(r"\frac", r"\dfrac") + "$"


def errata_table(n: int = 5) -> Figure:
    """The entries of section 2 that the paper prints wrongly (``compare_with_paper(n)``)."""
    rows = [r for r in sy.compare_with_paper(n) if not r.agrees]
    columns = (("entry", 0.01), ("printed as", 0.085), ("printed", 0.19),
               ("derived (correct)", 0.48), ("printed − derived", 0.79))
    row = 0.78                                      # inches per row
    height = 1.3 + row * len(rows)                  # title, headings, rows, a margin below
    fig = Figure(figsize=(17.0, height))
    ax = fig.add_axes((0, 0, 1, 1))
    ax.set_axis_off()
    top = 1 - 0.7 / height
    ax.text(0.01, 1 - 0.15 / height, f"Errata of the paper's section 2 (n = {n} path points, "
            "general end conditions; notebook 04, scara_lab.course.symbolic.compare_with_paper)",
            fontsize=13, weight="bold", va="top")
    for title, x in columns:
        ax.text(x, top, title, fontsize=12, weight="bold", va="center")
    for i, r in enumerate(rows):
        y = top - (i + 1) * row / height
        ax.axhline(y + row / 2 / height, color="0.85", lw=0.8)
        diff = "" if r.difference is None else _tex(sp.factor(r.difference))
        cells = (r.entry, f"${r.formula}$" if r.formula else "(none)",
                 _tex(r.printed) if r.printed is not None else "(no formula)", _tex(r.derived),
                 diff)
        for (_, x), text in zip(columns, cells):
            ax.text(x, y, text, fontsize=11, va="center",
                    family="monospace" if x == columns[0][1] else None)
    return fig


#: Name -> function drawing it, in the order they are written.
FIGURES: dict[str, Callable[[], Figure]] = {
    "figure2_workspace": figure2_workspace,
    "figure3_profiles": figure3_profiles,
    "natural_vs_virtual": natural_vs_virtual,
    "tracking": tracking,
    "errata_table": errata_table,
}


def _save(fig: Figure, path: Path, dpi: float) -> None:
    """``fig`` into ``path``, atomically (no partial file if drawing or writing fails)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "wb") as out:
            fig.savefig(out, format=path.suffix[1:], dpi=dpi)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_figures(out: Path = OUT, names: list[str] | None = None, dpi: float = 200.0) -> list[Path]:
    """Draw the figures ``names`` (default all) and write each as PNG and SVG into ``out``."""
    names = list(FIGURES) if names is None else names
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise ValueError(f"unknown figure(s) {unknown}: valid {', '.join(FIGURES)}")
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in names:
        fig = FIGURES[name]()
        for fmt in FORMATS:
            path = out / f"{name}.{fmt}"
            _save(fig, path, dpi)
            written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"figures to write (default all: {', '.join(FIGURES)})")
    parser.add_argument("--out", type=Path, default=OUT, help="output folder (default build/figures)")
    parser.add_argument("--dpi", type=float, default=200.0, help="resolution of the PNG files")
    args = parser.parse_args(argv)
    unknown = [n for n in args.names if n not in FIGURES]
    if unknown:
        parser.error(f"unknown figure(s) {', '.join(unknown)}: valid {', '.join(FIGURES)}")
    written = write_figures(args.out, args.names or None, args.dpi)
    for path in written:
        print(path.relative_to(ROOT) if path.is_relative_to(ROOT) else path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
