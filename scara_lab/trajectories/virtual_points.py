r"""The "virtual points" solution of section 2 (Sciavicco & Siciliano 1996).

The natural spline (:mod:`.natural`) cannot impose the start and end
velocity: its two free conditions are spent on zero end accelerations.  The
virtual-point solution adds two knots ``t_a`` and ``t_b`` of free position,
inside the first and the last interval (the paper's re-indexing
``t_1, t_2 ≡ t_a, t_3, …, t_n, t_{n+1} ≡ t_b, t_{n+2}``).  In the notation of
:mod:`.natural` (accelerations ``M_k`` at the knots, ``Δ_k = t_{k+1} - t_k``),
imposing the start velocity ``v0`` and acceleration ``a0`` on the first
segment and ``vf``, ``af`` on the last gives the virtual positions as affine
functions of the unknown accelerations there::

    q_2     = q_1     + Δ_1 v0     + Δ_1² a0/3       + Δ_1² M_2/6
    q_{n+1} = q_{n+2} - Δ_{n+1} vf + Δ_{n+1}² af/3   + Δ_{n+1}² M_{n+1}/6

(the paper prints these for rest-to-rest motion only).  Substituting them in
the rows ``R_2 … R_{n+1}`` moves their ``M`` terms to the left-hand side; the
result is the paper's n×n tridiagonal system ``A x = b`` (with its printed
errata corrected, see :mod:`scara_lab.course.symbolic`).  The substitution is
done generally here, so the small cases n = 2 and n = 3, where the paper's
first and last rows collide, come out right without special formulas.

The result is a :class:`~.trajectory.Trajectory` whose breakpoints are the
n + 2 knots; its ``virtual_times`` and ``virtual_positions`` give the two
virtual points.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import solve_banded

from .._validate import as_finite_array, as_path_values, as_per_joint, as_times
from . import methods
from .natural import _coefficients, _second_difference
from .trajectory import Trajectory

__all__ = ["virtual_point_spline", "default_virtual_times"]


def default_virtual_times(t: np.ndarray) -> np.ndarray:
    """Default virtual times: the midpoints of the first and last intervals.

    For n = 2 both virtual points share the one interval; they go to its
    thirds, ``t_1 + Δ/3`` and ``t_1 + 2Δ/3``, which splits it into three equal
    segments.
    """
    t = as_times("t", t)
    if t.size == 2:
        return t[0] + np.array([1.0, 2.0]) * (t[1] - t[0]) / 3.0
    return np.array([0.5 * (t[0] + t[1]), 0.5 * (t[-2] + t[-1])])


def virtual_point_spline(
    t: np.ndarray,
    q: np.ndarray,
    v0: Any = 0.0,
    vf: Any = 0.0,
    a0: Any = 0.0,
    af: Any = 0.0,
    t_virtual: Any = None,
) -> Trajectory:
    r"""The Sciavicco & Siciliano "virtual points" solution of section 2.

    Two knots of free position, the virtual points, are inserted in the
    first and last intervals so that the start and end velocity *and*
    acceleration can be imposed; the n interior accelerations solve a
    tridiagonal system.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.
    v0, vf : float or array_like, shape (joints,)
        Imposed start and end velocities.
    a0, af : float or array_like, shape (joints,)
        Imposed start and end accelerations.
    t_virtual : (t_a, t_b), optional
        Times of the virtual points, strictly inside the first and last
        intervals, ``t_1 < t_a`` and ``t_b < t_n`` (for n = 2 also
        ``t_a < t_b``).  Default: :func:`default_virtual_times`.

    Returns
    -------
    Trajectory
        A cubic PPoly whose breakpoints are the n + 2 knots
        ``t_1, t_a, t_2, …, t_{n-1}, t_b, t_n``, with attributes
        ``virtual_times`` (2,) and ``virtual_positions`` (2[, joints]).

    Raises
    ------
    ValueError
        Bad times or positions, or virtual times outside their interval.

    Notes
    -----
    See the module docstring for the derivation and
    :func:`scara_lab.course.symbolic.compare_with_paper` for the errata of the
    printed system.

    References
    ----------
    L. Sciavicco and B. Siciliano, *Modeling and Control of Robot
    Manipulators*, McGraw-Hill, 1996, section 5.2.

    Examples
    --------
    >>> from scara_lab import virtual_point_spline
    >>> s = virtual_point_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])
    >>> [round(float(s(0.0, nu)), 12) + 0.0 for nu in (1, 2)]
    [0.0, 0.0]
    >>> s.x.size
    5
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    n = t.size
    joints = q.shape[1:]
    v0, vf, a0, af = (as_per_joint(name, v, joints) for name, v in
                      (("v0", v0), ("vf", vf), ("a0", a0), ("af", af)))
    tv = default_virtual_times(t) if t_virtual is None else _check_virtual_times(t, t_virtual)

    # Knots after the paper's re-indexing: t_1, t_a, t_2 … t_{n-1}, t_b, t_n.
    x = np.concatenate([t[:1], tv[:1], t[1:-1], tv[1:], t[-1:]])
    dx = np.diff(x)                                   # Δ_1 … Δ_{n+1}
    d1, dl = dx[0], dx[-1]
    # Positions at the n + 2 knots, with the constant parts of the virtual ones.
    qk = np.empty((n + 2,) + joints)
    qk[0], qk[2:-2], qk[-1] = q[0], q[1:-1], q[-1]
    qk[1] = q[0] + d1 * v0 + d1 * d1 * a0 / 3.0       # q_2 without Δ_1² M_2/6
    qk[-2] = q[-1] - dl * vf + dl * dl * af / 3.0     # q_{n+1} without Δ_{n+1}² M_{n+1}/6
    e_a, e_b = d1 * d1 / 6.0, dl * dl / 6.0

    # Rows R_2 … R_{n+1} for the unknowns M_2 … M_{n+1} (paper's x_1 … x_n).
    ab = np.zeros((3, n))
    ab[0, 1:] = dx[1:-1]                   # super-diagonal: Δ_k
    ab[1] = 2.0 * (dx[:-1] + dx[1:])       # diagonal: 2(Δ_{k-1} + Δ_k)
    ab[2, :-1] = dx[1:-1]                  # sub-diagonal: Δ_{k-1}
    shape = (-1,) + (1,) * len(joints)
    slope = np.diff(qk, axis=0) / dx.reshape(shape)
    rhs = _second_difference(slope)
    # The known end accelerations M_1 = a0 and M_{n+2} = af go to the right.
    rhs[0] -= d1 * a0
    rhs[-1] -= dl * af
    # Substitute q_2 = ... + e_a M_2: R_k's coefficient of q_j times e_a joins
    # column M_2.  q_2 appears in R_2 (as -6/Δ_1 - 6/Δ_2) and R_3 (as 6/Δ_2),
    # which for n = 2 is R_{n+1}, the row of the other virtual point.
    ab[1, 0] += e_a * 6.0 * (1.0 / dx[0] + 1.0 / dx[1])          # a_11: + Δ_1 + Δ_1²/Δ_2
    ab[2, 0] -= e_a * 6.0 / dx[1]                                 # a_21: - Δ_1²/Δ_2
    # q_{n+1} appears in R_{n+1} (-6/Δ_n - 6/Δ_{n+1}) and R_n (6/Δ_n).
    ab[1, -1] += e_b * 6.0 * (1.0 / dx[-1] + 1.0 / dx[-2])        # a_nn: + Δ_{n+1} + Δ_{n+1}²/Δ_n
    ab[0, -1] -= e_b * 6.0 / dx[-2]                               # a_{n-1,n}: - Δ_{n+1}²/Δ_n
    m_inner = solve_banded((1, 1), ab, rhs, overwrite_ab=True, overwrite_b=True,
                           check_finite=False)

    m = np.empty_like(qk)
    m[0], m[1:-1], m[-1] = a0, m_inner, af
    qk[1] += e_a * m[1]
    qk[-2] += e_b * m[-2]
    # Only the four slopes next to the virtual points change.
    for k in {0, 1, n - 1, n}:
        slope[k] = (qk[k + 1] - qk[k]) / dx[k]
    return Trajectory(
        _coefficients(x, qk, m, slope),
        x,
        "virtual",
        {"v0": v0.tolist(), "vf": vf.tolist(), "a0": a0.tolist(), "af": af.tolist(),
         "t_virtual": tv.tolist()},
    )


