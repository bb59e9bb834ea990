r"""The robot's side of section 4: run a controller file on the simulated SCARA.

The paper's controller (XOberon on the robot's cabinet) reads the file the
workstation sent, then installs two tasks, a high-priority *every event*
that sends the position and velocity references to the joint controllers
every 1 ms, and a lower-priority *main event* that supervises the robot and
uninstalls the every event when the trajectory is over.  Its routines do,
in the order of the paper's Figure 4:

a) read the file and verify its integrity (:mod:`scara_lab.controller_files.files`);
b) convert it to numbers (reference rows, or polynomial coefficients);
c) install the process with the chosen controller, here independent-joint
   PD as in section 5, ``τ = Kp (q_ref - q) + Kd (q̇_ref - q̇)`` per joint;
d) move the arm from where it stands to the trajectory's start (a
   :func:`~scara_lab.trajectories.point_to_point.trapezoidal` move);
e) send the references: the every-event task takes one row of a reference
   file per tick, or evaluates a coefficient file's polynomials (any degree
   up to 5) online;
f) supervise: the main-event task checks following error, joint limits and
   velocity limits, and on a fault or at the end uninstalls the every
   event and stops the robot in a defined way.

Each step is a function or class below and writes an entry to the run's
event log, whose ``kind`` starts with the step's letter (``"a-read"``,
``"c-install"``, ``"f-fault"``…).

The two tasks are modelled explicitly: :class:`EveryEvent` and
:class:`MainEvent` are :class:`Task`\ s with a period and a priority, and a
:class:`Scheduler` runs, on every 1 ms tick, the installed tasks that are
due in priority order, then the servo (the PD controller and the
simulated robot, :mod:`scara_lab.robot_side.dynamics`) for one period.  A file that
fails step a) raises :class:`~scara_lab.controller_files.files.ControllerFileError` before
anything is installed, so nothing moves.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from array import array
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, NamedTuple, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import PPoly

from ..controller_files import files
from .._validate import as_choice, as_folder, as_instance, as_int, as_scalar, as_vector
from .dynamics import BlockedJoint, ScaraDynamics, ScaraSimulator
from ..trajectories.point_to_point import trapezoidal
from ..trajectories.timing import check_limits as _limit_violations
from ..robot.scara import JOINT_NAMES, JOINT_UNITS, Scara
from .transfer import fetch, parse_address

__all__ = [
    "CONTROL_PERIOD",
    "PDGains",
    "default_gains",
    "Event",
    "RunRecord",
    "SampledReference",
    "PolynomialReference",
    "JointPD",
    "Task",
    "EveryEvent",
    "MainEvent",
    "Scheduler",
    "RobotController",
    "execute",
    "home_position",
    "DEFAULT_FOLLOWING_ERROR",
    "TRACKING_BOUND",
    "MAX_DURATION",
    "MAX_DEGREE",
    "APPROACH_FRACTION_RANGE",
    "SUPERVISOR_PERIOD_RANGE",
    "RunRefusedError",
]

#: The every-event task's period, s (section 4: "a cada 1ms").
CONTROL_PERIOD = 1e-3
#: Supervisor period in ticks of :data:`CONTROL_PERIOD` (the main event, 10 ms).
SUPERVISOR_TICKS = 10
#: Following error beyond which the supervisor stops the robot, per joint (rad, rad, m, rad).
DEFAULT_FOLLOWING_ERROR = (0.05, 0.05, 0.01, 0.10)
#: The following error the default gains keep on the course's virtual-point
#: trajectory through :func:`~scara_lab.robot.path.example_path` (see docs/controller.md).
TRACKING_BOUND = (0.005, 0.005, 0.005, 0.005)

#: Below this speed on every joint (rad/s, m/s) a stopped arm counts as at rest.
REST_VELOCITY = 1e-3
#: Longest the supervisor lets the servo hold bring the arm to rest before the brakes, s.
MAX_STOP_TIME = 1.0

#: Longest run :func:`execute` accepts by default (approach, trajectory and stop), s: its
#: record keeps about 180 bytes per 1 ms tick, so 10 minutes take about 110 MB.
MAX_DURATION = 600.0
#: The largest ``max_duration`` that may be asked for, s (one hour: about 650 MB of record).
MAX_DURATION_LIMIT = 3600.0
#: Highest polynomial degree the every-event task evaluates online (quintic segments).
MAX_DEGREE = 5
#: Valid ``approach_fraction``: below 1 % the approach would crawl for minutes.
APPROACH_FRACTION_RANGE = (0.01, 1.0)
#: Valid ``supervisor_period`` in 1 ms ticks: at 100 ms a seized joint is noticed within 0.1 s.
SUPERVISOR_PERIOD_RANGE = (1, 100)
#: Longest ``settle_time``, s.
MAX_SETTLE_TIME = 10.0
#: Largest ``velocity_tolerance`` (the supervisor then allows twice the velocity limits).
MAX_VELOCITY_TOLERANCE = 1.0

StopMode = Literal["hold", "brake"]


class RunRefusedError(ValueError):
    """Step a) refused what it was given to run, before anything was installed.

    A file's own problems are :class:`~scara_lab.controller_files.files.ControllerFileError`;
    this one is a run longer than ``max_duration``, or a trajectory given as a
    PPoly that breaks the robot's limits.
    """


def home_position(robot: Scara | None = None) -> np.ndarray:
    """Where the simulated arm starts: stretched along x, quill at the top, wrist at 0."""
    robot = Scara() if robot is None else as_instance("robot", robot, Scara, "a scara_lab.Scara")
    return np.array([0.0, 0.0, robot.z_stroke[1], 0.0])


# ---------------------------------------------------------------------- gains
@dataclass(frozen=True)
class PDGains:
    """Per-joint PD gains of the independent-joint controller.

    Attributes
    ----------
    kp : tuple of 4 float
        N·m/rad for θ1, θ2, θ4; N/m for d3.
    kd : tuple of 4 float
        N·m·s/rad; N·s/m for d3.
    """

    kp: tuple
    kd: tuple

    def __post_init__(self) -> None:
        for name in ("kp", "kd"):
            object.__setattr__(self, name, as_vector(name, getattr(self, name), JOINT_NAMES,
                                                     item="gain", nonnegative=True))

    def scaled(self, factor: float) -> "PDGains":
        """Both gains multiplied by ``factor`` ≥ 0 (e.g. to show gains that are too low)."""
        factor = as_scalar("factor", factor, nonnegative=True)
        return PDGains(tuple(factor * k for k in self.kp), tuple(factor * k for k in self.kd))


def default_gains(dynamics: ScaraDynamics | None = None, bandwidth: float = 60.0,
                  damping: float = 1.0) -> PDGains:
    r"""PD gains that place each joint's closed loop at ``bandwidth`` rad/s.

    Each joint is treated as a double integrator with its largest inertia
    ``J`` (:meth:`~scara_lab.robot_side.dynamics.ScaraDynamics.nominal_inertias`), so
    ``J s² + Kd s + Kp`` has natural frequency ``ω`` and damping ``ζ`` with::

        Kp = J ω²,     Kd = 2 ζ ω J

    The default ``ω = 60 rad/s`` (about 10 Hz), ``ζ = 1`` tracks the course's
    trajectories within :data:`TRACKING_BOUND` and keeps ``ω · 1 ms`` small
    enough for the 1 ms sampled loop.
    """
    dynamics = ScaraDynamics() if dynamics is None else \
        as_instance("dynamics", dynamics, ScaraDynamics, "a scara_lab.ScaraDynamics")
    bandwidth = as_scalar("bandwidth", bandwidth, positive=True, unit="rad/s")
    damping = as_scalar("damping", damping, positive=True)
    J = dynamics.nominal_inertias()
    return PDGains(tuple(J * bandwidth**2), tuple(2.0 * damping * bandwidth * J))


# ---------------------------------------------------------------------- the run record
class Event(NamedTuple):
    """One entry of the event log: when, which step (``"a-read"`` … ``"f-end"``), what."""

    time: float
    kind: str
    message: str


@dataclass
class RunRecord:
    """What one execution did, tick by tick (one row per 1 ms).

    The arrays take about 172 bytes per tick (five float64 arrays of 4
    columns, the time and the saturation flags); ``following_error`` is
    computed when asked for, not stored.

    Attributes
    ----------
    time : ndarray, shape (N,)
        s since the execution started (the approach move included).
    q_ref, qd_ref : ndarray, shape (N, 4)
        References the every-event task sent at that tick; NaN where none
        was sent (before the approach, after the stop).
    q, qd : ndarray, shape (N, 4)
        Measured joint positions and velocities at that tick.
    following_error : ndarray, shape (N, 4)
        ``q_ref - q``; NaN where no reference was sent (a property,
        computed from the two on each access).
    torques : ndarray, shape (N, 4)
        Torques the drives applied during the period that starts at the tick.
    saturated : ndarray of bool, shape (N, 4)
        Where a drive was at its peak torque.
    events : list of Event
        The event log, ``(time, kind, message)``.
    completed : bool
        The whole trajectory was sent and no fault occurred.
    trajectory_start : float
        When the file's trajectory started (after the approach), s; NaN if
        a fault stopped the robot during the approach.
    stopped_at : float or None
        When the every-event task was uninstalled (at the end or a fault).
    fault : Event or None
        The fault that stopped the robot, if any.
    source : str
        The file (or TFTP address) that was run.
    kind : str
        ``"reference"`` or ``"coefficient"``.
    """

    time: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    torques: np.ndarray
    saturated: np.ndarray
    events: list
    completed: bool
    trajectory_start: float
    stopped_at: float | None
    fault: Event | None
    source: str
    kind: str
    gains: PDGains | None = None

    @property
    def following_error(self) -> np.ndarray:
        """``q_ref - q`` per tick and joint; NaN where no reference was sent."""
        return self.q_ref - self.q

    def events_of(self, prefix: str) -> list[Event]:
        """The events whose kind starts with ``prefix`` (``"f"``, ``"f-fault"``…)."""
        return [e for e in self.events if e.kind.startswith(prefix)]

    def max_following_error(self, start: float | None = None, end: float | None = None
                            ) -> np.ndarray:
        """Largest ``|following_error|`` per joint between ``start`` and ``end`` (s).

        Defaults: the file's trajectory (or the whole run if it never
        started), from its start to the stop.
        """
        if start is None:
            start = 0.0 if math.isnan(self.trajectory_start) else self.trajectory_start
        end = (self.stopped_at if self.stopped_at is not None else np.inf) if end is None else end
        mask = (self.time >= start - 1e-12) & (self.time <= end + 1e-12)
        err = np.abs(self.following_error[mask])
        if not np.isfinite(err).any():
            return np.full(4, np.nan)
        return np.nanmax(err, axis=0)


# ---------------------------------------------------------------------- b) references as numbers
class SampledReference:
    """References of a reference file: one row of positions and velocities per tick.

    b) The rows stay in two flat float64 buffers (8 bytes per number, no
    Python float per value); a tick takes a 4-number view of its row.
    """

    kind = "reference"
    __slots__ = ("positions", "velocities", "ticks", "duration", "_p", "_v")

    def __init__(self, positions: np.ndarray, velocities: np.ndarray,
                 duration: float | None = None) -> None:
        self.positions = np.ascontiguousarray(positions, dtype=float)
        self.velocities = np.ascontiguousarray(velocities, dtype=float)
        self._p = memoryview(self.positions.reshape(-1))
        self._v = memoryview(self.velocities.reshape(-1))
        self.ticks = len(self.positions)
        # The last row is the final instant, which may come less than 1 ms after the one before.
        self.duration = (self.ticks - 1) * CONTROL_PERIOD if duration is None else float(duration)

    @property
    def start(self) -> np.ndarray:
        """Joint positions of the first row (where the approach move must bring the arm)."""
        return self.positions[0].copy()

    @property
    def end(self) -> np.ndarray:
        """Joint positions of the last row."""
        return self.positions[-1].copy()

    def at(self, k: int) -> tuple[memoryview, memoryview]:
        """The references of tick ``k`` (0 = the first row), as 4-number views."""
        i = 4 * k
        return self._p[i:i + 4], self._v[i:i + 4]

    def describe(self) -> str:
        """One line for the event log (step b)."""
        return f"{self.ticks} rows of references ({self.duration:.3f} s at 1 ms)"


_DEGREE_NAMES = ("constant", "linear", "quadratic", "cubic", "quartic", "quintic")


class PolynomialReference:
    """References evaluated online from polynomial coefficients (a coefficient file).

    Any degree up to :data:`MAX_DEGREE` (a quintic segment has 6 coefficients
    per joint): the trajectory's ``c[k, i, j]`` multiplies ``(t - x[i])**(n - k)``
    as in :class:`scipy.interpolate.PPoly`.  Every tick evaluates, per joint,
    the position and its derivative in the current segment's local time
    ``τ`` by one Horner pass over the coefficients ``a_n … a_0``::

        d ← d τ + p,   p ← p τ + a_k        (p = q(τ), d = q̇(τ) at the end)

    and the segment index only moves forward, so a tick costs a few
    multiplications per coefficient.
    """

    kind = "coefficient"
    __slots__ = ("trajectory", "breaks", "coefficients", "degree", "ticks", "duration", "_seg")

    def __init__(self, traj: PPoly) -> None:
        as_instance("traj", traj, PPoly, "a scipy.interpolate.PPoly")
        c = np.asarray(traj.c, dtype=float)
        if c.ndim != 3 or c.shape[2] != 4 or not 1 <= c.shape[0] <= MAX_DEGREE + 1 \
                or not np.all(np.isfinite(c)):
            raise ValueError(f"a coefficient trajectory must have finite polynomial coefficients "
                             f"of degree 0..{MAX_DEGREE} for 4 joints, shape (degree + 1, "
                             f"segments, 4), got coefficients of shape {c.shape}")
        x = np.asarray(traj.x, dtype=float)
        self.trajectory = traj
        self.degree = c.shape[0] - 1
        self.breaks = (x - x[0]).tolist()
        # Per segment, per joint: (a_n, ..., a_1, a_0), highest power first.
        self.coefficients = np.moveaxis(c, 0, -1).tolist()
        self.duration = float(x[-1] - x[0])
        self.ticks = int(math.ceil(self.duration / CONTROL_PERIOD - 1e-9)) + 1
        self._seg = 0

    @property
    def start(self) -> np.ndarray:
        """Joint positions at the first breakpoint."""
        return np.array([cs[-1] for cs in self.coefficients[0]])

    @property
    def end(self) -> np.ndarray:
        """Joint positions at the last tick (the end of the trajectory)."""
        return np.array(self.at(self.ticks - 1, rewind=True)[0])

    def at(self, k: int, rewind: bool = False) -> tuple[list, list]:
        """The references of tick ``k``: the polynomials at ``min(k · 1 ms, duration)``."""
        t = k * CONTROL_PERIOD
        if t > self.duration:
            t = self.duration
        b = self.breaks
        seg = 0 if rewind else self._seg
        if t < b[seg]:
            seg = 0
        last = len(b) - 2
        while seg < last and t >= b[seg + 1]:
            seg += 1
        if not rewind:
            self._seg = seg
        tau = t - b[seg]
        q, v = [], []
        for cs in self.coefficients[seg]:
            p = d = 0.0
            for a in cs:
                d = d * tau + p
                p = p * tau + a
            q.append(p)
            v.append(d)
        return q, v

    def describe(self) -> str:
        """One line for the event log (step b)."""
        return (f"{_DEGREE_NAMES[self.degree]} coefficients of {len(self.coefficients)} segments "
                f"for 4 joints ({self.duration:.3f} s), evaluated online every 1 ms")


# ---------------------------------------------------------------------- c) the controller
class JointPD:
    r"""Independent-joint PD (section 5), per joint j.

    ``τ_j = Kp_j (q_ref,j - q_j) + Kd_j (q̇_ref,j - q̇_j)``.

    The every-event task sends the references with :meth:`set_reference`;
    the supervisor switches it to :meth:`hold` (a fixed set-point, zero
    velocity) or :meth:`off` when it stops the robot.  With
    ``gravity_compensation`` the quill's weight ``m3 g0`` is added to the
    d3 torque (a feed-forward, off by default as in the paper).
    """

    __slots__ = ("kp", "kd", "q_ref", "qd_ref", "mode", "bias")

    def __init__(self, gains: PDGains, gravity_bias: float = 0.0) -> None:
        self.kp, self.kd = list(gains.kp), list(gains.kd)
        self.q_ref: list | None = None
        self.qd_ref = [0.0] * 4
        self.mode = "track"
        self.bias = float(gravity_bias)

    def set_reference(self, q: list, qd: list) -> None:
        """The every-event task's 'send': the references for this period."""
        self.q_ref, self.qd_ref = q, qd

    def hold(self, q: Sequence[float]) -> None:
        """Servo at the set-point ``q`` with zero velocity."""
        self.mode = "hold"
        self.q_ref, self.qd_ref = [float(x) for x in q], [0.0] * 4

    def off(self) -> None:
        """Drives off (the brakes hold the arm)."""
        self.mode = "off"

    def torque(self, q: list, qd: list) -> list:
        """The drive torques for the measured state."""
        if self.mode == "off" or self.q_ref is None:
            return [0.0, 0.0, 0.0, 0.0]
        kp, kd, r, v = self.kp, self.kd, self.q_ref, self.qd_ref
        return [kp[0] * (r[0] - q[0]) + kd[0] * (v[0] - qd[0]),
                kp[1] * (r[1] - q[1]) + kd[1] * (v[1] - qd[1]),
                kp[2] * (r[2] - q[2]) + kd[2] * (v[2] - qd[2]) + self.bias,
                kp[3] * (r[3] - q[3]) + kd[3] * (v[3] - qd[3])]


