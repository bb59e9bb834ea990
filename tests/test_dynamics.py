"""The simulated SCARA against an independent Lagrangian derivation and scipy's integrators."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from scara_lab import Scara
from scara_lab.robot_side.dynamics import BlockedJoint, ScaraDynamics, ScaraSimulator

dyn = ScaraDynamics()


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = dyn.robot.joint_limits[:, 0], dyn.robot.joint_limits[:, 1]
    q = rng.uniform(lo, hi, size=(n, 4))
    qd = rng.uniform(-1, 1, size=(n, 4)) * dyn.robot.velocity_limits
    qdd = rng.uniform(-1, 1, size=(n, 4)) * dyn.robot.acceleration_limits
    return q, qd, qdd


# ---------------------------------------------------------------------- the model
def lagrangian_torques():
    """τ(q, q̇, q̈) without friction, derived from the bodies' kinetic energy with sympy."""
    q = sp.symbols("q1:5")
    qd = sp.symbols("qd1:5")
    qdd = sp.symbols("qdd1:5")
    t = sp.Symbol("t")
    f = [sp.Function(f"f{i}")(t) for i in range(4)]
    (m1, m2), (lc1, lc2), (i1, i2) = dyn.link_masses, dyn.com_distances, dyn.link_inertias
    m3, i4, g0 = dyn.quill_mass, dyn.wrist_inertia, dyn.gravity
    l1, l2 = dyn.robot.l1, dyn.robot.l2
    th1, th2, d3, th4 = f
    # Positions of the centres of mass, and the absolute angles of the bodies.
    p1 = sp.Matrix([lc1 * sp.cos(th1), lc1 * sp.sin(th1), 0])
    p2 = sp.Matrix([l1 * sp.cos(th1) + lc2 * sp.cos(th1 + th2),
                    l1 * sp.sin(th1) + lc2 * sp.sin(th1 + th2), 0])
    p3 = sp.Matrix([l1 * sp.cos(th1) + l2 * sp.cos(th1 + th2),
                    l1 * sp.sin(th1) + l2 * sp.sin(th1 + th2), d3])
    v2 = lambda p: (p.diff(t).T * p.diff(t))[0]                      # noqa: E731
    T = (m1 * v2(p1) + i1 * th1.diff(t) ** 2
         + m2 * v2(p2) + i2 * (th1 + th2).diff(t) ** 2
         + m3 * v2(p3) + i4 * (th1 + th2 + th4).diff(t) ** 2) / 2
    # Each motor's rotor spins at N times its joint's rate.
    T += sum(jm * (n * fj.diff(t)) ** 2 / 2
             for jm, n, fj in zip(dyn.rotor_inertias, dyn.gear_ratios, f))
    V = m3 * g0 * d3
    L = T - V
    tau = [sp.diff(sp.diff(L, fj.diff(t)), t) - sp.diff(L, fj) for fj in f]
    subs = {}
    for j in range(4):
        subs[f[j].diff(t, 2)] = qdd[j]
    for j in range(4):
        subs[f[j].diff(t)] = qd[j]
    for j in range(4):
        subs[f[j]] = q[j]
    tau = [e.subs(subs) for e in tau]
    return sp.lambdify([q, qd, qdd], tau, "numpy")


def test_inverse_dynamics_matches_an_independent_lagrangian():
    tau_of = lagrangian_torques()
    q, qd, qdd = random_states(50)
    ours = dyn.inverse_dynamics(q, qd, qdd) - dyn.friction(qd)
    ref = np.array([np.array(tau_of(a, b, c), dtype=float) for a, b, c in zip(q, qd, qdd)])
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-10)


def test_mass_matrix_is_symmetric_positive_definite_and_d3_decoupled():
    q, _, _ = random_states(200, seed=1)
    M = dyn.mass_matrix(q)
    np.testing.assert_allclose(M, np.swapaxes(M, -1, -2))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    np.testing.assert_array_equal(M[:, 2, [0, 1, 3]], 0.0)
    # It depends on the elbow angle only.
    q2 = q.copy()
    q2[:, [0, 2, 3]] = 0.0
    np.testing.assert_allclose(dyn.mass_matrix(q2), M)


