"""One place that checks user input, after scipy's ``prepare_input``.

Every public function of the core calls these helpers, so that each bad
input gets one clear message naming the argument, the offending index and
what would be valid.  No function re-checks by hand.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import PPoly

__all__ = [
    "as_finite_array",
    "as_scalar",
    "as_times",
    "as_path_values",
    "as_per_joint",
    "as_trajectory",
    "first_bad_index",
]


def first_bad_index(mask: np.ndarray) -> tuple[int, ...] | int:
    """Index of the first True entry of ``mask`` (an int for 1-D arrays)."""
    idx = np.argwhere(mask)[0]
    return int(idx[0]) if idx.size == 1 else tuple(int(i) for i in idx)


def as_finite_array(name: str, value: Any, ndim: int | tuple[int, ...] | None = None) -> np.ndarray:
    """Cast ``value`` to a float array and check that every entry is finite.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : array_like
        What the user passed.
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.

    Raises
    ------
    ValueError
        If ``value`` is not numeric, has the wrong number of dimensions or
        holds NaN or infinite values.
    """
    if value is None:                 # numpy would make it NaN and blame the "value"
        raise ValueError(f"`{name}` must be an array of real numbers, got None")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"`{name}` must be an array of real numbers, got {value!r:.80}") from exc
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else tuple(ndim)
        if arr.ndim not in allowed:
            want = " or ".join(f"{d}-D" for d in allowed)
            raise ValueError(f"`{name}` must be {want}, got an array of shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        if arr.ndim == 0:
            raise ValueError(f"`{name}` must be a finite number, got {arr[()]}")
        i = first_bad_index(bad)
        raise ValueError(f"`{name}` must hold finite numbers only, but `{name}[{i}]` is {arr[i]}")
    return arr


def as_scalar(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
              unit: str = "", minimum: float | None = None,
              maximum: float | None = None) -> float:
    """One finite real number (a Python ``float``), optionally > 0 or ≥ 0, within bounds.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : number
        What the user passed (a bool is refused: it is almost always a slip).
    positive, nonnegative : bool
        Require ``value > 0`` or ``value >= 0``.
    unit : str
        Appended to the value in messages (``"s"``, ``"rad/s"``).
    minimum, maximum : float, optional
        Require ``minimum <= value <= maximum``.

    Raises
    ------
    ValueError
        If ``value`` is not one finite real number, or out of the range asked.
    """
    if value is None or isinstance(value, (bool, np.bool_, str, bytes)):
        raise ValueError(f"`{name}` must be a number, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be a number, got {value!r:.80}") from None
    if arr.ndim != 0:
        raise ValueError(f"`{name}` must be one number, got an array of shape {arr.shape}")
    v = float(arr)
    if not np.isfinite(v):
        raise ValueError(f"`{name}` must be a finite number, got {v}")
    suffix = f" {unit}" if unit else ""
    if positive and not v > 0:
        raise ValueError(f"`{name}` must be positive, got {v:g}{suffix}")
    if nonnegative and not v >= 0:
        raise ValueError(f"`{name}` must not be negative, got {v:g}{suffix}")
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        low = "" if minimum is None else f"at least {minimum:g}{suffix}"
        high = "" if maximum is None else f"at most {maximum:g}{suffix}"
        raise ValueError(f"`{name}` must be {' and '.join(filter(None, (low, high)))}, "
                         f"got {v:g}{suffix}")
    return v


def as_times(name: str, value: Any, min_points: int = 2) -> np.ndarray:
    """Path-point times: 1-D, finite, at least ``min_points`` and strictly increasing."""
    t = as_finite_array(name, value, ndim=1)
    if t.size < min_points:
        raise ValueError(f"`{name}` needs at least {min_points} points, got {t.size}")
    dt = np.diff(t)
    bad = dt <= 0
    if bad.any():
        i = first_bad_index(bad)
        raise ValueError(
            f"`{name}` must be strictly increasing, but `{name}[{i + 1}]` = {t[i + 1]:g} "
            f"is not after `{name}[{i}]` = {t[i]:g}"
        )
    return t


def as_path_values(name: str, value: Any, n: int, t_name: str = "t") -> np.ndarray:
    """Values at ``n`` path points: shape ``(n,)`` or ``(n, joints)``, finite."""
    q = as_finite_array(name, value, ndim=(1, 2))
    if q.shape[0] != n:
        raise ValueError(
            f"`{name}` must have one row per time in `{t_name}` ({n}), got shape {q.shape}"
        )
    if q.ndim == 2 and q.shape[1] == 0:
        raise ValueError(f"`{name}` must have at least one joint column, got shape {q.shape}")
    return q


def as_per_joint(name: str, value: Any, joints: tuple[int, ...]) -> np.ndarray:
    """A scalar or one value per joint, broadcast to the trailing shape ``joints``."""
    v = as_finite_array(name, value)
    try:
        return np.broadcast_to(v, joints).astype(float)
    except ValueError:
        raise ValueError(
            f"`{name}` must be a scalar or have one value per joint (shape {joints}), "
            f"got shape {v.shape}"
        ) from None


def as_trajectory(name: str, value: Any, *, joints: int | None = None,
                  max_degree: int | None = None) -> PPoly:
    """A trajectory: a ``scipy.interpolate.PPoly`` with finite coefficients and increasing times.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : PPoly
        What the user passed.
    joints : int, optional
        Require coefficients of shape ``(degree + 1, segments, joints)``.
    max_degree : int, optional
        Require ``degree = c.shape[0] - 1 <= max_degree``.

    Raises
    ------
    ValueError
        Not a ``PPoly``, the wrong number of joints, a degree too high,
        coefficients or breakpoints that are not finite, or breakpoints that
        are not strictly increasing.
    """
    if not isinstance(value, PPoly):
        raise ValueError(f"`{name}` must be a trajectory (a scipy PPoly), got "
                         f"{type(value).__name__}")
    c = as_finite_array(f"{name}.c", value.c)
    if (joints is not None and (c.ndim != 3 or c.shape[2] != joints)) or (
            max_degree is not None and c.shape[0] > max_degree + 1):
        of = f" of {joints} joints" if joints is not None else ""
        deg = f" and degree at most {max_degree}" if max_degree is not None else ""
        raise ValueError(f"`{name}` must be a polynomial trajectory{of}{deg} (coefficients of "
                         f"shape (degree + 1, segments{', ' + str(joints) if joints else ''})), "
                         f"got shape {c.shape}")
    as_times(f"{name}.x", value.x)
    return value
