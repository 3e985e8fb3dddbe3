"""L1 adaptive control (004 eqs. 6–15) and the parallel-machine scenarios (short runs)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from helpers import build_controller
from trackctl.controllers.l1 import L1Adaptive
from trackctl.core.types import Measurement, Reference
from trackctl.scenarios import load_named
from trackctl.scenarios.tables.controllers import L1Table

control = pytest.importorskip("control")


class Unit:
    n_tracked = 1
    n_input = 1


def test_frozen_adaptation_without_filter_reduces_to_the_reference_model():
    """With θ̂, σ̂ frozen at the true disturbance and C(s) = 1, a plant whose combined error
    obeys ṙ = τ − σ (unit gain) follows the reference model ṙ = A_m r: r(t) = r(0) e^(−6t)
    to 1e-4 relative over 0.5 s (forward Euler at 0.1 ms: error ~ (A_m T)²/2 per step)."""
    sigma = 2.5
    ctrl = build_controller(L1Table(adapt=False, filter_frequency=None, sigma0=sigma), Unit(), 1e-4)
    state = ctrl.init(jax.random.key(0))
    step = jax.jit(lambda c, s, o, r: c.step(s, o, r))
    lam, T = 650.0, 1e-4
    q, qd = jnp.array([1e-3]), jnp.array([0.0])  # q_d = 0: r = q̇ + Λ q
    r0 = float(qd[0] + lam * q[0])
    zero = jnp.zeros(1)
    for _ in range(5000):
        state, tau = step(
            ctrl, state, Measurement.exact(jnp.concatenate([q, qd])), Reference(zero, zero, zero)
        )
        # q̈ = τ − σ − Λ q̇ makes ṙ = q̈ + Λ q̇ = τ − σ
        qdd = tau - sigma - lam * qd
        q, qd = q + T * qd, qd + T * qdd
    r = float(qd[0] + lam * q[0])
    assert r == pytest.approx(r0 * (1 - 6 * T) ** 5000, rel=1e-4)
    assert r0 * np.exp(-6 * 0.5) == pytest.approx(r, rel=1e-3)


def test_projection_keeps_the_estimates_within_their_bounds_under_a_saturated_input():
    """A plant whose input saturates at 0.1 N·m cannot follow a 1 rad step: the prediction
    error grows and Γ = 1e6 drives θ̂ and σ̂ hard, yet |θ̂| ≤ θ_max and |σ̂| ≤ σ_max at every
    step (exact bounds), and both reach them."""
    ctrl = build_controller(L1Table(), Unit(), 1e-4)
    state = ctrl.init(jax.random.key(0))
    step = jax.jit(lambda c, s, o, r: c.step(s, o, r))
    q, qd = jnp.zeros(1), jnp.zeros(1)
    ref = Reference(jnp.ones(1), jnp.zeros(1), jnp.zeros(1))
    peak_theta = peak_sigma = 0.0
    for _ in range(3000):
        state, tau = step(ctrl, state, Measurement.exact(jnp.concatenate([q, qd])), ref)
        qdd = jnp.clip(tau, -0.1, 0.1) / 0.01
        q, qd = q + 1e-4 * qd, qd + 1e-4 * qdd
        peak_theta = max(peak_theta, float(jnp.abs(state.theta).max()))
        peak_sigma = max(peak_sigma, float(jnp.abs(state.sigma).max()))
        assert peak_theta <= 50.0 and peak_sigma <= 30.0
    assert peak_theta == pytest.approx(50.0) and peak_sigma == pytest.approx(30.0)


@pytest.mark.parametrize("gain", [1.0, 40.0])
def test_exact_predictor_is_python_controls_zero_order_hold(gain):
    """l1_exact's predictor step (discretisation = zoh_predictor) equals control.c2d (zoh) of
    eq. 12 as the system r̂̇ = (b A_m − K) r̂ + [K, b] [r, τ_ad − η̂] at T = 0.1 ms, to 1e-12;
    the Euler step is r̂ + T ṙ̂ exactly (1e-15)."""
    T, am, k = 1e-4, -6.0, 6000.0
    exact = L1Adaptive.design(jnp.array([650.0]), jnp.array([am]), jnp.array([k]), T,
                              discretisation="zoh_predictor", input_gain=gain)  # fmt: skip
    euler = L1Adaptive.design(jnp.array([650.0]), jnp.array([am]), jnp.array([k]), T,
                              input_gain=gain)  # fmt: skip
    sys = control.c2d(control.ss([[gain * am - k]], [[k, gain]], [[1.0]], [[0.0, 0.0]]), T, "zoh")
    rng = np.random.default_rng(5)
    for r_hat, r, drive in rng.normal(size=(5, 3)):
        want = sys.A[0, 0] * r_hat + sys.B[0] @ np.array([r, drive])
        got = exact.predict(jnp.array([r_hat]), jnp.array([r]), jnp.array([drive]))
        assert abs(float(got[0]) - want) <= 1e-12 * max(1.0, abs(want))
        slope = (gain * am - k) * r_hat + k * r + gain * drive
        got = euler.predict(jnp.array([r_hat]), jnp.array([r]), jnp.array([drive]))
        assert abs(float(got[0]) - (r_hat + T * slope)) <= 1e-15 * max(1.0, abs(r_hat + T * slope))


def test_unknown_discretisation_names_its_key():
    """A discretisation other than euler or zoh_predictor raises FieldError on that key."""
    from trackctl.errors import FieldError

    with pytest.raises(FieldError, match="discretisation"):
        L1Adaptive.design(jnp.array([650.0]), jnp.array([-6.0]), jnp.array([6000.0]), 1e-4,
                          discretisation="tustin")  # fmt: skip


@pytest.fixture(scope="module")
def veloce():
    """0.3 s of veloce-l1 (two moves): pd at seeds 0 and 7, and every controller at 004's
    frictionless joints and at the cited friction (plant.friction_scale = 1), one vmapped
    batch per controller."""
    from trackctl.core import batch
    from trackctl.scenarios.build import build

    sets = ["duration=0.3", "metrics.final_window=0.3"]
    scenario = load_named("veloce-l1", sets)
    p0 = build(scenario)
    p1 = build(load_named("veloce-l1", [*sets, "plant.friction_scale=1"]))
    runs = {
        "pd": batch.run([p0, p1, p0], "pd", [0, 0, 7]),
        "l1": batch.run([p0, p1], "l1", [0, 0]),
    }
    return scenario, p0, runs


def test_veloce_runs_differ_between_seeds(veloce):
    """The encoders' count phase is drawn per run (no noise stage): the plan is stochastic
    and seeds 0 and 7 give different PD metrics."""
    _, plan, runs = veloce
    assert plan.stochastic
    rms = runs["pd"].metrics["rms_joint_deg"]
    assert rms[0] != rms[2]


def test_veloce_runs_with_its_keys_and_pins_the_orderings(veloce):
    """pd, l1 and l1_exact are the scenario's controllers, the published numbers are for the
    judged ones only (l1_exact is an unjudged variant), PD and L1 run stable with the issue's
    keys, and the full runs' orderings hold at 0.3 s: on 004's frictionless joints L1 is
    below PD on the joint RMS by less than 20 % (the claim fails), at the cited friction by
    more than 20 % (it holds)."""
    scenario, plan, runs = veloce
    assert set(plan.controllers) == {"pd", "l1", "l1_exact"}
    assert plan.controllers["l1_exact"].exact and not plan.controllers["l1"].exact
    keys = {"rms_joint_deg", "rms_translation_mm", "rms_rotation_deg"}
    published = scenario.published.values
    assert set(published) == {"pd", "l1"} and all(keys <= set(v) for v in published.values())
    assert all(c.better != "l1_exact" for c in scenario.published.claims)
    for name, result in runs.items():
        assert np.all(np.isinf(result.diverged_at)), name
        assert keys <= set(result.metrics), name
    joint = {n: r.metrics["rms_joint_deg"] for n, r in runs.items()}
    gain = 1 - joint["l1"][:2] / joint["pd"][:2]
    assert 0 < gain[0] < 0.2 and gain[1] > 0.2
