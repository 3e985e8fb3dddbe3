"""Helpers shared by rigid manipulators written as ``M(q) q̈ + C(q, q̇) q̇ + G(q) + F q̇ = τ``.

The state is ``x = [q, q̇]`` and the output seen by the sensors is the same vector (joint
encoders and tachometers); the tracked output is ``q``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from trackctl.core.types import Reference


def split_state(x: jax.Array, n_dof: int) -> tuple[jax.Array, jax.Array]:
    """Joint positions and velocities from a state ``[q, q̇]``."""
    return x[:n_dof], x[n_dof:]


def state_on_reference(ref: Reference) -> jax.Array:
    """The state ``[q_d(0), q̇_d(0)]`` that starts a manipulator exactly on its reference."""
    return jnp.concatenate([ref.pos, ref.vel])


def matvec(a: jax.Array, v: jax.Array) -> jax.Array:
    """``a @ v`` written as broadcast-multiply-sum, which XLA on CPU fuses (ARCHITECTURE.md)."""
    return (a * v).sum(-1)
