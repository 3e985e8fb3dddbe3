"""``trackctl bench``: speed of the closed loops against reference loops and peer tools.

    trackctl bench [--quick] [--json]

Everything is measured in one process (the step latency in a second one, see 3), after
warm-up, over several repeats (median and min–max):

1. single closed-loop runs (steps/s): planar2 CTC and PD, the sensing scenario with and
   without its chains, the UR5 under computed torque and the VELOCE L1 loop; compile time
   cold and warm from a temporary persistent compilation cache (the user's is untouched);
2. batches (arm-steps/s): 1000 planar2 arms with different payloads, vmapped in chunks,
   and 256 UR5 arms with different stiffness in one vmap;
3. controller step latency: one ``step`` called from Python through
   ``core.realtime.HardwareStep.packed`` (median and p99, µs; the measurement and the
   reference written into one vector, as a hardware loop writes its samples in place; the
   pytree call ``HardwareStep(obs, ref)`` beside it), each controller on its own study's
   plant and at its sample time, in a fresh process pinned to one CPU with synchronous
   dispatch, as a hardware loop's process runs on a core of its own;
4. anchors in the same run: the planar2 loop as a numpy Python loop and as a numpy batch,
   hand-fused in one JAX ``lax.scan`` and compiled whole by numba (``trackctl.fused_loops``),
   the UR5 loop fused in JAX and as a Python loop around Pinocchio, and the 2-DOF PD loop
   through python-control's ``input_output_response``.

The ratios against the anchors are the targets (``TARGETS``). Every anchor computes the same
loop as trackctl: ``tests/test_bench.py`` checks each trajectory against it.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental.compilation_cache import compilation_cache

from trackctl import fused_loops
from trackctl.core.integrators import whole_periods
from trackctl.core.realtime import HardwareStep, dedicated_cpu, synchronous_dispatch
from trackctl.core.simulate import _closed_loop_jit, closed_loop
from trackctl.core.types import Measurement, Reference
from trackctl.errors import FieldError
from trackctl.scenarios import build, bundled, load_named, registry

TARGETS = {
    "planar2 single run vs fused JAX loop": 0.8,
    "planar2 campaign vs numpy-vectorised batch": 2.0,
    "UR5 computed torque vs Python loop around Pinocchio": 1.0,
    "UR5 batch of 256 vs Python loop around Pinocchio": 3.0,
    "controllers with step median within 10 % of their sample time, fraction": 1.0,
    "controllers with step p99 within 50 % of their sample time, fraction": 1.0,
}
"""The speed targets on the 2-core machine: ratios against reference loops measured in the
same run, and the fraction of controllers whose step latency fits their own sample time."""


def _planar2_numpy(p: dict[str, float]):
    """Closed-form planar2 dynamics in numpy (the same equations as ``Planar2``)."""
    a2 = p["I2"] + p["m2"] * p["lc2"] ** 2 + p["payload"] * p["l2"] ** 2
    sx = p["m2"] * p["lc2"] * np.cos(p["delta2"]) + p["payload"] * p["l2"]
    sy = p["m2"] * p["lc2"] * np.sin(p["delta2"])
    a1 = p["I1"] + p["m1"] * p["lc1"] ** 2 + (p["m2"] + p["payload"]) * p["l1"] ** 2 + a2
    a3, a4, g = p["l1"] * sx, p["l1"] * sy, p["gravity"]
    g1c = g * (p["m1"] * p["lc1"] + (p["m2"] + p["payload"]) * p["l1"])
    fric = np.asarray(p["friction"])

    def mass_bias(q, qd):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        m = np.array(
            [[a1 + 2 * a3 * c2 + 2 * a4 * s2, a2 + a3 * c2 + a4 * s2], [a2 + a3 * c2 + a4 * s2, a2]]
        )
        h = a3 * s2 - a4 * c2
        q12 = q[0] + q[1]
        g2 = g * (sx * np.cos(q12) + sy * np.sin(q12))
        bias = np.array(
            [
                -h * qd[1] * qd[0] - h * (qd[0] + qd[1]) * qd[1] + g1c * np.cos(q[0]) + g2,
                h * qd[0] ** 2 + g2,
            ]
        )
        return m, bias + fric * qd

    return mass_bias


def _planar2_numpy_batch(p: dict[str, Any]):
    """``_planar2_numpy`` for a batch: ``p["payload"]`` is an array of N payloads, ``q`` and
    ``qd`` are ``(N, 2)`` and the mass matrices ``(N, 2, 2)``.
    """
    payload = np.asarray(p["payload"], dtype=float)
    a2 = p["I2"] + p["m2"] * p["lc2"] ** 2 + payload * p["l2"] ** 2
    sx = p["m2"] * p["lc2"] * np.cos(p["delta2"]) + payload * p["l2"]
    sy = p["m2"] * p["lc2"] * np.sin(p["delta2"])
    a1 = p["I1"] + p["m1"] * p["lc1"] ** 2 + (p["m2"] + payload) * p["l1"] ** 2 + a2
    a3, a4, g = p["l1"] * sx, p["l1"] * sy, p["gravity"]
    g1c = g * (p["m1"] * p["lc1"] + (p["m2"] + payload) * p["l1"])
    fric = np.asarray(p["friction"])

    def mass_bias(q, qd):
        c2, s2 = np.cos(q[..., 1]), np.sin(q[..., 1])
        m12 = a2 + a3 * c2 + a4 * s2
        m = np.stack(
            [np.stack([a1 + 2 * a3 * c2 + 2 * a4 * s2, m12], -1), np.stack([m12, a2 + 0 * c2], -1)],
            -2,
        )
        h = a3 * s2 - a4 * c2
        q12 = q[..., 0] + q[..., 1]
        g2 = g * (sx * np.cos(q12) + sy * np.sin(q12))
        b1 = -h * qd[..., 1] * qd[..., 0] - h * (qd[..., 0] + qd[..., 1]) * qd[..., 1]
        bias = np.stack([b1 + g1c * np.cos(q[..., 0]) + g2, h * qd[..., 0] ** 2 + g2], -1)
        return m, bias + fric * qd

    return mass_bias


def _solve2(m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``m⁻¹ b`` for (batches of) 2×2 matrices, by the explicit inverse."""
    det = m[..., 0, 0] * m[..., 1, 1] - m[..., 0, 1] * m[..., 1, 0]
    x0 = (m[..., 1, 1] * b[..., 0] - m[..., 0, 1] * b[..., 1]) / det
    x1 = (m[..., 0, 0] * b[..., 1] - m[..., 1, 0] * b[..., 0]) / det
    return np.stack([x0, x1], -1)


