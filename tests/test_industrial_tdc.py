"""001's robust and adaptive time-delay control, its offline gain identification, and the
four industrial-arm scenarios (short runs; the full runs are the report's)."""

import dataclasses
import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.controllers.adaptive_tdc import AdaptiveTDC
from trackctl.controllers.robust_tdc import RobustTDC
from trackctl.core.types import Measurement, Reference
from trackctl.identification import tdc_gain
from trackctl.scenarios import load_named, run, to_json


def linear_samples(seed=0, n=2, k=1500):
    """A task whose torques are exactly eq. 16 with known M̄, C, G, X (rad, N·m)."""
    rng = np.random.default_rng(seed)
    t = np.arange(k) * 0.002
    q = 0.5 * np.sin(np.outer(t, [1.3, 0.7][:n])) + 0.2 * np.sin(np.outer(t, [3.1, 2.3][:n]))
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    m = np.diag(rng.uniform(1.0, 2.0, n))
    c, g, x = (
        np.diag(rng.uniform(0.1, 0.5, n)),
        np.diag(rng.uniform(1, 3, n)),
        rng.uniform(-1, 1, n),
    )
    torque = qdd @ m.T + qd @ c.T + q @ g.T + x
    inertia = np.broadcast_to(m, (k, n, n)) * 1.5  # eq. 14's bound 2ρ = 3 m sits above m
    return tdc_gain.TaskSamples(q, qd, qdd, torque, inertia), m


def test_single_joint_pso_recovers_an_exact_linear_model():
    """On torques that are exactly eq. 16, PSO (001's settings) finds M̄ to 2 % and a mean
    absolute residual below 1 % of the torque scale; least squares agrees to 1e-6."""
    samples, m = linear_samples()
    fit = tdc_gain.identify_single(samples)
    np.testing.assert_allclose(np.diagonal(fit.gain), np.diagonal(m), rtol=0.02)
    assert fit.fitness < 0.01 * np.abs(samples.torque).max()
    np.testing.assert_allclose(tdc_gain.least_squares(samples).gain, m, rtol=1e-6, atol=1e-6)
    assert len(fit.history) == 2 and all(np.all(np.diff(h) <= 0) for h in fit.history)


def test_eq_14_caps_the_single_joint_gain():
    """With ρ below the true inertia, M̄_i stays at or under eq. 14's (2 − δ)ρ."""
    samples, m = linear_samples(seed=1)
    capped = tdc_gain.TaskSamples(*(samples.q, samples.qd, samples.qdd, samples.torque),
                                  np.broadcast_to(0.3 * m, samples.inertia.shape))  # fmt: skip
    fit = tdc_gain.identify_single(capped)
    cap = tdc_gain.gain_bound(capped)
    np.testing.assert_allclose(cap, (2 - tdc_gain.EQ14_MARGIN) * 0.3 * np.diagonal(m).min())
    assert np.all(np.diagonal(fit.gain) <= cap + 1e-12)


def test_multi_joint_pso_fits_at_least_as_well_as_the_single_joint_scheme_on_coupled_torques():
    """A coupled M̄ (off-diagonal 0.4): the full (Case 2) fit's eq. 17 objective is below the
    single-joint sum of eq. 15, which cannot represent the coupling. (The off-diagonal
    entries themselves are not identifiable on sinusoids: q̈_d is nearly collinear with q_d.)"""
    samples, m = linear_samples(seed=2)
    coupled = m + np.array([[0.0, 0.4], [0.4, 0.0]])
    torque = samples.torque + samples.qdd @ (coupled - m).T
    task = tdc_gain.TaskSamples(samples.q, samples.qd, samples.qdd, torque, samples.inertia + 0.4)
    single = tdc_gain.identify_single(task)
    multi = tdc_gain.identify_multi(task)
    assert multi.fitness < single.fitness


def reference_model_run(controller, steps, plant_acc):
    """Run a controller on a double integrator per joint, q̈ = plant_acc(τ), exact sensing."""
    state = controller.init(jax.random.key(0))
    step = eqx.filter_jit(controller.step)  # one compiled step, not op-by-op dispatch
    q, qd = jnp.zeros(2), jnp.zeros(2)
    T = float(controller.sample_time)
    errors = []
    for k in range(steps):
        t = k * T
        ref = Reference(
            pos=0.1 * jnp.sin(jnp.array([2.0, 3.0]) * t),
            vel=0.1 * jnp.array([2.0, 3.0]) * jnp.cos(jnp.array([2.0, 3.0]) * t),
            acc=-0.1 * jnp.array([4.0, 9.0]) * jnp.sin(jnp.array([2.0, 3.0]) * t),
        )
        state, tau = step(state, Measurement.exact(jnp.concatenate([q, qd])), ref)
        a = plant_acc(tau)
        q, qd = q + T * qd + 0.5 * T**2 * a, qd + T * a
        errors.append(np.asarray(ref.pos - q))
    return state, np.array(errors)


