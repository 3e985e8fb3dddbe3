"""Declaring physical parameters on component pytrees."""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax.numpy as jnp


def as_float64(value: Any):
    """Convert a parameter to a float64 array (a pytree leaf that ``vmap`` can batch)."""
    return jnp.asarray(value, dtype=jnp.float64)


def param(default: Any = None):
    """A float64 array field of an ``equinox.Module``, converted on construction.

    Parameters
    ----------
    default : scalar or sequence, optional
        Default value; omitted, the field is required.
    """
    if default is None:
        return eqx.field(converter=as_float64)
    return eqx.field(default=default, converter=as_float64)


def as_int32(value: Any):
    """Convert an integer parameter (counts, lags in periods) to an int32 array."""
    return jnp.asarray(value, dtype=jnp.int32)


def int_param():
    """A required int32 array field of an ``equinox.Module``, converted on construction."""
    return eqx.field(converter=as_int32)
