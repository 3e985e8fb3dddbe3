"""The numpy reference loop of the benchmark computes what the jitted loop computes."""

import numpy as np
import pytest

from trackctl.bench import numpy_batch_ctc_rate, numpy_ctc_loop
from trackctl.scenarios import load_named, run


def test_numpy_anchor_matches_jitted_loop():
    """Same states over 1 s of planar2-ctc (rtol/atol 1e-9: only round-off differs)."""
    scenario = load_named("planar2-ctc", ["duration=1.0", "metrics.final_window=1.0"])
    jitted = {r.controller: r for r in run(scenario)[1]}["ctc"].trace().state
    np.testing.assert_allclose(numpy_ctc_loop(scenario), jitted, rtol=1e-9, atol=1e-9)


def test_numpy_batch_anchor_matches_the_single_loop():
    """Each arm of the vectorised numpy batch is the single numpy loop with its payload."""
    payloads = np.array([0.6, 1.2, 1.8])
    _, final = numpy_batch_ctc_rate(load_named("planar2-ctc"), payloads, 500)
    for i, payload in enumerate(payloads):
        single = load_named(
            "planar2-ctc",
            ["duration=0.501", "metrics.final_window=0.5", f"plant.payload={payload}"],
        )
        np.testing.assert_allclose(final[i], numpy_ctc_loop(single)[-1], rtol=1e-12, atol=1e-12)


def test_fused_anchors_compute_the_same_loop():
    """The hand-fused JAX and numba planar2 loops end where the numpy loop (and so trackctl's
    loop) ends, with its sum of squared errors (1e-12: round-off only); the fused UR5 loop
    ends where trackctl's simulate of the bench's UR5 loop does (1e-10)."""
    from trackctl import fused_loops
    from trackctl.bench import _serial6_ctc
    from trackctl.core.simulate import simulate

    scenario = load_named("planar2-ctc", ["duration=0.5", "metrics.final_window=0.5"])
    states = numpy_ctc_loop(load_named("planar2-ctc", ["duration=0.501"]))
    traj = scenario.trajectory
    a = np.asarray(traj.amplitude, float)
    w = np.broadcast_to(np.asarray(traj.angular_frequency, float), (2,))
    t = np.arange(500) * scenario.sample_time
    pos = np.asarray(traj.offset, float) + a * (1 - np.cos(w * t[:, None]))
    error = pos - states[:500, :2]
    x, sq = fused_loops.planar2_ctc_jax(scenario)()
    np.testing.assert_allclose(np.asarray(x), states[500], rtol=0, atol=1e-12)
    assert float(sq) == pytest.approx(float((error**2).sum()), rel=1e-12)
    numba = fused_loops.planar2_ctc_numba(scenario)
    assert numba is not None, "numba is in the dev extra"
    out = numba()
    np.testing.assert_allclose(out[:4], states[500], rtol=0, atol=1e-12)
    assert out[4] == pytest.approx(float((error**2).sum()), rel=1e-12)

    arm, ctc, reference = _serial6_ctc()
    x6, _ = fused_loops.serial6_ctc_jax(arm, 400.0, 40.0, 0.201, 1e-3)()
    trace = simulate(arm, ctc, reference, sample_time=1e-3, duration=0.202)
    np.testing.assert_allclose(np.asarray(x6), np.asarray(trace.state[201]), rtol=0, atol=1e-10)


def test_compiled_step_equals_the_step():
    import jax
    import jax.numpy as jnp

    from trackctl.core.realtime import HardwareStep, compiled_step
    from trackctl.core.types import Measurement, Reference
    from trackctl.scenarios import build

    parts = build(load_named("planar2-ctc"))
    ctrl = parts.controllers["pid"]
    ref = Reference(pos=jnp.full(2, 0.1), vel=jnp.full(2, -0.2), acc=jnp.full(2, 0.3))
    obs = Measurement.exact(jnp.array([0.05, 0.08, -0.1, 0.2]))
    s0 = ctrl.init(jax.random.key(0))
    fast, slow = compiled_step(ctrl)(s0, obs, ref), ctrl.step(s0, obs, ref)
    for a, b in zip(jax.tree_util.tree_leaves(fast), jax.tree_util.tree_leaves(slow), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12)
    # the packed state over three periods against the step applied by hand: PID (all
    # floating state) and TDC on the flexible arm (an int32 delay counter in its state)
    from trackctl.scenarios import registry

    flexible = registry.build_example("plant", "flexible_rp")
    tdc = registry.build_example("controller", "tdc", flexible, 1e-3)
    n = flexible.n_tracked
    tdc_ref = Reference(pos=jnp.full(n, 0.1), vel=jnp.full(n, -0.2), acc=jnp.full(n, 0.3))
    tdc_obs = Measurement.exact(flexible.output(flexible.initial_state(tdc_ref)) + 1e-3)
    for controller, o, r in ((ctrl, obs, ref), (tdc, tdc_obs, tdc_ref)):
        step, fast, state = (
            HardwareStep(controller, jax.random.key(0)),
            HardwareStep(controller, jax.random.key(0)),
            controller.init(jax.random.key(0)),
        )
        for k in range(3):
            moved = Reference(r.pos + 0.01 * k, r.vel, r.acc)
            state, u = controller.step(state, o, moved)
            np.testing.assert_allclose(step(o, moved), u, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(fast.packed(fast.pack(o, moved)), u, rtol=1e-12, atol=1e-15)
        for held in (step.state, fast.state):
            for a, b in zip(
                jax.tree_util.tree_leaves(held), jax.tree_util.tree_leaves(state), strict=True
            ):
                np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)


