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

from ..robot.scara import Scara, as_robot
from . import methods
from .trajectory import Trajectory

__all__ = ["plan_trajectory"]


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