def _ctc_and_reference(scenario, controller: str) -> tuple[np.ndarray, ...]:
    """CTC gains ``kp, kv, ki`` and the 1 − cos reference's ``amplitude, ω, offset``."""
    ctc = scenario.controllers[controller]
    traj = scenario.trajectory
    return tuple(
        np.broadcast_to(np.asarray(v, float), (2,))
        for v in (ctc.kp, ctc.kv, ctc.ki, traj.amplitude, traj.angular_frequency, traj.offset)
    )


def _one_minus_cos(a, w, off, t):
    """Position, velocity and acceleration of ``off + a (1 − cos ω t)``."""
    return off + a * (1 - np.cos(w * t)), a * w * np.sin(w * t), a * w**2 * np.cos(w * t)


def _rk4(f, x, u, h):
    """One classical RK4 step of ``ẋ = f(x, u)`` with ``u`` held."""
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def numpy_ctc_loop(scenario, controller: str = "ctc") -> np.ndarray:
    """The planar2 computed-torque loop as a numpy Python loop; returns the states (N, 4).

    Same plant, nominal model, 1 − cos reference, CTC law (002 eq. 26) and RK4 step under
    zero-order hold as the jitted loop; one plant step per control period.
    """
    true = _planar2_numpy(scenario.plant.model_dump())
    model = _planar2_numpy(scenario.nominal.model_dump())
    kp, kv, ki, a, w, off = _ctc_and_reference(scenario, controller)
    ts = scenario.sample_time
    n = n_steps(scenario)

    def f(x, u):
        m, bias = true(x[:2], x[2:])
        return np.concatenate([x[2:], np.linalg.solve(m, u - bias)])

    x = np.concatenate([off, np.zeros(2)])
    integral = np.zeros(2)
    states = np.empty((n, 4))
    for k in range(n):
        pos, vel, acc = _one_minus_cos(a, w, off, k * ts)
        states[k] = x
        e, ed = pos - x[:2], vel - x[2:]
        m, bias = model(x[:2], x[2:])
        u = m @ (acc + kv * ed + kp * e + ki * integral) + bias
        integral = integral + ts * e
        x = _rk4(f, x, u, ts)
    return states


