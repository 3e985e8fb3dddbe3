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


def hovakimyan_cao_projection(theta, y, bound, eps):
    """Hovakimyan & Cao (L1 Adaptive Control Theory, SIAM 2010, Definition B.3) for a vector
    θ: f(θ) = ((ε + 1) θᵀθ − θ_max²) / (ε θ_max²), ∇f = 2 (ε + 1) θ / (ε θ_max²);
    Proj(θ, y) = y − ∇f ∇fᵀ y f(θ) / ‖∇f‖² where f > 0 and ∇fᵀ y > 0, else y."""
    theta, y = np.atleast_1d(theta).astype(float), np.atleast_1d(y).astype(float)
    f = ((eps + 1) * theta @ theta - bound**2) / (eps * bound**2)
    grad = 2 * (eps + 1) * theta / (eps * bound**2)
    if f > 0 and grad @ y > 0:
        return y - grad * (grad @ y) * f / (grad @ grad)
    return y


@pytest.mark.parametrize(
    ("theta", "y", "band"),
    [
        (10.0, 3.0, "inside"),  # f < 0: y unchanged
        (-40.0, -2.0, "inside"),
        (48.5, 3.0, "band"),  # θ_max/√(1+ε) = 47.67 < |θ| ≤ 50: 0 < f ≤ 1, y scaled down
        (-49.9, -2.0, "band"),
        (48.5, -3.0, "band"),  # pointing inwards: unchanged
        (52.0, 3.0, "outside"),  # f > 1: an outgoing y is reversed
        (-55.0, -1.5, "outside"),
        (55.0, -1.5, "outside"),  # inwards: unchanged
    ],
)
def test_project_is_hovakimyan_and_caos_operator(theta, y, band):
    """project() equals the book's Proj (one-dimensional, θ_max = 50, ε = 0.1) to 1e-12 in
    each region, and differs from y by more than 1 % wherever the book's does (so an
    identity projection fails)."""
    from trackctl.controllers.l1 import project

    want = hovakimyan_cao_projection(theta, y, 50.0, 0.1)[0]
    got = float(project(jnp.array([theta]), jnp.array([y]), jnp.array(50.0), 0.1)[0])
    assert abs(got - want) <= 1e-12 * max(1.0, abs(want))
    f = (1.1 * theta**2 - 2500.0) / (0.1 * 2500.0)
    assert (f < 0) == (band == "inside") and (f > 1) == (band == "outside")
    if f > 0 and theta * y > 0:
        assert abs(want - y) > 0.01 * abs(y)
        assert (want * y < 0) == (band == "outside")


def test_project_is_hovakimyan_and_caos_operator_on_a_vector_in_one_dimension_each():
    """Applied elementwise to four joints at once, project() is the book's operator on each
    joint's scalar estimate (004 bounds each joint's θ̂_i and σ̂_i separately), 1e-12."""
    from trackctl.controllers.l1 import project

    theta = np.array([10.0, 48.5, 52.0, -49.0])
    y = np.array([1.0, 2.0, 3.0, 4.0])
    got = np.asarray(project(jnp.asarray(theta), jnp.asarray(y), jnp.array(50.0), 0.1))
    want = [hovakimyan_cao_projection(t, v, 50.0, 0.1)[0] for t, v in zip(theta, y, strict=True)]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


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


SEED_SPREAD = 5e-4


def test_veloce_runs_differ_between_seeds(veloce):
    """The encoders' count phase is drawn per run (no noise stage): the plan is stochastic
    and seeds 0 and 7 give PD joint RMS that differ by more than SEED_SPREAD (relative; the
    0.3 s runs measured 1.3e-3: 0.022681 against 0.022651°), not merely in the last bits."""
    _, plan, runs = veloce
    assert plan.stochastic
    rms = runs["pd"].metrics["rms_joint_deg"]
    assert abs(rms[0] / rms[2] - 1) > SEED_SPREAD


def test_veloce_runs_with_its_keys_and_pins_the_orderings(veloce):
    """pd, l1, l1_exact and l1_nominal_gain are the scenario's controllers, the published
    numbers and claims are for the judged ones only (the two variants are unjudged), PD and
    L1 run stable with the scenario's keys, and the full runs' orderings hold at 0.3 s: on
    004's frictionless joints L1 is below PD on the joint RMS by less than 20 % (0.3 s: 11 %;
    full runs 15 %, the 24 % claim fails), at the cited friction by more than 20 % (0.3 s:
    23 %; full runs 26 %)."""
    scenario, plan, runs = veloce
    assert set(plan.controllers) == {"pd", "l1", "l1_exact", "l1_nominal_gain"}
    assert plan.controllers["l1_exact"].exact and not plan.controllers["l1"].exact
    # b = 1/M̂_ii of the nominal model at home (M̂_ii ≈ 0.025 kg·m²); the judged l1 keeps 1
    gain = np.asarray(plan.controllers["l1_nominal_gain"].input_gain)
    assert np.all((gain > 30) & (gain < 50)) and float(plan.controllers["l1"].input_gain) == 1
    keys = {"rms_joint_deg", "rms_translation_mm", "rms_rotation_deg"}
    published = scenario.published.values
    assert set(published) == {"pd", "l1"} and all(keys <= set(v) for v in published.values())
    assert all(c.better in {"l1", "pd"} for c in scenario.published.claims)
    for name, result in runs.items():
        assert np.all(np.isinf(result.diverged_at)), name
        assert keys <= set(result.metrics), name
    joint = {n: r.metrics["rms_joint_deg"] for n, r in runs.items()}
    gain = 1 - joint["l1"][:2] / joint["pd"][:2]
    assert 0 < gain[0] < 0.2 < gain[1]


def test_plate_mass_sweep_changes_the_plant_and_not_the_nominal_model():
    """plant.plate_mass replaces M_tp in the plant only: the nominal model states Table I's
    0.257 kg, so l1_nominal_gain's b = 1/M̂_ii does not see the payload."""
    scenario = load_named("veloce-l1", ['plant.plate_mass="1.0 kg"'])
    assert scenario.plant.plate_mass == pytest.approx(1.0)
    assert scenario.nominal.plate_mass == pytest.approx(0.257)
