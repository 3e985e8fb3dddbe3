"""Encoder quantization: a plain quantizer and an incremental encoder with a random count phase."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.core.params import Param, param
from trackctl.core.types import Sample


@jax.custom_jvp
def round_straight_through(x: jax.Array) -> jax.Array:
    """``jnp.round(x)``, whose derivative is taken as 1 (a straight-through estimator).

    The true derivative of rounding is 0 almost everywhere, which would hide the plant's
    response from a gradient taken through the closed loop (``trackctl tune --method
    grad``); the encoder's mean response, the identity, is what a gain gradient needs.
    The value is exactly ``jnp.round(x)``.
    """
    return jnp.round(x)


@round_straight_through.defjvp
def _round_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    return jnp.round(x), dx


class Quantizer(eqx.Module):
    """Round each channel to the nearest multiple of its resolution: ``y_q = r·round(y/r)``.

    The quantization error is at most half a count, ``|y_q − y| <= r/2``. Derivatives pass
    straight through the rounding (``round_straight_through``). An encoder with
    ``N`` counts per revolution has ``r = 2π/N`` rad (004: 5000 ppr; a linear encoder gives
    ``r`` in m directly).

    Attributes
    ----------
    resolution : jax.Array, shape (m,)
        One count per channel in the output's unit; 0 leaves a channel unquantized.
    """

    resolution: Param = param()

    def init(self, key: jax.Array) -> jax.Array:
        """Initial state (``Sensor.init``)."""
        return jnp.zeros(())

    def step(self, state, meas: Sample, t, key):
        """Transform one sample (``Sensor.step``)."""
        r = self.resolution
        safe = jnp.where(r > 0, r, 1.0)
        value = jnp.where(r > 0, safe * round_straight_through(meas.value / safe), meas.value)
        return state, meas.replace(value)


class IncrementalEncoder(eqx.Module):
    """Incremental encoder: ``y = r·round((q − φ)/r) + φ`` per channel, ``φ`` drawn once per
    run uniform in ``[−r/2, r/2)`` (with ``random_phase`` false ``φ = 0``: ``Quantizer``).

    Where the disc's count edges fall against the joint's kinematic zero is set by how the
    disc was mounted and the machine homed, so the phase is unknown and drawn per run; the
    reading is in error by at most half a count, and the error's pattern along a motion
    depends on ``φ`` (the H4's and VELOCE's motor encoders, 002 §2 and 004 §IV).

    Attributes
    ----------
    resolution : jax.Array, shape (m,)
        One count per channel (rad); 0 leaves a channel unquantized.
    random_phase : bool
        Whether ``φ`` is drawn from the run key (static).
    """

    resolution: Param = param()
    random_phase: bool = eqx.field(static=True, default=True)

    def draws_random(self) -> bool:
        """Whether a channel is quantized with a random phase (``RandomComponent``)."""
        return self.random_phase and bool(np.any(np.asarray(self.resolution) > 0))

    def init(self, key: jax.Array) -> jax.Array:
        """The phase ``φ`` (``Sensor.init``)."""
        if not self.random_phase:
            return jnp.zeros_like(self.resolution)
        u = jax.random.uniform(key, self.resolution.shape, minval=-0.5, maxval=0.5)
        return u * self.resolution

    def step(self, state: jax.Array, meas: Sample, t, key):
        """Read one sample (``Sensor.step``); the phase is kept."""
        r = self.resolution
        safe = jnp.where(r > 0, r, 1.0)
        counts = round_straight_through((meas.value - state) / safe)
        return state, meas.replace(jnp.where(r > 0, safe * counts + state, meas.value))
