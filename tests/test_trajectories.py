"""Analytic velocities and accelerations agree with autodiff of the position."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.trajectories.one_minus_cos import OneMinusCos
from trackctl.trajectories.quintic import Quintic
from trackctl.trajectories.sinusoids import SumOfSines

TRAJECTORIES = {
    "sum_of_sines_001": SumOfSines(
        offset=jnp.zeros(1),
        amplitude=jnp.array([[jnp.pi / 6], [-jnp.pi / 12]]),
        angular_frequency=jnp.array([[jnp.pi / 4], [jnp.pi / 6]]),
        phase=jnp.zeros((2, 1)),
    ),
    "one_minus_cos_003": OneMinusCos(
        offset=jnp.zeros(2),
        amplitude=jnp.deg2rad(jnp.array([30.0, 45.0])),
        angular_frequency=jnp.full(2, 2 * jnp.pi),
    ),
    "quintic": Quintic(
        start=jnp.array([0.0, 1.0]), goal=jnp.array([1.0, -0.5]), t0=0.5, move_time=2.0
    ),
}


@pytest.mark.parametrize("name", TRAJECTORIES)
@pytest.mark.parametrize("t", [0.1, 0.77, 1.3, 2.2])
def test_derivatives_match_autodiff(name, t):
    traj = TRAJECTORIES[name]
    pos = lambda s: traj.reference(s).pos  # noqa: E731
    t = jnp.float64(t)
    ref = traj.reference(t)
    np.testing.assert_allclose(ref.vel, jax.jacfwd(pos)(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(ref.acc, jax.jacfwd(jax.jacfwd(pos))(t), rtol=1e-12, atol=1e-12)


def test_001_reference_value():
    """001: q_d = π/6 sin(πt/4) − π/12 sin(πt/6); at t = 2 s: π/6 − π/12 · sin(π/3)."""
    ref = TRAJECTORIES["sum_of_sines_001"].reference(jnp.float64(2.0))
    np.testing.assert_allclose(ref.pos, [np.pi / 6 - np.pi / 12 * np.sin(np.pi / 3)], rtol=1e-14)


def test_quintic_rests_at_both_ends():
    traj = TRAJECTORIES["quintic"]
    for t, pos in [(0.0, [0.0, 1.0]), (0.5, [0.0, 1.0]), (2.5, [1.0, -0.5]), (4.0, [1.0, -0.5])]:
        ref = traj.reference(jnp.float64(t))
        np.testing.assert_allclose(ref.pos, pos, atol=1e-15)
        np.testing.assert_allclose(ref.vel, 0.0, atol=1e-15)
        np.testing.assert_allclose(ref.acc, 0.0, atol=1e-15)
    mid = traj.reference(jnp.float64(1.5))
    np.testing.assert_allclose(mid.pos, [0.5, 0.25], atol=1e-15)
