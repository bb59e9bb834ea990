"""Each exercise's cases and comparison, for the grader: built in its own process.

:func:`grader_parts` draws an exercise's cases from a seed of the grader's
(never the default one a student's session uses, and never sent to the
kernel), writing any files they need into a folder; ``SPECS[name].compare``
judges an answer.  The student's session uses the same builders through the
``check_*`` functions.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import _control, _fastest, _files, _kinematics, _per_point, _splines
from ._framework import Compare, Part

__all__ = ["Spec", "SPECS", "grader_parts"]


@dataclass(frozen=True)
class Spec:
    """How an exercise's cases are built and its answers compared."""

    build: Callable[[np.random.Generator, Path], list[Part]]
    compare: Compare


def _no_files(build: Callable[[np.random.Generator], list[Part]]):
    return lambda rng, folder: build(rng)


SPECS: dict[str, Spec] = {
    "ik": Spec(_no_files(_kinematics._ik_parts), _kinematics._compare_ik),
    "move_duration": Spec(_no_files(_kinematics._move_parts), _kinematics._compare_move),
    "natural_accelerations": Spec(_no_files(_splines._natural_parts), _splines._compare_natural),
    "virtual_positions": Spec(_no_files(_splines._positions_parts), _splines._compare_positions),
    "virtual_system": Spec(_no_files(_splines._system_parts), _splines._compare_system),
    "verify_reference_file": Spec(_files.build_parts, _files._compare_intact),
    "tune_gains": Spec(_control.build_parts, _control._compare),
    "hermite_coefficients": Spec(_no_files(_per_point._hermite_parts), _per_point._compare_hermite),
    "computed_velocities": Spec(_no_files(_per_point._velocity_parts),
                                _per_point._compare_velocities),
    "blend_timing": Spec(_no_files(_per_point._blend_parts), _per_point._compare_blends),
    "choose_times": Spec(_fastest.build_parts, _fastest._compare),
}


def grader_parts(name: str, seed: int, folder: Path) -> list[Part]:
    """Exercise ``name``'s cases for the grader's ``seed`` (files, if any, go to ``folder``)."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return SPECS[name].build(rng, folder)
