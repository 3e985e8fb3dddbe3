"""Driving a controller from Python, one period at a time (a hardware loop).

    >>> synchronous_dispatch()                       # first, before any JAX computation
    >>> step = HardwareStep(controller, jax.random.key(0))
    >>> u = step(measurement, reference)             # once a control period
    >>> io = step.pack(measurement, reference)       # or: one float64 vector, written
    >>> u = step.packed(io)                          #     in place each period
    >>> step.state                                   # the controller's state, as a pytree

What a call costs beyond the step's own arithmetic is dispatch: JAX checks and wraps one
buffer per argument and per result leaf, and by default hands the computation to another
thread and waits for it. ``HardwareStep`` keeps the state packed in one vector between calls
(the command written at its end), ``packed`` takes the measurement and the reference in one
more, and ``synchronous_dispatch`` runs each computation on the calling thread, which is
what a loop that needs the input now wants.

What no packing removes: XLA's CPU runtime runs a compiled program's kernels one after the
other on the calling thread only if there are at most 8, or none touches a buffer over 512
bytes, or each needs the one before; otherwise it hands ready kernels to its thread pool and
the caller waits for them. A standalone call then pays the pool's threads waking up (tens
of µs on the loaded 2-core machine: per call about 1 sleep of the caller and 2 of the pool's
threads), which a ``lax.scan`` pays at its start, not each period. The flexible link's laws
(``controllers.predictive_lag``) have such buffers: the model's 24-node quadrature (24 × 4
float64, 768 B) and the 256 past commands (4 KiB).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from trackctl.core.types import Measurement, Reference


def synchronous_dispatch() -> None:
    """Run JAX's CPU computations on the calling thread instead of a worker thread.

    JAX reads the setting when it creates its CPU backend, so call it before the process's
    first JAX computation; after that it changes nothing. ``trackctl bench`` measures step
    latency in a fresh process that calls it first.
    """
    jax.config.update("jax_cpu_enable_async_dispatch", False)


def dedicated_cpu(cpu: int | None = None) -> int:
    """Pin this process to one CPU (default: the last it may run on), as a hardware loop runs
    on a core of its own; return that CPU.

    Call it before the process's first JAX computation: XLA sizes its thread pool from the
    CPUs the process may use, and with one CPU a standalone call that XLA's runtime hands
    to its pool (see the module) wakes one thread instead of several. On the 2-core machine
    this halved the flexible link's laws' call (shuai 88 → 46 µs, predictive_lag 115 → 65)
    and left one without pool work (l1) as it was.

    Raises
    ------
    ValueError
        On a ``cpu`` this process may not run on.
    """
    import os

    allowed = sorted(os.sched_getaffinity(0))
    chosen = allowed[-1] if cpu is None else cpu
    if chosen not in allowed:
        raise ValueError(f"cpu {chosen} is not one this process may run on ({allowed})")
    os.sched_setaffinity(0, {chosen})
    return chosen


def compiled_step(controller) -> Callable:
    """``controller.step`` compiled for calls from Python: ``(state, obs, ref) -> (state, u)``.

    The controller's parameters are closed over, so XLA sees them as constants and each
    call passes only the state, the measurement and the reference: on the 2-core machine
    this measured 12.7 µs median per call for computed torque, against 22 µs with the
    controller passed as an argument and 46 µs through ``equinox.filter_jit`` (the pytree
    partitioning runs on every call). Build a new one after changing gains.
    """
    return jax.jit(lambda state, obs, ref: controller.step(state, obs, ref))


def _exact_in_float64(dtype) -> bool:
    """Whether float64 holds every value of ``dtype`` exactly (real floats up to 64 bits,
    bools, integers up to 32 bits): such leaves travel in the packed vector.
    """
    if jnp.issubdtype(dtype, jax.dtypes.prng_key):
        return False
    if dtype == jnp.bool_:
        return True
    if jnp.issubdtype(dtype, jnp.floating):
        return jnp.dtype(dtype).itemsize <= 8
    if jnp.issubdtype(dtype, jnp.integer):
        return jnp.dtype(dtype).itemsize <= 4
    return False


class HardwareStep:
    """A controller's ``step`` for a loop that calls it once a period, its state held inside.

    What a call costs beyond the step's arithmetic is mostly per buffer: on the 2-core
    machine each array passed in or out costs about 1 µs of dispatch. So the state travels
    packed: every leaf that float64 holds exactly (floating leaves, bools, integers up to 32
    bits: flags, counters) in one float64 vector, the command written at its end, which a
    call takes back and returns; other leaves (PRNG keys, 64-bit integers) travel as they
    are. The numbers are those of ``controller.step``
    (``tests/test_bench.py`` checks them to 1e-12).

    Two ways to call it each period:

    - ``step(obs, ref)`` with the measurement and the reference as pytrees;
    - ``step.packed(io)`` with both already in one float64 vector laid out as ``pack``
      writes it (``[y, age, pos, vel, acc, force]``): a hardware loop that writes its
      samples into that vector in place skips the pytrees; a call passes two buffers in
      (the state and ``io``) and one out.

    The first returns the command as a ``jax.Array`` (one more buffer out), ``packed`` as a
    numpy array read from the end of the state vector.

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
        self._exact = [_exact_in_float64(leaf.dtype) for leaf in leaves]
        self._layout = [(leaf.shape, leaf.dtype, leaf.size) for leaf in leaves]
        self._n_state = sum(leaf.size for leaf, e in zip(leaves, self._exact, strict=True) if e)
        self._others = [leaf for leaf, e in zip(leaves, self._exact, strict=True) if not e]
        self._controller = controller
        self._carry: jax.Array | None = None
        self._state0 = self._pack_state(leaves)
        self._u_shape: tuple[int, ...] = ()
        self._u_dtype: Any = None
        self._io_sizes: list[int] = []
        self._io_size = 0
        self._age_dtype: Any = None
        self._u_plain = False
        self._step = jax.jit(self._carry_step)
        self._step_packed = jax.jit(self._carry_step_packed)
        # with no other leaves, no argument for the empty list: each one costs dispatch
        self._step_alone = jax.jit(lambda carry, io: self._carry_step_packed(carry, [], io)[0])

    def _pack_state(self, leaves: list[Any]) -> jax.Array:
        exact = zip(leaves, self._exact, strict=True)
        parts = [jnp.ravel(x).astype(jnp.float64) for x, e in exact if e]
        return jnp.concatenate(parts) if parts else jnp.zeros(0)

    def _unpack_state(self, vec, others: list[Any], xp=jnp) -> Any:
        take_others, offset, leaves = iter(others), 0, []
        for (shape, dtype, size), exact in zip(self._layout, self._exact, strict=True):
            if not exact:
                leaves.append(next(take_others))
                continue
            x = vec[offset : offset + size].reshape(shape)
            offset += size
            leaves.append(x != 0 if dtype == jnp.bool_ else x.astype(dtype))
        return jax.tree_util.tree_unflatten(self._tree, [xp.asarray(x) for x in leaves])

    def _carry_step(self, carry, others, obs: Measurement, ref: Reference):
        state = self._unpack_state(carry[: self._n_state], others)
        new_state, u = self._controller.step(state, obs, ref)
        leaves = jax.tree_util.tree_leaves(new_state)
        rest = [x for x, e in zip(leaves, self._exact, strict=True) if not e]
        u_flat = jnp.ravel(u).astype(jnp.float64)
        return jnp.concatenate([self._pack_state(leaves), u_flat]), rest, u

    def _carry_step_packed(self, carry, others, io):
        ends = np.cumsum(self._io_sizes).tolist()
        value, age, pos, vel, acc, force = (
            io[a:b] for a, b in zip([0, *ends[:-1]], ends, strict=True)
        )
        obs = Measurement(value=value, age=age[0].astype(self._age_dtype))
        return self._carry_step(carry, others, obs, Reference(pos, vel, acc, force))[:2]

    def _start(self, obs: Measurement, ref: Reference) -> None:
        """Fix the command's and the packed input's layout from a first ``obs``, ``ref``."""
        state = self._unpack_state(self._state0, self._others)
        u = jax.eval_shape(self._controller.step, state, obs, ref)[1]
        self._u_shape, self._u_dtype = tuple(u.shape), u.dtype
        self._u_plain = u.dtype == jnp.float64 and u.ndim == 1
        self._carry = jnp.concatenate([self._state0, jnp.zeros(math.prod(u.shape))])
        self._io_sizes = self._input_sizes(obs, ref)
        self._io_size = sum(self._io_sizes)
        self._age_dtype = jnp.asarray(obs.age).dtype

    @staticmethod
    def _inputs(obs: Measurement, ref: Reference) -> tuple[Any, ...]:
        """The packed input's parts, in its order (``_carry_step_packed`` splits them back)."""
        return (obs.value, obs.age, ref.pos, ref.vel, ref.acc, ref.force)

    @classmethod
    def _input_sizes(cls, obs: Measurement, ref: Reference) -> list[int]:
        return [int(np.size(x)) for x in cls._inputs(obs, ref)]

    def _command(self) -> np.ndarray:
        u = np.asarray(self._carry)[self._n_state :]
        return u.copy() if self._u_plain else u.astype(self._u_dtype).reshape(self._u_shape)

    def __call__(self, obs: Measurement, ref: Reference) -> jax.Array:
        """One control period: the input for ``obs`` and ``ref``; the state moves on."""
        if self._carry is None:
            self._start(obs, ref)
        self._carry, self._others, u = self._step(self._carry, self._others, obs, ref)
        return u

    def pack(self, obs: Measurement, ref: Reference) -> np.ndarray:
        """``obs`` and ``ref`` in one float64 vector for ``packed``.

        Returns
        -------
        numpy.ndarray, shape (m + 1 + 3 n + f,)
            The measured output (units of ``Plant.output``), its age (periods), then the
            reference's ``pos``, ``vel``, ``acc`` (tracked units and their rates) and
            ``force`` (N). The first call fixes the sizes.

        Raises
        ------
        ValueError
            On ``obs`` or ``ref`` of other sizes than the first call's.
        """
        if self._carry is None:
            self._start(obs, ref)
        sizes = self._input_sizes(obs, ref)
        if sizes != self._io_sizes:
            raise ValueError(
                f"obs and ref sizes {sizes} differ from the first call's {self._io_sizes}"
            )
        parts = self._inputs(obs, ref)
        return np.concatenate([np.ravel(np.asarray(x, dtype=np.float64)) for x in parts])

    def packed(self, io: np.ndarray | jax.Array) -> np.ndarray:
        """One control period from ``io``, laid out as ``pack`` writes it (float64).

        Returns
        -------
        numpy.ndarray
            The command, as ``controller.step`` returns it (shape and dtype).

        Raises
        ------
        ValueError
            Before ``pack`` or a call has fixed the layout (the first call's sizes), or on
            an ``io`` of another length or dtype.
        """
        if self._carry is None:
            raise ValueError("packed input before its layout: call pack(obs, ref) once first")
        if io.shape != (self._io_size,) or io.dtype != np.float64:
            raise ValueError(f"packed input must be a float64 vector of {self._io_size} values")
        if self._others:
            self._carry, self._others = self._step_packed(self._carry, self._others, io)
        else:
            self._carry = self._step_alone(self._carry, io)
        return self._command()

    @property
    def state(self) -> Any:
        """The controller's current state, as ``controller.step`` takes it."""
        if self._carry is None:
            return self._unpack_state(self._state0, self._others)
        return self._unpack_state(np.asarray(self._carry), self._others, xp=jnp)
