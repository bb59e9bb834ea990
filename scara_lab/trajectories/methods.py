r"""The registry of trajectory methods: every part of the course reads it.

A :class:`Method` is a piece of data: its registry name, the label that apps
and plots show, the colour of its curves, the function that builds the
trajectory, the conditions it accepts (end or per-point velocities and
accelerations, virtual times, limits) and how its parameters change when
time is stretched.  The planner, the command line, the comparison and
teach-in apps, the plots, time scaling and the controller files look methods
up here instead of naming them, so a method registered at run time goes
end to end with no edit elsewhere.

>>> from scara_lab import methods
>>> methods.names()[:3]
('natural', 'virtual', 'trapezoidal')
>>> methods.get("virtual").label
'virtual-point spline'

Adding a method
---------------
Write its ``build(t, q, **conditions)`` (it may return any scipy
:class:`~scipy.interpolate.PPoly`; the registry attaches the provenance),
describe its conditions, and register it::

    methods.register(methods.Method(
        name="mine", label="my spline", color="C5", build=my_build,
        conditions=(methods.Condition("v0", "end", 0.0, "velocity", "start velocity"),)))

A test or a notebook may also derive one from an existing method with
``dataclasses.replace(methods.get("natural"), name=..., label=..., build=...)``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
from scipy.interpolate import PPoly

from .._validate import as_path_values, as_per_joint, as_times
from .trajectory import Trajectory, check_trajectory

__all__ = ["Method", "Condition", "QUANTITIES", "register", "unregister", "get", "names",
           "all_methods", "accepting"]

#: How a parameter changes when time is stretched by ``s`` about ``t0``
#: (``t' = t0 + s (t - t0)``): absolute times move, durations grow by ``s``,
#: a k-th time derivative shrinks by ``s**k``, the rest stays.
QUANTITIES: Mapping[str, float | None] = {
    "time": None,            # t0 + s (t - t0)
    "duration": 1.0,
    "position": 0.0,
    "velocity": -1.0,
    "acceleration": -2.0,
    "jerk": -3.0,
    "none": 0.0,
}

#: What a condition's value is shaped like.
SHAPES = {
    "end": "a scalar or one value per joint, shape (joints,)",
    "per_point": "one row per path point, shape (n,) or (n, joints); NaN where free",
    "per_joint": "a scalar or one value per joint, shape (joints,)",
    "times": "two times (t_a, t_b)",
}

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_.-]*")


@dataclass(frozen=True)
class Condition:
    """One condition a method accepts.

    Attributes
    ----------
    name : str
        The keyword, e.g. ``"v0"``.
    shape : {"end", "per_point", "per_joint", "times"}
        What the value looks like (:data:`SHAPES`).
    default : object
        The value used when none is given (``None``: free, or computed by
        the method).
    quantity : str
        A key of :data:`QUANTITIES`: how the value changes with time scaling.
    doc : str
        One line for help texts and error messages.
    """

    name: str
    shape: str
    default: Any
    quantity: str
    doc: str = ""

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ValueError(f"`shape` of condition {self.name!r} must be one of "
                             f"{', '.join(SHAPES)}, got {self.shape!r}")
        if self.quantity not in QUANTITIES:
            raise ValueError(f"`quantity` of condition {self.name!r} must be one of "
                             f"{', '.join(QUANTITIES)}, got {self.quantity!r}")

    def check(self, value: Any, n: int, joints: tuple[int, ...]) -> np.ndarray:
        """The value as a float array of its shape, or a ValueError naming the condition."""
        if self.shape in ("end", "per_joint"):
            return as_per_joint(self.name, value, joints)
        if self.shape == "per_point":
            v = as_path_values(self.name, value, n, allow_nan=True)
            try:
                return np.broadcast_to(v.reshape(v.shape + (1,) * (1 + len(joints) - v.ndim)),
                                       (n,) + joints).astype(float)
            except ValueError:
                raise ValueError(f"`{self.name}` must have one column per joint "
                                 f"{joints}, got shape {v.shape}") from None
        v = as_times(self.name, value, min_points=2)
        if v.shape != (2,):
            raise ValueError(f"`{self.name}` must be two times (t_a, t_b), got shape {v.shape}")
        return v


def _scale(value: Any, quantity: str, s: float, t0: float) -> Any:
    power = QUANTITIES.get(quantity, 0.0)
    if value is None or power == 0.0:
        return value
    arr = np.asarray(value, dtype=float)
    out = t0 + s * (arr - t0) if power is None else arr * s**power
    return _plain(out)                    # a free per-point entry stays None, not NaN


@dataclass(frozen=True)
class Method:
    """A way to build a joint trajectory through timed path points.

    Attributes
    ----------
    name : str
        The registry name: one word, as it appears on the command line and in
        the controller files' header.
    label : str
        What apps and plots show.
    build : callable
        ``build(t, q, **conditions)`` (plus ``robot=`` when ``uses_robot``)
        returning a :class:`~scipy.interpolate.PPoly` of degree ≤ 5.
    conditions : tuple of Condition
        The conditions it accepts.
    color : str
        A matplotlib colour for its curves.
    parameter_quantities : mapping
        How provenance parameters that are not conditions change with time
        scaling (keys of :data:`QUANTITIES`, e.g. ``{"durations": "duration"}``).
    uses_robot : bool
        ``build`` takes the robot (e.g. for its limits).
    interpolates : bool
        The trajectory passes through every path point at its time.
    summary : str
        One line on what it is (help texts, the README).
    """

    name: str
    label: str
    build: Callable[..., PPoly]
    conditions: tuple[Condition, ...] = ()
    color: str = "C7"
    parameter_quantities: Mapping[str, str] = field(default_factory=dict)
    uses_robot: bool = False
    interpolates: bool = True
    summary: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.fullmatch(self.name):
            raise ValueError(f"a method's `name` must be one word (letters, digits, _ . -), "
                             f"got {self.name!r}")
        if not callable(self.build):
            raise ValueError(f"method {self.name!r}: `build` must be callable, got "
                             f"{type(self.build).__name__}")
        conditions = tuple(self.conditions)
        for c in conditions:
            if not isinstance(c, Condition):
                raise ValueError(f"method {self.name!r}: `conditions` must hold Condition "
                                 f"objects, got {type(c).__name__}")
        object.__setattr__(self, "conditions", conditions)
        for key, quantity in self.parameter_quantities.items():
            if quantity not in QUANTITIES:
                raise ValueError(f"method {self.name!r}: parameter {key!r} has quantity "
                                 f"{quantity!r}; valid {', '.join(QUANTITIES)}")

    @property
    def condition_names(self) -> tuple[str, ...]:
        """The keywords it accepts."""
        return tuple(c.name for c in self.conditions)

    def accepts(self, name: str) -> bool:
        """Whether ``name`` is one of its conditions."""
        return name in self.condition_names

    def condition(self, name: str) -> Condition:
        """The condition called ``name`` (a ValueError listing the accepted ones)."""
        for c in self.conditions:
            if c.name == name:
                return c
        raise ValueError(self._refusal(name))

    def _refusal(self, name: str) -> str:
        takes = ", ".join(f"`{n}`" for n in self.condition_names) or "no conditions"
        others = [m.name for m in all_methods() if m.accepts(name)]
        hint = (f"; only the {' and '.join(repr(o) for o in others)} method"
                f"{'s take' if len(others) > 1 else ' takes'} it") if others else ""
        return f"`{name}`: the {self.name!r} method ({self.label}) takes {takes}{hint}"

    def __call__(self, t: Any, q: Any, robot: Any = None, **conditions: Any) -> Trajectory:
        """Build the trajectory through ``(t, q)`` and attach its provenance.

        Conditions given as ``None`` take their default.  A condition the
        method does not accept is a ValueError that names the methods that do.
        """
        t = as_times("t", t)
        q = as_path_values("q", q, t.size)
        given = {k: v for k, v in conditions.items() if v is not None}
        for name in given:
            if not self.accepts(name):
                raise ValueError(self._refusal(name))
        kwargs = dict(given)
        if self.uses_robot:
            kwargs["robot"] = robot
        result = check_trajectory(self.build(t, q, **kwargs), f"the {self.name!r} method's result")
        parameters = {k: _plain(v) for k, v in given.items()}
        parameters.update(getattr(result, "parameters", None) or {})
        return Trajectory(result.c, result.x, self.name, parameters)

    def scale_parameters(self, parameters: Mapping[str, Any], s: float,
                         t0: float) -> dict[str, Any]:
        """``parameters`` of a trajectory stretched ``s`` times about ``t0``.

        Conditions scale by their quantity, other parameters by
        ``parameter_quantities``; anything not described stays as it is.
        """
        quantities = {c.name: c.quantity for c in self.conditions}
        quantities.update(self.parameter_quantities)
        return {k: _scale(v, quantities.get(k, "none"), s, t0) for k, v in parameters.items()}


def _plain(value: Any) -> Any:
    """A JSON-able copy of a condition's value (lists of floats, NaN as None)."""
    if isinstance(value, (str, bool, int, float)) or value is None:
        return value
    arr = np.asarray(value, dtype=float)
    return np.where(np.isnan(arr), None, arr).tolist() if np.isnan(arr).any() else arr.tolist()


