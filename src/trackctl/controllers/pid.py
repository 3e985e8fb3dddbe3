"""PID joint control with back-calculation anti-windup."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.controllers.errors import joint_errors
from trackctl.core.params import param
from trackctl.core.types import Measurement, Reference


class PID(eqx.Module):
    """Discrete PID per joint with back-calculation anti-windup (Åström & Hägglund, 2006, §3.5).

    Per control period, with ``I`` the integral term (N·m):

        v = Kp e + I + Kd ė,     τ = sat(v) = clip(v, -u_limit, u_limit)
        I ← I + Ts (Ki e + (τ - v) / Tt)

    While the output is unsaturated ``τ = v`` and this is a plain forward-Euler PID; in
    saturation the integral is pulled back towards the limit with time constant ``Tt``.
    With ``u_limit = inf`` no windup can occur and ``Tt`` plays no part.

    Attributes
    ----------
    kp : jax.Array, shape (n,)
        Proportional gains (N·m/rad).
    ki : jax.Array, shape (n,)
        Integral gains (N·m/(rad·s)).
    kd : jax.Array, shape (n,)
        Derivative gains (N·m·s/rad).
    sample_time : jax.Array
        Control period ``Ts`` (s).
    u_limit : jax.Array, shape (n,)
        Output limit the anti-windup acts on (N·m); should equal the actuator's saturation.
    tracking_time : jax.Array, shape (n,)
        Anti-windup time constant ``Tt`` (s); a common choice is ``sqrt(Ti Td)`` with
        ``Ti = Kp/Ki``, ``Td = Kd/Kp``.
    """

    kp: jax.Array = param()
    ki: jax.Array = param()
    kd: jax.Array = param()
    sample_time: jax.Array = param()
    u_limit: jax.Array = param()
    tracking_time: jax.Array = param()

    def init(self, key: jax.Array) -> jax.Array:
        return jnp.zeros_like(self.kp)

    def step(self, state: jax.Array, obs: Measurement, ref: Reference):
        e, ed = joint_errors(obs, ref)
        v = self.kp * e + state + self.kd * ed
        u = jnp.clip(v, -self.u_limit, self.u_limit)
        integral = state + self.sample_time * (self.ki * e + (u - v) / self.tracking_time)
        return integral, u