# ---------------------------------------------------------------------- the tasks
class Task:
    """A periodic task: runs every ``period`` ticks; lower ``priority`` runs first."""

    name = "task"

    def __init__(self, period: int, priority: int) -> None:
        self.period = as_int("period", period, minimum=1, what="a positive number of ticks")
        self.priority = priority
        self.installed_at: int | None = None

    def run(self, tick: int, scheduler: "Scheduler") -> None:    # pragma: no cover - abstract
        """Do this period's work at ``tick``; log through ``scheduler.log``."""
        raise NotImplementedError


class EveryEvent(Task):
    """e) The every-event task: each tick, compute the references and send them.

    It plays its segments one after the other (the approach move, then the
    file's trajectory), and marks itself ``finished`` once the last
    reference of the last segment is sent.  It never stops the robot
    itself; the supervisor uninstalls it.

    Attributes
    ----------
    sent : int
        References sent so far.
    last_sent : int or None
        Tick of the last reference sent.
    """

    name = "every-event"

    def __init__(self, segments: Sequence[tuple[str, Any]], controller: JointPD) -> None:
        super().__init__(period=1, priority=0)
        self.segments = [(name, src) for name, src in segments if src.ticks > 0]
        self.controller = controller
        self.sent = 0
        self.last_sent: int | None = None
        self.finished = False
        self._i = 0
        self._k = 0
        self.sent_q: list | None = None
        self.sent_qd: list | None = None

    @property
    def segment(self) -> str | None:
        """Name of the segment being played."""
        return self.segments[self._i][0] if self._i < len(self.segments) else None

    def run(self, tick: int, scheduler: "Scheduler") -> None:
        """Send this tick's position and velocity references to the joint controllers."""
        if self.finished:
            return
        name, src = self.segments[self._i]
        if self._k == 0:
            scheduler.log("e-send" if name == "trajectory" else "d-approach",
                          f"every-event task starts sending the {name} references "
                          f"({src.ticks} ticks)")
            if name == "trajectory":
                scheduler.trajectory_start_tick = tick
        q, qd = src.at(self._k)
        self.controller.set_reference(q, qd)       # the 'send' to the joint controllers
        self.sent_q, self.sent_qd = q, qd
        self.sent += 1
        self.last_sent = tick
        self._k += 1
        if self._k >= src.ticks:
            self._i += 1
            self._k = 0
            if self._i >= len(self.segments):
                self.finished = True


