"""A tracking task as pure ``reset``/``step`` functions on pytrees, for JAX-based learners.

``TrackingTask`` is one closed loop of ``trackctl.core.simulate.closed_loop`` opened at the
controller: each ``step`` is one control period, in the loop's order,

1. the learner's action ``a`` (in ``[-1, 1]`` per input channel, clipped) becomes the
   command ``u_cmd = scale · a`` or, with a base controller, the residual
   ``u_cmd = controller(obs, ref) + scale · a``;
2. the actuator chain turns ``u_cmd`` into the applied input, held over the period while
   the plant is integrated by RK4 sub-steps (zero-order hold);
3. the sensor chain turns the new output into the next observation.

Observation: the measurement the sensor chain delivers (``Measurement.value``, the plant's
output units), with ``[ref.pos, ref.vel]`` of the next period appended when the task
``observes_reference``.

Reward: ``r_k = −‖e_{k+1}‖²``, the squared tracking error ``ref(t_{k+1}) − y_{k+1}`` (or the
plant's own error, ``TrackingErrorPlant``) at the end of the period, in the tracked output's
units squared (rad² for joints). A period whose state becomes non-finite or leaves the
loop's bound ``|x| <= state_bound`` ends the episode (``terminated``), freezes the state at
its last good value and earns ``−state_bound²``; so does a period whose tracking error leaves
the scenario's following-error bound ``|e| <= error_bound`` (the arm lost; its state, still
valid, is kept).

Episode: the scenario's duration, ``n_periods`` steps (``truncated`` at the last).

Randomness: a run key is split exactly as ``closed_loop`` splits it (sensor, controller,
actuator, one key per period), so a zero action with a base controller reproduces the
scenario's run with the same seed. Everything is ``jit``- and ``vmap``-able; the task is
an ``equinox.Module`` whose parameters are its components' arrays.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.core import accumulators
from trackctl.core.integrators import hold_and_integrate
from trackctl.core.params import Param, param
from trackctl.core.types import Measurement, Sample


class TaskState(NamedTuple):
    """The learner-side state of a running episode (a pytree).

    Attributes
    ----------
    k : jax.Array
        Index of the current control period (int).
    x : jax.Array
        Plant state at the start of period ``k``.
    sensor, controller, actuator : pytree
        The components' states.
    measurement : Measurement
        What the sensor chain delivered for period ``k`` (the base controller's input).
    keys : jax.Array
        One PRNG key per period, for the sensor chain.
    alive : jax.Array
        False once the state has diverged (bool).
    """

    k: jax.Array
    x: jax.Array
    sensor: Any
    controller: Any
    actuator: Any
    measurement: Measurement
    keys: jax.Array
    alive: jax.Array


class NoController(eqx.Module):
    """The base controller of a task without one: it commands zero."""

    n_input: int = eqx.field(static=True)

    def init(self, key: jax.Array) -> jax.Array:
        """No state (``Controller.init``)."""
        return jnp.zeros(())

    def step(self, state: jax.Array, obs: Measurement, ref: Any) -> tuple[jax.Array, jax.Array]:
        """A zero command (``Controller.step``)."""
        return state, jnp.zeros(self.n_input)


class TrackingTask(eqx.Module):
    """One scenario's closed loop with the command (or a residual on it) left to a learner.

    Attributes
    ----------
    plant, trajectory, sensor, actuator : components
        The true plant, the reference and the sensing and actuation chains.
    controller : Controller
        The base controller (``NoController`` for direct control of the input).
    x0 : jax.Array
        Initial plant state.
    scale : jax.Array, shape (n_input,)
        Input per unit action (the plant's input units).
    sample_time : float
        Control period (s), one step.
    substeps : int
        RK4 steps per period.
    n_periods : int
        Steps per episode.
    state_bound : float
        Divergence bound on ``|x|``.
    error_bound : float
        Following-error bound on ``|e|`` (the tracking error's units); ``inf``: none.
    observes_reference : bool
        Append ``[ref.pos, ref.vel]`` of the next period to the observation.
    """

    plant: Any
    trajectory: Any
    sensor: Any
    actuator: Any
    controller: Any
    x0: Param = param()
    scale: Param = param()
    sample_time: float = eqx.field(static=True, default=1e-3)
    substeps: int = eqx.field(static=True, default=1)
    n_periods: int = eqx.field(static=True, default=1)
    state_bound: float = eqx.field(static=True, default=1e6)
    error_bound: float = eqx.field(static=True, default=math.inf)
    observes_reference: bool = eqx.field(static=True, default=False)

    @property
    def n_observation(self) -> int:
        """Size of the observation vector."""
        return self.plant.n_output + (2 * self.plant.n_tracked if self.observes_reference else 0)

    def _observe(self, measurement: Measurement, k: jax.Array) -> jax.Array:
        value = jnp.asarray(measurement.value, dtype=jnp.float64)
        if not self.observes_reference:
            return value
        ref = self.trajectory.reference(k * self.sample_time)
        return jnp.concatenate([value, ref.pos, ref.vel])

    def _sense(self, state: Any, x: jax.Array, k: jax.Array, key: jax.Array):
        t = k * self.sample_time
        return self.sensor.step(state, Sample.exact(self.plant.output(x)), t, key)

    def reset(self, key: jax.Array) -> tuple[TaskState, jax.Array]:
        """Start an episode from run key ``key``: ``(state, observation)``."""
        k_sensor, k_ctrl, k_act, k_loop = jax.random.split(key, 4)
        keys = jax.random.split(k_loop, self.n_periods)
        k0 = jnp.asarray(0)
        x0 = jnp.asarray(self.x0, dtype=jnp.float64)
        sensor_state, sample = self._sense(self.sensor.init(k_sensor), x0, k0, keys[0])
        state = TaskState(
            k=k0,
            x=x0,
            sensor=sensor_state,
            controller=self.controller.init(k_ctrl),
            actuator=self.actuator.init(k_act),
            measurement=sample.measurement,
            keys=keys,
            alive=jnp.asarray(True),
        )
        return state, self._observe(sample.measurement, k0)

    def step(
        self, state: TaskState, action: jax.Array
    ) -> tuple[TaskState, jax.Array, jax.Array, jax.Array, jax.Array]:
        """One control period: ``(state, observation, reward, terminated, truncated)``."""
        k = state.k
        t = k * self.sample_time
        ref = self.trajectory.reference(t)
        c_new, u_base = self.controller.step(state.controller, state.measurement, ref)
        a = jnp.clip(jnp.asarray(action, dtype=jnp.float64), -1.0, 1.0)
        a_new, u = self.actuator.apply(state.actuator, u_base + self.scale * a, t)
        h = jnp.asarray(self.sample_time / self.substeps)
        x_new = hold_and_integrate(self.plant, t, state.x, u, h, self.substeps)
        bad = ~jnp.all(jnp.isfinite(x_new)) | jnp.any(jnp.abs(x_new) > self.state_bound)
        x_next = jnp.where(bad, state.x, x_new)
        k_next = k + 1
        last = k_next >= self.n_periods
        key = state.keys[jnp.minimum(k_next, self.n_periods - 1)]
        s_new, sample = self._sense(state.sensor, x_next, k_next, key)
        error = accumulators.tracking_error(
            self.plant,
            self.trajectory.reference(k_next * self.sample_time),
            self.plant.output(x_next),
        )
        if math.isfinite(self.error_bound):
            bad = bad | jnp.any(jnp.abs(error) > self.error_bound)
        reward = jnp.where(bad, -(self.state_bound**2), -jnp.sum(error**2))
        new = TaskState(
            k=k_next,
            x=x_next,
            sensor=s_new,
            controller=c_new,
            actuator=a_new,
            measurement=sample.measurement,
            keys=state.keys,
            alive=state.alive & ~bad,
        )
        return new, self._observe(sample.measurement, k_next), reward, bad, last & ~bad
