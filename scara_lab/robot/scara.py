"""The 4-axis SCARA of the paper's Figure 1: parameters, kinematics, workspace.

Joint vector ``q = (θ1, θ2, d3, θ4)`` in rad, rad, m, rad; Cartesian pose
``p = (x, y, z, φ)`` in m and rad.  Shoulder (θ1) and elbow (θ2) turn about
vertical axes, the quill (d3) slides along z and the wrist (θ4) turns the
tool, so that::

    x = l1 cos θ1 + l2 cos(θ1 + θ2)
    y = l1 sin θ1 + l2 sin(θ1 + θ2)
    z = d3                      (the quill's height above its lowest position)
    φ = θ1 + θ2 + θ4            (the tool's angle about z)

The paper gives no numbers for its robot ("Inter"); the defaults below are
illustrative values for a mid-size industrial SCARA with 0.6 m reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from .._validate import as_choice, as_finite_array

__all__ = ["Scara", "UnreachableError", "JOINT_NAMES", "JOINT_UNITS", "POSE_NAMES", "as_robot",
           "SINGULARITY_SIN"]

JOINT_NAMES = ("theta1", "theta2", "d3", "theta4")
JOINT_UNITS = ("rad", "rad", "m", "rad")
POSE_NAMES = ("x", "y", "z", "phi")

Elbow = Literal["right", "left"]


class UnreachableError(ValueError):
    """A Cartesian pose the robot cannot reach (names the point and the reason).

    Attributes
    ----------
    point : int or tuple of int or None
        Index of the offending point (as in the message), when there is one,
        so that a caller can name the line of a file it came from.
    """

    def __init__(self, message: str, point: int | tuple[int, ...] | None = None) -> None:
        super().__init__(message)
        self.point = point


#: The planar Jacobian of a SCARA is singular where ``sin θ2 = 0`` (arm
#: stretched or folded).  Below this ``|sin θ2|`` (0.57° from it) a tool
#: velocity needs joint rates about 1/(l2 |sin θ2|) > 360 per m/s: refused.
SINGULARITY_SIN = 1e-2


def _default_joint_limits() -> np.ndarray:
    return np.array([[-2.5, 2.5], [-2.6, 2.6], [0.0, 0.20], [-2 * np.pi, 2 * np.pi]])


@dataclass(eq=False)
class Scara:
    """Parameters and kinematics of a 4-axis SCARA.

    Parameters
    ----------
    l1, l2 : float
        Lengths of the shoulder and elbow links, in m.
    joint_limits : array_like, shape (4, 2)
        Minimum and maximum of each joint (rad, rad, m, rad).
    velocity_limits : array_like, shape (4,)
        Largest joint speeds (rad/s, rad/s, m/s, rad/s).
    acceleration_limits : array_like, shape (4,)
        Largest joint accelerations (rad/s², rad/s², m/s², rad/s²).

    Notes
    -----
    The defaults are illustrative (the paper gives none): a 0.325 m + 0.275 m
    arm, ±143° shoulder, ±149° elbow, a 0.2 m quill stroke and ±360° wrist,
    with speeds and accelerations of the order of a mid-size industrial SCARA.

    Examples
    --------
    >>> import numpy as np
    >>> from scara_lab import Scara
    >>> robot = Scara()
    >>> pose = np.array([0.4, 0.2, 0.1, 0.3])
    >>> bool(np.allclose(robot.fk(robot.ik(pose)), pose))
    True
    """

    l1: float = 0.325
    l2: float = 0.275
    joint_limits: np.ndarray = field(default_factory=_default_joint_limits)
    velocity_limits: np.ndarray = field(default_factory=lambda: np.array([3.0, 5.0, 1.0, 8.0]))
    acceleration_limits: np.ndarray = field(
        default_factory=lambda: np.array([12.0, 20.0, 6.0, 40.0])
    )

    def __post_init__(self) -> None:
        for name in ("l1", "l2"):
            value = float(as_finite_array(name, getattr(self, name), ndim=0))
            if value <= 0:
                raise ValueError(f"`{name}` must be a positive length in m, got {value}")
            setattr(self, name, value)
        lim = as_finite_array("joint_limits", self.joint_limits, ndim=2)
        if lim.shape != (4, 2):
            raise ValueError(f"`joint_limits` must have shape (4, 2), got {lim.shape}")
        bad = lim[:, 0] >= lim[:, 1]
        if bad.any():
            j = int(np.argmax(bad))
            raise ValueError(
                f"`joint_limits[{j}]` must be (min, max) with min < max, got {tuple(lim[j])}"
            )
        if not (0 <= lim[1, 1] <= np.pi and -np.pi <= lim[1, 0] <= 0):
            raise ValueError(
                "`joint_limits[1]` (the elbow) must lie within [-pi, pi] and include 0, "
                f"got {tuple(lim[1])}"
            )
        self.joint_limits = lim
        for name in ("velocity_limits", "acceleration_limits"):
            v = as_finite_array(name, getattr(self, name), ndim=1)
            if v.shape != (4,) or np.any(v <= 0):
                raise ValueError(f"`{name}` must be 4 positive numbers, got {v.tolist()}")
            setattr(self, name, v)

    def __eq__(self, other: object) -> bool:
        """Same link lengths and limits (the dataclass's own ``==`` compared arrays)."""
        if not isinstance(other, Scara):
            return NotImplemented
        return self.parameters() == other.parameters()

    # ------------------------------------------------------------------ kinematics
    def fk(self, q: np.ndarray) -> np.ndarray:
        """Forward kinematics: joints ``(..., 4)`` to poses ``(..., 4)``."""
        q = as_finite_array("q", q)
        if q.shape[-1:] != (4,):
            raise ValueError(f"`q` must end in 4 joint values (θ1, θ2, d3, θ4), got shape {q.shape}")
        t1, t2, d3, t4 = np.moveaxis(q, -1, 0)
        x = self.l1 * np.cos(t1) + self.l2 * np.cos(t1 + t2)
        y = self.l1 * np.sin(t1) + self.l2 * np.sin(t1 + t2)
        return np.stack([x, y, d3, t1 + t2 + t4], axis=-1)

    def ik(self, pose: np.ndarray, elbow: Elbow = "right", check_limits: bool = True) -> np.ndarray:
        """Inverse kinematics: poses ``(..., 4)`` to joints ``(..., 4)``.

        Parameters
        ----------
        pose : array_like, shape (..., 4)
            ``(x, y, z, φ)`` in m, m, m, rad.
        elbow : {"right", "left"}
            The elbow branch.  ``"right"``: seen from above, the elbow lies to
            the right of the line from the base to the tool (θ2 ≥ 0);
            ``"left"``: to its left (θ2 ≤ 0).
        check_limits : bool
            Raise when a solution lies beyond a joint limit.

        Returns
        -------
        q : ndarray, shape (..., 4)
            θ1 and θ4 wrapped to (-π, π].

        Raises
        ------
        UnreachableError
            Naming the first unreachable point: outside the reachable annulus,
            z outside the stroke, or beyond a joint limit.
        """
        as_choice("elbow", elbow, ("right", "left"))
        p = as_finite_array("pose", pose)
        if p.shape[-1:] != (4,):
            raise ValueError(f"`pose` must end in 4 values (x, y, z, φ), got shape {p.shape}")
        self.check_reach(p, elbow, check_limits=check_limits)
        x, y, z, phi = np.moveaxis(p, -1, 0)
        c2 = (x * x + y * y - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        t2 = np.arccos(np.clip(c2, -1.0, 1.0))
        if elbow == "left":
            t2 = -t2
        t1 = np.arctan2(y, x) - np.arctan2(self.l2 * np.sin(t2), self.l1 + self.l2 * np.cos(t2))
        t1 = _wrap(t1)
        t4 = _wrap(phi - t1 - t2)
        q = np.stack([t1, t2, z, t4], axis=-1)
        if check_limits:
            self.check_joint_limits(q, what="point")
        return q

    def check_reach(self, pose: np.ndarray, elbow: Elbow = "right",
                    check_limits: bool = True) -> None:
        """Raise :class:`UnreachableError` for the first pose outside the reachable xy annulus.

        Parameters
        ----------
        pose : array_like, shape (..., 4) or (..., 2)
            Poses ``(x, y, z, φ)``, or only their ``(x, y)``, in m.
        elbow : {"right", "left"}
            The branch whose elbow limit sets the inner radius.
        check_limits : bool
            With the limits, the annulus this branch's elbow limit allows
            (``0.1676 m ≤ r ≤ 0.6 m`` for the default robot, :attr:`reach`);
            without, the geometry's ``|l1 - l2| ≤ r ≤ l1 + l2``.
        """
        as_choice("elbow", elbow, ("right", "left"))
        p = as_finite_array("pose", pose)
        if p.shape[-1:] not in ((4,), (2,)):
            raise ValueError(f"`pose` must end in 4 values (x, y, z, φ) or in (x, y), "
                             f"got shape {p.shape}")
        x, y = p[..., 0], p[..., 1]
        r2 = x * x + y * y
        c2 = (r2 - self.l1**2 - self.l2**2) / (2 * self.l1 * self.l2)
        # The annulus the tool reaches: the geometry alone gives |l1 - l2| ≤ r ≤ l1 + l2;
        # with the limits checked, the elbow's limit on this branch keeps it further out.
        c2_max = 1.0
        if check_limits:
            lim = self.joint_limits[1, 1] if elbow == "right" else -self.joint_limits[1, 0]
            c2_min = float(np.cos(min(lim, np.pi)))
        else:
            c2_min = -1.0
        outside = (c2 > c2_max + 1e-12) | (c2 < c2_min - 1e-12)
        if outside.any():
            i = _index(outside)
            r = float(np.sqrt(r2[i]))
            r_min = np.sqrt(self.l1**2 + self.l2**2 + 2 * self.l1 * self.l2 * c2_min)
            why = ""
            # Inside the hole the elbow's limit leaves (not beyond l1 + l2): say why.
            if check_limits and abs(self.l1 - self.l2) <= r < r_min:
                why = (f" (the elbow's limit of {lim:.4g} rad keeps the tool at least "
                       f"{r_min:.4g} m from the base)")
            raise UnreachableError(
                f"point {_fmt(i)} (x={float(x[i]):.4g} m, y={float(y[i]):.4g} m) is outside the "
                f"reachable annulus: r = {r:.4g} m, valid {r_min:.4g} m ≤ r ≤ "
                f"{self.l1 + self.l2:.4g} m{why}", point=_point(i)
            )

    # ------------------------------------------------------------------ differential kinematics
    def jacobian(self, q: np.ndarray) -> np.ndarray:
        r"""The Jacobian ``J(q) = ∂(x, y, z, φ)/∂(θ1, θ2, d3, θ4)``, shape (..., 4, 4).

        Differentiating the kinematics of the module docstring::

            ẋ = -(l1 s1 + l2 s12) θ̇1 - l2 s12 θ̇2
            ẏ =  (l1 c1 + l2 c12) θ̇1 + l2 c12 θ̇2
            ż = ḋ3,   φ̇ = θ̇1 + θ̇2 + θ̇4

        Its determinant is ``l1 l2 sin θ2``.
        """
        q = self._joints("q", q)
        t1, t2 = q[..., 0], q[..., 1]
        s1, c1 = np.sin(t1), np.cos(t1)
        s12, c12 = np.sin(t1 + t2), np.cos(t1 + t2)
        J = np.zeros(q.shape[:-1] + (4, 4))
        J[..., 0, 0] = -(self.l1 * s1 + self.l2 * s12)
        J[..., 0, 1] = -self.l2 * s12
        J[..., 1, 0] = self.l1 * c1 + self.l2 * c12
        J[..., 1, 1] = self.l2 * c12
        J[..., 2, 2] = 1.0
        J[..., 3, [0, 1, 3]] = 1.0
        return J

    def jacobian_rate(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """``J̇(q, q̇)``, the time derivative of :meth:`jacobian`, shape (..., 4, 4)."""
        q, qd = self._joints("q", q), self._joints("qd", qd)
        t1, t2 = q[..., 0], q[..., 1]
        w1, w12 = qd[..., 0], qd[..., 0] + qd[..., 1]
        c1, s1 = np.cos(t1), np.sin(t1)
        c12, s12 = np.cos(t1 + t2), np.sin(t1 + t2)
        Jd = np.zeros(np.broadcast_shapes(q.shape, qd.shape)[:-1] + (4, 4))
        Jd[..., 0, 0] = -(self.l1 * c1 * w1 + self.l2 * c12 * w12)
        Jd[..., 0, 1] = -self.l2 * c12 * w12
        Jd[..., 1, 0] = -(self.l1 * s1 * w1 + self.l2 * s12 * w12)
        Jd[..., 1, 1] = -self.l2 * s12 * w12
        return Jd

    def joint_velocity(self, q: np.ndarray, pose_velocity: np.ndarray,
                       what: str = "the configuration") -> np.ndarray:
        r"""Joint rates ``q̇ = J⁻¹ ṗ`` that give the tool velocity ``ṗ = (ẋ, ẏ, ż, φ̇)`` at ``q``.

        Parameters
        ----------
        q : array_like, shape (4,)
            The joint positions.
        pose_velocity : array_like, shape (4,)
            ``(ẋ, ẏ, ż, φ̇)`` in m/s and rad/s.
        what : str
            How a message names ``q`` (e.g. ``"point 3"``).

        Raises
        ------
        ValueError
            Near a singular configuration (arm stretched or folded,
            ``|sin θ2| <`` :data:`SINGULARITY_SIN`) when the planar tool velocity
            is not zero: no joint rates of sensible size give it there.
        """
        q = self._joints("q", q, ndim=1)
        p = self._joints("pose_velocity", pose_velocity, ndim=1)
        self._check_regular(q, p, what)
        return np.linalg.solve(self.jacobian(q), p)

    def joint_acceleration(self, q: np.ndarray, qd: np.ndarray, pose_acceleration: np.ndarray,
                           what: str = "the configuration") -> np.ndarray:
        r"""Joint accelerations ``q̈ = J⁻¹ (p̈ − J̇ q̇)`` for the tool acceleration ``p̈`` at ``(q, q̇)``.

        Raises
        ------
        ValueError
            Near a singular configuration, as :meth:`joint_velocity`.
        """
        q = self._joints("q", q, ndim=1)
        qd = self._joints("qd", qd, ndim=1)
        a = self._joints("pose_acceleration", pose_acceleration, ndim=1)
        rhs = a - self.jacobian_rate(q, qd) @ qd
        self._check_regular(q, rhs, what)
        return np.linalg.solve(self.jacobian(q), rhs)

    def _check_regular(self, q: np.ndarray, planar: np.ndarray, what: str) -> None:
        if abs(np.sin(q[1])) < SINGULARITY_SIN and np.any(planar[:2] != 0):
            raise ValueError(f"{what}: θ2 = {q[1]:.4g} rad is (near) a singular configuration "
                             f"(|sin θ2| < {SINGULARITY_SIN:g}, the arm stretched or folded): no "
                             f"joint rates of sensible size give a planar tool velocity there")

    def _joints(self, name: str, value: Any, ndim: int | None = None) -> np.ndarray:
        v = as_finite_array(name, value, ndim=ndim)
        if v.shape[-1:] != (4,):
            raise ValueError(f"`{name}` must be 4 values (θ1, θ2, d3, θ4 or x, y, z, φ), "
                             f"got shape {v.shape}")
        return v

    def check_joint_limits(self, q: np.ndarray, what: str = "point") -> None:
        """Raise :class:`UnreachableError` for the first joint value beyond its limit."""
        q = np.asarray(q, dtype=float)
        lo, hi = self.joint_limits[:, 0], self.joint_limits[:, 1]
        tol = 1e-12
        bad = (q < lo - tol) | (q > hi + tol)
        if bad.any():
            idx = np.argwhere(bad)[0]
            *pt, j = (int(v) for v in idx)
            val = float(q[tuple(idx)])
            unit = JOINT_UNITS[j]
            if j == 2:
                reason = f"z = {val:.4g} m is outside the stroke [{lo[2]:.4g}, {hi[2]:.4g}] m"
            else:
                reason = (
                    f"{JOINT_NAMES[j]} = {val:.4g} {unit} is beyond its joint limit "
                    f"[{lo[j]:.4g}, {hi[j]:.4g}] {unit}"
                )
            where = f"{what} {_fmt(tuple(pt))}"
            raise UnreachableError(f"{where}: {reason}", point=_point(tuple(pt)))

    # ------------------------------------------------------------------ workspace
    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius of the reachable xy annulus, elbow limits included.

        The inner radius is that of the branch whose elbow limit is smaller
        (both branches have the same one for symmetric limits).
        """
        t2max = min(abs(self.joint_limits[1, 0]), abs(self.joint_limits[1, 1]))
        r_min = np.sqrt(self.l1**2 + self.l2**2 + 2 * self.l1 * self.l2 * np.cos(t2max))
        return float(r_min), self.l1 + self.l2

    @property
    def z_stroke(self) -> tuple[float, float]:
        """Lowest and highest z of the quill, in m."""
        return float(self.joint_limits[2, 0]), float(self.joint_limits[2, 1])

    def workspace_outline(self, elbow: Elbow = "right", n: int = 200) -> np.ndarray:
        """Closed xy outline of the region one elbow branch reaches (Figure 2, left).

        The image of the boundary of the (θ1, θ2) joint-limit rectangle of
        that branch; the map is one-to-one on a branch, so this is the exact
        outline of the reachable region.

        Returns
        -------
        xy : ndarray, shape (4 n + 1, 2)
        """
        lo, hi = self.joint_limits[:2, 0], self.joint_limits[:2, 1]
        t2a, t2b = (0.0, hi[1]) if elbow == "right" else (lo[1], 0.0)
        s = np.linspace(0.0, 1.0, n, endpoint=False)
        edges = [
            (lo[0] + (hi[0] - lo[0]) * s, np.full(n, t2a)),
            (np.full(n, hi[0]), t2a + (t2b - t2a) * s),
            (hi[0] - (hi[0] - lo[0]) * s, np.full(n, t2b)),
            (np.full(n, lo[0]), t2b - (t2b - t2a) * s),
        ]
        t1 = np.concatenate([e[0] for e in edges] + [[lo[0]]])
        t2 = np.concatenate([e[1] for e in edges] + [[t2a]])
        q = np.stack([t1, t2, np.zeros_like(t1), np.zeros_like(t1)], axis=-1)
        return self.fk(q)[:, :2]

    def is_reachable(self, pose: np.ndarray, elbow: Elbow = "right") -> np.ndarray:
        """Boolean mask: which poses ``(..., 4)`` this elbow branch reaches within the limits."""
        p = np.atleast_2d(as_finite_array("pose", pose))
        ok = np.empty(p.shape[:-1], dtype=bool)
        for i in np.ndindex(ok.shape):
            try:
                self.ik(p[i], elbow=elbow)
                ok[i] = True
            except UnreachableError:
                ok[i] = False
        return ok.reshape(np.shape(pose)[:-1])

    def parameters(self) -> dict[str, object]:
        """The robot's parameters as plain numbers (for file headers)."""
        return {
            "l1": self.l1,
            "l2": self.l2,
            "joint_limits": self.joint_limits.tolist(),
            "velocity_limits": self.velocity_limits.tolist(),
            "acceleration_limits": self.acceleration_limits.tolist(),
        }


def _wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles to (-π, π]."""
    w = np.mod(a + np.pi, 2 * np.pi) - np.pi
    return np.where(w == -np.pi, np.pi, w)


def _index(mask: np.ndarray):
    idx = np.argwhere(np.atleast_1d(mask))[0]
    return tuple(int(v) for v in idx) if mask.ndim else ()


def _point(i) -> int | tuple[int, ...]:
    """A point index as an int for 1-D data (0 for a single pose)."""
    if i == ():
        return 0
    return int(i[0]) if isinstance(i, tuple) and len(i) == 1 else i


def as_robot(robot: Any, name: str = "robot") -> "Scara":
    """``Scara()`` for None, the robot itself when it is a :class:`Scara`, else a ValueError."""
    if robot is None:
        return Scara()
    if not isinstance(robot, Scara):
        raise ValueError(f"`{name}` must be a scara_lab.Scara, got {type(robot).__name__}")
    return robot


def _fmt(i) -> str:
    if i == ():
        return "0"
    if isinstance(i, tuple) and len(i) == 1:
        return str(i[0])
    return str(i)
