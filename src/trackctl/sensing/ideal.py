"""The ideal sensor: the controller sees the true output, this period."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.core.types import Measurement


class IdealSensor(eqx.Module):
    """Exact, undelayed measurement of the plant output (age 0)."""

    def init(self, key: jax.Array) -> jax.Array:
        return jnp.zeros(())

    def step(self, state, y, t, key):
        return state, Measurement(value=y, age=jnp.zeros((), dtype=jnp.int32))
