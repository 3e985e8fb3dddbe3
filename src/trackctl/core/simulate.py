"""The closed loop: one jitted ``lax.scan`` over control periods.

Per control period ``k`` (time ``t_k = k·Ts``):

1. the trajectory gives ``ref_k``; the plant output ``y_k = h(x_k)``;
2. the sensor chain turns ``y_k`` into the sample the controller sees (its value and age;
   the noise it carries goes to the trace only);
3. the controller returns ``u_cmd``; the actuator turns it into the applied ``u_k``;
4. the plant is integrated over ``[t_k, t_k + Ts]`` by RK4 sub-steps with ``u_k`` held
   (zero-order hold).

Every index of the run comes from ``trackctl.core.accumulators``: an unrecorded loop adds
each period to the sums inside the scan; a recorded loop records one packed row per period
and adds all rows to the sums after the scan, inside the same compiled function.

Randomness: the run key is split once before the loop into one key per period (a
vectorised split outside the scan; deriving each period's key inside it cost a threefry hash
per step), and that key goes to the sensor chain.

Divergence guard: if ``x_{k+1}`` is non-finite or leaves ``|x| <= state_bound``, or (with a
finite ``error_bound``, a drive's following-error limit) period ``k``'s tracking error leaves
``|e| <= error_bound``, the run is marked unstable at ``t_{k+1}``, the plant and component
states freeze at their last good values, and the remaining rows are flagged invalid.
Nothing raises.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.core import accumulators
from trackctl.core.accumulators import MetricSpec, PeriodSignals, Sums
from trackctl.core.chains import ActuatorChain, SensorChain
from trackctl.core.integrators import hold_and_integrate
from trackctl.core.protocols import Actuator, Controller, Plant, Sensor, Trajectory
from trackctl.core.timing import DEFAULT_STATE_BOUND, LoopTiming
from trackctl.core.trace import Trace
from trackctl.core.types import Sample

__all__ = [
    "DEFAULT_STATE_BOUND",
    "LoopResult",
    "LoopSamples",
    "closed_loop",
    "simulate",
    "start_on_reference",
    "to_trace",
]


class LoopSamples(NamedTuple):
    """Per-period arrays stacked by the scan (the device-side form of ``Trace``)."""

    reference: jax.Array
    output: jax.Array
    measured: jax.Array
    noise: jax.Array
    measurement_age: jax.Array
    state: jax.Array
    command: jax.Array
    commanded: jax.Array
    valid: jax.Array
    error: jax.Array


class LoopResult(NamedTuple):
    """Everything one run returns from the device: the recorded periods (``record=True``
    only), the final state, the divergence time (``inf`` for a run that stayed ok) and the
    sums every index comes from, and the controller's final state (an adaptive law's
    estimates).
    """

    samples: LoopSamples | None
    final_state: jax.Array
    diverged_at: jax.Array
    sums: Sums
    controller_state: Any


def _freeze(alive: jax.Array, new: Any, old: Any) -> Any:
    return jax.tree_util.tree_map(lambda a, b: jnp.where(alive, a, b), new, old)


def closed_loop(
    plant: Plant,
    controller: Controller,
    trajectory: Trajectory,
    sensor: Sensor,
    actuator: Actuator,
    x0: jax.Array,
    key: jax.Array,
    *,
    timing: LoopTiming,
    metrics: MetricSpec | None = None,
    record: bool = True,
) -> LoopResult:
    """The pure closed-loop function: traceable, ``jit``-able and ``vmap``-able.

    Parameters
    ----------
    plant, controller, trajectory, sensor, actuator
        The components (pytrees); ``plant`` is the true plant.
    x0 : jax.Array, shape (n_state,)
        Initial plant state.
    key : jax.Array
        PRNG key of the run; every random draw derives from it.
    timing : LoopTiming
        Control period, periods, RK4 sub-steps, divergence bound, final window (static).
    metrics : MetricSpec, optional
        Which named indices the sums carry (static); the base indices only when omitted.
    record : bool
        Record every period's signals (static). Without records the loop keeps only the
        final state, the divergence time and the sums: what batches need.

    Returns
    -------
    LoopResult
    """
    metrics = MetricSpec() if metrics is None else metrics
    ts = timing.sample_time
    k_sensor, k_ctrl, k_act, k_loop = jax.random.split(key, 4)
    h = ts / timing.substeps
    x0 = jnp.asarray(x0, dtype=jnp.float64)
    n_error = accumulators.error_width(plant)
    sums0 = accumulators.zeros(n_error, plant.n_input, metrics)
    carry0 = (
        x0,
        sensor.init(k_sensor),
        controller.init(k_ctrl),
        actuator.init(k_act),
        jnp.array(True),
        jnp.array(jnp.inf),
        None if record else sums0,
    )

    finite_bound = min(timing.state_bound, float(np.finfo(np.float64).max))

    def period(carry, step):
        k, k_step = step
        x, s_state, c_state, a_state, alive, diverged_at, sums = carry
        t = k * ts
        ref = trajectory.reference(t)
        y = plant.output(x)
        s_new, sample = sensor.step(s_state, Sample.exact(y), t, k_step)
        c_new, u_cmd = controller.step(c_state, sample.measurement, ref)
        a_new, u = actuator.apply(a_state, u_cmd, t)
        x_new = hold_and_integrate(plant, t, x, u, h, timing.substeps)
        # one reduction: a NaN or an infinity fails the comparison as an overlarge value does
        bad = jnp.logical_not(jnp.all(jnp.abs(x_new) <= finite_bound))
        if np.isfinite(timing.error_bound):
            error = accumulators.tracking_error(plant, ref, y)
            bad = bad | jnp.logical_not(jnp.all(jnp.abs(error) <= timing.error_bound))
        alive_new = alive & jnp.logical_not(bad)
        diverged_at_new = jnp.where(alive & bad, t + ts, diverged_at)
        if not record:
            signals = accumulators.period_signals(plant, metrics, k, ref, x, y, u, u_cmd)
            sums = accumulators.update(
                sums,
                jax.tree_util.tree_map(lambda a: a[None], signals),
                alive[None],
                (k >= timing.final_from)[None],
                metrics,
            )
        carry_new = (
            _freeze(alive_new, x_new, x),
            _freeze(alive_new, s_new, s_state),
            _freeze(alive_new, c_new, c_state),
            _freeze(alive_new, a_new, a_state),
            alive_new,
            diverged_at_new,
            sums,
        )
        if not record:
            return carry_new, None
        zero_u = jnp.zeros_like(u)
        row = jnp.concatenate(
            [
                ref.pos,
                y,
                sample.value,
                sample.noise,
                jnp.asarray(sample.age, dtype=jnp.float64)[None],
                x,
                jnp.where(alive, u, zero_u),
                jnp.where(alive, u_cmd, zero_u),
                alive.astype(jnp.float64)[None],
                accumulators.tracking_error(plant, ref, y),
            ]
        )
        return carry_new, row

    steps = (jnp.arange(timing.n_periods), jax.random.split(k_loop, timing.n_periods))
    carry, rows = jax.lax.scan(period, carry0, steps)
    if not record:
        assert carry[6] is not None
        return LoopResult(None, carry[0], carry[5], carry[6], carry[2])
    samples = _unpack(rows, plant, n_error)
    sums = recorded_sums(plant, samples, timing, metrics)
    return LoopResult(samples, carry[0], carry[5], sums, carry[2])


def recorded_sums(
    plant: Plant, samples: LoopSamples, timing: LoopTiming, metrics: MetricSpec
) -> Sums:
    """The sums of a recorded run's periods, added as one block (after the scan)."""
    xyz = yaw = None
    if metrics.needs_kinematics:
        n = plant.n_tracked
        poses = jax.vmap(plant.forward_kinematics)  # type: ignore[attr-defined]
        (rot_d, pos_d), (rot, pos) = poses(samples.reference), poses(samples.output[:, :n])
        if metrics.cartesian is not None:
            xyz = pos_d - pos
        if metrics.rotation is not None:
            d = jnp.arctan2(rot_d[:, 1, 0], rot_d[:, 0, 0]) - jnp.arctan2(
                rot[:, 1, 0], rot[:, 0, 0]
            )
            yaw = jnp.arctan2(jnp.sin(d), jnp.cos(d))
    periods = jnp.arange(timing.n_periods)
    peaks = (
        jax.vmap(lambda y, x: accumulators.peak_values(metrics, y, x))(
            samples.output, samples.state
        )
        if metrics.peaks
        else None
    )
    signals = PeriodSignals(
        periods, samples.error, samples.command, samples.commanded, xyz, yaw, peaks
    )
    in_final = periods >= timing.final_from
    sums0 = accumulators.zeros(samples.error.shape[1], plant.n_input, metrics)
    return accumulators.update(sums0, signals, samples.valid, in_final, metrics)


