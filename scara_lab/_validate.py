"""One place that checks user input, after scipy's ``prepare_input``.

Every public function of the core calls these helpers, so that each bad
input gets one clear message naming the argument, the offending index and
what would be valid.  No function re-checks by hand.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

__all__ = [
    "as_finite_array",
    "as_scalar",
    "as_int",
    "as_index",
    "as_choice",
    "as_instance",
    "as_times",
    "as_path_values",
    "as_per_joint",
    "as_shaped_like",
    "as_vector",
    "as_text",
    "as_path",
    "as_folder",
    "first_bad_index",
]


def first_bad_index(mask: np.ndarray) -> tuple[int, ...] | int:
    """Index of the first True entry of ``mask`` (an int for 1-D arrays)."""
    idx = np.argwhere(mask)[0]
    return int(idx[0]) if idx.size == 1 else tuple(int(i) for i in idx)


def as_finite_array(name: str, value: Any, ndim: int | tuple[int, ...] | None = None, *,
                    allow_nan: bool = False) -> np.ndarray:
    """Cast ``value`` to a float array and check that every entry is finite.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : array_like
        What the user passed.
    ndim : int or tuple of int, optional
        Allowed numbers of dimensions.
    allow_nan : bool
        Let NaN through (it marks an entry left free, e.g. a path point's
        velocity that the method computes); infinities are still refused.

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
    bad = np.isinf(arr) if allow_nan else ~np.isfinite(arr)
    if bad.any():
        if arr.ndim == 0:
            raise ValueError(f"`{name}` must be a finite number, got {arr[()]}")
        i = first_bad_index(bad)
        raise ValueError(f"`{name}` must hold finite numbers only, but `{name}[{i}]` is {arr[i]}")
    return arr


def as_scalar(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
              unit: str = "", what: str | None = None, low: float | None = None,
              high: float | None = None) -> float:
    """One finite real number (a Python ``float``), optionally > 0, ≥ 0 or within bounds.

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
    what : str, optional
        What a value in range is, for the range messages ("a positive time in s").
    low, high : float, optional
        Inclusive bounds; the message names the valid range.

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
        raise ValueError(f"`{name}` must be {what or 'positive'}, got {v:g}{suffix}")
    if nonnegative and not v >= 0:
        raise ValueError(f"`{name}` must {'be ' + what if what else 'not be negative'}, "
                         f"got {v:g}{suffix}")
    if (low is not None and v < low) or (high is not None and v > high):
        raise ValueError(f"`{name}` must be {what or _range(low, high, suffix)}, "
                         f"got {v:g}{suffix}")
    return v


def _range(low: float | None, high: float | None, suffix: str = "") -> str:
    if low is None:
        return f"at most {high:g}{suffix}"
    if high is None:
        return f"at least {low:g}{suffix}"
    return f"in [{low:g}, {high:g}]{suffix}"


def as_int(name: str, value: Any, *, minimum: int | None = None,
           maximum: int | None = None, what: str | None = None,
           whole_floats: bool = False) -> int:
    """One whole number (a Python ``int``), optionally within ``[minimum, maximum]``.

    A bool, a float (even ``2.0``) or a string is refused: a count or an
    index given as ``2.7`` is a slip that truncation would hide.

    Parameters
    ----------
    what : str, optional
        What the message says a valid value is (default: "a whole number"
        with the range), as in "`samples` must be a whole number of at least 2".
    whole_floats : bool
        Also take a float that is a whole number (``4.0``), for the lessons'
        helpers that students call by hand.

    Raises
    ------
    ValueError
        ``"`name` must be <what>, got <value>"``.
    """
    if what is None:
        if minimum is not None and maximum is not None:
            what = f"a whole number from {minimum} to {maximum}"
        elif minimum is not None:
            what = f"a whole number of at least {minimum}"
        elif maximum is not None:
            what = f"a whole number of at most {maximum}"
        else:
            what = "a whole number"
    if (whole_floats and isinstance(value, (float, np.floating)) and math.isfinite(value)
            and float(value).is_integer()):
        value = int(value)
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer))
            or (minimum is not None and value < minimum)
            or (maximum is not None and value > maximum)):
        raise ValueError(f"`{name}` must be {what}, got {value!r:.80}")
    return int(value)


def as_index(what: str, value: Any, size: int) -> int:
    """An index into ``size`` items, ``0 … size - 1``; ``what`` names it ("point index")."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{what} must be an integer, got {value!r:.80}")
    if not 0 <= value < size:
        raise ValueError(f"{what} {value} is out of range: valid 0 … {size - 1}")
    return int(value)


def as_choice(name: str, value: Any, choices: Any) -> Any:
    """One of ``choices`` (compared with ``==``, so strings and ints work alike).

    Raises
    ------
    ValueError
        Listing every valid choice.
    """
    choices = tuple(choices)
    try:
        ok = any(value == c and type(value) is not bool for c in choices)
    except Exception:                      # an array compared with == is not a choice
        ok = False
    if not ok:
        shown = [f'"{c}"' if isinstance(c, str) else repr(c) for c in choices]
        listed = shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " or " + shown[-1]
        raise ValueError(f"`{name}` must be {listed}, got {value!r:.80}")
    return value