class MainEvent(Task):
    """f) The main-event task: the supervisor, every 10 ms at a lower priority.

    Each run compares the robot's measured state with the reference being
    sent and with the robot's limits:

    * following error ``|q_ref - q|`` above ``max_following_error``;
    * a joint beyond its joint limit, except for a servo that sags against a
      limit the reference itself keeps: while the set point is within the
      limits, a joint may pass them by up to :data:`TRACKING_BOUND` (plain
      PD holds the quill with a static error ``m3 g0 / Kp``, so a trajectory
      that ends exactly at ``d3 = 0`` sits about 1.3 mm below it);
    * a joint faster than its velocity limit (times ``1 + velocity_tolerance``).

    On a fault it logs it, uninstalls the every-event task (no reference is
    sent after that) and stops the robot: ``"hold"`` servos at the position
    measured at the fault, ``"brake"`` switches the drives off and engages
    the holding brakes.  When the every-event task has sent its last
    reference it uninstalls it and holds the final position.  Either way it
    then watches the robot for at least ``settle_time`` until it is at rest
    (every joint slower than :data:`REST_VELOCITY`), engages the brakes if
    it is not within :data:`MAX_STOP_TIME`, and uninstalls itself, which
    ends the run.
    """

    name = "main-event"

    def __init__(self, every: EveryEvent, controller: JointPD, simulator: ScaraSimulator,
                 robot: Scara, max_following_error: Sequence[float], stop: StopMode,
                 velocity_tolerance: float, settle_time: float,
                 period: int = SUPERVISOR_TICKS) -> None:
        super().__init__(period=period, priority=1)
        self.every, self.controller, self.sim, self.robot = every, controller, simulator, robot
        self.max_error = list(max_following_error)
        self.stop_mode = stop
        self.lo = robot.joint_limits[:, 0].tolist()
        self.hi = robot.joint_limits[:, 1].tolist()
        self.overtravel = list(TRACKING_BOUND)
        self.vmax = (robot.velocity_limits * (1.0 + velocity_tolerance)).tolist()
        self.settle_ticks = int(round(settle_time / CONTROL_PERIOD))
        self.max_stop_ticks = max(self.settle_ticks, int(round(MAX_STOP_TIME / CONTROL_PERIOD)))
        self.rest_velocity = REST_VELOCITY
        self.fault: Event | None = None
        self.stopped_at: int | None = None
        self.completed = False

    # -- checks -----------------------------------------------------------
    def check(self) -> tuple[str, str] | None:
        """The first violated condition as ``(kind, message)``, or None."""
        q, qd = self.sim.q, self.sim.qd
        ref = self.every.sent_q
        for j in range(4):
            unit = JOINT_UNITS[j]
            if ref is not None:
                e = ref[j] - q[j]
                if abs(e) > self.max_error[j]:
                    return ("f-fault", f"following error of {JOINT_NAMES[j]} is {e:+.4g} {unit}, "
                                       f"beyond ±{self.max_error[j]:.4g} {unit}")
            lo, hi = self.lo[j] - 1e-9, self.hi[j] + 1e-9
            if not lo <= q[j] <= hi:
                problem = self._beyond_limit(j, q[j], unit)
                if problem is not None:
                    return problem
            if abs(qd[j]) > self.vmax[j]:
                return ("f-fault", f"{JOINT_NAMES[j]} moves at {qd[j]:+.4g} {unit}/s, beyond "
                                   f"its velocity limit {self.robot.velocity_limits[j]:.4g} "
                                   f"{unit}/s")
        return None

    def _beyond_limit(self, j: int, x: float, unit: str) -> tuple[str, str] | None:
        """The fault of joint ``j`` at ``x`` beyond a limit, or None for a servo sag at a stop."""
        lo, hi = self.lo[j], self.hi[j]
        where = (f"{JOINT_NAMES[j]} = {x:.4g} {unit} is beyond its joint limit "
                 f"[{lo:.4g}, {hi:.4g}] {unit}")
        ref = self.controller.q_ref
        if ref is None or not lo - 1e-9 <= ref[j] <= hi + 1e-9:
            return ("f-fault", where)
        margin = self.overtravel[j]
        if lo - margin <= x <= hi + margin:
            return None            # the set point is within the limits: the servo's own error
        return ("f-fault", f"{where} by more than the tracking bound {margin:.4g} {unit} "
                           f"(its set point {ref[j]:.4g} {unit} is within the limits)")

    def run(self, tick: int, scheduler: "Scheduler") -> None:
        """Check the robot; on a fault or at the end stop it, then wait until it rests."""
        if self.stopped_at is None:
            problem = self.check()
            if problem is not None:
                kind, message = problem
                self.fault = scheduler.log(kind, message)
                self._stop(tick, scheduler, self.stop_mode, "fault")
            elif self.every.finished:
                self.completed = True
                scheduler.log("f-end", f"the trajectory is complete: "
                                       f"{self.every.segments[-1][1].ticks} references sent "
                                       f"({self.every.sent} with the approach)")
                self._stop(tick, scheduler, "hold", "end", hold_at=self.every.sent_q)
            return
        if self.fault is None:
            # Still watched while it settles at the end: a fault there also counts.
            problem = self.check()
            if problem is not None:
                self.fault = scheduler.log(problem[0], problem[1] + " (while settling)")
                self.completed = False
        waited = tick - self.stopped_at
        at_rest = max(abs(v) for v in self.sim.qd) <= self.rest_velocity
        if waited >= self.settle_ticks and (at_rest or waited >= self.max_stop_ticks):
            if not at_rest:
                # A defined end even when the servo cannot bring the arm to rest.
                self.controller.off()
                self.sim.engage_brakes()
                scheduler.log("f-brake", f"not at rest {waited * CONTROL_PERIOD:.3f} s after "
                                         f"the stop: drives off, holding brakes engaged")
            q = ", ".join(f"{x:.4g}" for x in self.sim.q)
            scheduler.log("f-uninstall", f"stopped at q = ({q}) after "
                                         f"{waited * CONTROL_PERIOD:.3f} s; "
                                         f"the supervisor uninstalls itself")
            scheduler.uninstall(self)

    def _stop(self, tick: int, scheduler: "Scheduler", mode: str, why: str,
              hold_at=None) -> None:
        # Uninstall first: from this tick on no reference is sent.
        scheduler.uninstall(self.every)
        scheduler.log("f-uninstall", f"every-event task uninstalled ({why}) after "
                                     f"{self.every.sent} references")
        self.stopped_at = tick
        if mode == "brake":
            self.controller.off()
            self.sim.engage_brakes()
            scheduler.log("f-brake", "drives off, holding brakes engaged on every joint")
        else:
            target = list(self.sim.q) if hold_at is None else list(hold_at)
            self.controller.hold(target)
            where = ", ".join(f"{x:.4g}" for x in target)
            scheduler.log("f-hold", f"servo hold at q = ({where})")


