r"""The joint trajectory: a piecewise polynomial with its provenance.

Every method of the course (:mod:`scara_lab.methods`) gives a
:class:`Trajectory`, a :class:`scipy.interpolate.PPoly` of any degree up to
:data:`MAX_DEGREE` whose coefficients ``c[k, i, j]`` multiply
``(t - x[i])**(degree - k)`` for joint ``j``.  Evaluation, derivatives, roots
and integrals are scipy's; what the class adds is where the trajectory came
from (the method's registry name and its parameters), which the controller
files write in their header and time scaling updates.

The helpers below are the one place that checks a trajectory argument and
evaluates segment polynomials in local time, so that limit checks, the
controller files and the controller work for every degree alike.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_trajectory

__all__ = ["Trajectory", "MAX_DEGREE", "check_trajectory", "local_derivative",
           "evaluate_local", "unnamed_method"]

#: The highest polynomial degree the course handles end to end (a quintic:
#: six coefficients per joint and segment).
MAX_DEGREE = 5

#: ``method`` of a trajectory that no registered method made, whatever its degree.
UNKNOWN_METHOD = "piecewise-polynomial"

_DEGREE_NAMES = ("constant", "linear", "quadratic", "cubic", "quartic", "quintic")


def unnamed_method(degree: int) -> str:
    """What a trajectory that no method made calls itself: ``"piecewise-cubic"`` for degree 3.

    (The name a bare coefficient file reads back with, and a file header gets
    for a trajectory without a method.)
    """
    return f"piecewise-{_DEGREE_NAMES[degree]}" if 0 <= degree < len(_DEGREE_NAMES) \
        else UNKNOWN_METHOD


class Trajectory(PPoly):
    """A joint trajectory: a :class:`~scipy.interpolate.PPoly` that knows its method.

    Parameters
    ----------
    c : array_like, shape (degree + 1, segments[, joints])
        Coefficients, highest power first, in each segment's local time.
    x : array_like, shape (segments + 1,)
        Breakpoints, increasing.
    method : str, optional
        The registry name of the method that made it (:mod:`scara_lab.methods`);
        default :func:`unnamed_method` of its degree (``"piecewise-cubic"``).
    parameters : dict, optional
        The method's parameters (end conditions, virtual times, limits…),
        plain numbers and lists, as they go into a file header.
    derivative_order : int
        0 for positions; ``traj.derivative(n)`` keeps the provenance and adds ``n``.
    extrapolate : bool
        As for :class:`~scipy.interpolate.PPoly`.

    Notes
    -----
    Construction goes through ``PPoly.__init__``, which checks the shapes and
    the breakpoints.  scipy's own operations build results with
    ``construct_fast``; :meth:`derivative` and :meth:`antiderivative` carry the
    provenance through, anything else made that way is marked
    ``"piecewise-cubic"`` (or its degree; it no longer is what the method made).

    Examples
    --------
    >>> from scara_lab import natural_spline
    >>> s = natural_spline([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    >>> s.method, s.degree, s.derivative().method, s.derivative().derivative_order
    ('natural', 3, 'natural', 1)
    """

    def __init__(self, c: Any, x: Any, method: str | None = None,
                 parameters: dict[str, Any] | None = None, *, derivative_order: int = 0,
                 extrapolate: bool = True) -> None:
        super().__init__(c, x, extrapolate=extrapolate)
        self._set_provenance(unnamed_method(self.c.shape[0] - 1) if method is None else method,
                             parameters, derivative_order)

    def _set_provenance(self, method: str, parameters: dict[str, Any] | None,
                        derivative_order: int) -> None:
        self.method = str(method)
        self.parameters = dict(parameters or {})
        self.derivative_order = int(derivative_order)

    @classmethod
    def from_coefficients(cls, c: Any, x: Any, method: str | None = None,
                          parameters: dict[str, Any] | None = None) -> "Trajectory":
        """``Trajectory(c, x, method, parameters)``: kept for the course's older code."""
        return cls(c, x, method, parameters)

    @classmethod
    def construct_fast(cls, c, x, extrapolate=None, axis=0):  # noqa: D102 (scipy's)
        # scipy builds derivatives, antiderivatives and conversions through
        # here, without __init__: give them an honest "unknown" provenance.
        self = super().construct_fast(c, x, extrapolate, axis)
        self._set_provenance(unnamed_method(self.c.shape[0] - 1), None, 0)
        return self

    def derivative(self, nu: int = 1) -> "Trajectory":
        """The ``nu``-th derivative, with this trajectory's method and parameters."""
        out = super().derivative(nu)
        out._set_provenance(self.method, self.parameters, self.derivative_order + nu)
        return out

    def antiderivative(self, nu: int = 1) -> "Trajectory":
        """The ``nu``-th antiderivative, with this trajectory's method and parameters."""
        out = super().antiderivative(nu)
        out._set_provenance(self.method, self.parameters, self.derivative_order - nu)
        return out

    # ------------------------------------------------------------------ properties
    @property
    def degree(self) -> int:
        """Polynomial degree of the segments (3 for the cubic splines)."""
        return int(self.c.shape[0] - 1)

    @property
    def duration(self) -> float:
        """Length of the trajectory in s."""
        return float(self.x[-1] - self.x[0])

    @property
    def n_joints(self) -> int:
        """Number of joints (1 for a 1-D trajectory)."""
        return int(np.prod(self.c.shape[2:], dtype=int)) if self.c.ndim > 2 else 1

    @property
    def label(self) -> str:
        """What apps and plots call the method (its registry label, else its name)."""
        from . import methods                         # the registry imports this module
        return methods.get(self.method).label if self.method in methods.names() else self.method

    @property
    def virtual_times(self) -> np.ndarray | None:
        """Times ``(t_a, t_b)`` of the virtual points, for a method that has them."""
        tv = self.parameters.get("t_virtual")
        return None if tv is None else np.asarray(tv, dtype=float)

    @property
    def virtual_positions(self) -> np.ndarray | None:
        """Positions at the virtual points, shape (2[, joints]) (of a position trajectory)."""
        tv = self.virtual_times
        if tv is None or self.derivative_order != 0:
            return None
        return PPoly.__call__(self, tv)

    def __repr__(self) -> str:
        what = self.method + (f", derivative {self.derivative_order}"
                              if self.derivative_order else "")
        return (f"<Trajectory {what}: degree {self.degree}, {self.c.shape[1]} segments, "
                f"{self.n_joints} joints, {self.duration:.6g} s>")


def check_trajectory(traj: Any, name: str = "traj", *, joints: int | None = None,
                     max_degree: int | None = MAX_DEGREE) -> PPoly:
    """``traj`` itself, after checking that the course can use it.

    :func:`scara_lab._validate.as_trajectory` with the course's highest degree
    (:data:`MAX_DEGREE`) as the default bound; breakpoints may repeat (a
    segment of no duration, e.g. scipy's splines with repeated knots, or a
    null move) but not decrease.

    Parameters
    ----------
    traj : PPoly
        A trajectory (any :class:`~scipy.interpolate.PPoly`).
    name : str
        The argument's name in messages.
    joints : int, optional
        The number of joints required (4 for the SCARA).
    max_degree : int or None
        The highest degree accepted (None: any, for computations such as
        exact peaks that work for every degree).

    Raises
    ------
    ValueError
        Not a PPoly, of too high a degree, with the wrong number of joints,
        holding coefficients or breakpoints that are not finite, or with
        breakpoints that decrease.
    """
    return as_trajectory(name, traj, joints=joints, max_degree=max_degree,
                         strictly_increasing=False)


def local_derivative(c: np.ndarray, order: int) -> np.ndarray:
    """Coefficients of the ``order``-th derivative, in the same local-time basis.

    ``c`` has the powers on its first axis, highest first (a PPoly's ``c``);
    the result has ``max(len(c) - order, 1)`` rows.
    """
    k = c.shape[0] - 1                                  # degree
    if order > k:
        return np.zeros((1,) + c.shape[1:])
    powers = np.arange(k, order - 1, -1)                # k, k-1, …, order
    factor = np.ones(powers.size)
    for m in range(order):
        factor *= powers - m                            # k (k-1) … (k-order+1)
    return c[: k + 1 - order] * factor.reshape((-1,) + (1,) * (c.ndim - 1))


def evaluate_local(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Horner's rule over the first axis of ``c`` at local times ``tau`` (broadcast)."""
    out = np.zeros(np.broadcast_shapes(c.shape[1:], np.shape(tau)))
    for row in c:
        out = out * tau + row
    return out
