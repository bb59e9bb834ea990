"""Plot a controller run: tracking and following error (matplotlib lives here, not in the core).

To be merged into :mod:`scara_lab.plots`.
"""

from __future__ import annotations

import math
from typing import Sequence

import matplotlib.pyplot as plt
import numpy as np

from .controller import RunRecord
from .robot import JOINT_NAMES, JOINT_UNITS

__all__ = ["plot_tracking"]

_COLOURS = ("C0", "C1", "C2", "C3")


def plot_tracking(run: RunRecord, ax: Sequence | None = None, joints: Sequence[int] = (0, 1, 2, 3)):
    """Tracking (reference dashed, measured solid) and following error of a run.

    Parameters
    ----------
    run : RunRecord
        What :func:`scara_lab.controller.execute` returned.
    ax : pair of matplotlib Axes, optional
        Where to draw the tracking (first) and the following error (second);
        default: a new figure with two stacked axes sharing the time axis.
    joints : sequence of int
        Which joints to draw.

    Returns
    -------
    (Axes, Axes)
        The tracking and following-error axes.

    Notes
    -----
    The following error is drawn in mrad for the revolute joints and mm
    for the quill.  Dotted vertical lines mark the trajectory's start (after
    the approach move) and the stop; a fault's time is drawn in red.
    """
    if not isinstance(run, RunRecord):
        raise ValueError(f"`run` must be a RunRecord from execute(), got {type(run).__name__}")
    bad = [j for j in joints if j not in (0, 1, 2, 3)]
    if bad:
        raise ValueError(f"`joints` must be joint indices 0..3, got {bad[0]!r}")
    if ax is None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6), constrained_layout=True)
    try:
        ax_q, ax_e = ax
    except (TypeError, ValueError):
        raise ValueError("`ax` must be a pair of Axes (tracking, following error)") from None
    t = run.time
    for j in joints:
        c = _COLOURS[j]
        label = f"{JOINT_NAMES[j]} [{JOINT_UNITS[j]}]"
        ax_q.plot(t, run.q_ref[:, j], "--", color=c, lw=1.0)
        ax_q.plot(t, run.q[:, j], "-", color=c, lw=1.2, label=label)
        unit = "mm" if JOINT_UNITS[j] == "m" else "mrad"
        ax_e.plot(t, 1e3 * run.following_error[:, j], color=c, lw=1.0,
                  label=f"{JOINT_NAMES[j]} [{unit}]")
    ax_q.set_ylabel("joint position")
    ax_q.set_title("tracking: reference (dashed) and measured (solid)"
                   + ("" if run.completed else " — stopped by the supervisor"))
    ax_q.legend(loc="best", fontsize="small")
    ax_e.set_ylabel("following error  q_ref - q")
    ax_e.set_xlabel("time [s]")
    ax_e.axhline(0.0, color="0.6", lw=0.6)
    ax_e.legend(loc="best", fontsize="small")
    for a in (ax_q, ax_e):
        if not math.isnan(run.trajectory_start):
            a.axvline(run.trajectory_start, color="0.4", ls=":", lw=0.8)
        if run.stopped_at is not None:
            a.axvline(run.stopped_at, color="C3" if run.fault else "0.4", ls=":", lw=0.8)
    if run.fault is not None:
        ax_e.annotate(run.fault.message, (run.fault.time, 0.0), xytext=(4, 4),
                      textcoords="offset points", color="C3", fontsize="small")
    if np.isfinite(run.following_error).any():
        ax_e.set_xlim(t[0], t[-1])
    return ax_q, ax_e
