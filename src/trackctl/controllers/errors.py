"""Tracking errors from a joint-space measurement ``[q, q̇]`` and a reference."""

from __future__ import annotations

import jax

from trackctl.core.types import Measurement, Reference


def joint_errors(obs: Measurement, ref: Reference) -> tuple[jax.Array, jax.Array]:
    """Position and velocity errors ``e = q_d - q``, ``ė = q̇_d - q̇``.

    The measurement is ``[q, q̇]`` with as many positions as the reference has channels.
    """
    n = ref.pos.shape[0]
    return ref.pos - obs.value[:n], ref.vel - obs.value[n : 2 * n]


def measured_joints(obs: Measurement, n: int) -> tuple[jax.Array, jax.Array]:
    """Measured ``q`` and ``q̇`` from a measurement ``[q, q̇]``."""
    return obs.value[:n], obs.value[n : 2 * n]