# ---------------------------------------------------------------------- the scheduler
class Scheduler:
    """Runs the installed tasks on a 1 ms clock, then the servo for one period.

    On every tick the tasks that are due (``(tick - installed_at) % period
    == 0``) run in priority order (the every event before the main event,
    as XOberon's time-critical tasks pre-empt the others); then the
    controller computes the torques from the measured state and the robot
    moves one period.  The run ends when no task is installed.
    """

    def __init__(self, controller: JointPD, simulator: ScaraSimulator,
                 faults: Sequence[BlockedJoint] = ()) -> None:
        self.controller, self.sim = controller, simulator
        self.tasks: list[Task] = []
        self.tick = 0
        self.events: list[Event] = []
        self.faults = list(faults)
        self.trajectory_start_tick: int | None = None
        # The record: flat float64 (and int8) buffers, 8 bytes a number, that become numpy
        # arrays without a copy at the end (a Python list would hold a 24-byte float object
        # and an 8-byte pointer per number).
        self._qr = array("d")
        self._vr = array("d")
        self._q = array("d")
        self._qd = array("d")
        self._tau = array("d")
        self._sat = array("b")

    @property
    def time(self) -> float:
        """The scheduler's clock, s (ticks of :data:`CONTROL_PERIOD`)."""
        return self.tick * CONTROL_PERIOD

    def log(self, kind: str, message: str) -> Event:
        """Append an :class:`Event` at the current time to the run's log, and return it."""
        event = Event(round(self.time, 9), kind, message)
        self.events.append(event)
        return event

    def install(self, task: Task) -> None:
        """Install ``task``: it runs from this tick on, every ``task.period`` ticks."""
        task.installed_at = self.tick
        self.tasks.append(task)
        self.tasks.sort(key=lambda t: t.priority)

    def uninstall(self, task: Task) -> None:
        """Remove ``task``; it does not run again (the run ends when none is left)."""
        if task in self.tasks:
            self.tasks.remove(task)
            task.installed_at = None

    def run(self, every: EveryEvent, max_ticks: int) -> None:
        """Tick until no task is installed (or ``max_ticks``, a safety net)."""
        sim, ctrl = self.sim, self.controller
        nan4 = [math.nan] * 4
        pending = sorted(self.faults, key=lambda f: f.at)
        qr_, vr_, q_, qd_, tau_, sat_ = (self._qr, self._vr, self._q, self._qd, self._tau,
                                         self._sat)
        step = sim.step_unchecked           # the controller's torques are 4 floats: no checks
        while self.tasks and self.tick < max_ticks:
            tick = self.tick
            for task in tuple(self.tasks):
                if (tick - task.installed_at) % task.period == 0:
                    task.run(tick, self)
            # The simulated hardware: injected faults, then the servo for one period.
            if pending and self.trajectory_start_tick is not None:
                while pending and tick >= self.trajectory_start_tick + round(
                        pending[0].at / CONTROL_PERIOD):
                    f = pending.pop(0)
                    sim.block(f.joint)
                    self.log("injected", f"{JOINT_NAMES[f.joint]} seizes (blocked joint)")
            q, qd = sim.q, sim.qd
            if every.last_sent == tick:
                qr_.extend(every.sent_q)           # a list, or a view of a reference row
                vr_.extend(every.sent_qd)
            else:
                qr_.fromlist(nan4)
                vr_.fromlist(nan4)
            q_.fromlist(q)                         # fromlist: lists only, and cheaper
            qd_.fromlist(qd)
            step(ctrl.torque(q, qd))
            tau_.fromlist(sim.applied)
            sat_.fromlist(sim.saturated)
            self.tick += 1
        if self.tasks:
            self.log("f-timeout", f"the run was cut after {max_ticks} ticks with tasks still "
                                  f"installed")

    def arrays(self) -> dict[str, np.ndarray]:
        """The tick-by-tick record as arrays, one row per tick (see :class:`RunRecord`).

        The arrays share the record's buffers (no copy); the scheduler records
        nothing more after this.
        """
        n = len(self._q) // 4
        shape = (n, 4)
        as_rows = lambda buf, dtype: np.frombuffer(buf, dtype=dtype).reshape(shape)  # noqa: E731
        return {
            "time": np.arange(n) * CONTROL_PERIOD,
            "q_ref": as_rows(self._qr, float),
            "qd_ref": as_rows(self._vr, float),
            "q": as_rows(self._q, float),
            "qd": as_rows(self._qd, float),
            "torques": as_rows(self._tau, float),
            "saturated": as_rows(self._sat, np.int8).view(bool),
        }