class _Leaves:
    """A stand-in controller whose state has every kind of leaf ``HardwareStep`` packs or
    passes through: float64, bool, int32, a float32 pair and (``with_key``) a PRNG key.
    """

    def __init__(self, with_key: bool) -> None:
        self.with_key = with_key

    def init(self, key):
        import jax.numpy as jnp

        state = {
            "x": jnp.zeros(3),
            "started": jnp.zeros((), bool),
            "count": jnp.zeros((), jnp.int32),
            "pair": jnp.ones(2, jnp.float32),
        }
        return {**state, "key": key} if self.with_key else state

    def step(self, state, obs, ref):
        import jax
        import jax.numpy as jnp

        x = state["x"] + obs.value[:3] * (1 + state["count"]) - ref.pos[0]
        x = jnp.where(state["started"], x, x + obs.age)
        new = {
            "x": x,
            "started": jnp.ones((), bool),
            "count": state["count"] + 1,
            "pair": state["pair"] * 0.5,
        }
        noise = state["pair"][0]
        if self.with_key:
            new["key"], sub = jax.random.split(state["key"])
            noise = jax.random.normal(sub)
        u = jnp.stack([x.sum(), noise, ref.force.sum()]).astype(jnp.float32)
        return new, u


@pytest.mark.parametrize("with_key", [True, False])
def test_hardware_step_packs_every_leaf_kind(with_key):
    """Both call paths, apart and taking turns, give ``step``'s command (its dtype and shape)
    and state over four periods, bools, counters, float32 leaves and a PRNG key included;
    ``packed`` refuses an input of the wrong length or dtype, or before its layout is known,
    in one line.
    """
    import jax
    import jax.numpy as jnp

    from trackctl.core.realtime import HardwareStep
    from trackctl.core.types import Measurement, Reference

    ctrl = _Leaves(with_key)
    obs = Measurement(value=jnp.array([0.1, -0.2, 0.3, 0.4]), age=jnp.asarray(2, jnp.int32))
    ref = Reference(jnp.array([0.5]), jnp.array([0.0]), jnp.array([0.0]), jnp.array([1.0, 2.0]))
    step, fast, both = (HardwareStep(ctrl, jax.random.key(3)) for _ in range(3))
    with pytest.raises(ValueError, match="call pack"):
        fast.packed(np.zeros(10))
    io = fast.pack(obs, ref)
    np.testing.assert_array_equal(both.pack(obs, ref), io)
    assert io.dtype == np.float64 and io.shape == (4 + 1 + 3 + 2,)
    state = ctrl.init(jax.random.key(3))
    for k in range(4):
        state, u = ctrl.step(state, obs, ref)
        turn = both(obs, ref) if k % 2 else both.packed(io)
        for got in (step(obs, ref), fast.packed(io), turn):
            assert got.dtype == np.float32 and got.shape == (3,)
            np.testing.assert_array_equal(got, np.asarray(u))
    for held in (step.state, fast.state, both.state):
        assert set(held) == set(state)
        for name in ("x", "started", "count", "pair"):
            assert held[name].dtype == state[name].dtype
            np.testing.assert_array_equal(held[name], state[name])
        if with_key:
            np.testing.assert_array_equal(
                jax.random.key_data(held["key"]), jax.random.key_data(state["key"])
            )
    with pytest.raises(ValueError, match="float64 vector of 10 values"):
        fast.packed(io[:-1])
    with pytest.raises(ValueError, match="float64 vector of 10 values"):
        fast.packed(io.astype(np.float32))
    with pytest.raises(ValueError, match="differ from the first call"):
        fast.pack(Measurement.exact(jnp.zeros(5)), ref)


