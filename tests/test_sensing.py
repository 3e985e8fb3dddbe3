"""Sensor stages: lag statistics and exactness, AR(1) fit, quantization bound, velocity."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy import stats

from helpers import run_by_name
from trackctl.core.types import Sample
from trackctl.scenarios import build, load_named
from trackctl.scenarios.tables.sensing import LagTable, QuantizerTable
from trackctl.sensing.noise import AR1Noise, fit_ar1
from trackctl.sensing.quantizer import Quantizer
from trackctl.sensing.velocity import VelocityEstimator

TABLE2 = {"periods": [1, 2, 3, 4, 5, 6], "probabilities": [0.1, 0.1, 0.2, 0.3, 0.2, 0.1]}


class _Plant:
    n_tracked, n_output, n_input = 2, 4, 2


def scan_stage(stage, values, ts=1e-3, seed=0):
    """Run a stage over a sequence of true outputs; return the delivered measurements."""
    key, init_key = jax.random.split(jax.random.key(seed))

    def body(s, k):
        s, m = stage.step(s, Sample.exact(values[k]), k * ts, jax.random.fold_in(key, k))
        return s, m

    return jax.lax.scan(body, stage.init(init_key), jnp.arange(len(values)))[1]


def ctc_trace(sensor_overrides, duration=1.0):
    """The computed-torque trace of planar2-sensing with only the given sensor stages."""
    scenario = load_named(
        "planar2-sensing",
        ["sensor={}", *sensor_overrides, f"duration={duration}", "metrics.final_window=0.5"],
    )
    return run_by_name(scenario)["ctc"].trace()


def test_lag_frequencies_match_table_2():
    """20 000 draws: chi-square goodness of fit against 000 Table 2, p > 0.001."""
    lag = LagTable(**TABLE2).build(_Plant, 1e-3)
    keys = jax.random.split(jax.random.key(3), 20_000)
    n = np.asarray(jax.vmap(lambda k: lag.draw(jnp.int32(10_000), k))(keys))
    observed = np.array([(n == p).sum() for p in TABLE2["periods"]])
    assert observed.sum() == n.size, "every draw is one of the listed lags"
    expected = np.array(TABLE2["probabilities"]) * n.size
    assert stats.chisquare(observed, expected).pvalue > 1e-3


def test_controller_sees_exactly_the_sample_n_periods_earlier():
    """planar2 run with only the lag stage: measured[k] == output[k − age[k]] bit for bit."""
    trace = ctc_trace(
        [
            "sensor.lag.kind='lag'",
            "sensor.lag.periods=[1,2,3,4,5,6]",
            "sensor.lag.probabilities=[0.1,0.1,0.2,0.3,0.2,0.1]",
            "sensor.lag.serious=[{start=0.3, stop=0.32, lag=0.2}]",
        ]
    )
    k = np.arange(len(trace.time))
    age = trace.measurement_age
    np.testing.assert_array_equal(trace.measured, trace.output[k - age])
    assert set(age[6:300]) <= set(range(1, 7)) and set(age[320:]) <= set(range(1, 7))
    np.testing.assert_array_equal(age[300:320], 200)
    assert np.all(age[:6] <= k[:6]), "before enough history the true (smaller) age is reported"


def test_ar1_fit_recovers_alpha_and_sigma():
    """200 000 samples of 001's α = 0.8: |α̂ − α| < 0.01 (≈ 7 standard errors,
    sqrt((1 − α²)/N) = 0.0013) and σ̂ within 2 % of σ."""
    stage = AR1Noise(alpha=jnp.array([0.8]), std=jnp.array([1e-3]))
    out = scan_stage(stage, jnp.zeros((200_000, 1)))
    w = np.asarray(out.noise[:, 0])
    np.testing.assert_array_equal(out.value[:, 0], w)
    alpha, sigma = fit_ar1(w)
    assert abs(alpha - 0.8) < 0.01
    assert abs(sigma - 1e-3) < 0.02 * 1e-3
    assert abs(w.std() - 1e-3 / np.sqrt(1 - 0.64)) < 0.05 * 1e-3 / 0.6, "stationary variance"


@settings(max_examples=200, deadline=None)
@given(st.floats(-20, 20), st.integers(16, 1 << 16))
@example(np.pi, 10209)
def test_quantization_error_is_at_most_half_a_count(y, counts):
    q = QuantizerTable(counts_per_revolution=counts).build(_Plant, 1e-3)
    meas = q.step(None, Sample.exact(jnp.array([y, -y, y, 3.0])), 0.0, None)[1]
    count = 2 * np.pi / counts
    # at a tie (y = π with an odd count: y / count = k + ½) the error is half a count plus
    # the rounding of k · count near |y|: a few units in the last place of y
    slack = 8 * np.spacing(max(abs(y), 1.0))
    assert np.all(np.abs(np.asarray(meas.value[:2]) - [y, -y]) <= count / 2 + slack)
    assert float(meas.value[2]) == y and float(meas.value[3]) == 3.0, "rate channels untouched"
    steps = np.asarray(meas.value[:2]) / count
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_quantizer_with_a_linear_resolution():
    q = Quantizer(resolution=jnp.array([1e-6, 0.0]))
    out = q.step(None, Sample.exact(jnp.array([0.12345678, 0.5])), 0.0, None)[1]
    np.testing.assert_allclose(out.value, [0.123457, 0.5], atol=1e-15)


@pytest.mark.parametrize("method", ["backward", "central", "lowpass"])
def test_velocity_estimates_a_ramp(method):
    """Positions p = 0.3 t + 1: backward and central are exact after their memory fills;
    the low-pass estimate converges to 0.3 (within 1e-6 after 200 periods at a = 0.9)."""
    ts = 1e-3
    t = np.arange(400) * ts
    y = jnp.stack([0.3 * t + 1, -0.3 * t, 0 * t, 0 * t], axis=1)
    est = VelocityEstimator(method=method, n=2, sample_time=ts, smoothing=0.9)
    v = np.asarray(scan_stage(est, y).value[:, 2:])
    start = 200 if method == "lowpass" else 2
    np.testing.assert_allclose(v[start:], np.tile([0.3, -0.3], (400 - start, 1)), rtol=1e-6)
    assert np.all(v[0] == 0.0)


@pytest.mark.parametrize("method", ["backward", "central", "lowpass"])
def test_a_moving_start_estimates_the_ramp_from_the_first_sample(method):
    """start = moving: the memory before the first sample lies along the first sample's
    rate channels, so on p = 0.3 t + 1 (rates given as 0.3, -0.3) every method gives the
    ramp's rate from the first period on (1e-9 rad/s); at rest the first estimate is 0."""
    ts = 1e-3
    t = np.arange(50) * ts
    rates = np.tile([0.3, -0.3], (50, 1))
    y = jnp.asarray(np.column_stack([0.3 * t + 1, -0.3 * t, rates]))
    moving = VelocityEstimator(method=method, n=2, sample_time=ts, smoothing=0.9, moving=True)
    v = np.asarray(scan_stage(moving, y).value[:, 2:])
    np.testing.assert_allclose(v, rates, rtol=0, atol=1e-9)
    at_rest = VelocityEstimator(method=method, n=2, sample_time=ts, smoothing=0.9)
    assert np.all(np.asarray(scan_stage(at_rest, y).value[0, 2:]) == 0.0)


