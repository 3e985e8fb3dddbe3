"""The flexible rotating–prismatic link: an independent kinetic energy, energy conservation,
the clamped–free beam's frequencies, and a positive definite M(q)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

from trackctl.core.integrators import rk4_step
from trackctl.plants import flexible_rp
from trackctl.plants.flexible_rp import FlexibleRP

PLANT = FlexibleRP()
RNG = np.random.default_rng(4)


def random_states(n):
    q = np.column_stack(
        [RNG.uniform(-np.pi, np.pi, n), RNG.uniform(-0.3, 0.5, n), RNG.uniform(-0.02, 0.02, (n, 2))]
    )
    qd = RNG.uniform(-2.0, 2.0, (n, 4))
    return q, qd


def material_point(plant, q, s):
    """Inertial position of the beam point ``s`` metres from the tip (the oracle's own
    kinematics: no Jacobian, only positions)."""
    exposed = plant.length + q[1]
    r = exposed - s
    xi = jnp.clip(r / exposed, 0.0, 1.0)
    phi = flexible_rp.mode_shapes(xi)[0]
    w = jnp.where(r > 0, phi @ q[2:], 0.0)
    c, sn = jnp.cos(q[0]), jnp.sin(q[0])
    return jnp.stack([c * r - sn * w, sn * r + c * w])


def kinetic_energy_oracle(plant, q, qd, n=400):
    """½ Σ m |v|² over the beam (midpoint rule in s, velocities by jax.jvp of positions),
    plus the payload and the hub."""
    exposed = plant.length + q[1]
    rho_a = plant.density * plant.area

    def point_energy(s, ds):
        _, v = jax.jvp(lambda q_: material_point(plant, q_, s), (q,), (qd,))
        return 0.5 * rho_a * ds * v @ v

    # exposed part [0, L] by Gauss–Legendre (smooth); the rigid rear rod [L, L_b] likewise
    nodes, weights = np.polynomial.legendre.leggauss(48)
    total = 0.0
    for a, b in ((0.0, exposed), (exposed, plant.beam_length)):
        s = (b - a) * (nodes + 1) / 2 + a
        total += sum(point_energy(si, (b - a) / 2 * wi) for si, wi in zip(s, weights, strict=True))
    _, v_tip = jax.jvp(lambda q_: material_point(plant, q_, 0.0), (q,), (qd,))
    return total + 0.5 * plant.payload * v_tip @ v_tip + 0.5 * plant.hub_inertia * qd[0] ** 2


def test_kinetic_energy_matches_an_independent_oracle():
    """M(q) from the hand-derived velocity Jacobian against ½∫ρA|∂p/∂q q̇|² (rtol 1e-10)."""
    for q, qd in zip(*random_states(4), strict=True):
        q, qd = jnp.asarray(q), jnp.asarray(qd)
        expected = kinetic_energy_oracle(PLANT, q, qd)
        assert float(PLANT.kinetic_energy(q, qd)) == pytest.approx(float(expected), rel=1e-10)


def test_mass_matrix_is_symmetric_positive_definite_over_the_operating_range():
    qs, _ = random_states(200)
    eig = np.array([np.linalg.eigvalsh(PLANT.mass_matrix(jnp.asarray(q))) for q in qs])
    assert eig.min() > 0.05  # kg or kg·m²; the smallest is a modal mass near the hub
    m = PLANT.mass_matrix(jnp.asarray(qs[0]))
    np.testing.assert_allclose(m, m.T, atol=1e-14)


@pytest.mark.parametrize(("gravity", "duration"), [(0.0, 1.0), (9.81, 0.3)])
def test_energy_is_conserved_with_no_input(gravity, duration):
    """RK4 at 0.1 ms from a swinging, sliding, vibrating state: |ΔE| / E < 1e-7.

    With gravity and no force the beam slides out of the hub, so that run is kept short
    (u stays within [−0.2, 0.2] m)."""
    plant = FlexibleRP(gravity=gravity)
    x = jnp.array([0.2, 0.1, 0.004, -0.001, 1.5, -0.3, 0.05, 0.2])
    step = jax.jit(lambda x_: rk4_step(plant, 0.0, x_, jnp.zeros(2), 1e-4))
    e0 = float(plant.energy(x))
    worst = 0.0
    for _ in range(10):
        x = jax.lax.fori_loop(0, int(round(duration * 1000)), lambda _, x_: step(x_), x)
        assert abs(float(x[1])) < 0.2
        worst = max(worst, abs(float(plant.energy(x)) - e0))
    assert worst / abs(e0) < 1e-7


def clamped_free_with_tip_mass(mu, k):
    """k-th root β of 1 + cos β cosh β + μ β (cos β sinh β − sin β cosh β) = 0."""

    def f(b):
        return (
            1 + np.cos(b) * np.cosh(b) + mu * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))
        )

    grid = np.linspace(0.5, 12.0, 2000)
    roots = [brentq(f, a, b) for a, b in zip(grid[:-1], grid[1:], strict=True) if f(a) * f(b) < 0]
    return roots[k]


@pytest.mark.parametrize("u", [0.0, 0.3])
def test_locked_joint_frequencies_match_the_clamped_free_beam_with_tip_mass(u):
    """First mode within 2 % (the issue's bound; measured about 0.1 %), second within 5 %."""
    plant = FlexibleRP(gravity=0.0)
    q = jnp.array([0.0, u, 0.0, 0.0])
    mass = np.asarray(plant.mass_matrix(q))[2:, 2:]
    stiffness = np.asarray(jax.hessian(plant.potential_energy)(q))[2:, 2:]
    omega = np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiffness)).real))
    length = plant.length + u
    rho_a = plant.density * plant.area
    mu = plant.payload / (rho_a * length)
    scale = np.sqrt(plant.youngs_modulus * plant.second_moment / (rho_a * length**4))
    exact = [clamped_free_with_tip_mass(mu, k) ** 2 * scale for k in (0, 1)]
    assert omega[0] == pytest.approx(exact[0], rel=0.02)
    assert omega[1] == pytest.approx(exact[1], rel=0.05)


