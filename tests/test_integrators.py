"""RK4 convergence order and the timing checks."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.core.integrators import hold_and_integrate, steps_per_period, whole_periods
from trackctl.plants.planar2 import Planar2

ARM = Planar2(payload=0.5, gravity=9.81, friction=(0.1, 0.2))
X0 = jnp.array([0.2, 0.9, 1.5, -2.0])
U = jnp.array([3.0, -1.0])


def integrate(h: float, T: float = 1.0) -> np.ndarray:
    n = round(T / h)
    return np.asarray(jax.jit(lambda x: hold_and_integrate(ARM, jnp.float64(0.0), x, U, h, n))(X0))


def test_rk4_is_fourth_order():
    """Errors at h = 5, 2.5, 1.25 ms against h = 1/81920 s over 1 s of forced motion.

    Observed order log2(e(h)/e(h/2)) must lie in 4 ± 0.15 (measured 3.91 and 3.96; at
    h ≥ 10 ms the motion is not yet in the asymptotic range and the order reads 3.7–4.4).
    """
    exact = integrate(1.0 / 81920)
    errors = [np.linalg.norm(integrate(h) - exact) for h in (0.005, 0.0025, 0.00125)]
    orders = [np.log2(a / b) for a, b in zip(errors, errors[1:], strict=False)]
    assert all(3.85 < p < 4.15 for p in orders), orders


def test_substeps_equal_one_long_integration():
    """Ten sub-steps of h in one period equal ten separate one-step calls (to 1e-14)."""
    a = hold_and_integrate(ARM, jnp.float64(0.0), X0, U, 1e-4, 10)
    b = X0
    for i in range(10):
        b = hold_and_integrate(ARM, jnp.float64(i * 1e-4), b, U, 1e-4, 1)
    np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-15)


def test_steps_per_period():
    assert steps_per_period(1e-3, 1e-4) == 10
    assert steps_per_period(1.5e-3, 1.5e-3) == 1


@pytest.mark.parametrize("ts, h", [(1e-3, 3e-4), (1e-3, 2e-3), (1e-3, 0.0)])
def test_bad_plant_step_names_both_numbers(ts, h):
    with pytest.raises(ValueError) as err:
        steps_per_period(ts, h)
    assert str(ts) in str(err.value) and str(h) in str(err.value)


def test_duration_must_be_whole_periods():
    assert whole_periods(10.0, 1e-3) == 10000
    with pytest.raises(ValueError, match=r"0\.0105 s.*0\.001 s"):
        whole_periods(0.0105, 1e-3)