def test_central_difference_is_exact_one_period_late_on_a_parabola():
    ts = 1e-3
    t = np.arange(50) * ts
    y = jnp.stack([t**2, t, 0 * t, 0 * t], axis=1)
    v = np.asarray(scan_stage(VelocityEstimator(method="central", n=2, sample_time=ts), y).value)
    np.testing.assert_allclose(v[2:, 2], 2 * t[1:-1], rtol=1e-9, atol=1e-12)


def test_sensing_scenario_is_deterministic_per_seed_and_differs_across_seeds():
    scenario = load_named("planar2-sensing", ["duration=1.0", "metrics.final_window=0.5"])
    a, b, c = (next(iter(run_by_name(scenario, s).values())).trace() for s in (3, 3, 4))
    np.testing.assert_array_equal(a.measured, b.measured)
    np.testing.assert_array_equal(a.measurement_age, b.measurement_age)
    np.testing.assert_array_equal(a.state, b.state)
    assert not np.array_equal(a.noise, c.noise)
    assert not np.array_equal(a.measurement_age, c.measurement_age)


def test_trace_records_the_noise_that_travels_with_each_sample():
    """AR(1) noise then lag: measured[k] − noise[k] == output[k − age[k]] (to 1e-15), and the
    noise sequence in sample order is the AR(1) draw (lag-1 correlation 0.8 ± 0.05)."""
    trace = ctc_trace(
        [
            "sensor.noise={kind='ar1_noise', alpha=0.8, std=6e-4}",
            "sensor.lag={kind='lag', periods=[1,2,3], probabilities=[0.3,0.4,0.3]}",
        ],
        duration=5.0,
    )
    k = np.arange(len(trace.time))
    source = k - trace.measurement_age
    np.testing.assert_allclose(trace.measured - trace.noise, trace.output[source], atol=1e-15)
    assert np.all(trace.noise[:, 2:] == 0.0), "noise acts on the position channels only"
    w = np.full(len(k), np.nan)
    w[source] = trace.noise[:, 0]
    both = ~np.isnan(w[:-1]) & ~np.isnan(w[1:])
    assert both.sum() > 2000
    assert abs(np.corrcoef(w[:-1][both], w[1:][both])[0, 1] - 0.8) < 0.05


def test_built_scenario_chains_are_in_file_order():
    parts = build(load_named("planar2-sensing"))
    assert [type(s).__name__ for s in parts.sensor.stages] == [
        "AR1Noise",
        "Quantizer",
        "VelocityEstimator",
        "StochasticLag",
    ]
    assert [type(s).__name__ for s in parts.actuator.stages] == ["Saturation"]


def test_quantizer_rounds_exactly_and_passes_derivatives_straight_through():
    from trackctl.sensing.quantizer import round_straight_through

    x = jnp.linspace(-3.0, 3.0, 61)
    np.testing.assert_array_equal(round_straight_through(x), jnp.round(x))
    np.testing.assert_array_equal(jax.vmap(jax.grad(round_straight_through))(x), 1.0)