def test_robust_tdc_tracks_an_unknown_inertia_and_bias():
    """True plant q̈ = (τ − b) / m with m = 1.3 M̄ and a constant bias b unknown to the
    controller: after 1 s robust TDC tracks to 1e-3 rad, and its filtered velocity follows."""
    gain = jnp.diag(jnp.array([1.0, 2.0]))
    ctrl = RobustTDC(
        gain=gain, kp=jnp.array([400.0, 400.0]), kv=jnp.array([40.0, 40.0]),
        f1=jnp.array([-60.0, -60.0]), f2=jnp.array([400.0 + 60 * 40 - 2500.0] * 2),
        alpha=jnp.array([0.8, 0.8]), noise_std=jnp.array([1e-5, 1e-5]),
        white_std=jnp.array([1e-5, 1e-5]), process_std=jnp.array([1e-6, 1e-1]),
        sample_time=0.002,
    )  # fmt: skip
    m = 1.3 * jnp.array([1.0, 2.0])
    _, errors = reference_model_run(ctrl, 1000, lambda tau: (tau - jnp.array([3.0, -2.0])) / m)
    assert np.abs(errors[500:]).max() < 1e-3


def test_robust_tdc_filtered_velocity_beats_the_backward_difference_under_noise():
    """Eqs. 24-27 under the noise they model (AR(1) α = 0.8, σ_η = 1e-5 rad, white 1e-5 rad)
    on the reference model of the test above: with the filter's process noise on z₂ at
    1e-2 rad/s per period, its velocity z₂ is nearer the true velocity than the backward
    difference of the measured positions (RMS over 1-3 s; measured 0.0069 / 0.0074 against
    0.0083 / 0.0087 rad/s, so at least 8 % lower on each joint), while tracking holds to
    1e-3 rad. At 0.1, near the tuned 001 scenarios' 0.13, the two are within 1 %."""
    ctrl = RobustTDC(
        gain=jnp.diag(jnp.array([1.0, 2.0])), kp=jnp.array([400.0, 400.0]),
        kv=jnp.array([40.0, 40.0]), f1=jnp.array([-60.0, -60.0]),
        f2=jnp.array([400.0 + 60 * 40 - 2500.0] * 2), alpha=jnp.array([0.8, 0.8]),
        noise_std=jnp.array([1e-5, 1e-5]), white_std=jnp.array([1e-5, 1e-5]),
        process_std=jnp.array([1e-6, 1e-2]), sample_time=0.002,
    )  # fmt: skip
    rng = np.random.default_rng(0)
    state, step = ctrl.init(jax.random.key(0)), eqx.filter_jit(ctrl.step)
    q, qd, w, previous, T = np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2), 0.002
    filtered, differenced, errors = [], [], []
    for k in range(1500):
        s = np.array([2.0, 3.0]) * k * T
        ref = Reference(
            pos=jnp.asarray(0.1 * np.sin(s)),
            vel=jnp.asarray(0.1 * np.array([2.0, 3.0]) * np.cos(s)),
            acc=jnp.asarray(-0.1 * np.array([4.0, 9.0]) * np.sin(s)),
        )
        w = 0.8 * w + 1e-5 * rng.standard_normal(2)
        measured = q + w + 1e-5 * rng.standard_normal(2)
        state, tau = step(state, Measurement.exact(jnp.asarray(np.r_[measured, qd])), ref)
        if k > 500:
            filtered.append(np.asarray(state.z2_prev) - qd)
            differenced.append((measured - previous) / T - qd)
            errors.append(np.asarray(ref.pos) - q)
        previous = measured
        a = (np.asarray(tau) - np.array([3.0, -2.0])) / (1.3 * np.array([1.0, 2.0]))
        q, qd = q + T * qd + 0.5 * T**2 * a, qd + T * a
    filtered_rms = np.sqrt(np.mean(np.square(filtered), 0))
    differenced_rms = np.sqrt(np.mean(np.square(differenced), 0))
    assert np.all(filtered_rms < 0.92 * differenced_rms)
    assert np.abs(errors).max() < 1e-3