def test_kinetic_energy_equals_half_qd_M_qd_from_finite_differences():
    # ½ q̇ᵀ M q̇ against the bodies' energy from numerically differentiated positions.
    (m1, m2), (lc1, lc2), (i1, i2) = dyn.link_masses, dyn.com_distances, dyn.link_inertias
    l1, l2 = dyn.robot.l1, dyn.robot.l2

    def com(q):
        a, b = q[0], q[0] + q[1]
        return (np.array([lc1 * np.cos(a), lc1 * np.sin(a), 0]),
                np.array([l1 * np.cos(a) + lc2 * np.cos(b), l1 * np.sin(a) + lc2 * np.sin(b), 0]),
                np.array([l1 * np.cos(a) + l2 * np.cos(b), l1 * np.sin(a) + l2 * np.sin(b), q[2]]))

    q, qd, _ = random_states(20, seed=2)
    for qi, vi in zip(q, qd):
        h = 1e-6
        vel = [(p - m) / (2 * h) for p, m in zip(com(qi + h * vi), com(qi - h * vi))]
        w = [vi[0], vi[0] + vi[1], vi[0] + vi[1] + vi[3]]
        T = 0.5 * (m1 * vel[0] @ vel[0] + m2 * vel[1] @ vel[1] + dyn.quill_mass * vel[2] @ vel[2]
                   + i1 * w[0] ** 2 + i2 * w[1] ** 2 + dyn.wrist_inertia * w[2] ** 2
                   + sum(j * (n * v) ** 2 for j, n, v in
                         zip(dyn.rotor_inertias, dyn.gear_ratios, vi)))
        assert dyn.kinetic_energy(qi, vi) == pytest.approx(T, rel=1e-8)


def test_forward_dynamics_inverts_inverse_dynamics():
    q, qd, qdd = random_states(30, seed=3)
    tau = dyn.inverse_dynamics(q, qd, qdd)
    for a, b, c, t in zip(q, qd, qdd, tau):
        np.testing.assert_allclose(dyn.forward_dynamics(a, b, t), c, rtol=1e-9, atol=1e-9)


def test_friction_is_smooth_odd_and_bounded_by_its_parts():
    v = np.linspace(-2, 2, 401)[:, None] * np.ones(4)
    f = dyn.friction(v)
    np.testing.assert_allclose(f, -dyn.friction(-v))
    b, F = np.array(dyn.viscous), np.array(dyn.coulomb)
    assert np.all(np.abs(f) <= b * np.abs(v) + F + 1e-12)
    # Far from rest the Coulomb part is its full value.
    np.testing.assert_allclose(dyn.friction(np.full(4, 2.0)), 2 * b + F, rtol=1e-6)


# ---------------------------------------------------------------------- the simulator
def test_simulator_closed_form_solve_matches_dense_solve():
    sim = dyn.simulator()
    q, qd, _ = random_states(30, seed=4)
    rng = np.random.default_rng(5)
    for a, b in zip(q, qd):
        tau = rng.uniform(-1, 1, 4) * np.array(dyn.torque_limits)
        np.testing.assert_allclose(sim.accelerations(list(a), list(b), list(tau)),
                                   dyn.forward_dynamics(a, b, tau), rtol=1e-10, atol=1e-9)


def zoh_torques(n, seed=6):
    """A torque per 1 ms period: smooth random-ish waves within the drives' limits."""
    t = np.arange(n) * 1e-3
    lim = np.array(dyn.torque_limits)
    tau = 0.15 * lim * np.sin(2 * np.pi * np.array([1.3, 2.1, 0.7, 3.0]) * t[:, None])
    tau[:, 2] += dyn.quill_mass * dyn.gravity
    return tau


def reference_solution(q0, tau, dt=1e-3):
    """scipy's RK45 at tight tolerance, one period at a time with the torque held."""
    y = np.concatenate([q0, np.zeros(4)])
    for u in tau:
        sol = solve_ivp(lambda t, s: np.concatenate([s[4:], dyn.forward_dynamics(s[:4], s[4:], u)]),
                        (0, dt), y, rtol=1e-10, atol=1e-12)
        y = sol.y[:, -1]
    return y


def test_integration_converges_to_scipy_reference_with_first_order():
    q0 = np.array([0.3, 1.0, 0.1, 0.0])
    tau = zoh_torques(300)
    ref = reference_solution(q0, tau)
    errors = []
    for sub in (1, 2, 4):
        sim = dyn.simulator(q0, dt=1e-3, substeps=sub)
        for u in tau:
            sim.step(u)
        errors.append(np.max(np.abs(np.concatenate([sim.q, sim.qd]) - ref)))
    # Semi-implicit Euler is first order: halving the step halves the error.
    assert errors[0] < 1e-2 * np.max(np.abs(ref))          # 1 % after 0.3 s at 1 ms
    assert errors[1] < 0.65 * errors[0] and errors[2] < 0.65 * errors[1]