# ---------------------------------------------------------------------- argument checks
#: What :func:`execute` runs: a local file, ``(host, port, filename)``, ``"tftp://..."``, or a
#: trajectory held in memory (a scipy PPoly of 4 joints).
Source = str | os.PathLike | tuple[str, int, str] | PPoly


def _tftp_tuple(source: tuple) -> tuple[str, int, str]:
    """``(host, port, filename)`` of a TFTP source given as a tuple, checked."""
    if len(source) != 3:
        raise ValueError(f"a TFTP `source` must be (host, port, filename), got {source!r}")
    host, port, name = source
    if not isinstance(host, str) or not host:
        raise ValueError(f"the host of the TFTP `source` must be a non-empty string, "
                         f"got {host!r}")
    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) \
            or not 0 < port <= 65535:
        raise ValueError(f"the port of the TFTP `source` must be an integer in 1..65535, "
                         f"got {port!r}")
    if not isinstance(name, str) or not name:
        raise ValueError(f"the file name of the TFTP `source` must be a non-empty string, "
                         f"got {name!r}")
    return host, int(port), name


def _as_gains(gains: object) -> PDGains:
    """A :class:`PDGains`, or one built from a pair ``(kp, kd)``."""
    if isinstance(gains, PDGains):
        return gains
    if isinstance(gains, (tuple, list)) and len(gains) == 2:
        return PDGains(*gains)
    raise ValueError(f"`gains` must be a PDGains or a pair (kp, kd) of 4 gains each, "
                     f"got {gains!r:.80}")