def test_adaptive_tdc_keeps_its_gain_within_the_projection_bounds():
    """A huge adaptation rate drives M̄ to its bounds, never past them (exact bounds)."""
    ctrl = AdaptiveTDC(
        coupling=jnp.zeros((2, 2)), initial_gain=jnp.array([1.0, 2.0]),
        low=jnp.array([0.5, 1.0]), high=jnp.array([1.5, 3.0]), rate=jnp.array([1e6, 1e6]),
        scale=1.0, kp=jnp.array([400.0, 400.0]), kv=jnp.array([40.0, 40.0]), sample_time=0.002,
    )  # fmt: skip
    m = jnp.array([1.2, 2.4])
    state, _ = reference_model_run(ctrl, 300, lambda tau: tau / m)
    gain = np.asarray(state.gain)
    assert np.all(gain >= np.array([0.5, 1.0])) and np.all(gain <= np.array([1.5, 3.0]))


def test_adaptive_update_carries_the_noise_of_shared_samples():
    """AdaptiveTDC.step itself, on white position noise σ and no motion (reference 0,
    K_p = K_v = 0, so u = 0 and the miss is ξ = −q̈(t − L), the regressor φ = −q̈(t − 2L)):
    the first update (the fourth period) moves M̄ by γ T ξ φ / (φ₀² + φ²). Both central
    differences use q(t − L) and q(t − 2L), so E[ξ φ] = −4σ²/L⁴ whatever M̄ is; with φ₀ =
    1e4 rad/s² (φ² / φ₀² < 1e-5) the mean update over 100 000 noise draws, divided by
    γ T / φ₀², is −4σ²/L⁴ to 3 % (Monte Carlo: the estimate's relative standard error is
    about 1.2 %): the update is biased downwards by noise alone."""
    sigma, period, gamma, phi0 = 1e-5, 0.002, 1e6, 1e4
    ctrl = AdaptiveTDC(
        coupling=jnp.zeros((1, 1)), initial_gain=jnp.array([1.0]), low=jnp.array([0.0]),
        high=jnp.array([2.0]), rate=jnp.array([gamma]), scale=phi0, kp=jnp.zeros(1),
        kv=jnp.zeros(1), sample_time=period,
    )  # fmt: skip
    ref = Reference(pos=jnp.zeros(1), vel=jnp.zeros(1), acc=jnp.zeros(1))

    def first_update(noise):
        state = ctrl.init(jax.random.key(0))
        for k in range(4):
            obs = Measurement.exact(jnp.array([noise[k], 0.0]))
            state, _ = ctrl.step(state, obs, ref)
        return state.gain[0] - 1.0

    noise = sigma * np.random.default_rng(0).normal(size=(100_000, 4))
    updates = np.asarray(jax.jit(jax.vmap(first_update))(jnp.asarray(noise)))
    mean_product = updates.mean() / (gamma * period / phi0**2)
    assert mean_product == pytest.approx(-4 * sigma**2 / period**4, rel=0.03)


TDC_KINDS = {"tdc", "robust_tdc", "adaptive_tdc"}


def short_run(name, keep, *overrides):
    """A 0.2 s run of a bundled scenario's controllers ``keep`` (all where None) as
    ``trackctl run --json`` prints it, and its plan. (Each UR5 controller compiles its own
    loop, so the path scenarios run only two; the full runs are the report's.)"""
    scenario = load_named(name, ["duration=0.2", "metrics.final_window=0.1", *overrides])
    kept = {k: v for k, v in scenario.controllers.items() if keep is None or k in keep}
    scenario = scenario.model_copy(update={"controllers": kept})
    plan, results = run(scenario)
    return plan, json.loads(json.dumps(to_json(scenario, scenario.seed, results, plan)))


GAIN_KEYS = ("gain_0.8", "gain_1.2", "gain_identified", "gain_identified_ls")


