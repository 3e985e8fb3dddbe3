"""The one protocol per component kind, with one argument order everywhere.

Every component is an immutable pytree (an ``equinox.Module``) whose array fields are its
parameters, so a batch of components with different parameters is a batch of pytrees.
Methods are pure functions of their arguments; randomness comes only from the ``key``
arguments. The argument order is always ``(state, signal, t, key)``, dropping what a kind
does not need.

Output convention for mechanical plants: ``output(x)`` returns ``[p, ṗ]`` where ``p``
(``n_tracked`` channels) is the tracked output compared with ``Reference.pos``. Sensors see
this whole vector; the tracking error is ``Reference.pos - y[:n_tracked]``.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import jax

from trackctl.core.types import Measurement, Reference

State = Any
"""A component's internal state: any pytree of arrays."""


@runtime_checkable
class Plant(Protocol):
    """A continuous-time plant ``ẋ = f(t, x, u)`` with output ``y = h(x)``."""

    n_state: int
    n_input: int
    n_output: int
    n_tracked: int

    def dynamics(self, t: jax.Array, x: jax.Array, u: jax.Array) -> jax.Array:
        """State derivative ``ẋ`` at time ``t`` (s) for state ``x`` and input ``u``."""

    def output(self, x: jax.Array) -> jax.Array:
        """Physical output seen by the sensors, shape ``(n_output,)``."""

    def initial_state(self, ref: Reference) -> jax.Array:
        """The state at which the plant sits exactly on ``ref`` (used when no ``x0`` is given)."""

    def signal_names(self) -> dict[str, list[str]]:
        """Names of the ``state``, ``input`` and ``output`` channels, for traces and figures."""


@runtime_checkable
class Controller(Protocol):
    """A discrete-time controller run once per control period."""

    def init(self, key: jax.Array) -> State:
        """Initial controller state (integrators, observers, estimates)."""

    def step(self, state: State, obs: Measurement, ref: Reference) -> tuple[State, jax.Array]:
        """One control period: new state and the commanded input ``u`` (plant input units)."""


@runtime_checkable
class Sensor(Protocol):
    """A measurement stage, or a chain of them, between the plant output and the controller.

    The loop hands the true output in as ``Measurement.exact(y)``; each stage transforms a
    measurement (quantizes, adds noise, delays, estimates rates) so stages compose in any
    order and a chain of stages is itself a ``Sensor``.
    """

    def init(self, key: jax.Array) -> State:
        """Initial sensor state (delay buffers, filter memories, noise states)."""

    def step(
        self, state: State, meas: Measurement, t: jax.Array, key: jax.Array
    ) -> tuple[State, Measurement]:
        """Transform ``meas`` taken at time ``t`` (s); ``key`` drives any random draw."""


@runtime_checkable
class Actuator(Protocol):
    """What stands between the commanded and the applied input; stages and chains alike."""

    def init(self, key: jax.Array) -> State:
        """Initial actuator state (previous output for rate limits, fault memories)."""

    def apply(self, state: State, u: jax.Array, t: jax.Array) -> tuple[State, jax.Array]:
        """Map the commanded input ``u`` at time ``t`` (s) to the applied input."""


@runtime_checkable
class Trajectory(Protocol):
    """A desired motion, analytic in time."""

    n: int

    def reference(self, t: jax.Array) -> Reference:
        """Desired position, velocity and acceleration at time ``t`` (s)."""
