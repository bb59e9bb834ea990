"""Run every benchmark and print one table of ratios against same-run baselines.

Usage: ``python benchmarks/run.py [--quick] [--only NAME] [--markdown FILE]``.
Each ``bench_*.py`` module exposes ``run(quick) -> list[Row]``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import importlib
import os
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ.setdefault("MPLBACKEND", "Agg")

from _common import Row  # noqa: E402


HEADER = """# Benchmarks

`make bench` runs every `benchmarks/bench_*.py` and rewrites this file. Each line compares the
code with a baseline timed **in the same run**, the two interleaved, medians of several runs:
absolute times on a shared 2-core machine mean little, ratios do. A ratio is ours / baseline
(lower is better), except against real time, where it is simulated seconds per wall second
(higher is better). Where a goal is missed the table says **NO**; goals are never loosened.

"""


def machine() -> str:
    import numpy
    import scipy
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {numpy.__version__}, scipy {scipy.__version__}")


def table(rows: list[Row]) -> str:
    out = ["| benchmark | baseline | ratio | goal | met | ours (s) | baseline (s) |",
           "|---|---|---:|---|---|---:|---:|"]
    for r in rows:
        out.append(f"| {r.name} | {r.baseline} | {r.ratio:.3g}x | {r.goal} | "
                   f"{'yes' if r.ok else '**NO**'} | {r.ours_s:.3g} | {r.baseline_s:.3g} |"
                   + (f" {r.detail}" if r.detail else ""))
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes, fewer repeats")
    ap.add_argument("--only", action="append", default=[], help="run only bench_NAME (repeatable)")
    ap.add_argument("--markdown", type=Path, help="also write the table, with the machine, to this file")
    args = ap.parse_args(argv)
    names = sorted(p.stem for p in HERE.glob("bench_*.py"))
    if args.only:
        names = [n for n in names if n.removeprefix("bench_") in args.only or n in args.only]
    rows: list[Row] = []
    for name in names:
        print(f"running {name} ...", file=sys.stderr, flush=True)
        rows.extend(importlib.import_module(name).run(quick=args.quick))
    text = table(rows)
    print(text)
    missed = [r for r in rows if not r.ok]
    if missed:
        print(f"\n{len(missed)} goal(s) missed: " + "; ".join(r.name for r in missed))
    if args.markdown:
        stamp = _dt.date.today().isoformat()
        args.markdown.write_text(f"{HEADER}Machine: {machine()}  \nDate: {stamp}\n\n{text}\n",
                                 encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