def test_gain_scenario_runs_both_readings_inside_eq_14s_eigenvalue_bound():
    """industrial-tdc-gain (0.2 s, noisy sensing): gain_0.8, gain_1.2, gain_identified and
    gain_identified_ls stable with their keys and a finite spectral_radius_max. Both
    identified gains (fitted on the whole 24 s task) lie in eq. 14's box, 0 < M̄_i ≤ (2 − δ)
    min_s λ_min(M(q_d(s))) with λ_min by numpy.linalg.eigvalsh over the task (1e-9), and so
    meet eq. 8 there: ρ(I − M⁻¹M̄) ≤ 1 − δ by numpy.linalg.eigvals (1e-9)."""
    from trackctl.identification import tdc_stability

    plan, out = short_run("industrial-tdc-gain", GAIN_KEYS)
    assert plan.stochastic
    entries = {c["name"]: c for c in out["controllers"]}
    assert set(GAIN_KEYS) == set(entries)
    for c in out["controllers"]:
        assert c["status"] == "ok", c["name"]
        assert {"mean_abs_rad", "rms_rad"} <= set(c["metrics"]), c["name"]
        assert np.isfinite(c["artifacts"]["spectral_radius_max"]), c["name"]
        assert c["spectral_radius_max"] == c["artifacts"]["spectral_radius_max"], c["name"]
    _, inertia = tdc_stability.task_inertia(plan.nominal, plan.trajectory, 0.002, 24.0)
    lam_min = np.linalg.eigvalsh(inertia)[:, 0].min()
    delta = tdc_gain.EQ14_MARGIN
    for name in ("gain_identified", "gain_identified_ls"):
        gain = np.asarray(plan.controllers[name].gain)
        assert np.all(np.diagonal(gain) > 0), name
        assert np.all(np.diagonal(gain) <= (2 - delta) * lam_min * (1 + 1e-9)), name
        step = np.eye(2) - np.linalg.solve(inertia, np.broadcast_to(gain, inertia.shape))
        assert np.abs(np.linalg.eigvals(step)).max() <= 1 - delta + 1e-9, name


@pytest.fixture(scope="module")
def circle_run():
    """One 0.2 s run of robust TDC on the circle, shared by the tests that read it."""
    return short_run("industrial-tdc-circle", ("robust_tdc",))


def test_circle_runs_robust_tdc_with_its_published_keys_and_eq_8_figure(circle_run):
    """A 0.2 s run of robust TDC on the circle: stable, the Cartesian and joint keys, five
    joints, published numbers carried, ρ below 1. (Plain TDC, the ablation, is built and
    checked on the load task below; one UR5 loop compiles here.)"""
    keys = {"rms_x_mm", "rms_y_mm", "rms_z_mm", "rms_cartesian_mm", "rms_joint_rad"}
    _, out = circle_run
    (c,) = out["controllers"]
    assert c["name"] == "robust_tdc" and c["status"] == "ok"
    assert keys <= set(c["metrics"]) and len(c["metrics"]["rms_joint_rad"]) == 5
    assert keys <= set(c["published"])
    assert c["artifacts"]["spectral_radius_max"] < 1.0


@pytest.mark.parametrize("name", ["industrial-tdc-load"])
def test_every_tdc_of_the_arm_scenarios_has_its_eq_8_figure(name):
    """Built (not run): plain TDC (the ablation), robust TDC and tdc_diagonal carry
    spectral_radius_max below 1, and tdc_diagonal its stable limit of c, which its c lies
    under (adaptive TDC's figure comes from the same TDCGains.artifacts)."""
    from trackctl.scenarios.build import build

    scenario = load_named(name)
    kept = {k: scenario.controllers[k] for k in ("tdc", "robust_tdc", "tdc_diagonal")}
    plan = build(scenario.model_copy(update={"controllers": kept}))
    for c, table in kept.items():
        if table.kind in TDC_KINDS:
            assert np.isfinite(plan.artifacts[c]["spectral_radius_max"]), c
    for c in ("tdc", "robust_tdc", "tdc_diagonal"):
        assert plan.artifacts[c]["spectral_radius_max"] < 1.0, c
    limit = plan.artifacts["tdc_diagonal"]["diagonal_scale_limit"]
    assert kept["tdc_diagonal"].gain.diagonal_scale < limit < 1.0


