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
from typing import Any, NamedTuple, Sequence

import numpy as np

from numpy.typing import ArrayLike

from .._validate import as_finite_array, as_instance, as_int, as_scalar, as_vector
from ..robot.scara import JOINT_NAMES, Scara

__all__ = ["ScaraDynamics", "ScaraSimulator", "BlockedJoint"]

_JOINT_INDEX = f"a joint index 0..3 ({', '.join(JOINT_NAMES)})"


def _joint_index(name: str, joint: object) -> int:
    """A joint index 0..3 (an integer; a bool or a float such as 1.0 is a slip)."""
    return as_int(name, joint, minimum=0, maximum=3, what=_JOINT_INDEX)


def _broadcast(name_a: str, a: np.ndarray, name_b: str, b: np.ndarray) -> tuple[int, ...]:
    """The common shape of two stacks of joint vectors, or a ValueError naming both."""
    try:
        return np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ValueError(f"`{name_a}` (shape {a.shape}) and `{name_b}` (shape {b.shape}) must "
                         f"have the same shape, or shapes that broadcast") from None


# ---------------------------------------------------------------------- the model, written once
# Each term of M(q) q̈ + C(q, q̇) q̇ + g + f(q̇) = τ is one function below.  They take plain
# floats (the simulator's 1 kHz loop, with math.tanh) or numpy arrays of any shape (the array
# API of ScaraDynamics, with np.tanh), so the equations exist once and both paths use them.

class _Constants(NamedTuple):
    """The model's constant parts, from :class:`ScaraDynamics` (see the module docstring)."""

    m11: float          # a + b + I4 + N1² Jm1   (M11 without its 2 c cos θ2)
    m12: float          # b + I4                  (M12 without its c cos θ2)
    m22: float          # b + I4 + N2² Jm2
    m33: float          # m3 + N3² Jm3
    m44: float          # I4 + N4² Jm4
    i4: float           # M14 = M24 = I4
    c: float            # (m2 lc2 + m3 l2) l1
    weight: float       # m3 g0, the quill's gravity term
    viscous: tuple      # b_j
    coulomb: tuple      # F_j
    inv_v: tuple        # 1 / v_j
    limits: tuple       # the drives' peak torques


def _inertia(k: _Constants, c2: Any) -> tuple:
    """The entries of ``M(q)`` from ``cos θ2``: ``(M11, M12, M22, M33, M44, M14 = M24)``."""
    return (k.m11 + 2.0 * k.c * c2, k.m12 + k.c * c2, k.m22, k.m33, k.m44, k.i4)


def _coriolis(k: _Constants, s2: Any, v0: Any, v1: Any) -> tuple:
    """``(C q̇)_1, (C q̇)_2`` from ``sin θ2`` and the arm's rates (zero for d3 and θ4)."""
    h = k.c * s2
    return -h * (2.0 * v0 * v1 + v1 * v1), h * v0 * v0


def _friction(k: _Constants, v0: Any, v1: Any, v2: Any, v3: Any, tanh) -> tuple:
    """``f_j = b_j q̇_j + F_j tanh(q̇_j / v_j)`` for the four joints."""
    b, F, w = k.viscous, k.coulomb, k.inv_v
    return (b[0] * v0 + F[0] * tanh(v0 * w[0]), b[1] * v1 + F[1] * tanh(v1 * w[1]),
            b[2] * v2 + F[2] * tanh(v2 * w[2]), b[3] * v3 + F[3] * tanh(v3 * w[3]))


def _dense(m: tuple) -> np.ndarray:
    """``M`` as a 4×4 array from the entries :func:`_inertia` gives for one state."""
    m11, m12, m22, m33, m44, i4 = m
    return np.array([[m11, m12, 0.0, i4], [m12, m22, 0.0, i4],
                     [0.0, 0.0, m33, 0.0], [i4, i4, 0.0, m44]])