def numpy_batch_ctc_rate(scenario, payloads: np.ndarray, n: int, controller: str = "ctc"):
    """Arm-steps/s of the planar2 CTC loop as a numpy-vectorised batch (arms on the array
    axis, a Python loop over ``n`` periods); returns ``(rate, final states (N, 4))``.
    """
    true = _planar2_numpy_batch({**scenario.plant.model_dump(), "payload": payloads})
    model = _planar2_numpy_batch(scenario.nominal.model_dump())
    kp, kv, ki, a, w, off = _ctc_and_reference(scenario, controller)
    ts = scenario.sample_time

    def f(x, u):
        m, bias = true(x[:, :2], x[:, 2:])
        return np.concatenate([x[:, 2:], _solve2(m, u - bias)], axis=1)

    x = np.tile(np.concatenate([off, np.zeros(2)]), (payloads.size, 1))
    integral = np.zeros((payloads.size, 2))
    start = time.perf_counter()
    for k in range(n):
        pos, vel, acc = _one_minus_cos(a, w, off, k * ts)
        e, ed = pos - x[:, :2], vel - x[:, 2:]
        m, bias = model(x[:, :2], x[:, 2:])
        u = (m * (acc + kv * ed + kp * e + ki * integral)[:, None, :]).sum(-1) + bias
        integral = integral + ts * e
        x = _rk4(f, x, u, ts)
    return payloads.size * n / (time.perf_counter() - start), x


CAMPAIGN_SPEC = """
[campaign]
name = "bench-payload"
scenario = "planar2-ctc"
draws = {draws}
seed = 0
[set]
duration = "{duration} s"
[draw."plant.payload"]
uniform = [0.5, 1.5]
relative = true
"""


def campaign_rate(draws: int, duration: float = 10.0) -> dict[str, float]:
    """Wall time of a fresh ``planar2-ctc`` payload campaign (``draws`` × 3 controllers),
    compilation, building and recording included, and its arm-steps/s.
    """
    import tempfile

    from trackctl.campaign import runner, spec

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "bench.toml"
        path.write_text(CAMPAIGN_SPEC.format(draws=draws, duration=duration))
        campaign = spec.load(path)
        start = time.perf_counter()
        runner.run(campaign, Path(folder) / "out")
        wall = time.perf_counter() - start
    steps = campaign.planned * whole_periods(duration, campaign.scenario.sample_time)
    return {"runs": campaign.planned, "wall_s": wall, "arm_steps_per_s": steps / wall}


def _serial6_ctc():
    """The UR5 (bundled URDF) under computed torque (Kp = 400, Kv = 40 on every joint) on
    q_d = 0.2 + 0.5 sin t rad, 1 kHz, RK4 at the control period: plant, controller, reference.
    """
    from trackctl.controllers.ctc import ComputedTorque
    from trackctl.plants.serial import URDF_DIR, SerialArm
    from trackctl.trajectories.sinusoids import SumOfSines

    arm = SerialArm.from_urdf(URDF_DIR / "ur5.urdf")
    ctc = ComputedTorque(
        model=arm, kp=np.full(6, 400.0), kv=np.full(6, 40.0), ki=np.zeros(6), sample_time=1e-3
    )
    reference = SumOfSines(
        offset=np.full(6, 0.2),
        amplitude=np.full((1, 6), 0.5),
        angular_frequency=np.ones((1, 6)),
        phase=np.zeros((1, 6)),
    )
    return arm, ctc, reference