def test_diagonal_scale_gain_and_quoted_controller_names_in_set():
    """``gain = {diagonal_scale = c}`` is c · diag M(q_d(0)) of the nominal model (1e-12);
    ``--set controllers."gain_ls_0.8".scale=0.7`` reaches the controller whose name holds a
    dot; a non-positive c is one error naming the key."""
    from trackctl.errors import ScenarioError
    from trackctl.identification import tdc_stability
    from trackctl.scenarios.build import build

    over = 'controllers.diag={kind="tdc", gain={diagonal_scale=0.3}, kp=400.0, kv=40.0}'
    short = ["duration=2", 'controllers."gain_ls_0.8".identification.duration="2 s"']
    scenario = load_named(
        "industrial-tdc-gain", [*short, over, 'controllers."gain_ls_0.8".scale=0.7']
    )
    assert scenario.controllers["gain_ls_0.8"].scale == 0.7
    kept = {k: v for k, v in scenario.controllers.items() if k in ("diag", "gain_ls_0.8")}
    plan = build(scenario.model_copy(update={"controllers": kept}))
    start = tdc_stability.diagonal_start(plan.nominal, plan.trajectory)
    np.testing.assert_allclose(np.asarray(plan.controllers["diag"].gain), 0.3 * start, rtol=1e-12)
    identified = plan.artifacts["gain_ls_0.8"]["gain"]  # rounded to 6 decimals
    np.testing.assert_allclose(
        np.asarray(plan.controllers["gain_ls_0.8"].gain), identified, atol=1e-6
    )
    with pytest.raises(ScenarioError, match="diagonal_scale"):
        load_named("industrial-tdc-gain", [over.replace("0.3", "-0.3")])


def test_cartesian_error_of_a_joint_error_is_the_jacobian_times_it(circle_run):
    """On the circle, the flange error of a small joint offset δq equals J δq to 1e-6
    relative (first order): the metric maps joint errors through the kinematics."""
    from trackctl.metrics import cartesian_indices

    parts, _ = circle_run
    fk = lambda qs: np.asarray(jax.vmap(parts.plant.forward_kinematics)(jnp.asarray(qs))[1])  # noqa: E731
    q = np.asarray(parts.trajectory.reference(1.0).pos)[None]
    dq = 1e-7 * np.array([[1.0, -2.0, 0.5, 1.0, 3.0]])
    jac = np.asarray(parts.plant.jacobian(jnp.asarray(q[0])))[:3]
    err = fk(q) - fk(q + dq)
    np.testing.assert_allclose(err[0], -(jac @ dq[0]), rtol=1e-6)
    out = cartesian_indices(np.repeat(err, 4, 0), "mm")
    np.testing.assert_allclose(out["rms_cartesian_mm"], 1000 * np.linalg.norm(err[0]), rtol=1e-12)


def test_robust_tdc_design_places_the_observer_error_poles_at_a_double_minus_omega():
    """Eq. 23's observer error ẽ = (z₁ − q, z₂ − q̇) on the reference model has the matrix
    [[F₁, 1], [F₂ − K_p, −K_v]] per joint; design's F₁, F₂ give it the characteristic
    polynomial (λ + ω_o)²: trace −2ω_o and determinant ω_o² (numpy, 1e-12 relative)."""
    kp, kv = np.array([400.0, 600.0, 900.0]), np.array([38.0, 45.0, 60.0])
    for omega in (5.0, 50.0, 188.0):
        c = RobustTDC.design(np.eye(3), kp, kv, 0.002, observer_bandwidth=omega)
        for i in range(3):
            a = np.array([[float(c.f1[i]), 1.0], [float(c.f2[i]) - kp[i], -kv[i]]])
            assert np.trace(a) == pytest.approx(-2 * omega, rel=1e-12)
            assert np.linalg.det(a) == pytest.approx(omega**2, rel=1e-12)
            assert np.allclose(np.linalg.eigvals(a).real, -omega, rtol=1e-6)


def test_shared_identification_table_moves_every_gain_controller_together():
    """A top-level [identification] sits under each time-delay controller's own table:
    ``--set identification.margin=0.2`` reaches every identified gain of
    industrial-tdc-gain (their own keys, as reading, still apply); an unknown key or a bad
    value of the shared table is one ScenarioError naming ``identification.<key>``."""
    from trackctl.errors import ScenarioError

    scenario = load_named("industrial-tdc-gain", ["identification.margin=0.2"])
    tdcs = {k: v for k, v in scenario.controllers.items() if v.kind in TDC_KINDS}
    assert tdcs and all(v.identification.margin == 0.2 for v in tdcs.values())
    assert scenario.controllers["gain_identified_ls"].identification.reading == "square"
    assert scenario.controllers["gain_identified"].identification.reading == "abs"
    for bad, key in (("identification.margn=0.2", "margn"), ("identification.margin=3", "margin")):
        with pytest.raises(ScenarioError, match=f"identification.{key}") as err:
            load_named("industrial-tdc-gain", [bad])
        assert "\n" not in str(err.value)


