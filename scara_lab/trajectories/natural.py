r"""The "natural solution" of section 2: the C² cubic spline with zero end accelerations.

The paper credits it to Chapra & Canale (1992), Sedgewick (1983) and Qiulin &
Davies (1987) and does not print it.  It and the virtual-point solution
(:mod:`.virtual_points`) are written in terms of the accelerations ``M_k`` at the knots (section 2
of the paper, after Sciavicco & Siciliano 1996).  With ``Δ_k = t_{k+1} - t_k``
the cubic on segment ``k`` whose second derivative is linear (the paper's
eq. (2), printed with ``(t - t_{k+1})`` where ``(t - t_k)`` is meant) is, in
local time ``τ = t - t_k``::

    P_k(τ) = (M_{k+1} - M_k)/(6 Δ_k) τ³ + M_k/2 τ² + s_k τ + q_k
    s_k    = (q_{k+1} - q_k)/Δ_k - Δ_k (2 M_k + M_{k+1})/6

which is the paper's eq. (4) expanded about ``t_k``.  Velocity continuity at
an interior knot ``k`` gives one tridiagonal row::

    Δ_{k-1} M_{k-1} + 2 (Δ_{k-1} + Δ_k) M_k + Δ_k M_{k+1}
        = 6 [(q_{k+1} - q_k)/Δ_k - (q_k - q_{k-1})/Δ_{k-1}]          (R_k)

The virtual-point solution adds two knots ``t_a`` and ``t_b`` of free
position.  Imposing the start velocity ``v0`` and acceleration ``a0`` on the
first segment and ``vf``, ``af`` on the last gives the virtual positions as
affine functions of the unknown accelerations there::

    q_2     = q_1     + Δ_1 v0     + Δ_1² a0/3       + Δ_1² M_2/6
    q_{n+1} = q_{n+2} - Δ_{n+1} vf + Δ_{n+1}² af/3   + Δ_{n+1}² M_{n+1}/6

(the paper prints these for rest-to-rest motion only).  Substituting them in
the rows ``R_2 … R_{n+1}`` moves their ``M`` terms to the left-hand side; the
result is the paper's n×n tridiagonal system ``A x = b`` (with its printed
errata corrected, see :mod:`scara_lab.course.symbolic`).  The substitution is done
generally here, so the small cases n = 2 and n = 3, where the paper's first
and last rows collide, come out right without special formulas.

Every result is a :class:`scipy.interpolate.PPoly` (a :class:`Trajectory`):
breakpoints ``x``, coefficients ``c[k, i, j]`` of ``(t - x[i])**(3 - k)`` for
joint ``j``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded

from .._validate import as_path_values, as_times
from . import methods
from .trajectory import Trajectory

__all__ = ["natural_spline"]


def _coefficients(x: np.ndarray, q: np.ndarray, m: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Local-time cubic coefficients from knot positions ``q`` and accelerations ``m``.

    The paper's eq. (4) expanded about the segment start; ``slope`` is
    ``diff(q) / Δ``.  Arrays have the knot axis first and any joint axes after
    it.  Written with ``out=`` so that 10^5 points make no large temporaries.
    """
    dx = np.diff(x).reshape((-1,) + (1,) * (q.ndim - 1))
    c = np.empty((4, x.size - 1) + q.shape[1:])
    np.subtract(m[1:], m[:-1], out=c[0])
    c[0] /= 6.0 * dx                                  # (M_{k+1} - M_k) / (6 Δ_k)
    np.multiply(m[:-1], 0.5, out=c[1])                # M_k / 2
    np.multiply(m[:-1], 2.0, out=c[3])                # c[3] as scratch: 2 M_k + M_{k+1}
    c[3] += m[1:]
    c[3] *= dx / 6.0
    np.subtract(slope, c[3], out=c[2])                # s_k
    c[3] = q[:-1]                                     # q_k
    return c


def _second_difference(slope: np.ndarray) -> np.ndarray:
    """``6 (s_k - s_{k-1})``, the right-hand side of the rows R_k.

    Built in Fortran order, the layout LAPACK's tridiagonal solver works in,
    so that ``solve_banded`` does not copy it.
    """
    rhs = np.empty((slope.shape[0] - 1,) + slope.shape[1:], order="F")
    np.subtract(slope[1:], slope[:-1], out=rhs)
    rhs *= 6.0
    return rhs


def natural_spline(t: np.ndarray, q: np.ndarray) -> Trajectory:
    r"""The "natural solution": the C² cubic spline with zero end accelerations.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times of the path points, n ≥ 2.
    q : array_like, shape (n,) or (n, joints)
        Joint positions at the path points.

    Returns
    -------
    Trajectory
        A cubic PPoly with breakpoints ``t``.  Its end velocities are whatever
        the data give: the natural spline does not control them.

    Notes
    -----
    The interior accelerations solve the rows ``R_k`` (module docstring) for
    k = 2 … n-1 with ``M_1 = M_n = 0``; for n = 2 the spline is the straight
    line through the two points.  Equal to
    ``scipy.interpolate.CubicSpline(t, q, bc_type="natural")``.

    Examples
    --------
    >>> import numpy as np
    >>> from scara_lab import natural_spline
    >>> s = natural_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    >>> float(s(1.0)), float(s(0.0, 2))
    (1.0, 0.0)
    """
    t = as_times("t", t)
    q = as_path_values("q", q, t.size)
    n = t.size
    dt = np.diff(t)
    m = np.zeros_like(q)
    slope = np.diff(q, axis=0) / dt.reshape((-1,) + (1,) * (q.ndim - 1))
    if n > 2:
        ab = np.zeros((3, n - 2))
        # R_k, k = 2..n-1: sub-diagonal Δ_{k-1}, diagonal 2(Δ_{k-1} + Δ_k), super-diagonal Δ_k.
        ab[0, 1:] = dt[1:-1]
        ab[1] = 2.0 * (dt[:-1] + dt[1:])
        ab[2, :-1] = dt[1:-1]
        rhs = _second_difference(slope)
        m[1:-1] = solve_banded((1, 1), ab, rhs, overwrite_ab=True, overwrite_b=True,
                               check_finite=False)
    return Trajectory(_coefficients(t, q, m, slope), t, "natural")


methods.register(methods.Method(
    name="natural",
    label="natural spline",
    build=natural_spline,
    color="C0",
    summary="C² cubic spline, zero end accelerations, end velocities left to the data "
            "(section 2)",
))