def _as_faults(faults: object) -> list[BlockedJoint]:
    """The injected faults as a list of :class:`BlockedJoint` (one alone is accepted too)."""
    if isinstance(faults, BlockedJoint):
        return [faults]
    if isinstance(faults, (str, bytes)) or not hasattr(faults, "__iter__"):
        raise ValueError(f"`faults` must be a sequence of BlockedJoint(joint, at), "
                         f"got {faults!r:.80}")
    out = []
    for i, f in enumerate(faults):
        if isinstance(f, BlockedJoint):
            out.append(f)
        elif isinstance(f, (tuple, list)) and 1 <= len(f) <= 2:
            try:
                out.append(BlockedJoint(*f))
            except ValueError as exc:
                raise ValueError(f"`faults[{i}]`: {exc}") from None
        else:
            raise ValueError(f"`faults[{i}]` must be a BlockedJoint(joint, at) or a pair "
                             f"(joint, at), got {f!r:.80}")
    return out


# ---------------------------------------------------------------------- a) + the whole run
class RobotController:
    """The robot's cabinet: a simulated SCARA that keeps its state between runs.

    Parameters
    ----------
    robot : Scara, optional
        Kinematics and limits; default ``Scara()`` (or ``dynamics.robot``).
    dynamics : ScaraDynamics, optional
        The simulated robot's model; default ``ScaraDynamics(robot)``.  When
        both are given they must describe the same robot (equal parameters).
    q_initial : array_like, shape (4,), optional
        Where the arm stands at first; default :func:`home_position`.

    Attributes
    ----------
    simulator : ScaraSimulator
        The arm; after a run it stands where the run left it.
    events : list of Event
        The log of refused files (runs keep their own log).
    """

    def __init__(self, robot: Scara | None = None, dynamics: ScaraDynamics | None = None,
                 q_initial: ArrayLike | None = None) -> None:
        if dynamics is not None:
            as_instance("dynamics", dynamics, ScaraDynamics, "a scara_lab.ScaraDynamics")
        if robot is not None:
            as_instance("robot", robot, Scara, "a scara_lab.Scara")
        if dynamics is None:
            dynamics = ScaraDynamics(robot=Scara() if robot is None else robot)
        elif robot is not None and robot != dynamics.robot:      # Scara compares parameters
            raise ValueError("`robot` and `dynamics.robot` differ; give one of them "
                             "(or two robots with the same parameters)")
        self.dynamics = dynamics
        self.robot = dynamics.robot
        q0 = as_vector("q_initial", home_position(self.robot) if q_initial is None
                       else q_initial, JOINT_NAMES)
        self.robot.check_joint_limits(q0, what="q_initial")
        self.simulator = dynamics.simulator(q0, dt=CONTROL_PERIOD)
        self.events: list[Event] = []

    # -- a) read and verify --------------------------------------------------
    def _obtain(self, source: Source, download_dir: str | os.PathLike | None, timeout: float,
                retries: int) -> tuple[Path, str, str | None, Path | None]:
        """The local file to run (``source`` itself, or its TFTP download).

        Returns the path, a label for the log, a note on the download, and
        the temporary folder to remove once the file is read (when no
        ``download_dir`` was given).
        """
        address = None
        if isinstance(source, tuple):
            address = _tftp_tuple(source)
        elif isinstance(source, str) and source.lower().startswith("tftp://"):
            address = parse_address(source)
        if address is None:
            if not isinstance(source, (str, os.PathLike)):
                raise ValueError(f"`source` must be a file path, (host, port, filename), "
                                 f"'tftp://host:port/filename' or a scipy PPoly, "
                                 f"got {source!r:.80}")
            path = Path(source)
            return path, str(path), None, None
        host, port, name = address
        folder = as_folder("download_dir", download_dir) if download_dir is not None else Path(
            tempfile.mkdtemp(prefix="scara_cabinet_"))
        try:
            local = fetch(host, port, name, folder, timeout=timeout, retries=retries)
        except BaseException:
            if download_dir is None:
                shutil.rmtree(folder, ignore_errors=True)
            raise
        label = f"tftp://{host}:{port}/{name}"
        note = f"downloaded {label} by TFTP ({local.stat().st_size} bytes) to {local}"
        return local, label, note, (folder if download_dir is None else None)

    def read(self, path: Path, kind: str | None = None, check_limits: bool = True
             ) -> "SampledReference | PolynomialReference":
        """a) + b): read and verify the file, and convert it to a reference source.

        The verification is :mod:`scara_lab.controller_files.files`' own (layout, header,
        CRCs, rows, smoothness); a reference file must be sampled at the
        controller's 1 ms, and with ``check_limits`` the trajectory must keep
        the robot's joint, velocity and acceleration limits.

        Raises
        ------
        scara_lab.controller_files.files.ControllerFileError
            Naming the file, the line and the reason.
        """
        if kind is None:
            kind = files.detect_layout(path)
        as_choice("kind", kind, ("reference", "coefficient"))
        robot = self.robot if check_limits else None
        if kind == "reference":
            ref = files.read_reference_file(path, robot=robot, dt=CONTROL_PERIOD)
            return SampledReference(ref.positions, ref.velocities, ref.duration)
        return PolynomialReference(files.read_coefficient_file(path, robot=robot))

    def _from_memory(self, traj: PPoly, check_limits: bool) -> PolynomialReference:
        """a) + b) for a trajectory given as a PPoly: its shape and the robot's limits."""
        src = PolynomialReference(traj)
        if check_limits:
            broken = _limit_violations(traj, self.robot)
            if broken:
                raise RunRefusedError(f"`source`: the trajectory breaks the robot's limits: "
                               f"{broken[0]} ({len(broken)} stretch(es) beyond a limit in all)")
        return src

    # -- the whole run ---------------------------------------------------------
    def execute(
        self,
        source: Source,
        gains: PDGains | tuple | None = None,
        *,
        kind: str | None = None,
        stop: StopMode = "hold",
        max_following_error: Sequence[float] | None = None,
        velocity_tolerance: float = 0.1,
        check_file_limits: bool = True,
        approach_fraction: float = 0.5,
        gravity_compensation: bool = False,
        faults: Sequence[BlockedJoint] = (),
        settle_time: float = 0.1,
        supervisor_period: int = SUPERVISOR_TICKS,
        max_duration: float = MAX_DURATION,
        download_dir: str | os.PathLike | None = None,
        timeout: float = 1.0,
        retries: int = 3,
    ) -> RunRecord:
        """Run a controller file, steps a) to f).  See :func:`execute` for the parameters."""
        as_choice("stop", stop, ("hold", "brake"))
        if kind is not None:
            as_choice("kind", kind, ("reference", "coefficient"))
        lo, hi = APPROACH_FRACTION_RANGE
        approach_fraction = as_scalar("approach_fraction", approach_fraction, low=lo, high=hi)
        velocity_tolerance = as_scalar("velocity_tolerance", velocity_tolerance, nonnegative=True,
                                       high=MAX_VELOCITY_TOLERANCE)
        settle_time = as_scalar("settle_time", settle_time, nonnegative=True, unit="s",
                                high=MAX_SETTLE_TIME)
        lo, hi = SUPERVISOR_PERIOD_RANGE
        supervisor_period = as_int(
            "supervisor_period", supervisor_period, minimum=lo, maximum=hi,
            what=f"a positive whole number of 1 ms ticks, at most {hi} (a fault must be "
                 f"noticed within {hi * CONTROL_PERIOD:g} s)")
        max_duration = as_scalar("max_duration", max_duration, positive=True, unit="s",
                                 high=MAX_DURATION_LIMIT)
        max_err = as_vector("max_following_error", DEFAULT_FOLLOWING_ERROR
                            if max_following_error is None else max_following_error,
                            JOINT_NAMES, item="bound", positive=True)
        faults = _as_faults(faults)
        gains = default_gains(self.dynamics) if gains is None else _as_gains(gains)

        # a) read and verify the file (a download first for a TFTP source), or take the
        # trajectory given in memory.
        fetched, label = None, "the source"
        try:
            if isinstance(source, PPoly):
                label = f"a {type(source).__name__} given in memory"
                src = self._from_memory(source, check_file_limits)
            else:
                path, label, fetched, scratch = self._obtain(source, download_dir, timeout,
                                                             retries)
                try:
                    src = self.read(path, kind, check_limits=check_file_limits)
                finally:
                    if scratch is not None:       # b) holds the numbers now; the download can go
                        shutil.rmtree(scratch, ignore_errors=True)

            # d) the approach: a trapezoidal move from where the arm stands to the start,
            # played by the every-event task before the trajectory.
            q_now = np.array(self.simulator.q)
            move = None
            if np.any(np.abs(src.start - q_now) > 1e-9):
                move = trapezoidal(q_now, src.start,
                                   vmax=approach_fraction * self.robot.velocity_limits,
                                   amax=approach_fraction * self.robot.acceleration_limits)
            _check_duration(src.duration, 0.0 if move is None else move.duration, max_duration)
        except (files.ControllerFileError, RunRefusedError) as exc:
            self.events.append(Event(0.0, "a-refused", f"{label}: {exc}; nothing installed, "
                                                       f"nothing moves"))
            raise

        controller = JointPD(gains, self.dynamics.quill_mass * self.dynamics.gravity
                             if gravity_compensation else 0.0)
        scheduler = Scheduler(controller, self.simulator, faults)
        if fetched is not None:
            scheduler.log("a-fetch", fetched)
        scheduler.log("a-read", f"read and verified the {src.kind} file {label}"
                      if not isinstance(source, PPoly) else f"took {label}")
        # b) convert to numbers.
        scheduler.log("b-convert", f"converted to numbers: {src.describe()}")

        # c) install the process with the chosen controller.
        fmt = lambda v: "(" + ", ".join(f"{x:.4g}" for x in v) + ")"     # noqa: E731
        law = "PD with gravity feed-forward on d3" if gravity_compensation else "PD"
        scheduler.log("c-install", f"process installed: independent-joint {law}, "
                                   f"Kp = {fmt(gains.kp)}, Kd = {fmt(gains.kd)}")

        segments: list[tuple[str, Any]] = []
        if move is not None:
            segments.append(("approach", PolynomialReference(move)))
            approach = (f"trapezoidal move from q = {fmt(q_now)} to the start "
                        f"{fmt(src.start)} in {move.duration:.3f} s "
                        f"({approach_fraction:g} of the robot's limits)")
        else:
            approach = "the arm already stands at the trajectory's start"
        segments.append(("trajectory", src))

        # c) the two tasks of the process.
        every = EveryEvent(segments, controller)
        supervisor = MainEvent(every, controller, self.simulator, self.robot, list(max_err),
                               stop, velocity_tolerance, settle_time, supervisor_period)
        scheduler.install(every)
        scheduler.install(supervisor)
        scheduler.log("c-install", f"every-event task installed (every 1 ms, priority 0); "
                                   f"main-event supervisor installed (every "
                                   f"{supervisor_period} ms, priority 1)")
        scheduler.log("d-approach", approach)
        total = sum(s.ticks for _, s in segments)
        scheduler.run(every, max_ticks=total + supervisor.max_stop_ticks
                      + 2 * supervisor_period + 10)
        start_tick = scheduler.trajectory_start_tick
        return RunRecord(
            events=scheduler.events,
            completed=supervisor.completed and supervisor.fault is None,
            trajectory_start=math.nan if start_tick is None else start_tick * CONTROL_PERIOD,
            stopped_at=None if supervisor.stopped_at is None
            else supervisor.stopped_at * CONTROL_PERIOD,
            fault=supervisor.fault,
            source=label,
            kind=src.kind,
            gains=gains,
            **scheduler.arrays(),
        )


