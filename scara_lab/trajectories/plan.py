r"""Planning: a joint path to a trajectory by a registered method (sections 1-3).

The offline tool of section 3 takes the points the user placed, turns them
into joint positions by inverse kinematics (:func:`scara_lab.joint_path`) and
interpolates them with the method chosen.  The methods are those of the
registry, :mod:`scara_lab.methods`: the natural spline and the virtual-point
spline of section 2, the trapezoidal moves the robot shipped with
(section 1), and any method registered later.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..robot.scara import Scara, as_robot
from . import methods
from .trajectory import Trajectory

__all__ = ["plan_trajectory", "END_CONDITIONS", "per_point_condition", "honoured_points",
           "point_conditions"]

#: The end conditions that stand for a path's first and last point, by quantity.
END_CONDITIONS = {"velocity": ("v0", "vf"), "acceleration": ("a0", "af")}


def plan_trajectory(t: Any, q: Any, method: str = "virtual", robot: Scara | None = None,
                    **conditions: Any) -> Trajectory:
    """The joint trajectory through the path points by a registered method.

    Parameters
    ----------
    t : array_like, shape (n,)
        Times of the points.
    q : array_like, shape (n, 4)
        Joint positions at the points (e.g. from :func:`scara_lab.joint_path`).
    method : str
        A name of :func:`scara_lab.methods.names`: ``"virtual"`` (rest to
        rest unless ``v0``/``vf``/``a0``/``af`` say otherwise), ``"natural"``
        (end velocities left to the data), ``"trapezoidal"`` (stops at every
        point, within the robot's limits), …
    robot : Scara, optional
        Passed to the methods that use it (the trapezoidal moves' limits).
    **conditions
        The method's conditions (:attr:`Method.conditions`); ``None`` means
        "not given".

    Raises
    ------
    ValueError
        An unknown method (listing the registered ones), or a condition the
        method does not take (naming the methods that do).

    Examples
    --------
    >>> import scara_lab as sl
    >>> path = sl.example_path()
    >>> q = sl.joint_path(path.t, path.poses)
    >>> sl.plan_trajectory(path.t, q, "natural").method
    'natural'
    """
    m = methods.get(method)
    return m(t, q, robot=as_robot(robot), **conditions)


# ----------------------------------------------------------------------------- per-point rates
# Section 3: "velocidade e/ou aceleração em cada ponto do caminho, conforme a técnica de
# interpolação escolhida" — which points a method honours is read from its conditions.
def per_point_condition(method: Any, quantity: str) -> str | None:
    """The name of the method's per-point condition of ``quantity`` (``"qd"``, ``"qdd"``), or None."""
    for c in methods.get(method).conditions:
        if c.shape == "per_point" and c.quantity == quantity:
            return c.name
    return None


def honoured_points(method: Any, quantity: str, n: int) -> np.ndarray:
    """Which of ``n`` path points can be given a ``quantity`` ("velocity", "acceleration").

    Every point for a method with a per-point condition of it (``qd``,
    ``qdd``); the first and the last for one that takes the end conditions
    (``v0``/``vf``, ``a0``/``af``); none otherwise.
    """
    m = methods.get(method)
    out = np.zeros(n, dtype=bool)
    if per_point_condition(m, quantity) is not None:
        out[:] = True
    elif all(m.accepts(k) for k in END_CONDITIONS[quantity]):
        out[[0, -1]] = True
    return out


def point_conditions(method: Any, qd: Any = None, qdd: Any = None) -> dict[str, Any]:
    """The method's conditions from joint velocities / accelerations given per point.

    Parameters
    ----------
    method : str or Method
    qd, qdd : array_like, shape (n, joints), optional
        Joint rates per path point, NaN rows where free.

    Returns
    -------
    dict
        ``{"qd": qd}`` (NaN rows free) for a method that takes them at every
        point, ``{"v0": qd[0], "vf": qd[-1]}`` (the given ends only) for one
        with end conditions; the same for ``qdd`` / ``a0``, ``af``.  Rows a
        method cannot honour are left out: refuse them first where that
        matters (:func:`honoured_points`).
    """
    m = methods.get(method)
    out: dict[str, Any] = {}
    for quantity, values in (("velocity", qd), ("acceleration", qdd)):
        if values is None:
            continue
        values = np.asarray(values, dtype=float)
        given = ~np.isnan(values.reshape(values.shape[0], -1)).any(axis=1)
        if not given.any():
            continue
        name = per_point_condition(m, quantity)
        if name is not None:
            out[name] = values
        elif all(m.accepts(k) for k in END_CONDITIONS[quantity]):
            for key, row in zip(END_CONDITIONS[quantity], (0, -1)):
                if given[row]:
                    out[key] = values[row]
    return out
