"""Shared timing helpers for the benchmarks: interleaved runs, medians, ratios.

Every benchmark compares the code with a baseline *in the same run*,
alternating the two so that a noisy machine slows both alike, and reports
the ratio of the medians.  Absolute times are printed for information only.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass, field
from typing import Callable


@dataclass
class Row:
    """One line of the benchmark table."""

    name: str            # what is measured, e.g. "natural_spline, n = 10^5"
    baseline: str        # what it is compared with
    ratio: float         # ours / baseline (or baseline / ours for "faster than" goals)
    goal: str            # e.g. "<= 1.0x"
    ok: bool
    ours_s: float = float("nan")
    baseline_s: float = float("nan")
    detail: str = ""
    extra: dict = field(default_factory=dict)


def interleaved(ours: Callable[[], object], baseline: Callable[[], object], repeat: int = 7,
                warmup: int = 1) -> tuple[float, float]:
    """Median wall times of ``ours`` and ``baseline``, run alternately ``repeat`` times."""
    for _ in range(warmup):
        ours()
        baseline()
    a, b = [], []
    for i in range(repeat):
        pair = [(ours, a), (baseline, b)]
        if i % 2:
            pair.reverse()
        for fn, bucket in pair:
            t0 = time.perf_counter()
            fn()
            bucket.append(time.perf_counter() - t0)
    return statistics.median(a), statistics.median(b)


def ratio_row(name: str, baseline_name: str, ours: Callable[[], object],
              baseline: Callable[[], object], goal: float, repeat: int = 7,
              detail: str = "") -> Row:
    """A row whose goal is ``ours / baseline <= goal``."""
    t_ours, t_base = interleaved(ours, baseline, repeat)
    r = t_ours / t_base
    return Row(name, baseline_name, r, f"<= {goal:g}x", r <= goal, t_ours, t_base, detail)
