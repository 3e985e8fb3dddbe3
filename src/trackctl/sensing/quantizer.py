"""Encoder quantization."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.core.params import param
from trackctl.core.types import Measurement


class Quantizer(eqx.Module):
    """Round each channel to the nearest multiple of its resolution: ``y_q = r·round(y/r)``.

    The quantization error is at most half a count, ``|y_q − y| <= r/2``. An encoder with
    ``N`` counts per revolution has ``r = 2π/N`` rad (004: 5000 ppr; a linear encoder gives
    ``r`` in m directly).

    Attributes
    ----------
    resolution : jax.Array, shape (m,)
        One count per channel in the output's unit; 0 leaves a channel unquantized.
    """

    resolution: jax.Array = param()

    def init(self, key: jax.Array) -> jax.Array:
        return jnp.zeros(())

    def step(self, state, meas: Measurement, t, key):
        r = self.resolution
        safe = jnp.where(r > 0, r, 1.0)
        value = jnp.where(r > 0, safe * jnp.round(meas.value / safe), meas.value)
        return state, Measurement(value=value, age=meas.age, noise=meas.noise)
