r"""The simulated SCARA: a rigid-body model of the four axes, motors and gears.

The course has no robot, so the controller of section 4 drives this model.
With ``q = (θ1, θ2, d3, θ4)`` and joint-side drive torques ``τ`` (N·m for
the revolute joints, N for the quill) the model is the Euler–Lagrange
equation (Sciavicco & Siciliano 1996, ch. 4)::

    M(q) q̈ + C(q, q̇) q̇ + g + f(q̇) = τ

**Bodies.**  Link 1 (mass ``m1``, centre of mass ``lc1`` from the shoulder,
inertia ``I1`` about its centre) and link 2 (``m2``, ``lc2``, ``I2``; it
carries the quill's and the wrist's motors) turn in the horizontal plane.
The quill, wrist, tool and payload (mass ``m3``) ride at the end of link 2,
slide along z (against gravity) and the wrist body (inertia ``I4`` about
the quill axis) turns with the absolute angle ``θ1 + θ2 + θ4``.  With::

    a = I1 + m1 lc1² + (m2 + m3) l1²
    b = I2 + m2 lc2² + m3 l2²
    c = (m2 lc2 + m3 l2) l1

the standard two-link planar inertia, plus the wrist's and the motors'::

    M11 = a + b + 2 c cos θ2 + I4 + N1² Jm1
    M12 = b + c cos θ2 + I4              M14 = M24 = I4
    M22 = b + I4 + N2² Jm2               M44 = I4 + N4² Jm4
    M33 = m3 + N3² Jm3                   (d3 couples with nothing)

The Coriolis and centrifugal terms of the arm, with ``h = c sin θ2``::

    (C q̇)_1 = -h (2 θ̇1 θ̇2 + θ̇2²)      (C q̇)_2 = h θ̇1²

and gravity acts on the quill only, ``g = (0, 0, m3 g0, 0)`` (d3 is the
height, so holding the quill up takes ``+m3 g0``).

**Motors and gears.**  Each joint's motor (rotor inertia ``Jm``) drives it
through a reduction ``N`` (rad of motor per rad, or per m for the quill's
ball screw); its inertia appears reflected, ``N² Jm``, on the diagonal (the
smaller ``N Jm`` coupling terms are neglected, as usual for high ratios).
Motor and gear friction, lumped at the joint, is viscous plus Coulomb with
the sign function smoothed so that the equations stay smooth at rest::

    f_j = b_j q̇_j + F_j tanh(q̇_j / v_j)

**Drives.**  Each drive delivers at most its peak torque; the simulator
saturates the commanded torque there (that is the amplifier, not input
checking) and reports it.

**Integration.**  The controller holds its torque for each 1 ms period (a
zero-order hold); the simulator integrates the period with semi-implicit
(symplectic) Euler sub-steps, ``v += h q̈(q, v); q += h v``.  That scheme is
stable while ``h`` times the largest friction rate ``(b + F/v)/M`` stays
below 2; :meth:`ScaraDynamics.stable_substeps` picks the number of
sub-steps that keeps it below 1/2.

**Faults.**  :meth:`ScaraSimulator.block` seizes a joint: it stops dead and
stays put (a jammed gear or a brake that engages); the others move on with
the constrained dynamics (the blocked joint's row and column removed).

All parameters are illustrative (the paper gives none), chosen for a
mid-size SCARA like the default :class:`~scara_lab.robot.scara.Scara`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Sequence

import numpy as np

from numpy.typing import ArrayLike

from .._validate import as_finite_array, as_scalar
from ..robot.scara import JOINT_NAMES, Scara

__all__ = ["ScaraDynamics", "ScaraSimulator", "BlockedJoint"]

_COUPLED = (0, 1, 3)      # θ1, θ2, θ4 share the inertia matrix; d3 is on its own


def _joint_index(name: str, joint: object) -> int:
    """A joint index 0..3 (an integer; a bool or a float such as 1.0 is a slip)."""
    if isinstance(joint, (bool, np.bool_)) or not isinstance(joint, (int, np.integer)) \
            or not 0 <= joint <= 3:
        raise ValueError(f"`{name}` must be a joint index 0..3 ({', '.join(JOINT_NAMES)}), "
                         f"got {joint!r}")
    return int(joint)


def _four(name: str, value: ArrayLike, positive: bool = False, nonnegative: bool = False
          ) -> tuple:
    v = as_finite_array(name, value, ndim=1)
    if v.shape != (4,):
        raise ValueError(f"`{name}` must have one value per joint (4), got shape {v.shape}")
    if positive and np.any(v <= 0):
        j = int(np.argmax(v <= 0))
        raise ValueError(f"`{name}` must be positive, but `{name}[{j}]` ({JOINT_NAMES[j]}) "
                         f"is {v[j]:g}")
    if nonnegative and np.any(v < 0):
        j = int(np.argmax(v < 0))
        raise ValueError(f"`{name}` must not be negative, but `{name}[{j}]` ({JOINT_NAMES[j]}) "
                         f"is {v[j]:g}")
    return tuple(float(x) for x in v)


def _broadcast(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> tuple[int, ...]:
    """The common shape of two stacks of joint vectors, or a ValueError naming both."""
    try:
        return np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ValueError(f"`{name_a}` (shape {a.shape}) and `{name_b}` (shape {b.shape}) must "
                         f"have the same shape, or shapes that broadcast") from None


@dataclass(frozen=True)
class BlockedJoint:
    """Fault injection: ``joint`` seizes ``at`` seconds after the trajectory starts."""

    joint: int
    at: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint", _joint_index("joint", self.joint))
        object.__setattr__(self, "at", as_scalar("at", self.at, nonnegative=True, unit="s"))


@dataclass(frozen=True)
class ScaraDynamics:
    """Inertial, friction and drive parameters of a :class:`~scara_lab.robot.scara.Scara`.

    Parameters
    ----------
    robot : Scara
        Kinematics and limits (link lengths ``l1``, ``l2`` come from here).
    link_masses : (m1, m2)
        Masses of link 1 and link 2 (with the motors it carries), kg.
    com_distances : (lc1, lc2)
        Distance of each link's centre of mass from its joint axis, m.
    link_inertias : (I1, I2)
        Each link's inertia about a vertical axis through its centre, kg·m².
    quill_mass : float
        Quill, wrist, tool and payload, kg (moves with the arm's end and z).
    wrist_inertia : float
        Wrist, tool and payload about the quill axis, kg·m².
    gravity : float
        m/s², acting along -z.
    gear_ratios : (4,)
        Motor rad per joint rad (per m for the ball screw of d3).
    rotor_inertias : (4,)
        Motor rotor inertias, kg·m².
    viscous : (4,)
        Viscous friction at the joint, N·m·s/rad (N·s/m for d3).
    coulomb : (4,)
        Coulomb friction at the joint, N·m (N for d3).
    friction_velocity : (4,)
        Velocity over which the Coulomb term goes smoothly through zero
        (the ``v_j`` of ``tanh(q̇/v_j)``), rad/s (m/s for d3).
    torque_limits : (4,)
        Peak joint-side drive torques, N·m (N for d3).

    Notes
    -----
    Equations and conventions: see the module docstring.  The defaults are
    illustrative, of the order of a 0.6 m reach, 2 kg-payload industrial
    SCARA: 9 kg and 6 kg links, a 20 mm-lead ball screw (N3 = 2π/0.02).

    Examples
    --------
    >>> import numpy as np
    >>> from scara_lab.robot_side.dynamics import ScaraDynamics
    >>> dyn = ScaraDynamics()
    >>> M = dyn.mass_matrix(np.zeros(4))
    >>> bool(np.allclose(M, M.T)), bool(np.all(np.linalg.eigvalsh(M) > 0))
    (True, True)
    """

    robot: Scara = field(default_factory=Scara)
    link_masses: tuple = (9.0, 6.0)
    com_distances: tuple = (0.16, 0.12)
    link_inertias: tuple = (0.08, 0.045)
    quill_mass: float = 2.5
    wrist_inertia: float = 0.004
    gravity: float = 9.81
    gear_ratios: tuple = (80.0, 50.0, 2 * math.pi / 0.02, 25.0)
    rotor_inertias: tuple = (2.0e-4, 1.0e-4, 3.0e-5, 3.0e-5)
    viscous: tuple = (3.0, 1.5, 60.0, 0.15)
    coulomb: tuple = (2.5, 1.2, 12.0, 0.15)
    friction_velocity: tuple = (0.02, 0.02, 0.005, 0.02)
    torque_limits: tuple = (150.0, 60.0, 400.0, 6.0)

    def __post_init__(self) -> None:
        if not isinstance(self.robot, Scara):
            raise ValueError(f"`robot` must be a scara_lab.Scara, got {type(self.robot).__name__}")
        for name in ("link_masses", "com_distances", "link_inertias"):
            v = as_finite_array(name, getattr(self, name), ndim=1)
            if v.shape != (2,) or np.any(v < 0):
                raise ValueError(f"`{name}` must be two non-negative numbers (link 1, link 2), "
                                 f"got {v.tolist()}")
            object.__setattr__(self, name, tuple(float(x) for x in v))
        for name in ("quill_mass", "wrist_inertia", "gravity"):
            object.__setattr__(self, name, as_scalar(name, getattr(self, name), nonnegative=True))
        for name, kind in (("gear_ratios", "positive"), ("rotor_inertias", "nonnegative"),
                           ("viscous", "nonnegative"), ("coulomb", "nonnegative"),
                           ("friction_velocity", "positive"), ("torque_limits", "positive")):
            object.__setattr__(self, name, _four(name, getattr(self, name),
                                                 positive=kind == "positive",
                                                 nonnegative=kind == "nonnegative"))
        if self.quill_mass + self.reflected_inertias[2] <= 0:
            raise ValueError("the quill needs a mass or a rotor inertia, else M33 = 0")

    # ------------------------------------------------------------------ constants
    @property
    def reflected_inertias(self) -> tuple:
        """``N² Jm`` per joint: the motors' inertia seen at the joints."""
        return tuple(n * n * j for n, j in zip(self.gear_ratios, self.rotor_inertias))

    @property
    def arm_constants(self) -> tuple[float, float, float]:
        """``(a, b, c)`` of the two-link inertia (module docstring)."""
        (m1, m2), (lc1, lc2), (i1, i2) = self.link_masses, self.com_distances, self.link_inertias
        m3, l1, l2 = self.quill_mass, self.robot.l1, self.robot.l2
        a = i1 + m1 * lc1**2 + (m2 + m3) * l1**2
        b = i2 + m2 * lc2**2 + m3 * l2**2
        c = (m2 * lc2 + m3 * l2) * l1
        return a, b, c

    def parameters(self) -> dict[str, object]:
        """The parameters as plain numbers (robot's included)."""
        out: dict[str, object] = {"robot": self.robot.parameters()}
        for f in fields(self):
            if f.name != "robot":
                v = getattr(self, f.name)
                out[f.name] = list(v) if isinstance(v, tuple) else v
        return out

    def nominal_inertias(self) -> np.ndarray:
        """The largest diagonal inertia of each joint over the elbow's range (for tuning)."""
        a, b, c = self.arm_constants
        jr, i4 = self.reflected_inertias, self.wrist_inertia
        lo, hi = self.robot.joint_limits[1]
        cmax = 1.0 if lo <= 0.0 <= hi else max(math.cos(lo), math.cos(hi))
        return np.array([a + b + 2 * c * cmax + i4 + jr[0], b + i4 + jr[1],
                         self.quill_mass + jr[2], i4 + jr[3]])

    # ------------------------------------------------------------------ the model (vectorised)
    def _q(self, name: str, q: ArrayLike) -> np.ndarray:
        q = as_finite_array(name, q)
        if q.shape[-1:] != (4,):
            raise ValueError(f"`{name}` must end in 4 joint values (θ1, θ2, d3, θ4), "
                             f"got shape {q.shape}")
        return q

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Inertia matrix ``M(q)``, shape ``(..., 4, 4)``, symmetric positive definite."""
        q = self._q("q", q)
        a, b, c = self.arm_constants
        jr, i4 = self.reflected_inertias, self.wrist_inertia
        c2 = np.cos(q[..., 1])
        M = np.zeros(q.shape[:-1] + (4, 4))
        M[..., 0, 0] = a + b + 2 * c * c2 + i4 + jr[0]
        M[..., 0, 1] = M[..., 1, 0] = b + c * c2 + i4
        M[..., 1, 1] = b + i4 + jr[1]
        M[..., 2, 2] = self.quill_mass + jr[2]
        M[..., 3, 3] = i4 + jr[3]
        M[..., 0, 3] = M[..., 3, 0] = M[..., 1, 3] = M[..., 3, 1] = i4
        return M

    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Coriolis and centrifugal torques ``C(q, q̇) q̇``, shape ``(..., 4)``."""
        q, qd = self._q("q", q), self._q("qd", qd)
        h = self.arm_constants[2] * np.sin(q[..., 1])
        out = np.zeros(_broadcast("q", q, "qd", qd))
        out[..., 0] = -h * (2 * qd[..., 0] * qd[..., 1] + qd[..., 1] ** 2)
        out[..., 1] = h * qd[..., 0] ** 2
        return out

    def gravity_torque(self, q: ArrayLike | None = None) -> np.ndarray:
        """Gravity torques ``g`` (only the quill feels gravity), shape ``(4,)``."""
        return np.array([0.0, 0.0, self.quill_mass * self.gravity, 0.0])

    def friction(self, qd: ArrayLike) -> np.ndarray:
        """Motor and gear friction ``b q̇ + F tanh(q̇ / v)``, shape ``(..., 4)``."""
        qd = self._q("qd", qd)
        b, F, v = (np.array(x) for x in (self.viscous, self.coulomb, self.friction_velocity))
        return b * qd + F * np.tanh(qd / v)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> np.ndarray:
        """Torques ``τ = M q̈ + C q̇ + g + f`` that produce ``qdd``, shape ``(..., 4)``."""
        qdd = self._q("qdd", qdd)
        _broadcast("q", self._q("q", q), "qdd", qdd)
        M = self.mass_matrix(q)
        return (np.einsum("...ij,...j->...i", M, qdd) + self.coriolis(q, qd)
                + self.gravity_torque() + self.friction(qd))

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike,
                         blocked: Sequence[int] = ()) -> np.ndarray:
        """Accelerations ``q̈ = M⁻¹ (τ - C q̇ - g - f)`` for one state, shape ``(4,)``.

        ``blocked`` joints are held (their acceleration is 0 and the rest
        solve the reduced system).  Torques are used as given (no
        saturation; :class:`ScaraSimulator` applies the drives' limits).
        """
        q, qd, tau = self._q("q", q), self._q("qd", qd), self._q("tau", tau)
        if q.shape != (4,) or qd.shape != (4,) or tau.shape != (4,):
            raise ValueError("`forward_dynamics` takes one state: q, qd and tau of shape (4,)")
        if isinstance(blocked, (int, np.integer)):
            blocked = (blocked,)
        try:
            held = {_joint_index(f"blocked[{i}]", j) for i, j in enumerate(blocked)}
        except TypeError:
            raise ValueError(f"`blocked` must be a sequence of joint indices 0..3, "
                             f"got {blocked!r}") from None
        rhs = tau - self.coriolis(q, qd) - self.gravity_torque() - self.friction(qd)
        free = [j for j in range(4) if j not in held]
        out = np.zeros(4)
        if free:
            M = self.mass_matrix(q)
            out[free] = np.linalg.solve(M[np.ix_(free, free)], rhs[free])
        return out

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """``½ q̇ᵀ M q̇``, shape ``(...)``."""
        qd = self._q("qd", qd)
        return 0.5 * np.einsum("...i,...ij,...j->...", qd, self.mass_matrix(q), qd)

    def potential_energy(self, q: ArrayLike) -> np.ndarray:
        """``m3 g0 d3`` (zero at the quill's lowest position)."""
        q = self._q("q", q)
        return self.quill_mass * self.gravity * q[..., 2]

    # ------------------------------------------------------------------ simulation
    def stable_substeps(self, dt: float, safety: float = 0.5) -> int:
        """Sub-steps per ``dt`` that keep the explicit friction terms well inside stability.

        Semi-implicit Euler on ``v̇ = -(k/M) v`` is stable for ``h k / M < 2``;
        the largest rate here is the Coulomb term's slope at rest,
        ``k = b + F / v``, over the smallest inertia the joint can have.
        """
        dt = as_scalar("dt", dt, positive=True, unit="s")
        safety = as_scalar("safety", safety, positive=True)
        a, b, c = self.arm_constants
        jr, i4 = self.reflected_inertias, self.wrist_inertia
        # Smallest effective inertia per joint: the inverse of the largest (M⁻¹)_jj.
        lo, hi = self.robot.joint_limits[1]
        worst = 0.0
        for t2 in np.linspace(lo, hi, 25):
            minv = np.diag(np.linalg.inv(self.mass_matrix(np.array([0.0, t2, 0.0, 0.0]))))
            k = np.array(self.viscous) + np.array(self.coulomb) / np.array(self.friction_velocity)
            worst = max(worst, float(np.max(k * minv)))
        return max(1, int(math.ceil(dt * worst / safety)))

    def simulator(self, q0: ArrayLike | None = None, qd0: ArrayLike | None = None,
                  dt: float = 1e-3, substeps: int | None = None) -> "ScaraSimulator":
        """A :class:`ScaraSimulator` of this robot, at rest at ``q0`` by default."""
        return ScaraSimulator(self, q0, qd0, dt, substeps)