def serial6_ctc_rate(duration: float, repeats: int) -> dict[str, float]:
    """Steps/s of the jitted UR5 computed-torque loop (after its compile)."""
    from trackctl.core.simulate import simulate

    arm, ctc, reference = _serial6_ctc()
    kw: dict[str, Any] = {"sample_time": 1e-3, "duration": duration}
    simulate(arm, ctc, reference, **kw)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        simulate(arm, ctc, reference, **kw)
        rates.append(duration / 1e-3 / (time.perf_counter() - start))
    return _stats(rates)


def serial6_batch_rate(n_arms: int, duration: float, repeats: int) -> dict[str, float]:
    """Arm-steps/s of ``n_arms`` UR5 computed-torque loops in one ``vmap`` of trackctl's
    unrecorded loop, their stiffness spread over Kp = 200 … 600 (Kv = 2 √Kp).
    """
    from trackctl.core.chains import ActuatorChain, SensorChain
    from trackctl.core.simulate import start_on_reference
    from trackctl.core.timing import LoopTiming

    arm, ctc, reference = _serial6_ctc()
    timing = LoopTiming.of(1e-3, duration)
    x0 = start_on_reference(arm, reference)
    kp = np.linspace(200.0, 600.0, n_arms)
    key = jax.random.key(0)

    def one(kp_i):
        gains = (jnp.full(6, kp_i), jnp.full(6, 2 * jnp.sqrt(kp_i)))
        c = eqx.tree_at(lambda c: (c.kp, c.kv), ctc, gains)
        loop = closed_loop(
            arm, c, reference, SensorChain(), ActuatorChain(), x0, key, timing=timing, record=False
        )
        return loop.sums.error_sq_sum

    run = jax.jit(jax.vmap(one))
    rates = steps_per_s(lambda: run(kp), n_arms * timing.n_periods, repeats)
    return {**_stats(rates), "arms": n_arms}


def pinocchio_serial6_ctc_rate(duration: float) -> float | None:
    """The same loop in Python around ``pin.rnea`` (controller) and ``pin.aba`` (RK4 plant);
    None without Pinocchio (``pin``, in the dev extra).
    """
    try:
        import pinocchio as pin
    except ImportError:
        return None
    from trackctl.plants.serial import URDF_DIR

    model = pin.buildModelFromUrdf(str(URDF_DIR / "ur5.urdf"))
    data = model.createData()
    ts, n = 1e-3, int(round(duration / 1e-3))

    def f(x, tau):
        return np.concatenate([x[6:], pin.aba(model, data, x[:6], x[6:], tau)])

    x = np.concatenate([np.full(6, 0.2), np.full(6, 0.5)])
    start = time.perf_counter()
    for k in range(n):
        t = k * ts
        pos, vel, acc = 0.2 + 0.5 * np.sin(t), 0.5 * np.cos(t), -0.5 * np.sin(t)
        tau = pin.rnea(
            model, data, x[:6], x[6:], acc + 40.0 * (vel - x[6:]) + 400.0 * (pos - x[:6])
        )
        x = _rk4(f, x, tau, ts)
    return n / (time.perf_counter() - start)


def steps_per_s(run: Callable[[], Any], steps: int, repeats: int) -> list[float]:
    """``steps`` per second of each of ``repeats`` calls of ``run`` (after one warm-up call
    that compiles it), each timed to ``block_until_ready``.
    """
    jax.block_until_ready(run())
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(run())
        rates.append(steps / (time.perf_counter() - start))
    return rates


def n_steps(scenario) -> int:
    """Control periods in one run of ``scenario``."""
    return round(scenario.duration / scenario.sample_time)


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _loop_args(scenario, controller: str):
    plan = build(scenario)
    return plan.loop_inputs(controller), {"timing": plan.timing}


def loop_rate(scenario, controller: str, repeats: int) -> tuple[float, list[float]]:
    """First-call time (s, tracing + compilation + one run) and steps/s of each repeat.

    The loop is the scenario's own: its plant, trajectory, sensor and actuator chains.
    """
    args, kw = _loop_args(scenario, controller)
    key = jax.random.key(0)

    def once():
        jax.block_until_ready(_closed_loop_jit(*args, key, **kw))

    start = time.perf_counter()
    once()
    first = time.perf_counter() - start
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        once()
        rates.append(kw["timing"].n_periods / (time.perf_counter() - start))
    return first, rates


