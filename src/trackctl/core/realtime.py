"""Driving a controller from Python, one period at a time (a hardware loop).

    >>> synchronous_dispatch()                       # first, before any JAX computation
    >>> step = HardwareStep(controller, jax.random.key(0))
    >>> u = step(measurement, reference)             # once a control period
    >>> step.state                                   # the controller's state, as a pytree

What a call costs beyond the step's own arithmetic is dispatch: JAX checks and wraps one
buffer per argument and per result leaf, and by default hands the computation to another
thread and waits for it. ``HardwareStep`` keeps the state's floating-point leaves packed in
one vector between calls, and ``synchronous_dispatch`` runs each computation on the calling
thread, which is what a loop that needs the input now wants.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
from jax.flatten_util import ravel_pytree

from trackctl.core.types import Measurement, Reference


def synchronous_dispatch() -> None:
    """Run JAX's CPU computations on the calling thread instead of a worker thread.

    JAX reads the setting when it creates its CPU backend, so call it before the process's
    first JAX computation; after that it changes nothing. ``trackctl bench`` measures step
    latency in a fresh process that calls it first.
    """
    jax.config.update("jax_cpu_enable_async_dispatch", False)


def compiled_step(controller) -> Callable:
    """``controller.step`` compiled for calls from Python: ``(state, obs, ref) -> (state, u)``.

    The controller's parameters are closed over, so XLA sees them as constants and each
    call passes only the state, the measurement and the reference: on the 2-core machine
    this measured 12.7 µs median per call for computed torque, against 22 µs with the
    controller passed as an argument and 46 µs through ``equinox.filter_jit`` (the pytree
    partitioning runs on every call). Build a new one after changing gains.
    """
    return jax.jit(lambda state, obs, ref: controller.step(state, obs, ref))


class HardwareStep:
    """A controller's ``step`` for a loop that calls it once a period, its state held inside.

    The state's floating-point leaves travel packed in one float64 vector (one buffer in
    and one out per call instead of one per leaf); other leaves (PRNG keys, counters,
    flags) travel as they are. Each call returns the input and keeps the new state, so the
    numbers are those of ``controller.step`` (``tests/test_bench.py`` checks it to 1e-12).

    Parameters
    ----------
    controller
        A built controller (``init``, ``step``); its parameters are compiled in as
        constants, so build a new ``HardwareStep`` after changing gains.
    key : jax.Array
        The PRNG key of ``controller.init``.
    """

    def __init__(self, controller, key: jax.Array) -> None:
        leaves, self._tree = jax.tree_util.tree_flatten(controller.init(key))
        self._floating = [jnp.issubdtype(leaf.dtype, jnp.floating) for leaf in leaves]
        self._packed, self._unpack = ravel_pytree(self._split(leaves)[0])
        self._others = self._split(leaves)[1]

        def packed_step(packed, others, obs, ref):
            state = self._join(self._unpack(packed), others)
            new_state, u = controller.step(state, obs, ref)
            floating, rest = self._split(jax.tree_util.tree_leaves(new_state))
            return ravel_pytree(floating)[0], rest, u

        self._step = jax.jit(packed_step)

    def _split(self, leaves: list[Any]) -> tuple[list[Any], list[Any]]:
        floating = [x for x, f in zip(leaves, self._floating, strict=True) if f]
        rest = [x for x, f in zip(leaves, self._floating, strict=True) if not f]
        return floating, rest

    def _join(self, floating: list[Any], rest: list[Any]) -> Any:
        take_floating, take_rest = iter(floating), iter(rest)
        leaves = [next(take_floating) if f else next(take_rest) for f in self._floating]
        return jax.tree_util.tree_unflatten(self._tree, leaves)

    def __call__(self, obs: Measurement, ref: Reference) -> jax.Array:
        """One control period: the input for ``obs`` and ``ref``; the state moves on."""
        self._packed, self._others, u = self._step(self._packed, self._others, obs, ref)
        return u

    @property
    def state(self) -> Any:
        """The controller's current state, as ``controller.step`` takes it."""
        return self._join(self._unpack(self._packed), self._others)