def _check_virtual_times(t: np.ndarray, t_virtual: Any) -> np.ndarray:
    tv = as_finite_array("t_virtual", t_virtual, ndim=1)
    if tv.shape != (2,):
        raise ValueError(f"`t_virtual` must be two times (t_a, t_b), got shape {tv.shape}")
    ta, tb = tv
    if not t[0] < ta < t[1]:
        raise ValueError(
            f"`t_virtual[0]` = {ta:g} must lie strictly inside the first interval "
            f"({t[0]:g}, {t[1]:g})"
        )
    if not t[-2] < tb < t[-1]:
        raise ValueError(
            f"`t_virtual[1]` = {tb:g} must lie strictly inside the last interval "
            f"({t[-2]:g}, {t[-1]:g})"
        )
    if t.size == 2 and not ta < tb:
        raise ValueError(
            f"with two path points both virtual points share one interval: `t_virtual[0]` = "
            f"{ta:g} must come before `t_virtual[1]` = {tb:g}"
        )
    return tv


methods.register(methods.Method(
    name="virtual",
    label="virtual-point spline",
    build=virtual_point_spline,
    color="C1",
    conditions=(
        methods.Condition("v0", "end", 0.0, "velocity", "start velocity"),
        methods.Condition("vf", "end", 0.0, "velocity", "end velocity"),
        methods.Condition("a0", "end", 0.0, "acceleration", "start acceleration"),
        methods.Condition("af", "end", 0.0, "acceleration", "end acceleration"),
        methods.Condition("t_virtual", "times", None, "time",
                          "times (t_a, t_b) of the two virtual points"),
    ),
    summary="C² cubic spline through two extra knots of free position, so that start and end "
            "velocity and acceleration are imposed (section 2, Sciavicco & Siciliano)",
))