# ----------------------------------------------------------------------------- the registry
_REGISTRY: dict[str, Method] = {}


def register(method: Method, *, replace: bool = False) -> Method:
    """Add ``method`` to the registry and return it.

    Parameters
    ----------
    method : Method
    replace : bool
        Allow replacing a method of the same name (e.g. when a notebook cell
        that registers one runs again).

    Raises
    ------
    ValueError
        Not a Method, or its name is taken (and ``replace`` is False).
    """
    if not isinstance(method, Method):
        raise ValueError(f"`method` must be a scara_lab.methods.Method, got "
                         f"{type(method).__name__}")
    if method.name in _REGISTRY and not replace:
        raise ValueError(f"a method called {method.name!r} is already registered "
                         f"({_REGISTRY[method.name].label}); choose another name or pass "
                         f"replace=True")
    _REGISTRY[method.name] = method
    return method


def unregister(name: str) -> Method:
    """Remove the method called ``name`` and return it (a ValueError if unknown)."""
    method = get(name)
    del _REGISTRY[name]
    return method


def get(name: Any) -> Method:
    """The method called ``name``.

    Raises
    ------
    ValueError
        An unknown name, listing the registered ones.
    """
    if isinstance(name, Method):
        return name
    try:
        return _REGISTRY[name]
    except (KeyError, TypeError):
        raise ValueError(f"`method` must be one of {', '.join(map(repr, _REGISTRY))}; "
                         f"got {name!r:.80}") from None


def names() -> tuple[str, ...]:
    """Registered method names, in registration order."""
    return tuple(_REGISTRY)


def all_methods() -> tuple[Method, ...]:
    """Registered methods, in registration order."""
    return tuple(_REGISTRY.values())


def accepting(condition: str) -> tuple[str, ...]:
    """Names of the registered methods that accept ``condition``."""
    return tuple(m.name for m in _REGISTRY.values() if m.accepts(condition))