def _unpack(rows: jax.Array, plant: Plant, n_error: int) -> LoopSamples:
    """Split the packed per-period rows into named signals.

    The scan writes one row per period instead of one array per signal: each recorded array
    costs a kernel per step on CPU, and packing made the planar2 loop 3.6× faster.
    """
    widths = [
        plant.n_tracked,
        plant.n_output,
        plant.n_output,
        plant.n_output,
        1,
        plant.n_state,
        plant.n_input,
        plant.n_input,
        1,
        n_error,
    ]
    cuts = [sum(widths[:i]) for i in range(len(widths) + 1)]
    ref, y, meas, noise, age, x, u, u_cmd, valid, error = (
        rows[:, a:b] for a, b in zip(cuts[:-1], cuts[1:], strict=True)
    )
    return LoopSamples(
        reference=ref,
        output=y,
        measured=meas,
        noise=noise,
        measurement_age=age[:, 0].astype(jnp.int32),
        state=x,
        command=u,
        commanded=u_cmd,
        valid=valid[:, 0] > 0.5,
        error=error,
    )


_closed_loop_jit = eqx.filter_jit(closed_loop)


@eqx.filter_jit
def start_on_reference(plant: Plant, trajectory: Trajectory) -> jax.Array:
    """``plant.initial_state(trajectory.reference(0))``, compiled once per structure (a
    parallel machine's starts with a Newton iteration, slow op by op).
    """
    return plant.initial_state(trajectory.reference(jnp.float64(0.0)))


