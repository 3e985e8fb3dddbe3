"""Slew-rate limit on the applied input."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.core.params import param


class RateLimit(eqx.Module):
    """``u_k = u_{k−1} + clip(u_cmd − u_{k−1}, −r Ts, r Ts)``, starting from ``u_{−1} = 0``.

    Attributes
    ----------
    rate : jax.Array, shape (n_input,)
        Largest rate of change per channel (input units per second, e.g. N·m/s).
    sample_time : jax.Array
        Control period ``Ts`` (s).
    """

    rate: jax.Array = param()
    sample_time: jax.Array = param()

    def init(self, key: jax.Array) -> jax.Array:
        return jnp.zeros_like(self.rate)

    def apply(self, state: jax.Array, u: jax.Array, t: jax.Array):
        step = self.rate * self.sample_time
        out = state + jnp.clip(u - state, -step, step)
        return out, out