class ScaraSimulator:
    """The simulated robot: state, drives, and one controller period per :meth:`step`.

    Parameters
    ----------
    dynamics : ScaraDynamics
    q0, qd0 : array_like, shape (4,), optional
        Start position (default: zeros, within the limits) and velocity (zeros).
    dt : float
        The controller period the torque is held for, s.
    substeps : int, optional
        Semi-implicit Euler steps per period; default
        :meth:`ScaraDynamics.stable_substeps`.

    Attributes
    ----------
    q, qd : list of float
        Measured position and velocity (what the encoders report).
    t : float
        Simulated time, s.
    steps : int
        Periods simulated so far.
    saturated : list of bool
        Which drive hit its torque limit in the last step.
    applied : list of float
        The torques the drives applied in the last step (after saturation).
    blocked : frozenset of int
        The seized joints.

    Notes
    -----
    The state is kept in plain Python floats and the 3×3 coupled block
    (θ1, θ2, θ4) is solved in closed form: at 4 joints, per-step numpy
    calls would cost more than the arithmetic.
    """

    __slots__ = ("dynamics", "dt", "substeps", "q", "qd", "t", "steps", "saturated", "applied",
                 "_blocked", "_held", "_k")

    def __init__(self, dynamics: ScaraDynamics, q0: ArrayLike | None = None,
                 qd0: ArrayLike | None = None, dt: float = 1e-3,
                 substeps: int | None = None) -> None:
        if not isinstance(dynamics, ScaraDynamics):
            raise ValueError(f"`dynamics` must be a ScaraDynamics, got {type(dynamics).__name__}")
        self.dynamics = dynamics
        self.dt = as_scalar("dt", dt, positive=True, unit="s")
        if substeps is None:
            substeps = dynamics.stable_substeps(self.dt)
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) \
                or substeps < 1:
            raise ValueError(f"`substeps` must be a positive integer, got {substeps!r}")
        self.substeps = int(substeps)
        q0 = np.zeros(4) if q0 is None else _four("q0", q0)
        qd0 = np.zeros(4) if qd0 is None else _four("qd0", qd0)
        self.q = [float(x) for x in q0]
        self.qd = [float(x) for x in qd0]
        self.t = 0.0
        self.steps = 0
        self.saturated = [False] * 4
        self.applied = [0.0] * 4
        self._blocked: set[int] = set()
        self._held: dict[int, float] = {}
        a, b, c = dynamics.arm_constants
        jr, i4 = dynamics.reflected_inertias, dynamics.wrist_inertia
        self._k = (a + b + i4 + jr[0], b + i4, b + i4 + jr[1], i4 + jr[3], i4, c,
                   dynamics.quill_mass + jr[2], dynamics.quill_mass * dynamics.gravity,
                   dynamics.viscous, dynamics.coulomb,
                   tuple(1.0 / v for v in dynamics.friction_velocity), dynamics.torque_limits)

    # ------------------------------------------------------------------ faults and brakes
    @property
    def blocked(self) -> frozenset:
        """The seized joints (indices 0..3)."""
        return frozenset(self._blocked)

    def block(self, joint: int) -> None:
        """Seize ``joint`` where it is: it stops dead and stays there."""
        joint = _joint_index("joint", joint)
        self._blocked.add(joint)
        self._held[joint] = self.q[joint]
        self.qd[joint] = 0.0

    def release(self, joint: int | None = None) -> None:
        """Free ``joint`` (all joints when None)."""
        for j in (range(4) if joint is None else (_joint_index("joint", joint),)):
            self._blocked.discard(j)
            self._held.pop(j, None)

    def engage_brakes(self) -> None:
        """The holding brakes: every joint stops where it is and stays."""
        for j in range(4):
            self.block(j)

    # ------------------------------------------------------------------ one period
    def accelerations(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> list[float]:
        """``q̈`` for the given state and (already saturated) torques, blocks respected."""
        return self._accelerations(_four("q", q), _four("qd", qd), _four("tau", tau))

    def _accelerations(self, q: Sequence[float], qd: Sequence[float],
                       tau: Sequence[float]) -> list[float]:
        # The unchecked hot path of step(): plain floats in, plain floats out.
        (k11, k12, k22, k44, i4, c, m33, grav, visc, coul, inv_v, _) = self._k
        c2, s2 = math.cos(q[1]), math.sin(q[1])
        v0, v1, v2, v3 = qd
        f0 = tau[0] - visc[0] * v0 - coul[0] * math.tanh(v0 * inv_v[0])
        f1 = tau[1] - visc[1] * v1 - coul[1] * math.tanh(v1 * inv_v[1])
        f2 = tau[2] - visc[2] * v2 - coul[2] * math.tanh(v2 * inv_v[2]) - grav
        f3 = tau[3] - visc[3] * v3 - coul[3] * math.tanh(v3 * inv_v[3])
        h = c * s2
        f0 += h * (2.0 * v0 * v1 + v1 * v1)          # minus (C q̇)_1
        f1 -= h * v0 * v0                            # minus (C q̇)_2
        if self._blocked:
            return self._constrained(c2, c, (f0, f1, f2, f3))
        # Symmetric 3×3 block [[p, r, s], [r, u, s], [s, s, w]] for (θ1, θ2, θ4),
        # solved by its cofactors.
        p, r, u, w, s = k11 + 2.0 * c * c2, k12 + c * c2, k22, k44, i4
        c00, c01, c02 = u * w - s * s, s * s - r * w, s * (r - u)
        c11, c12, c22 = p * w - s * s, s * (r - p), p * u - r * r
        det = p * c00 + r * c01 + s * c02
        return [(c00 * f0 + c01 * f1 + c02 * f3) / det,
                (c01 * f0 + c11 * f1 + c12 * f3) / det,
                f2 / m33,
                (c02 * f0 + c12 * f1 + c22 * f3) / det]

    def _constrained(self, c2: float, c: float, rhs) -> list[float]:
        free = [j for j in range(4) if j not in self._blocked]
        out = [0.0] * 4
        if free:
            (k11, k12, k22, k44, i4, _, m33, *_rest) = self._k
            M = np.array([[k11 + 2 * c * c2, k12 + c * c2, 0.0, i4],
                          [k12 + c * c2, k22, 0.0, i4],
                          [0.0, 0.0, m33, 0.0],
                          [i4, i4, 0.0, k44]])
            sol = np.linalg.solve(M[np.ix_(free, free)], np.asarray(rhs)[free])
            for j, a in zip(free, sol.tolist()):
                out[j] = a
        return out

    def step(self, tau: ArrayLike) -> None:
        """Advance one period ``dt`` with the torques ``tau`` held (zero-order hold).

        Each torque is limited to its drive's peak (``saturated`` tells which
        were); blocked joints do not move.

        Raises
        ------
        ValueError
            ``tau`` is not 4 finite numbers (N·m for θ1, θ2, θ4; N for d3).
        """
        self._step(_four("tau", tau))

    def _step(self, tau: Sequence[float]) -> None:
        # The 1 ms loop's own entry: the controller's torques are 4 floats by
        # construction, so the per-tick cost stays free of input checks.
        lim = self._k[11]
        t = self.applied = [0.0] * 4
        sat = self.saturated
        for j in range(4):
            x = tau[j]
            if x > lim[j]:
                t[j], sat[j] = lim[j], True
            elif x < -lim[j]:
                t[j], sat[j] = -lim[j], True
            else:
                t[j], sat[j] = x, False
        h = self.dt / self.substeps
        q, qd = self.q, self.qd
        acc = self._accelerations
        for _ in range(self.substeps):
            a = acc(q, qd, t)
            # Semi-implicit Euler: velocity first, then position with the new velocity.
            qd[0] += h * a[0]
            qd[1] += h * a[1]
            qd[2] += h * a[2]
            qd[3] += h * a[3]
            q[0] += h * qd[0]
            q[1] += h * qd[1]
            q[2] += h * qd[2]
            q[3] += h * qd[3]
        if self._held:
            for j, pos in self._held.items():
                q[j], qd[j] = pos, 0.0
        self.steps += 1
        self.t = self.steps * self.dt

    @property
    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` as arrays (copies)."""
        return np.array(self.q), np.array(self.qd)