def as_instance(name: str, value: Any, cls: type | tuple[type, ...], what: str) -> Any:
    """``value`` itself when it is an instance of ``cls``; else a ValueError naming ``what``.

    Parameters
    ----------
    what : str
        How the message names the expected kind, e.g. ``"a scara_lab.Scara"``.
    """
    if not isinstance(value, cls):
        raise ValueError(f"`{name}` must be {what}, got {type(value).__name__}")
    return value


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


def as_path_values(name: str, value: Any, n: int, t_name: str = "t", *,
                   allow_nan: bool = False) -> np.ndarray:
    """Values at ``n`` path points: shape ``(n,)`` or ``(n, joints)``, finite (NaN if allowed)."""
    q = as_finite_array(name, value, ndim=(1, 2), allow_nan=allow_nan)
    if q.shape[0] != n:
        raise ValueError(
            f"`{name}` must have one row per time in `{t_name}` ({n}), got shape {q.shape}"
        )
    if q.ndim == 2 and q.shape[1] == 0:
        raise ValueError(f"`{name}` must have at least one joint column, got shape {q.shape}")
    return q


def as_per_joint(name: str, value: Any, joints: tuple[int, ...], *,
                 positive: bool = False) -> np.ndarray:
    """A scalar or one value per joint, broadcast to the trailing shape ``joints``.

    With ``positive``, every value must be > 0 (limits, gains); the message
    names the first joint that is not.
    """
    v = as_finite_array(name, value)
    try:
        out = np.broadcast_to(v, joints).astype(float)
    except ValueError:
        raise ValueError(
            f"`{name}` must be a scalar or have one value per joint (shape {joints}), "
            f"got shape {v.shape}"
        ) from None
    if positive and np.any(out <= 0):
        if out.ndim == 0:
            raise ValueError(f"`{name}` must be positive, got {float(out):g}")
        i = first_bad_index(out <= 0)
        raise ValueError(f"`{name}` must be positive, but `{name}[{i}]` is {out[i]:g}")
    return out


def as_shaped_like(name: str, value: Any, shape: tuple[int, ...], like: str, *,
                   allow_nan: bool = False) -> np.ndarray:
    """Values with exactly ``shape``, the shape of the argument ``like`` (e.g. ``qd`` like ``q``).

    Finite (or NaN where ``allow_nan``: an entry left free).  The message
    names both arguments, or the first entry that is not finite.
    """
    v = as_finite_array(name, value, allow_nan=allow_nan)
    if v.shape != tuple(shape):
        raise ValueError(f"`{name}` must have the shape of `{like}`, {tuple(shape)} (one row per "
                         f"path point), got shape {v.shape}")
    return v


def as_vector(name: str, value: Any, labels: Sequence[str], *, item: str = "value",
              per: str = "joint", positive: bool = False, nonnegative: bool = False
              ) -> tuple[float, ...]:
    """Exactly one finite number per label (``len(labels)`` of them), as a tuple of floats.

    Parameters
    ----------
    name : str
        The argument's name, used in error messages.
    value : array_like, 1-D
        What the user passed.
    labels : sequence of str
        What each entry is (``("theta1", "theta2", "d3", "theta4")``); the
        message of a bad entry names its index and its label.
    item, per : str
        Words of the shape message: "`kp` must have one gain per joint (4)".
    positive, nonnegative : bool
        Require every entry > 0 or ≥ 0.

    Raises
    ------
    ValueError
        If ``value`` is not 1-D with ``len(labels)`` finite numbers, or an entry
        is out of the range asked.
    """
    v = as_finite_array(name, value, ndim=1)
    if v.shape != (len(labels),):
        raise ValueError(f"`{name}` must have one {item} per {per} ({len(labels)}), "
                         f"got shape {v.shape}")
    for flag, bad, rule in ((positive, v <= 0, "must be positive"),
                            (nonnegative, v < 0, "must not be negative")):
        if flag and bad.any():
            j = first_bad_index(bad)
            raise ValueError(f"`{name}` {rule}, but `{name}[{j}]` ({labels[j]}) is {v[j]:g}")
    return tuple(float(x) for x in v)


def as_text(name: str, value: Any, hint: str = "") -> str:
    """A non-empty ``str`` (``hint`` says what one looks like, in the message)."""
    if not isinstance(value, str) or not value:
        extra = f" ({hint})" if hint else ""
        raise ValueError(f"`{name}` must be a non-empty string{extra}, got {value!r:.80}")
    return value


def as_path(name: str, value: Any) -> Path:
    """A :class:`~pathlib.Path` from a ``str`` or ``os.PathLike`` (not empty)."""
    if not isinstance(value, (str, os.PathLike)) or not str(value):
        raise ValueError(f"`{name}` must be a path (str or os.PathLike), got {value!r:.80}")
    return Path(value)


def as_folder(name: str, value: Any, purpose: str = "") -> Path:
    """An existing folder as a :class:`~pathlib.Path` (``purpose`` ends the message: "to serve")."""
    path = as_path(name, value)
    if not path.is_dir():
        extra = f" {purpose}" if purpose else ""
        raise ValueError(f"`{name}` must be an existing folder{extra}, got {str(value)!r}")
    return path
