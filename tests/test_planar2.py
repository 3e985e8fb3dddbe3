"""planar2 against an independent Lagrangian, and energy conservation.

Oracle: kinetic and potential energy written from the positions of the link centres of
mass and the payload (not from a1..a4), M = ∂²T/∂q̇², bias from Lagrange's equations
τ = M q̈ + Ṁ q̇ − ∂T/∂q + ∂V/∂q, all by jax autodiff. Tolerance 1e-10 (float64 round-off
on quantities of order 10).
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.controllers.pd import PD
from trackctl.core.simulate import simulate
from trackctl.plants.planar2 import Planar2
from trackctl.trajectories.quintic import Quintic

ARM = Planar2(payload=0.7, gravity=9.81)


def points(p: Planar2, q):
    """World positions of link-1 COM, link-2 COM (δ2 clockwise from the link, as 003's M11
    implies) and the payload."""
    q12 = q[0] + q[1]
    elbow = p.l1 * jnp.array([jnp.cos(q[0]), jnp.sin(q[0])])
    c1 = p.lc1 * jnp.array([jnp.cos(q[0]), jnp.sin(q[0])])
    c2 = elbow + p.lc2 * jnp.array([jnp.cos(q12 - p.delta2), jnp.sin(q12 - p.delta2)])
    tip = elbow + p.l2 * jnp.array([jnp.cos(q12), jnp.sin(q12)])
    return c1, c2, tip


def kinetic(p: Planar2, q, qd):
    vel = jax.jvp(lambda q_: points(p, q_), (q,), (qd,))[1]
    v1, v2, vp = vel
    return 0.5 * (
        p.m1 * v1 @ v1
        + p.I1 * qd[0] ** 2
        + p.m2 * v2 @ v2
        + p.I2 * (qd[0] + qd[1]) ** 2
        + p.payload * vp @ vp
    )


def potential(p: Planar2, q):
    c1, c2, tip = points(p, q)
    return p.gravity * (p.m1 * c1[1] + p.m2 * c2[1] + p.payload * tip[1])


def oracle_mass(p, q):
    return jax.hessian(lambda qd: kinetic(p, q, qd))(jnp.zeros(2))


def oracle_bias(p, q, qd):
    mdot = jax.jvp(lambda q_: oracle_mass(p, q_), (q,), (qd,))[1]
    dT_dq = jax.grad(lambda q_: kinetic(p, q_, qd))(q)
    dV_dq = jax.grad(lambda q_: potential(p, q_))(q)
    return mdot @ qd - dT_dq + dV_dq


@pytest.mark.parametrize("seed", range(5))
def test_mass_matrix_and_bias_match_lagrangian(seed):
    rng = np.random.default_rng(seed)
    q, qd = jnp.asarray(rng.uniform(-3, 3, 2)), jnp.asarray(rng.uniform(-3, 3, 2))
    np.testing.assert_allclose(ARM.mass_matrix(q), oracle_mass(ARM, q), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(ARM.bias(q, qd), oracle_bias(ARM, q, qd), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(
        ARM.gravity_torque(q), jax.grad(lambda q_: potential(ARM, q_))(q), rtol=1e-10, atol=1e-10
    )
    np.testing.assert_allclose(
        ARM.potential_energy(q) - ARM.potential_energy(jnp.zeros(2)),
        potential(ARM, q) - potential(ARM, jnp.zeros(2)),
        rtol=1e-10,
        atol=1e-10,
    )


def test_mdot_minus_2c_is_skew_symmetric():
    q, qd = jnp.array([0.4, -1.1]), jnp.array([2.0, -0.7])
    mdot = jax.jvp(ARM.mass_matrix, (q,), (qd,))[1]
    n = mdot - 2 * ARM.coriolis(q, qd)
    np.testing.assert_allclose(n + n.T, 0.0, atol=1e-12)


def test_coefficients_reduce_to_003_without_payload():
    """003 line 60: a1 = I1 + m1 lc1² + Ie + me lce² + me l1², a2 = Ie + me lce², ..."""
    p = Planar2()
    a1 = 0.12 + 1 * 0.5**2 + 0.25 + 2 * 0.6**2 + 2 * 1**2
    a2 = 0.25 + 2 * 0.6**2
    a3 = 2 * 1 * 0.6 * math.cos(math.pi / 6)
    a4 = 2 * 1 * 0.6 * math.sin(math.pi / 6)
    q2 = 0.8
    expected = np.array(
        [
            [
                a1 + 2 * a3 * math.cos(q2) + 2 * a4 * math.sin(q2),
                a2 + a3 * math.cos(q2) + a4 * math.sin(q2),
            ],
            [a2 + a3 * math.cos(q2) + a4 * math.sin(q2), a2],
        ]
    )
    np.testing.assert_allclose(p.mass_matrix(jnp.array([0.3, q2])), expected, rtol=1e-14)


@pytest.mark.parametrize("gravity", [0.0, 9.81])
def test_zero_torque_conserves_energy(gravity):
    """Frictionless arm, zero torque, 10 s at h = 1 ms by RK4.

    Bound: relative drift of T + V below 1e-7 (measured ~1e-9 to 1e-8: RK4's local error
    O(h⁵) on a motion with joint rates up to ~6 rad/s).
    """
    arm = Planar2(payload=0.5, gravity=gravity)
    hold = Quintic(start=jnp.zeros(2), goal=jnp.zeros(2))
    x0 = jnp.array([0.3, -0.5, 1.0, -1.5])
    trace = simulate(
        arm, PD(kp=jnp.zeros(2), kd=jnp.zeros(2)), hold, sample_time=1e-3, duration=10.0, x0=x0
    )
    energy = np.array(
        [arm.kinetic_energy(x[:2], x[2:]) + arm.potential_energy(x[:2]) for x in trace.state[::100]]
    )
    scale = float(arm.kinetic_energy(x0[:2], x0[2:])) + abs(float(arm.potential_energy(x0[:2])))
    assert trace.status == "ok"
    assert np.max(np.abs(energy - energy[0])) / scale < 1e-7


def test_friction_dissipation_balances_energy():
    """Viscous friction, zero torque: E(T) − E(0) = −∫ q̇ᵀ F q̇ dt.

    The integral is taken by the trapezoid rule on the 1 ms samples; tolerance 1e-5 of the
    energy lost (trapezoid error O(h²) on a smooth integrand).
    """
    arm = Planar2(friction=(0.3, 0.5))
    hold = Quintic(start=jnp.zeros(2), goal=jnp.zeros(2))
    x0 = jnp.array([0.3, -0.5, 1.0, -1.5])
    trace = simulate(
        arm, PD(kp=jnp.zeros(2), kd=jnp.zeros(2)), hold, sample_time=1e-3, duration=2.0, x0=x0
    )
    qd = trace.state[:, 2:]
    energy = np.array([float(arm.kinetic_energy(x[:2], x[2:])) for x in trace.state])
    power = (qd**2 * np.array([0.3, 0.5])).sum(1)
    dissipated = np.trapezoid(power, trace.time)
    lost = energy[0] - energy[-1]
    assert lost > 0.3 * energy[0]
    assert abs(lost - dissipated) < 1e-5 * lost


@pytest.mark.parametrize("seed", range(3))
def test_fast_paths_equal_matrix_forms(seed):
    """bias/inverse/forward dynamics (scalar code) equal C q̇ + G + F q̇ and M q̈ + bias (1e-12)."""
    arm = Planar2(payload=0.4, gravity=9.81, friction=(0.2, 0.3))
    rng = np.random.default_rng(seed)
    q, qd, qdd = (jnp.asarray(rng.uniform(-2, 2, 2)) for _ in range(3))
    bias = arm.coriolis(q, qd) @ qd + arm.gravity_torque(q) + arm.friction_torque(qd)
    np.testing.assert_allclose(arm.bias(q, qd), bias, rtol=1e-12, atol=1e-12)
    tau = arm.mass_matrix(q) @ qdd + bias
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd), tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, rtol=1e-10, atol=1e-10)