def compile_times(scenario, controller: str) -> dict[str, Any]:
    """Compile time of one loop, cold and warm from the persistent cache (s).

    Cold: a new, empty cache folder (a temporary one, removed afterwards: the user's cache
    is never touched), so XLA compiles. Warm: the in-memory jit caches are cleared and the
    same loop is lowered again, so the executable comes from the cache folder. The run time
    itself is subtracted from both.
    """
    previous = jax.config.jax_compilation_cache_dir  # type: ignore[attr-defined]
    with tempfile.TemporaryDirectory(prefix="trackctl-bench-cache-") as cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", -1)
        jax.clear_caches()
        try:
            cold_first, rates = loop_rate(scenario, controller, 3)
            run_s = n_steps(scenario) / statistics.median(rates)
            jax.clear_caches()
            warm_first, _ = loop_rate(scenario, controller, 1)
        finally:
            jax.config.update("jax_compilation_cache_dir", previous)
            # JAX keeps the cache object it opened on the temporary folder: drop it, so
            # later compiles go to the user's folder (or nowhere) and not to a removed one
            compilation_cache.reset_cache()
            jax.clear_caches()
    return {"cold": cold_first - run_s, "warm": warm_first - run_s, "cache_dir": "temporary"}


def batch_rate(
    scenario, controller: str, n_arms: int, chunk: int, repeats: int
) -> dict[str, float]:
    """Arm-steps/s of ``n_arms`` planar2 loops with payloads spread ±50 %, vmapped in chunks.

    Each chunk of ``chunk`` arms is one ``vmap``; ``lax.map`` runs the chunks in turn. Runs
    are not recorded (``record=False``): each keeps its final state and metric sums.
    """
    (plant, ctrl, traj, sensor, actuator, x0), kw = _loop_args(scenario, controller)
    payloads = float(plant.payload) * np.linspace(0.5, 1.5, n_arms).reshape(-1, chunk)
    key = jax.random.key(0)

    def one(payload):
        arm = eqx.tree_at(lambda p: p.payload, plant, payload)
        return closed_loop(
            arm, ctrl, traj, sensor, actuator, x0, key, **kw, record=False
        ).sums.error_sq_sum

    run = jax.jit(lambda p: jax.lax.map(jax.vmap(one), p))
    rates = steps_per_s(lambda: run(payloads), n_arms * kw["timing"].n_periods, repeats)
    return {**_stats(rates), "arms": n_arms, "chunk": chunk}


def _example_case(name: str):
    """The controller ``name`` built from its table's example on the first registered
    example plant it accepts, at 1 ms (for a kind no bundled scenario uses).
    """
    for plant_name in registry.names("plant"):
        plant = registry.build_example("plant", plant_name)
        try:
            ctrl = registry.build_example("controller", name, plant, 1e-3)
        except FieldError:
            continue
        return f"{plant_name} (example)", None, 1e-3, plant, ctrl
    raise ValueError(f"no registered plant accepts controller {name!r}")


def _owners() -> dict[str, tuple[Any, str]]:
    """For each controller kind, the first bundled scenario (by name) that uses it, loaded,
    and the controller's name there.
    """
    owners: dict[str, tuple[Any, str]] = {}
    for scenario_name in sorted(bundled()):
        scenario = load_named(scenario_name)
        for controller, table in scenario.controllers.items():
            owners.setdefault(table.kind, (scenario, controller))
    return owners


def _study_case(scenario, controller: str, example: bool):
    """The controller ``controller`` of the bundled ``scenario`` on that scenario's plant at
    its sample time: as the scenario designs it (its own gains, and any offline
    identification or learning trials), or with ``example`` its table's example gains on the
    scenario's nominal model where they fit it (cheap: no design-time runs).
    """
    table = scenario.controllers[controller]
    ts = scenario.sample_time
    if example:
        nominal = scenario.nominal.build()
        try:
            ctrl = registry.build_example("controller", table.kind, nominal, ts)
            return scenario.plant.kind, scenario.name, ts, scenario.plant.build(), ctrl
        except (FieldError, ValueError, TypeError):
            pass
    plan = build(scenario.model_copy(update={"controllers": {controller: table}}))
    return scenario.plant.kind, scenario.name, ts, plan.plant, plan.controllers[controller]