def test_energy_is_kept_without_friction_and_lost_with_it():
    frictionless = ScaraDynamics(viscous=(0, 0, 0, 0), coulomb=(0, 0, 0, 0))
    hold_z = [0.0, 0.0, frictionless.quill_mass * frictionless.gravity, 0.0]
    q0, qd0 = [0.2, 0.8, 0.1, 0.0], [1.0, -1.5, 0.0, 2.0]
    sim = frictionless.simulator(q0, qd0, substeps=1)
    e0 = float(frictionless.kinetic_energy(q0, qd0))
    energies = []
    for _ in range(2000):
        sim.step(hold_z)
        energies.append(float(frictionless.kinetic_energy(sim.q, sim.qd)))
    assert max(abs(e - e0) for e in energies) < 1e-3 * e0       # symplectic: bounded drift

    sim = dyn.simulator(q0, qd0)
    hold_z = [0.0, 0.0, dyn.quill_mass * dyn.gravity, 0.0]
    energies = [float(dyn.kinetic_energy(q0, qd0))]
    for _ in range(4000):
        sim.step(hold_z)
        energies.append(float(dyn.kinetic_energy(sim.q, sim.qd)))
    assert np.all(np.diff(energies) <= 1e-12)
    assert energies[-1] < 1e-6 * energies[0]                      # friction stops it
    assert max(abs(v) for v in sim.qd) < 1e-3                     # and no chatter at rest


def test_holding_the_quill_takes_its_weight():
    sim = dyn.simulator([0, 0, 0.1, 0])
    for _ in range(200):
        sim.step([0, 0, dyn.quill_mass * dyn.gravity, 0])
    assert sim.q == pytest.approx([0, 0, 0.1, 0], abs=1e-12)
    sim.step([0, 0, 0, 0])
    assert sim.qd[2] < 0                                          # without it, it falls


def test_drives_saturate_at_their_peak_torque():
    a = dyn.simulator([0.1, 0.2, 0.1, 0.0])
    b = dyn.simulator([0.1, 0.2, 0.1, 0.0])
    lim = list(dyn.torque_limits)
    a.step([1e6, -1e6, 1e6, 0.0])
    b.step([lim[0], -lim[1], lim[2], 0.0])
    assert a.saturated == [True, True, True, False]
    assert b.saturated == [False] * 4
    assert a.q == b.q and a.qd == b.qd


def test_blocked_joint_stays_put_and_the_others_follow_reduced_dynamics():
    q0 = [0.3, 1.0, 0.1, 0.2]
    sim = dyn.simulator(q0)
    sim.block(1)
    tau = [20.0, 30.0, dyn.quill_mass * dyn.gravity + 5.0, 0.5]
    acc = sim.accelerations(sim.q, sim.qd, tau)
    assert acc[1] == 0.0
    # The free joints solve M_ff a_f = rhs_f: check by the full equation's free rows.
    free = [0, 2, 3]
    rhs = np.array(tau) - dyn.coriolis(q0, np.zeros(4)) - dyn.gravity_torque() \
        - dyn.friction(np.zeros(4))
    M = dyn.mass_matrix(q0)
    np.testing.assert_allclose((M @ np.array(acc))[free], rhs[free], rtol=1e-10)
    np.testing.assert_allclose(acc, dyn.forward_dynamics(q0, np.zeros(4), tau, blocked=[1]))
    for _ in range(300):
        sim.step(tau)
    assert sim.q[1] == q0[1] and sim.qd[1] == 0.0
    assert abs(sim.q[0] - q0[0]) > 0.01
    sim.release(1)
    sim.step(tau)
    assert sim.q[1] != q0[1]


def test_brakes_stop_every_joint():
    sim = dyn.simulator([0.1, 0.2, 0.1, 0.0], [1.0, 1.0, 0.1, 1.0])
    sim.engage_brakes()
    held = list(sim.q)
    for _ in range(10):
        sim.step([100.0, 50.0, 0.0, 5.0])
    assert sim.q == held and sim.qd == [0.0] * 4
    assert sim.blocked == frozenset(range(4))


def test_stable_substeps_grow_with_stiffer_friction():
    assert dyn.stable_substeps(1e-3) == 1
    stiff = ScaraDynamics(friction_velocity=(1e-4, 1e-4, 1e-5, 1e-4))
    n = stiff.stable_substeps(1e-3)
    assert n > 10
    # With the chosen sub-steps a joint coasting to rest stays calm.
    sim = stiff.simulator([0.0, 0.5, 0.1, 0.0], [0.0, 0.0, 0.0, 0.3])
    assert sim.substeps == n
    for _ in range(300):
        sim.step([0, 0, stiff.quill_mass * stiff.gravity, 0])
    assert all(math.isfinite(v) and abs(v) < 1e-2 for v in sim.qd)


def test_parameters_and_links_come_from_the_robot():
    robot = Scara(l1=0.4, l2=0.3)
    d = ScaraDynamics(robot=robot)
    a, b, c = d.arm_constants
    assert c == pytest.approx((6.0 * 0.12 + 2.5 * 0.3) * 0.4)
    p = d.parameters()
    assert p["robot"]["l1"] == 0.4 and p["gear_ratios"][0] == 80.0
    assert np.all(d.nominal_inertias() > 0)