def test_bench_quick_json_has_the_keys(tmp_path, monkeypatch):
    """``trackctl bench --quick --json``: one object with the issue's keys (about 15 s).
    Run in a folder holding a cache folder of the same name the bench once emptied: the
    bench leaves the working folder exactly as it was."""
    import json

    from typer.testing import CliRunner

    from trackctl.cli import app

    kept = tmp_path / ".cache" / "trackctl-bench-jax" / "keep.txt"
    kept.parent.mkdir(parents=True)
    kept.write_text("someone's file")
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(app, ["bench", "--quick", "--json"])
    assert result.exit_code == 0, result.output
    assert sorted(tmp_path.rglob("*")) == [kept.parent.parent, kept.parent, kept]
    assert kept.read_text() == "someone's file"
    data = json.loads(result.stdout)
    for key in (
        "single_steps_per_s",
        "batch_arm_steps_per_s",
        "step_latency_us",
        "compile_s",
        "anchors",
        "ratios",
    ):
        assert key in data
    assert data["single_steps_per_s"]["planar2_ctc"]["median"] > 0
    from trackctl.scenarios import registry

    assert set(data["step_latency_us"]) == set(registry.names("controller"))
    lag = data["step_latency_us"]["predictive_lag"]
    assert lag["plant"] == "flexible_rp" and lag["scenario"] == "flexible-lag"
    assert data["step_latency_us"]["l1"]["sample_time_us"] == pytest.approx(100.0)
    for v in data["step_latency_us"].values():
        assert set(v) >= {"median", "p99", "plant", "sample_time_us"} and v["median"] > 0
    assert data["anchors"]["numpy_planar2_ctc_steps_per_s"] > 0
    assert data["anchors"]["numpy_batch_planar2_ctc_arm_steps_per_s"] > 0
    assert data["campaign"]["runs"] == 150 and data["campaign"]["arm_steps_per_s"] > 0
    assert data["single_steps_per_s"]["serial6_ctc"]["median"] > 0
    assert data["anchors"]["pinocchio_serial6_ctc_steps_per_s"] > 0
    for key in (
        "fused_jax_planar2_ctc_steps_per_s",
        "numba_planar2_ctc_steps_per_s",
        "fused_jax_serial6_ctc_steps_per_s",
    ):
        assert data["anchors"][key] > 0, key
    for key in (
        "planar2_ctc_vs_fused_jax",
        "campaign_vs_numpy_batch",
        "serial6_ctc_vs_pinocchio_loop",
        "serial6_batch_vs_pinocchio_loop",
    ):
        assert data["ratios"][key] > 0, key
    assert data["batch_arm_steps_per_s"]["serial6_ctc_256"]["arms"] == 32  # 256 without --quick


def test_in_loop_step_time_is_the_step_compute_without_a_python_call():
    """The in-loop figure of a PID step (a few flops) is a positive time below 50 µs, where
    a call from Python costs about 12 µs on its own."""
    import jax
    import jax.numpy as jnp

    from trackctl.bench import in_loop_step_us
    from trackctl.core.types import Measurement, Reference
    from trackctl.scenarios import build, load_named

    plan = build(load_named("planar2-ctc", ["duration=0.1", "metrics.final_window=0.1"]))
    pid = plan.controllers["pid"]
    obs = Measurement.exact(jnp.array([0.1, 0.2, 0.0, 0.0]))
    ref = Reference(jnp.zeros(2), jnp.zeros(2), jnp.zeros(2))
    state = pid.init(jax.random.key(0))
    assert 0 < in_loop_step_us(pid, state, obs, ref, steps=200) < 50.0


def _pinned_affinity(cpu):
    import os

    from trackctl.core.realtime import dedicated_cpu

    try:
        chosen = dedicated_cpu(cpu)
    except ValueError as exc:
        return str(exc)
    return chosen, sorted(os.sched_getaffinity(0))


def test_dedicated_cpu_pins_the_process_to_one_cpu():
    """In a fresh process: pinned to the last CPU it may use (its affinity is then that CPU
    alone); a CPU outside its affinity is refused with a one-line error naming it."""
    import multiprocessing
    import os

    allowed = sorted(os.sched_getaffinity(0))
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        assert pool.apply(_pinned_affinity, (None,)) == (allowed[-1], [allowed[-1]])
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        message = pool.apply(_pinned_affinity, (max(allowed) + 1000,))
    assert message.startswith(f"cpu {max(allowed) + 1000} is not one this process may run on")