def test_tuning_with_an_effort_limit_rejects_gains_above_it():
    """``effort_limit``: a candidate whose peak |command| on any joint exceeds the scenario's
    ``[published.effort] limit`` scores +inf. Plain TDC on planar2-ctc (0.2 s): kp_scale = 1
    scores finite with no limit and +inf, through the compiled swarm path, with a limit of
    1e-9 N·m on joint 2 alone (1e9 on joint 1) read from ``[published.effort]``; the rule
    keeps a peak equal to its limit and rejects one above it on one channel, or a diverged
    run; ``effort_limit=True`` is refused, naming the table, where a scenario has none."""
    from trackctl.campaign import tune

    law = 'controllers.tdc={kind="tdc", gain=[[9.42, 4.01], [4.01, 1.97]], kp=400.0, kv=40.0}'
    over = ["duration=0.2", "metrics.final_window=0.1", law]
    params = [tune.Param("kp_scale", 0.5, 2.0, log=True)]

    def problem(*extra, limit=False):
        return tune.problem_for(
            "planar2-ctc", "tdc", params, tune.Objective("rms"), None, [*over, *extra],
            effort_limit=limit,
        )  # fmt: skip

    free = problem()
    assert free.effort_limit is None
    assert np.isfinite(free.evaluate(np.array([[1.0]]))[0])
    limited = problem("published.effort={limit=[1e9, 1e-9]}", limit=True)
    np.testing.assert_array_equal(limited.effort_limit, [1e9, 1e-9])
    assert np.isinf(limited.evaluate(np.array([[1.0]]))[0])
    rule = dataclasses.replace(free, effort_limit=np.array([150.0, 28.0]))
    peaks = np.array([[150.0, 28.0], [150.0, 28.0 + 1e-9], [151.0, 1.0], [1.0, 1.0]])
    diverged = np.array([np.inf, np.inf, np.inf, 0.1])
    assert rule._admissible(diverged, peaks).tolist() == [True, False, False, False]
    with pytest.raises(tune.TuneError, match="published.effort"):
        problem(limit=True)


@pytest.mark.parametrize(
    "name", ["industrial-tdc-circle", "industrial-tdc-line", "industrial-tdc-load"]
)
def test_every_claim_threshold_is_the_judged_statistic_on_001s_tables(name):
    """Each ``by_at_least`` is ``1 − better/worse`` (as ``verdicts`` judges it) on 001's own
    entries, rounded down to 2 digits: for ``rms_cartesian_mm`` the root-sum-square of the
    table's x, y, z (mm), for ``mean_rms_joint_rad`` the mean of its joint RMS (rad); the
    TOML's value must equal it to 1e-12 and its text must print the percentage."""
    scenario = load_named(name)
    values = scenario.published.values
    judged = 0
    for claim in scenario.published.claims:
        if getattr(claim, "by_at_least", None) is None:
            continue
        b, w = values[claim.better], values[claim.worse]
        if claim.metric == "rms_cartesian_mm":
            bb, ww = (np.sqrt(sum(v[f"rms_{a}_mm"] ** 2 for a in "xyz")) for v in (b, w))
        else:
            assert claim.metric == "mean_rms_joint_rad"
            bb, ww = (float(np.mean(v["rms_joint_rad"])) for v in (b, w))
        reduction = 1.0 - bb / ww
        assert claim.by_at_least == pytest.approx(np.floor(100 * reduction) / 100, abs=1e-12)
        assert f"= {100 * reduction:.1f} %, rounded down to {100 * claim.by_at_least:.0f} %" in (
            claim.text
        )
        judged += 1
    assert judged == (0 if name == "industrial-tdc-load" else 4)