def in_loop_step_us(ctrl, state, obs: Measurement, ref: Reference, steps: int = 1000) -> float:
    """Best-of-three µs per ``ctrl.step`` inside one ``lax.scan`` of ``steps`` calls, the
    measurement and reference moved a little each step so that XLA cannot hoist the work:
    the step's own compute, without a call from Python around it.
    """
    offsets = jnp.linspace(0.0, 1e-4, steps)

    def body(s, d):
        moved = eqx.tree_at(lambda r: r.pos, ref, ref.pos + d)
        return ctrl.step(s, Measurement.exact(obs.value + d), moved)

    loop = jax.jit(lambda s: jax.lax.scan(body, s, offsets))
    jax.block_until_ready(loop(state))
    return min(steps_per_s(lambda: loop(state), steps, 3)) ** -1 * 1e6


def step_latency(
    calls: int, example_gains: bool = False, in_loop: bool = False
) -> dict[str, dict[str, Any]]:
    """Median and p99 (µs) of one controller ``step`` called from Python, per controller.

    Measured in a fresh process that first pins itself to one CPU (``dedicated_cpu``) and
    calls ``synchronous_dispatch``, as a hardware loop's process would
    (``step_latency_here`` does the work; see there).
    """
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(1, initializer=_latency_process) as pool:
        return pool.apply(step_latency_here, (calls, example_gains, in_loop))


def _latency_process() -> None:
    """A hardware loop's process: on one CPU, JAX dispatching on the calling thread."""
    dedicated_cpu()
    synchronous_dispatch()


def step_latency_here(
    calls: int, example_gains: bool = False, in_loop: bool = False
) -> dict[str, dict[str, Any]]:
    """``step_latency`` in this process, with whatever dispatch it has.

    Every registered controller kind is measured on the plant and at the sample time of the
    first bundled scenario that uses it (``scenario``), as that scenario builds it, or with
    ``example_gains`` from its table's example on that plant where the example fits (the
    quick bench: no design-time identification runs). It is driven by ``HardwareStep``
    (the hardware-loop entry point: the state held packed between calls), given that
    plant's output a little off the reference's start: ``median`` and ``p99`` time
    ``HardwareStep.packed`` on the measurement and reference packed once (a loop writing
    its samples into that vector in place), ``call_median`` and ``call_p99`` the pytree
    call ``HardwareStep(obs, ref)`` timed with ``block_until_ready``. A kind no scenario
    uses runs on the first example plant that accepts it, at 1 ms. With ``in_loop``,
    ``in_loop_us`` is the same step's compute inside a scan (``in_loop_step_us``): what the
    call costs beyond it is the dispatch from Python.
    """
    owners = _owners()
    out: dict[str, dict[str, Any]] = {}
    for name in registry.names("controller"):
        if name in owners:
            plant_name, scenario, ts, plant, ctrl = _study_case(*owners[name], example_gains)
        else:
            plant_name, scenario, ts, plant, ctrl = _example_case(name)
        n = plant.n_tracked
        ref = Reference(pos=jnp.full(n, 0.01), vel=jnp.full(n, -0.02), acc=jnp.full(n, 0.03))
        start_ref = Reference(jnp.zeros(n), jnp.zeros(n), jnp.zeros(n))
        obs = Measurement.exact(plant.output(plant.initial_state(start_ref)) + 1e-3)
        step = HardwareStep(ctrl, jax.random.key(0))
        jax.block_until_ready(step(obs, ref))
        call_times = []
        for _ in range(calls):
            begin = time.perf_counter_ns()
            jax.block_until_ready(step(obs, ref))
            call_times.append((time.perf_counter_ns() - begin) / 1e3)
        io = step.pack(obs, ref)
        step.packed(io)
        times = []
        for _ in range(calls):
            begin = time.perf_counter_ns()
            step.packed(io)
            times.append((time.perf_counter_ns() - begin) / 1e3)
        median, p99 = float(np.median(times)), float(np.percentile(times, 99))
        if in_loop:
            extra = {"in_loop_us": in_loop_step_us(ctrl, ctrl.init(jax.random.key(0)), obs, ref)}
        else:
            extra = {}
        out[name] = {
            **extra,
            "median": median,
            "p99": p99,
            "call_median": float(np.median(call_times)),
            "call_p99": float(np.percentile(call_times, 99)),
            "plant": plant_name,
            "scenario": scenario,
            "sample_time_us": ts * 1e6,
            "median_fraction_of_period": median / (ts * 1e6),
            "p99_fraction_of_period": p99 / (ts * 1e6),
        }
    return out