#: Bytes of run record per tick, for the duration error's estimate (measured in the tests).
_RECORD_BYTES_PER_TICK = 180


def _check_duration(trajectory: float, approach: float, bound: float) -> None:
    """Refuse a run longer than ``bound`` s before anything is installed."""
    total = trajectory + approach
    if total > bound:
        size = (total + MAX_STOP_TIME) / CONTROL_PERIOD * _RECORD_BYTES_PER_TICK
        size = f"{size / 1e9:.3g} GB" if size >= 1e9 else f"{size / 1e6:.3g} MB"
        raise RunRefusedError(
            f"`source`: the run would last {total:.6g} s (trajectory {trajectory:.6g} s, "
            f"approach {approach:.6g} s), beyond the {bound:g} s that `max_duration` allows "
            f"(its record would take about {size} at 1 ms); pass a larger "
            f"`max_duration` (at most {MAX_DURATION_LIMIT:g} s) or split the trajectory")


def execute(source: Source, robot: Scara | None = None, gains: PDGains | tuple | None = None,
            *, dynamics: ScaraDynamics | None = None, q_initial: ArrayLike | None = None,
            **options: Any) -> RunRecord:
    """Run a controller file on a fresh simulated SCARA: the paper's steps a) to f).

    Parameters
    ----------
    source : path, ``(host, port, filename)``, ``"tftp://host:port/filename"`` or PPoly
        The reference or coefficient file, or where a TFTP server offers it
        (it is then downloaded first, as the paper's controller does).  A
        :class:`scipy.interpolate.PPoly` of 4 joints and degree up to
        :data:`MAX_DEGREE` is run as a coefficient file would be, without
        the file: step a) checks its shape and (with ``check_file_limits``)
        the robot's limits.
    robot : Scara, optional
        Kinematics and limits (default ``Scara()``).
    gains : PDGains or (kp, kd), optional
        Per-joint PD gains; default :func:`default_gains`.
    dynamics : ScaraDynamics, optional
        The simulated robot; default ``ScaraDynamics(robot)``.
    q_initial : array_like, shape (4,), optional
        Where the arm stands before the run; default :func:`home_position`.
    kind : {"reference", "coefficient"}, optional
        The file's kind; default: told by the file itself.
    stop : {"hold", "brake"}
        How a fault stops the robot: servo hold where it is (default), or
        drives off and holding brakes on.
    max_following_error : (4,), optional
        Supervisor's bound per joint; default :data:`DEFAULT_FOLLOWING_ERROR`.
    velocity_tolerance : float
        The supervisor allows velocities up to ``(1 + velocity_tolerance)``
        times the limits (default 0.1) for the servo's transients; at most 1.
    check_file_limits : bool
        Refuse, before moving, a trajectory that breaks the robot's joint or
        velocity limits (default True).  With False the supervisor is the
        only guard.
    approach_fraction : float
        The approach move uses this fraction of the robot's velocity and
        acceleration limits (default 0.5), within
        :data:`APPROACH_FRACTION_RANGE` = [0.01, 1].
    gravity_compensation : bool
        Add the quill's weight to the d3 torque (default False: plain PD).
    faults : BlockedJoint or sequence of BlockedJoint or (joint, at) pairs
        Fault injection: joints that seize, at times after the trajectory's start.
    settle_time : float
        How long the supervisor watches the stopped robot before it ends the run, s
        (0 to 10).
    supervisor_period : int
        The main event's period in ms (default 10), within
        :data:`SUPERVISOR_PERIOD_RANGE` = 1..100.
    max_duration : float
        The longest run accepted, approach and trajectory, s (default
        :data:`MAX_DURATION` = 600; at most 3600).  The run record keeps
        about 180 bytes per 1 ms tick, so the bound keeps a run within about
        110 MB (650 MB at 3600 s) and a few seconds of computing.
    download_dir : path, optional
        Where a TFTP source is downloaded (default: a new temporary folder).
    timeout, retries : float, int
        For the TFTP download.

    Returns
    -------
    RunRecord

    Raises
    ------
    scara_lab.controller_files.files.ControllerFileError
        Step a) refused the file (damaged, wrong time step, or beyond the
        robot's limits): nothing was installed and nothing moved.
    scara_lab.robot_side.transfer.TransferError
        The TFTP download failed.
    ValueError
        A bad argument, named in the message (checked before anything is
        read or moved).
    RunRefusedError
        A :class:`ValueError`: a run longer than ``max_duration``, or a PPoly
        ``source`` beyond the robot's limits (refused in step a), before
        anything moves).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from scara_lab import example_path, joint_path, virtual_point_spline
    >>> from scara_lab.controller_files.files import write_coefficient_file
    >>> path = example_path()
    >>> traj = virtual_point_spline(path.t, joint_path(path.t, path.poses))
    >>> file = write_coefficient_file(pathlib.Path(tempfile.mkdtemp()) / "pick.coef", traj)
    >>> run = execute(file)
    >>> run.completed, [e.kind for e in run.events][:3]
    (True, ['a-read', 'b-convert', 'c-install'])
    >>> bool(np.all(run.max_following_error() < TRACKING_BOUND))
    True
    """
    cabinet = RobotController(robot=robot, dynamics=dynamics, q_initial=q_initial)
    return cabinet.execute(source, gains, **options)
