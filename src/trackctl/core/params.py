"""Declaring physical parameters on component pytrees.

Parameter fields convert their values to JAX arrays. Inside ``host_leaves()`` they convert
to read-only numpy arrays instead: a campaign builds its thousands of cases that way, since
making a JAX array costs tens of microseconds and a numpy array well under one, and the
compiled loop receives the same numbers either way.
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.errors import FieldError

if TYPE_CHECKING:
    Param = Any
else:
    Param = jax.Array
"""The annotation of a parameter field: a float64 ``jax.Array`` once built; its constructor
accepts any array-like (numbers, lists, numpy arrays), which ``param()`` converts, so type
checkers see the constructor argument as ``Any``."""


_HOST = contextvars.ContextVar("trackctl_host_leaves", default=False)


@contextlib.contextmanager
def host_leaves() -> Iterator[None]:
    """Within this block, parameter fields hold read-only numpy arrays, not JAX arrays.

    Values, shapes and dtypes are those of the JAX arrays the fields hold otherwise; a
    value that is already a JAX array (a tracer, a design computed with ``jnp``) stays one.
    """
    token = _HOST.set(True)
    try:
        yield
    finally:
        _HOST.reset(token)


def _convert(value: Any, np_dtype: Any, jnp_dtype: Any):
    if _HOST.get() and not isinstance(value, jax.Array):
        array = np.array(value, dtype=np_dtype)
        array.flags.writeable = False
        return array
    return jnp.asarray(value, dtype=jnp_dtype)


def as_float64(value: Any):
    """Convert a parameter to a float64 array (a pytree leaf that ``vmap`` can batch)."""
    return _convert(value, np.float64, jnp.float64)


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


def as_bool(value: Any):
    """Convert a flag parameter (masks) to a bool array."""
    return _convert(value, np.bool_, bool)


def bool_param():
    """A required bool array field of an ``equinox.Module``, converted on construction."""
    return eqx.field(converter=as_bool)


def as_int32(value: Any):
    """Convert an integer parameter (counts, lags in periods) to an int32 array."""
    return _convert(value, np.int32, jnp.int32)


def int_param():
    """A required int32 array field of an ``equinox.Module``, converted on construction."""
    return eqx.field(converter=as_int32)


def require(key: str, ok: Any, message: str) -> None:
    """Raise ``FieldError(key, message)`` unless ``ok`` holds everywhere.

    A design constructor states its input rules with this; when it is traced (a design
    parameter moved by ``vmap`` or a gradient), ``ok`` is a tracer and the rule was already
    checked on the concrete values, so nothing is raised.
    """
    if isinstance(ok, jax.core.Tracer):
        return
    if not bool(np.all(np.asarray(ok))):
        raise FieldError(key, message)