def test_feedforward_wrist_factors_scale_only_the_named_joints():
    """``wrist_kp_scale`` / ``wrist_kv_scale`` multiply only the listed joints' gains on top of
    ``kp_scale`` / ``kv_scale`` (1e-12); a bad or repeated index is one error naming ``wrist``."""
    from trackctl.controllers.feedforward import DynamicFeedforward
    from trackctl.errors import FieldError, ScenarioError

    kp, kv = np.array([400.0, 600.0, 300.0, 2.0, 0.5]), np.array([38.0, 45.0, 30.0, 0.2, 0.05])
    ff = DynamicFeedforward.design(
        None, kp, kv, kp_scale=2.0, kv_scale=3.0, wrist=(3, 4), wrist_kp_scale=10.0,
        wrist_kv_scale=5.0,
    )  # fmt: skip
    np.testing.assert_allclose(np.asarray(ff.kp), 2.0 * kp * [1, 1, 1, 10, 10], rtol=1e-12)
    np.testing.assert_allclose(np.asarray(ff.kv), 3.0 * kv * [1, 1, 1, 5, 5], rtol=1e-12)
    plain = DynamicFeedforward.design(None, kp, kv, wrist_kp_scale=10.0)
    np.testing.assert_allclose(np.asarray(plain.kp), kp, rtol=1e-12)
    with pytest.raises(FieldError, match="wrist"):
        DynamicFeedforward.design(None, kp, kv, wrist=(5,))
    with pytest.raises(FieldError, match="wrist"):
        DynamicFeedforward.design(None, kp, kv, wrist=(3, 3))
    with pytest.raises(FieldError, match="wrist_kp_scale"):
        DynamicFeedforward.design(None, kp, kv, wrist=(3,), wrist_kp_scale=-1.0)
    scenario = load_named("industrial-tdc-load", ["controllers.feedforward.wrist=[3, 7]"])
    from trackctl.scenarios.build import build

    with pytest.raises((FieldError, ScenarioError), match=r"wrist.*0\.\.4.*\[7\]"):
        build(scenario)


def test_a_preloaded_tdc_starts_at_the_torque_it_was_given():
    """Measured exactly on the reference's start, each preloaded TDC's first command is the
    preload torque (1e-9 N·m): its extrapolated history makes the delayed acceleration
    q̈_d(0) exactly (the Taylor history is quadratic), which cancels the injection's q̈_d, and
    robust TDC's observer and filter start on the reference with no innovation."""
    from trackctl.controllers.tdc import TDCPreload, TimeDelayControl

    ts = 0.002
    gain = jnp.array([[1.5, 0.2], [0.2, 0.4]])
    kp, kv = jnp.array([400.0, 300.0]), jnp.array([40.0, 35.0])
    start = TDCPreload.hold(
        torque=jnp.array([12.0, -3.5]),
        pos=jnp.array([0.3, -0.2]),
        vel=jnp.array([0.5, 0.1]),
        acc=jnp.array([-2.0, 4.0]),
    )
    obs = Measurement.exact(jnp.concatenate([start.pos, start.vel]))
    ref = Reference(pos=start.pos, vel=start.vel, acc=start.acc)
    controllers = [
        TimeDelayControl.design(gain, kp, kv, ts, preload=start),
        AdaptiveTDC.design(gain, kp, kv, ts, preload=start),
        RobustTDC.design(gain, kp, kv, ts, noise_std=1e-5, preload=start),
    ]
    for controller in controllers:
        _, tau = controller.step(controller.init(jax.random.key(0)), obs, ref)
        np.testing.assert_allclose(tau, start.torque, rtol=0, atol=1e-9)
    cold = TimeDelayControl.design(gain, kp, kv, ts)
    _, tau = cold.step(cold.init(jax.random.key(0)), obs, ref)
    np.testing.assert_allclose(tau, gain @ start.acc, rtol=0, atol=1e-12)