def python_control_pd_rate(scenario) -> float:
    """Output samples/s of the planar2 PD loop through ``control.input_output_response``.

    The closed loop (reference, PD law, planar2 dynamics in numpy) is one
    ``control.nlsys``; python-control integrates it with scipy's adaptive RK45 and returns
    it at the 1 kHz sample times.
    """
    import control

    true = _planar2_numpy(scenario.plant.model_dump())
    pd = scenario.controllers["pd"]
    kp, kd = np.asarray(pd.kp, float), np.asarray(pd.kd, float)
    traj = scenario.trajectory
    a = np.asarray(traj.amplitude)
    w = np.broadcast_to(np.asarray(traj.angular_frequency), (2,))

    def update(t, x, u, params):
        tau = kp * (a * (1 - np.cos(w * t)) - x[:2]) + kd * (a * w * np.sin(w * t) - x[2:])
        m, bias = true(x[:2], x[2:])
        return np.concatenate([x[2:], np.linalg.solve(m, tau - bias)])

    system = control.nlsys(update, None, inputs=0, states=4, outputs=4, name="planar2_pd")
    times = np.arange(n_steps(scenario)) * scenario.sample_time
    start = time.perf_counter()
    control.input_output_response(system, times, 0, X0=np.zeros(4))
    return len(times) / (time.perf_counter() - start)


