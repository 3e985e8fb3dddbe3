"""The ideal actuator: the input is applied as commanded."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp


class IdealActuator(eqx.Module):
    """Applies the commanded input unchanged."""

    def init(self, key: jax.Array) -> jax.Array:
        return jnp.zeros(())

    def apply(self, state, u, t):
        return state, u