def test_a_tdc_with_a_torque_limit_holds_the_torque_the_drive_applied():
    """Each TDC given the drive's limit commands what its unlimited twin commands (exact: the
    command goes out unclipped, the drive clips it) but holds that command clipped to the
    limit as τ(t − L): its second command is the twin's second command from the same state
    with τ(t − L) replaced by the clipped first command."""
    from trackctl.controllers.tdc import TDCPreload, TimeDelayControl

    ts, limit = 0.002, jnp.array([5.0, 2.0])
    gain = jnp.array([[1.5, 0.2], [0.2, 0.4]])
    kp, kv = jnp.array([400.0, 300.0]), jnp.array([40.0, 35.0])
    start = TDCPreload.hold(
        torque=jnp.array([4.0, -1.0]), pos=jnp.zeros(2), vel=jnp.zeros(2), acc=jnp.zeros(2)
    )
    ref = Reference(pos=jnp.array([0.1, -0.05]), vel=jnp.zeros(2), acc=jnp.zeros(2))
    obs = Measurement.exact(jnp.zeros(4))
    designs = [
        lambda **kw: TimeDelayControl.design(gain, kp, kv, ts, preload=start, **kw),
        lambda **kw: AdaptiveTDC.design(gain, kp, kv, ts, preload=start, **kw),
        lambda **kw: RobustTDC.design(gain, kp, kv, ts, noise_std=1e-5, preload=start, **kw),
    ]
    for design in designs:
        free, limited = design(), design(torque_limit=limit)
        s_free, u_free = free.step(free.init(jax.random.key(0)), obs, ref)
        s_lim, u_lim = limited.step(limited.init(jax.random.key(0)), obs, ref)
        assert np.any(np.abs(u_free) > limit), "the test must saturate"
        np.testing.assert_array_equal(u_lim, u_free)
        applied = jnp.clip(u_free, -limit, limit)
        held = (
            (applied, *s_free[1:])
            if type(s_free) is tuple
            else eqx.tree_at(lambda state: state.tau, s_free, applied)
        )
        _, u2_free = free.step(held, obs, ref)
        _, u2_lim = limited.step(s_lim, obs, ref)
        np.testing.assert_array_equal(u2_lim, u2_free)
        _, u2_wound = free.step(s_free, obs, ref)
        assert not np.allclose(u2_wound, u2_lim), "holding the unclipped command must differ"


def test_preload_hold_removes_the_start_transient_on_the_load_task():
    """industrial-tdc-load, 0.2 s, noise-free encoder, the scenario's tuned gains: with
    preload = hold and the velocity estimate's moving start, every TDC's command stays within
    10 % of the true plant's peak inverse-dynamics torque on the reference (66 N·m) of that
    torque over the first 0.2 s (measured 3.2-4.2 N·m, the encoder's counts through the
    delayed acceleration); cold it departs by more than that peak (measured 174-564 N·m, the
    arm falling for two periods and the velocity estimate starting at 0 on a moving arm)."""

    def departures(*overrides):
        scenario = load_named(
            "industrial-tdc-load",
            [
                "duration=0.2",
                "metrics.final_window=0.1",
                'sensor={encoder = {kind = "quantizer", counts_per_revolution = 1048576}, '
                'velocity = {kind = "velocity", method = "backward"}}',
                *overrides,
            ],
        )
        kept = {k: v for k, v in scenario.controllers.items() if k in TDC_KINDS}
        plan, results = run(scenario.model_copy(update={"controllers": kept}))
        refs = [plan.trajectory.reference(k * 0.002) for k in range(100)]
        ideal = np.array([plan.plant.inverse_dynamics(r.pos, r.vel, r.acc) for r in refs])
        peak = np.abs(ideal).max()
        return {
            r.controller: np.abs(np.asarray(r.trace().command)[:100] - ideal).max() / peak
            for r in results
        }

    hold = departures(
        *(f'controllers.{name}.preload="hold"' for name in TDC_KINDS),
        'sensor.velocity.start="moving"',
    )
    cold = departures(
        *(f'controllers.{name}.preload="none"' for name in TDC_KINDS),
        'sensor.velocity.start="at_rest"',
    )
    assert set(hold) == set(cold) == TDC_KINDS
    assert all(v < 0.1 for v in hold.values()), hold
    assert all(v > 1.0 for v in cold.values()), cold


def test_builds_sharing_a_design_memo_fit_the_identified_gain_once(monkeypatch):
    """Two builds of industrial-tdc-gain with one (empty) memo dict: the first fills that dict
    (an empty one is still the caller's), the second fits nothing again, and both give the
    same gains bit for bit; a payload case (another model of the task) is fitted anew."""
    from trackctl.scenarios.build import build

    calls = []
    for name in ("identify_single", "least_squares"):
        original = getattr(tdc_gain, name)

        def counted(*args, _original=original, _name=name, **kwargs):
            calls.append(_name)
            return _original(*args, **kwargs)

        monkeypatch.setattr(tdc_gain, name, counted)
    scenario = load_named("industrial-tdc-gain")
    memo: dict = {}
    first = build(scenario, memo)
    fitted = len(calls)
    assert fitted >= 2 and memo
    second = build(scenario, memo)
    assert len(calls) == fitted
    for name in ("gain_identified", "gain_identified_ls"):
        assert np.array_equal(first.controllers[name].gain, second.controllers[name].gain)
    build(load_named("industrial-tdc-gain", ["nominal.payload_mass=1.0"]), memo)
    assert len(calls) == 2 * fitted