def simulate(
    plant: Plant,
    controller: Controller,
    trajectory: Trajectory,
    *,
    sensor: Sensor | None = None,
    actuator: Actuator | None = None,
    sample_time: float,
    duration: float,
    plant_step: float | None = None,
    x0: jax.Array | None = None,
    seed: int = 0,
    state_bound: float = DEFAULT_STATE_BOUND,
    error_bound: float = math.inf,
) -> Trace:
    """Run one closed loop and return its ``Trace``.

    Parameters
    ----------
    plant : Plant
        The *true* plant (the controller holds its own nominal model).
    controller : Controller
    trajectory : Trajectory
    sensor : Sensor, optional
        Measurement chain; ideal (an empty chain: exact, age 0) when omitted.
    actuator : Actuator, optional
        Actuation chain; ideal (an empty chain: ``u`` applied as commanded) when omitted.
    sample_time : float
        Control period (s).
    duration : float
        Length of the run (s); a whole number of control periods.
    plant_step : float, optional
        RK4 step (s); must divide ``sample_time``. Defaults to ``sample_time``.
    x0 : jax.Array, optional
        Initial state; defaults to ``plant.initial_state(trajectory.reference(0))``.
    seed : int
        Run seed: the same seed gives a bit-identical trace.
    state_bound : float
        Divergence bound on ``max |x|``.
    error_bound : float
        Following-error bound on ``max |e|`` (the tracking error's units); none by default.

    Raises
    ------
    ValueError
        If the timing relations do not hold (both numbers are named).
    """
    timing = LoopTiming.of(sample_time, duration, plant_step, state_bound, error_bound=error_bound)
    if x0 is None:
        x0 = start_on_reference(plant, trajectory)
    result = _closed_loop_jit(
        plant,
        controller,
        trajectory,
        SensorChain() if sensor is None else sensor,
        ActuatorChain() if actuator is None else actuator,
        jnp.asarray(x0, dtype=jnp.float64),
        jax.random.key(seed),
        timing=timing,
    )
    return to_trace(result.samples, float(result.diverged_at), plant, sample_time)


def to_trace(
    samples: LoopSamples | None, diverged_at: float, plant: Plant, sample_time: float
) -> Trace:
    """One run's recorded periods on the host as a ``Trace``."""
    assert samples is not None, "a trace needs a recorded run"
    s = jax.device_get(samples)
    n = s.state.shape[0]
    return Trace(
        time=np.arange(n) * sample_time,
        reference=np.asarray(s.reference),
        output=np.asarray(s.output),
        measured=np.asarray(s.measured),
        noise=np.asarray(s.noise),
        measurement_age=np.asarray(s.measurement_age),
        state=np.asarray(s.state),
        command=np.asarray(s.command),
        commanded=np.asarray(s.commanded),
        valid=np.asarray(s.valid),
        error=np.asarray(s.error),
        status="ok" if np.isinf(diverged_at) else "unstable",
        diverged_at=None if np.isinf(diverged_at) else diverged_at,
        n_tracked=plant.n_tracked,
        names=plant.signal_names(),
        units=plant.signal_units(),
    )