def measure(quick: bool = False) -> dict[str, Any]:
    """Run the whole benchmark; the ``--json`` object."""
    repeats = 3 if quick else 7
    demo = load_named("planar2-ctc", ["duration=2.0"] if quick else [])
    sensing = load_named("planar2-sensing", ["duration=2.0"] if quick else [])
    ideal = load_named(
        "planar2-sensing", ["sensor={}", "actuator={}", *(["duration=2.0"] if quick else [])]
    )
    single: dict[str, Any] = {}
    for label, scenario, controller in [
        ("planar2_ctc", demo, "ctc"),
        ("planar2_pd", demo, "pd"),
        ("planar2_sensing_ctc", sensing, "ctc"),
        ("planar2_sensing_ctc_ideal_chain", ideal, "ctc"),
    ]:
        single[label] = _stats(loop_rate(scenario, controller, repeats)[1])
    serial6_s = 2.0 if quick else 10.0
    single["serial6_ctc"] = serial6_ctc_rate(serial6_s, repeats)
    single["veloce_l1"] = _stats(
        loop_rate(load_named("veloce-l1", ["duration=0.5"] if quick else []), "l1", repeats)[1]
    )
    compile_s = {"planar2_ctc": compile_times(demo, "ctc")}
    batch: dict[str, Any] = {
        "planar2_ctc": batch_rate(demo, "ctc", 100 if quick else 1000, 50, 3 if quick else 5),
        "serial6_ctc_256": serial6_batch_rate(32 if quick else 256, 0.2 if quick else 1.0, 3),
    }
    latency = step_latency(300 if quick else 3000, example_gains=quick, in_loop=not quick)
    start = time.perf_counter()
    numpy_ctc_loop(demo)
    numpy_single = n_steps(demo) / (time.perf_counter() - start)
    try:
        python_control = python_control_pd_rate(demo)
    except ImportError:  # the peer tools are the optional `bench` extra
        python_control = None
    numpy_batch, _ = numpy_batch_ctc_rate(
        demo,
        float(demo.plant.model_dump()["payload"]) * np.linspace(0.5, 1.5, 1000),
        200 if quick else 1000,
    )
    campaign = campaign_rate(50, 2.0) if quick else campaign_rate(1000)
    fused = statistics.median(
        steps_per_s(fused_loops.planar2_ctc_jax(demo), n_steps(demo), repeats)
    )
    numba_loop = fused_loops.planar2_ctc_numba(demo)
    numba = (
        None
        if numba_loop is None
        else statistics.median(steps_per_s(numba_loop, n_steps(demo), repeats))
    )
    arm = _serial6_ctc()[0]
    fused6 = statistics.median(
        steps_per_s(
            fused_loops.serial6_ctc_jax(arm, 400.0, 40.0, serial6_s, 1e-3),
            round(serial6_s / 1e-3),
            repeats,
        )
    )
    pinocchio = pinocchio_serial6_ctc_rate(serial6_s)
    anchors = {
        "numpy_planar2_ctc_steps_per_s": numpy_single,
        "fused_jax_planar2_ctc_steps_per_s": fused,
        "numba_planar2_ctc_steps_per_s": numba,
        "python_control_planar2_pd_steps_per_s": python_control,
        "pinocchio_serial6_ctc_steps_per_s": pinocchio,
        "fused_jax_serial6_ctc_steps_per_s": fused6,
        "mujoco_serial6_steps_per_s": None,
        "numpy_batch_planar2_ctc_arm_steps_per_s": numpy_batch,
    }
    ratios = {
        "planar2_ctc_vs_numpy": single["planar2_ctc"]["median"] / numpy_single,
        "planar2_ctc_vs_fused_jax": single["planar2_ctc"]["median"] / fused,
        "planar2_ctc_vs_numba": None if numba is None else single["planar2_ctc"]["median"] / numba,
        "planar2_pd_vs_python_control": None
        if python_control is None
        else single["planar2_pd"]["median"] / python_control,
        "sensing_chain_rate_fraction": single["planar2_sensing_ctc"]["median"]
        / single["planar2_sensing_ctc_ideal_chain"]["median"],
        "campaign_vs_numpy_batch": campaign["arm_steps_per_s"] / numpy_batch,
        "serial6_ctc_vs_fused_jax": single["serial6_ctc"]["median"] / fused6,
        "serial6_ctc_vs_pinocchio_loop": None
        if pinocchio is None
        else single["serial6_ctc"]["median"] / pinocchio,
        "serial6_batch_vs_pinocchio_loop": None
        if pinocchio is None
        else batch["serial6_ctc_256"]["median"] / pinocchio,
    }
    achieved: dict[str, float] = {
        "planar2 single run vs fused JAX loop": ratios["planar2_ctc_vs_fused_jax"],
        "planar2 campaign vs numpy-vectorised batch": ratios["campaign_vs_numpy_batch"],
        "controllers with step median within 10 % of their sample time, fraction": float(
            np.mean([v["median_fraction_of_period"] <= 0.1 for v in latency.values()])
        ),
        "controllers with step p99 within 50 % of their sample time, fraction": float(
            np.mean([v["p99_fraction_of_period"] <= 0.5 for v in latency.values()])
        ),
    }
    if pinocchio is not None:
        achieved["UR5 computed torque vs Python loop around Pinocchio"] = ratios[
            "serial6_ctc_vs_pinocchio_loop"
        ]
        achieved["UR5 batch of 256 vs Python loop around Pinocchio"] = ratios[
            "serial6_batch_vs_pinocchio_loop"
        ]
    if quick:  # 50 short draws say nothing about the 1000-draw target
        del achieved["planar2 campaign vs numpy-vectorised batch"]
    targets = {
        name: {"target": TARGETS[name], "achieved": value, "met": value >= TARGETS[name]}
        for name, value in achieved.items()
    }
    return {
        "quick": quick,
        "device": str(jax.devices()[0]),
        "jax": jax.__version__,
        "single_steps_per_s": single,
        "batch_arm_steps_per_s": batch,
        "step_latency_us": latency,
        "compile_s": compile_s,
        "campaign": campaign,
        "anchors": anchors,
        "ratios": ratios,
        "targets": targets,
        "null_entries": "the MuJoCo anchor is not measured here (the interop benchmark "
        "covers it); numba's, python-control's and Pinocchio's anchors are null without the "
        "`bench` extra",
    }


def to_json(results: dict[str, Any]) -> str:
    """The ``trackctl tune --json`` object."""
    return json.dumps(results, allow_nan=False)