def _solve_reduced(m: tuple, rhs: Sequence[float], held: Sequence[int]) -> list[float]:
    """``q̈`` with the ``held`` joints stopped: the free rows and columns of ``M``, solved."""
    free = [j for j in range(4) if j not in held]
    out = [0.0] * 4
    if free:
        sol = np.linalg.solve(_dense(m)[np.ix_(free, free)], np.asarray(rhs, dtype=float)[free])
        for j, a in zip(free, sol.tolist()):
            out[j] = a
    return out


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
        as_instance("robot", self.robot, Scara, "a scara_lab.Scara")
        for name in ("link_masses", "com_distances", "link_inertias"):
            object.__setattr__(self, name, as_vector(name, getattr(self, name),
                                                     ("link 1", "link 2"), per="link",
                                                     nonnegative=True))
        for name in ("quill_mass", "wrist_inertia", "gravity"):
            object.__setattr__(self, name, as_scalar(name, getattr(self, name), nonnegative=True))
        for name, kind in (("gear_ratios", "positive"), ("rotor_inertias", "nonnegative"),
                           ("viscous", "nonnegative"), ("coulomb", "nonnegative"),
                           ("friction_velocity", "positive"), ("torque_limits", "positive")):
            object.__setattr__(self, name, as_vector(name, getattr(self, name), JOINT_NAMES,
                                                     positive=kind == "positive",
                                                     nonnegative=kind == "nonnegative"))
        if self.quill_mass + self.reflected_inertias[2] <= 0:
            raise ValueError("the quill needs a mass or a rotor inertia, else M33 = 0")
        a, b, c = self.arm_constants
        jr, i4 = self.reflected_inertias, self.wrist_inertia
        object.__setattr__(self, "_k", _Constants(
            a + b + i4 + jr[0], b + i4, b + i4 + jr[1], self.quill_mass + jr[2], i4 + jr[3], i4, c,
            self.quill_mass * self.gravity, self.viscous, self.coulomb,
            tuple(1.0 / v for v in self.friction_velocity), self.torque_limits))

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
        lo, hi = self.robot.joint_limits[1]
        cmax = 1.0 if lo <= 0.0 <= hi else max(math.cos(lo), math.cos(hi))
        m11, _, m22, m33, m44, _ = _inertia(self._k, cmax)
        return np.array([m11, m22, m33, m44])

    # ------------------------------------------------------------------ the model (arrays)
    def _q(self, name: str, q: ArrayLike) -> np.ndarray:
        q = as_finite_array(name, q)
        if q.shape[-1:] != (4,):
            raise ValueError(f"`{name}` must end in 4 joint values (θ1, θ2, d3, θ4), "
                             f"got shape {q.shape}")
        return q

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Inertia matrix ``M(q)``, shape ``(..., 4, 4)``, symmetric positive definite."""
        q = self._q("q", q)
        m11, m12, m22, m33, m44, i4 = _inertia(self._k, np.cos(q[..., 1]))
        M = np.zeros(q.shape[:-1] + (4, 4))
        M[..., 0, 0] = m11
        M[..., 0, 1] = M[..., 1, 0] = m12
        M[..., 1, 1] = m22
        M[..., 2, 2] = m33
        M[..., 3, 3] = m44
        M[..., 0, 3] = M[..., 3, 0] = M[..., 1, 3] = M[..., 3, 1] = i4
        return M

    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> np.ndarray:
        """Coriolis and centrifugal torques ``C(q, q̇) q̇``, shape ``(..., 4)``."""
        q, qd = self._q("q", q), self._q("qd", qd)
        out = np.zeros(_broadcast("q", q, "qd", qd))
        out[..., 0], out[..., 1] = _coriolis(self._k, np.sin(q[..., 1]), qd[..., 0], qd[..., 1])
        return out

    def gravity_torque(self, q: ArrayLike | None = None) -> np.ndarray:
        """Gravity torques ``g`` (only the quill feels gravity), shape ``(4,)``."""
        return np.array([0.0, 0.0, self._k.weight, 0.0])

    def friction(self, qd: ArrayLike) -> np.ndarray:
        """Motor and gear friction ``b q̇ + F tanh(q̇ / v)``, shape ``(..., 4)``."""
        qd = self._q("qd", qd)
        return np.stack(np.broadcast_arrays(*_friction(self._k, *np.moveaxis(qd, -1, 0),
                                                       np.tanh)), axis=-1)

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
        The system is solved densely (:func:`numpy.linalg.solve`); the
        simulator's loop solves the same ``M`` in closed form, and the tests
        compare the two.
        """
        q, qd, tau = self._q("q", q), self._q("qd", qd), self._q("tau", tau)
        if q.shape != (4,) or qd.shape != (4,) or tau.shape != (4,):
            raise ValueError("`forward_dynamics` takes one state: q, qd and tau of shape (4,)")
        if isinstance(blocked, (int, np.integer)):
            blocked = (blocked,)
        if not hasattr(blocked, "__iter__"):
            blocked = (blocked,)                # named as `blocked[0]` below
        held = {_joint_index(f"blocked[{i}]", j) for i, j in enumerate(blocked)}
        rhs = tau - self.coriolis(q, qd) - self.gravity_torque() - self.friction(qd)
        return np.array(_solve_reduced(_inertia(self._k, math.cos(q[1])), rhs, sorted(held)))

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
        # Smallest effective inertia per joint: the inverse of the largest (M⁻¹)_jj.
        q = np.zeros((25, 4))
        q[:, 1] = np.linspace(*self.robot.joint_limits[1], 25)
        minv = np.diagonal(np.linalg.inv(self.mass_matrix(q)), axis1=-2, axis2=-1)
        k = np.array(self.viscous) + np.array(self.coulomb) / np.array(self.friction_velocity)
        worst = float(np.max(k * minv))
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
    The state is kept in plain Python floats.  The model's terms are the
    same functions the array API of :class:`ScaraDynamics` uses, called on
    floats; only the solve differs: the 3×3 coupled block (θ1, θ2, θ4) is
    solved here in closed form (at 4 joints, per-step numpy calls would cost
    more than the arithmetic), and densely with blocked joints.
    """

    __slots__ = ("dynamics", "dt", "substeps", "q", "qd", "t", "steps", "saturated", "applied",
                 "_blocked", "_held", "_k")

    def __init__(self, dynamics: ScaraDynamics, q0: ArrayLike | None = None,
                 qd0: ArrayLike | None = None, dt: float = 1e-3,
                 substeps: int | None = None) -> None:
        self.dynamics = as_instance("dynamics", dynamics, ScaraDynamics, "a ScaraDynamics")
        self.dt = as_scalar("dt", dt, positive=True, unit="s")
        self.substeps = as_int("substeps", dynamics.stable_substeps(self.dt)
                               if substeps is None else substeps, minimum=1,
                               what="a positive whole number of sub-steps")
        self.q = [0.0] * 4 if q0 is None else list(as_vector("q0", q0, JOINT_NAMES))
        self.qd = [0.0] * 4 if qd0 is None else list(as_vector("qd0", qd0, JOINT_NAMES))
        self.t = 0.0
        self.steps = 0
        self.saturated = [False] * 4
        self.applied = [0.0] * 4
        self._blocked: set[int] = set()
        self._held: dict[int, float] = {}
        self._k = dynamics._k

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
        return self._accelerations(as_vector("q", q, JOINT_NAMES),
                                   as_vector("qd", qd, JOINT_NAMES),
                                   as_vector("tau", tau, JOINT_NAMES))

    def _accelerations(self, q: Sequence[float], qd: Sequence[float],
                       tau: Sequence[float]) -> list[float]:
        # The unchecked hot path: plain floats in, plain floats out, the model's own terms.
        k = self._k
        v0, v1, v2, v3 = qd
        m = _inertia(k, math.cos(q[1]))
        cq0, cq1 = _coriolis(k, math.sin(q[1]), v0, v1)
        f0, f1, f2, f3 = _friction(k, v0, v1, v2, v3, math.tanh)
        r0 = tau[0] - cq0 - f0                       # τ - C q̇ - g - f
        r1 = tau[1] - cq1 - f1
        r2 = tau[2] - k.weight - f2
        r3 = tau[3] - f3
        if self._blocked:
            return _solve_reduced(m, (r0, r1, r2, r3), self._blocked)
        # The symmetric 3×3 block [[p, r, s], [r, u, s], [s, s, w]] of (θ1, θ2, θ4) by its
        # cofactors; d3 is decoupled.
        p, r, u, m33, w, s = m
        c00, c01, c02 = u * w - s * s, s * s - r * w, s * (r - u)
        c11, c12, c22 = p * w - s * s, s * (r - p), p * u - r * r
        det = p * c00 + r * c01 + s * c02
        return [(c00 * r0 + c01 * r1 + c02 * r3) / det,
                (c01 * r0 + c11 * r1 + c12 * r3) / det,
                r2 / m33,
                (c02 * r0 + c12 * r1 + c22 * r3) / det]

    def step(self, tau: ArrayLike) -> None:
        """Advance one period ``dt`` with the torques ``tau`` held (zero-order hold).

        Each torque is limited to its drive's peak (``saturated`` tells which
        were); blocked joints do not move.

        Raises
        ------
        ValueError
            ``tau`` is not 4 finite numbers (N·m for θ1, θ2, θ4; N for d3).
        """
        self.step_unchecked(as_vector("tau", tau, JOINT_NAMES))

    def step_unchecked(self, tau: Sequence[float]) -> None:
        """:meth:`step` without the check of ``tau``: the 1 kHz control loop's entry.

        The controller's torques are 4 finite Python floats by construction,
        so its loop skips the per-tick check that :meth:`step` makes.  The
        caller guarantees ``tau``: a sequence of exactly 4 finite floats.
        Anything else gives wrong motion or an ``IndexError``/``TypeError``
        from inside; use :meth:`step` for any other input.
        """
        lim = self._k.limits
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
