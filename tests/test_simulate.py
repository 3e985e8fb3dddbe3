"""The closed loop: determinism, the divergence guard, the trace."""

import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.actuation.saturation import Saturation
from trackctl.controllers.pd import PD
from trackctl.core.simulate import simulate
from trackctl.plants.planar2 import Planar2
from trackctl.trajectories.one_minus_cos import OneMinusCos

ARM = Planar2(payload=1.0, gravity=9.81)
REF = OneMinusCos(
    offset=jnp.zeros(2), amplitude=jnp.array([0.5, 0.8]), angular_frequency=jnp.full(2, 2 * jnp.pi)
)
PD_OK = PD(kp=jnp.array([2500.0, 800.0]), kd=jnp.array([150.0, 50.0]))


def run(controller=PD_OK, **kw):
    kw.setdefault("sample_time", 1e-3)
    kw.setdefault("duration", 1.0)
    return simulate(ARM, controller, REF, **kw)


def test_same_seed_gives_identical_trace():
    a, b = run(seed=7), run(seed=7)
    for field in ("state", "command", "measured", "output"):
        assert np.array_equal(getattr(a, field), getattr(b, field))


def test_huge_gain_is_unstable_not_an_exception():
    trace = run(PD(kp=jnp.full(2, 1e9), kd=jnp.full(2, 1e3)))
    assert trace.status == "unstable"
    assert 0 < trace.diverged_at <= 0.05
    first_bad = int(np.argmin(trace.valid))
    assert not trace.valid[first_bad:].any() and trace.valid[:first_bad].all()
    assert np.all(np.isfinite(trace.state)), "frozen rows hold the last finite state"
    assert np.all(trace.state[first_bad:] == trace.state[first_bad])


def test_state_bound_marks_divergence():
    trace = run(PD(kp=jnp.zeros(2), kd=jnp.zeros(2)), state_bound=1.0, duration=2.0)
    assert trace.status == "unstable"
    bad = trace.time[~trace.valid][0]
    assert trace.diverged_at == pytest.approx(bad, abs=1e-12)


def test_error_bound_marks_a_lost_run_one_period_after_its_error_passes():
    """With the gains off the arm falls; the first period ``k`` whose tracking error passes
    0.1 rad ends the run at ``t_{k+1}``, the state itself far inside ``state_bound``; the
    periods before are those of the unbounded run, bit for bit.
    """
    limp = PD(kp=jnp.zeros(2), kd=jnp.zeros(2))
    free = run(limp, duration=2.0)
    error = np.abs(free.reference - free.output[:, :2]).max(axis=1)
    k = int(np.argmax(error > 0.1))
    assert 0 < k < len(error) - 1 and free.status == "ok"
    lost = run(limp, duration=2.0, error_bound=0.1)
    assert lost.status == "unstable"
    assert lost.diverged_at == pytest.approx((k + 1) * 1e-3, abs=1e-12)
    assert lost.valid[: k + 1].all() and not lost.valid[k + 1 :].any()
    assert np.array_equal(lost.state[: k + 1], free.state[: k + 1])
    assert np.abs(lost.state).max() < 1e3


def test_saturation_limits_applied_torque():
    trace = run(actuator=Saturation(limit=jnp.array([30.0, 10.0])))
    assert np.all(np.abs(trace.command) <= np.array([30.0, 10.0]) + 1e-12)
    assert np.any(np.abs(trace.commanded[:, 0]) > 30.0)


def test_starts_on_reference_and_trace_shapes():
    trace = run()
    n = len(trace.time)
    assert n == 1000 and trace.time[1] == pytest.approx(1e-3)
    assert trace.state.shape == (n, 4) and trace.command.shape == (n, 2)
    np.testing.assert_allclose(trace.state[0], np.zeros(4), atol=1e-15)
    df = trace.to_pandas()
    assert {"reference.q1", "error.q2", "state.qd1", "command.tau2", "measured.q1"} <= set(
        df.columns
    )
    assert len(df) == n and df.index.name == "time"


def test_bad_timing_raises_at_build():
    with pytest.raises(ValueError, match="integer multiple"):
        run(plant_step=3e-4)


def test_unrecorded_loop_keeps_final_state_and_squared_error():
    """record=False returns the same final state and Σe² as the recorded loop (1e-12)."""
    import jax

    from trackctl.core.chains import ActuatorChain, SensorChain
    from trackctl.core.simulate import closed_loop
    from trackctl.core.timing import LoopTiming

    args = (ARM, PD_OK, REF, SensorChain(), ActuatorChain(), jnp.zeros(4), jax.random.key(0))
    kw = {"timing": LoopTiming(sample_time=1e-3, n_periods=500, substeps=1)}
    full = jax.jit(lambda: closed_loop(*args, **kw))()
    bare = jax.jit(lambda: closed_loop(*args, **kw, record=False))()
    assert bare.samples is None
    np.testing.assert_allclose(bare.final_state, full.final_state, rtol=1e-12)
    error = np.asarray(full.samples.reference - full.samples.output[:, :2])
    np.testing.assert_allclose(bare.sums.error_sq_sum, (error**2).sum(0), rtol=1e-12)


def test_unrecorded_loop_ends_a_lost_run_where_the_recorded_one_does():
    """``error_bound`` acts in the loop without records as in the recorded one: the same
    divergence time and final state (exact).
    """
    import jax

    from trackctl.core.chains import ActuatorChain, SensorChain
    from trackctl.core.simulate import closed_loop
    from trackctl.core.timing import LoopTiming

    limp = PD(kp=jnp.zeros(2), kd=jnp.zeros(2))
    args = (ARM, limp, REF, SensorChain(), ActuatorChain(), jnp.zeros(4), jax.random.key(0))
    kw = {"timing": LoopTiming(sample_time=1e-3, n_periods=2000, substeps=1, error_bound=0.1)}
    full = jax.jit(lambda: closed_loop(*args, **kw))()
    bare = jax.jit(lambda: closed_loop(*args, **kw, record=False))()
    assert np.isfinite(float(full.diverged_at)) and float(full.diverged_at) < 2.0
    assert float(bare.diverged_at) == float(full.diverged_at)
    assert np.array_equal(bare.final_state, full.final_state)
