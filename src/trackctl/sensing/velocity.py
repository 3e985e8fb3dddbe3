"""Velocity estimation from measured positions."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.core.params import Param, param
from trackctl.core.types import Sample

METHODS = ("backward", "central", "lowpass")


class VelocityEstimator(eqx.Module):
    """Replace the rate channels ``[n, 2n)`` by an estimate from the positions ``[0, n)``.

    With positions ``p_k`` sampled every ``Ts``:

    - ``backward``: ``v_k = (p_k − p_{k−1}) / Ts``;
    - ``central``:  ``v_k = (p_k − p_{k−2}) / (2 Ts)``, the central difference of 002 §2.B
      made causal: it estimates the rate at ``k − 1``, one period late;
    - ``lowpass``:  ``v_k = a v_{k−1} + (1 − a)(p_k − p_{k−1}) / Ts``, ``a = exp(−ω_c Ts)``,
      the backward difference through a first-order low-pass of cutoff ``ω_c`` (rad/s).

    The memory starts at the first measured position (first estimate 0, an estimator that
    starts at rest), or, with ``moving``, along the rate channels of the first sample
    (``p₋ⱼ = p₀ − j Ts v₀``, the low-pass's memory at ``v₀``): a differentiator that was
    already running on a machine in motion at ``t = 0``, whose first estimate is that rate.
    The age of the measurement is unchanged: the estimate is computed from the positions
    delivered.

    Attributes
    ----------
    method : str
        One of ``backward``, ``central``, ``lowpass`` (static).
    n : int
        Number of position channels (static).
    sample_time : jax.Array
        ``Ts`` (s).
    smoothing : jax.Array
        ``a`` of the low-pass (unused by the other methods).
    moving : bool
        Start the memory along the first sample's rates (static; default False: at rest).
    """

    method: str = eqx.field(static=True)
    n: int = eqx.field(static=True)
    sample_time: Param = param()
    smoothing: Param = param(0.0)
    moving: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        """Refuse an unknown estimation method."""
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")

    def init(self, key: jax.Array):
        """Previous two positions, previous estimate, and whether the memory is filled."""
        z = jnp.zeros(self.n)
        return (z, z, z, jnp.array(False))

    def step(self, state, meas: Sample, t, key):
        """Transform one sample (``Sensor.step``)."""
        p_prev, p_prev2, v_prev, primed = state
        p = meas.value[: self.n]
        if self.moving:
            rate = meas.value[self.n : 2 * self.n]
            p_prev = jnp.where(primed, p_prev, p - self.sample_time * rate)
            p_prev2 = jnp.where(primed, p_prev2, p - 2.0 * self.sample_time * rate)
            v_prev = jnp.where(primed, v_prev, rate)
        else:
            p_prev = jnp.where(primed, p_prev, p)
            p_prev2 = jnp.where(primed, p_prev2, p)
        backward = (p - p_prev) / self.sample_time
        if self.method == "backward":
            v = backward
        elif self.method == "central":
            v = (p - p_prev2) / (2 * self.sample_time)
        else:
            v = self.smoothing * v_prev + (1 - self.smoothing) * backward
        value = meas.value.at[self.n : 2 * self.n].set(v)
        noise = meas.noise.at[self.n : 2 * self.n].set(0.0)
        out = Sample(value=value, age=meas.age, noise=noise)
        return (p, p_prev, v, jnp.array(True)), out