def test_quadrature_is_converged():
    """The beam's part of M(q) with 24 Gauss–Legendre nodes equals 64 nodes' to 1e-12."""
    q = jnp.array([0.4, 0.2, 0.01, -0.004])

    def beam_part(xi, weights):
        phi, dphi, _ = (np.asarray(a) for a in flexible_rp.mode_shapes(xi))
        ax, nm = PLANT._jacobians(q, jnp.asarray(phi), jnp.asarray(dphi), jnp.asarray(xi))
        mass = PLANT.density * PLANT.area * (PLANT.length + q[1])
        return mass * (
            np.einsum("g,gi,gj->ij", weights, ax, ax) + np.einsum("g,gi,gj->ij", weights, nm, nm)
        )

    nodes, weights = np.polynomial.legendre.leggauss(64)
    fine = beam_part((nodes + 1) / 2, weights / 2)
    np.testing.assert_allclose(
        beam_part(flexible_rp.XI, flexible_rp.XI_WEIGHTS), fine, rtol=1e-12, atol=1e-12
    )


def test_initial_state_starts_at_rest_on_the_reference():
    from trackctl.core.types import Reference

    ref = Reference(pos=jnp.array([0.1, 0.02]), vel=jnp.zeros(2), acc=jnp.zeros(2))
    x = PLANT.initial_state(ref)
    np.testing.assert_allclose(PLANT.output(x)[:2], [0.1, 0.02], atol=1e-12)
    # The modal coordinates sit in gravity's static deflection: no elastic force remains.
    np.testing.assert_allclose(PLANT.bias(x[:4], x[4:])[2:], 0.0, atol=1e-9)


def test_structural_damping_only_dissipates():
    """With ζ = 0.02 and no input or gravity, the energy never rises (to RK4's 1e-9) and the
    vibration loses energy; ζ = 0 is the conservative model above."""
    plant = FlexibleRP(gravity=0.0, damping_ratio=0.02)
    x = jnp.array([0.2, 0.1, 0.004, -0.001, 0.5, -0.1, 0.05, 0.2])
    step = jax.jit(lambda x_: rk4_step(plant, 0.0, x_, jnp.zeros(2), 1e-4))
    energies = [float(plant.energy(x))]
    for _ in range(20):
        x = jax.lax.fori_loop(0, 100, lambda _, x_: step(x_), x)
        energies.append(float(plant.energy(x)))
    assert np.all(np.diff(energies) <= 1e-9 * energies[0])
    assert energies[-1] < 0.99 * energies[0]