@pytest.mark.parametrize("kwargs, match", [
    ({"link_masses": (1.0, -1.0)}, "link_masses"),
    ({"gear_ratios": (1.0, 0.0, 1.0, 1.0)}, r"gear_ratios\[1\].*theta2"),
    ({"viscous": (1.0, 1.0, 1.0)}, "viscous"),
    ({"friction_velocity": (1.0, 1.0, np.nan, 1.0)}, "friction_velocity"),
    ({"robot": "scara"}, "robot"),
])
def test_bad_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScaraDynamics(**kwargs)


def test_bad_simulator_arguments():
    with pytest.raises(ValueError, match="substeps"):
        ScaraSimulator(dyn, substeps=0)
    with pytest.raises(ValueError, match="q0"):
        ScaraSimulator(dyn, q0=[0, 0, 0])
    with pytest.raises(ValueError, match="joint"):
        dyn.simulator().block(4)
    with pytest.raises(ValueError, match="joint"):
        BlockedJoint(7, 0.1)
    with pytest.raises(ValueError, match="at"):
        BlockedJoint(1, -1.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"quill_mass": [1.0, 2.0]}, r"`quill_mass` must be one number"),
    ({"gravity": "9.81"}, r"`gravity` must be a number"),
    ({"wrist_inertia": -0.1}, r"`wrist_inertia` must not be negative"),
])
def test_bad_scalar_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ScaraDynamics(**kwargs)


@pytest.mark.parametrize("call, match", [
    (lambda: dyn.coriolis(np.zeros((2, 4)), np.zeros((3, 4))), r"`q` \(shape \(2, 4\)\) and `qd`"),
    (lambda: dyn.inverse_dynamics(np.zeros((2, 4)), np.zeros(4), np.zeros((3, 4))),
     r"`q` \(shape \(2, 4\)\) and `qdd`"),
    (lambda: dyn.forward_dynamics(np.zeros(4), np.zeros(4), np.zeros(4), blocked=[7]),
     r"`blocked\[0\]` must be a joint index 0..3"),
    (lambda: dyn.forward_dynamics(np.zeros(4), np.zeros(4), np.zeros(4), blocked="x"),
     r"`blocked\[0\]` must be a joint index"),
    (lambda: dyn.friction(None), r"`qd` must be an array of real numbers, got None"),
    (lambda: dyn.stable_substeps(1e-3, safety=0), r"`safety` must be positive"),
    (lambda: dyn.stable_substeps("1ms"), r"`dt` must be a number"),
])
def test_bad_model_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_forward_dynamics_takes_one_blocked_joint_as_an_int():
    tau = np.array([1.0, 1.0, 30.0, 0.1])
    one = dyn.forward_dynamics(np.zeros(4), np.zeros(4), tau, blocked=1)
    np.testing.assert_array_equal(one, dyn.forward_dynamics(np.zeros(4), np.zeros(4), tau,
                                                            blocked=[1]))
    assert one[1] == 0.0


@pytest.mark.parametrize("tau, match", [
    ([1.0, 2.0], r"`tau` must have one value per joint \(4\)"),
    ("abcd", r"`tau` must be an array of real numbers"),
    ([0.0, np.nan, 0.0, 0.0], r"`tau` must hold finite numbers only, but `tau\[1\]` is nan"),
])
def test_simulator_step_refuses_bad_torques_and_leaves_the_state(tau, match):
    # Regression: a NaN torque was integrated silently, a short list raised IndexError.
    sim = dyn.simulator(np.array([0.1, 0.2, 0.1, 0.0]))
    before = sim.state
    with pytest.raises(ValueError, match=match):
        sim.step(tau)
    np.testing.assert_array_equal(sim.state[0], before[0])
    assert sim.steps == 0


def test_simulator_joint_arguments_are_checked():
    sim = dyn.simulator()
    for call in (lambda: sim.release(5), lambda: sim.block(True), lambda: sim.block(1.0)):
        with pytest.raises(ValueError, match=r"`joint` must be a joint index 0..3"):
            call()
    with pytest.raises(ValueError, match=r"`q` must have one value per joint"):
        sim.accelerations([0.0], [0.0] * 4, [0.0] * 4)
    with pytest.raises(ValueError, match=r"`at` must be a number, got 'x'"):
        BlockedJoint(1, "x")
    with pytest.raises(ValueError, match="joint"):
        BlockedJoint(True, 0.1)
    assert BlockedJoint(np.int64(2), 1).at == 1.0 and type(BlockedJoint(np.int64(2)).joint) is int


def test_checked_step_matches_the_controllers_unchecked_step():
    tau = [20.0, -5.0, 30.0, 0.2]
    a, b = dyn.simulator(), dyn.simulator()
    for _ in range(50):
        a.step(np.array(tau))
        b.step_unchecked(tau)
    assert a.q == b.q and a.qd == b.qd
