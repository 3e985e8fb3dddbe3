"""000's predictive controller: the closed form against direct least squares (eq. 20), the
lag recursion (eqs. 5–7) against stepping, the non-minimum-phase finding, and the scenarios."""

import json
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import null_space

from trackctl.controllers.predictive_lag import PredictiveLag
from trackctl.core.types import Reference
from trackctl.plants.flexible_rp import FlexibleRP

PLANT = FlexibleRP()
TS = 1e-3
RNG = np.random.default_rng(8)


def random_case():
    q = jnp.asarray([RNG.uniform(-1, 1), RNG.uniform(-0.1, 0.1), *RNG.uniform(-0.005, 0.005, 2)])
    qd = jnp.asarray(RNG.uniform(-0.5, 0.5, 4))
    ref = Reference(
        pos=jnp.asarray(RNG.uniform(-1, 1, 2)),
        vel=jnp.asarray(RNG.uniform(-1, 1, 2)),
        acc=jnp.asarray(RNG.uniform(-1, 1, 2)),
    )
    return q, qd, ref


def direct_least_squares(ctrl, q0, qd0, ref):
    """Minimise J = Σ e_kᵀ P e_k (eq. 19) over a constant input by numpy's lstsq on the
    stacked, P-weighted prediction errors (built step by step, not by the closed form)."""
    c = np.asarray(PLANT.tracked_map(ctrl.tip_weight))
    m = np.asarray(PLANT.mass_matrix(q0))
    h = np.asarray(PLANT.bias(q0, qd0))
    b = np.zeros((4, 2))
    b[0, 0] = b[1, 1] = 1.0
    d = np.asarray(PLANT.tracked(q0, ctrl.tip_weight)) - c @ np.asarray(q0)
    sqrt_p = np.sqrt(np.asarray(ctrl.weights))
    rows, rhs = [], []
    for k in range(1, ctrl.horizon + 1):
        t = k * TS
        r = np.asarray(ref.pos + t * ref.vel + 0.5 * t**2 * ref.acc)
        # q_k = q0 + t q̇0 + ½ t² M⁻¹ (B u − h): linear in u
        free = c @ (np.asarray(q0) + t * np.asarray(qd0) - 0.5 * t**2 * np.linalg.solve(m, h)) + d
        rows.append(sqrt_p[:, None] * (0.5 * t**2 * c @ np.linalg.solve(m, b)))
        rhs.append(sqrt_p * (r - free))
    u, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return u


@pytest.mark.parametrize(
    ("horizon", "weights", "tip_weight"),
    [(5, [1, 1], 1.0), (1, [1, 1], 1.0), (5, [3, 0.5], 0.5), (20, [1, 2], 0.8)],
)
def test_closed_form_equals_direct_least_squares(horizon, weights, tip_weight):
    """Eq. 25 (our closed form) against lstsq of eq. 20; rtol 1e-8 (conditioning of G)."""
    ctrl = PredictiveLag(
        model=PLANT, sample_time=TS, weights=weights, horizon=horizon, tip_weight=tip_weight
    )
    for _ in range(5):
        q, qd, ref = random_case()
        np.testing.assert_allclose(
            ctrl.optimal_input(q, qd, ref), direct_least_squares(ctrl, q, qd, ref), rtol=1e-8
        )


def test_lag_recursion_equals_stepping_the_frozen_model():
    """Eqs. 5–7 in closed form against n explicit steps of q̈ = M⁻¹(B u − h) with M, h
    frozen at the measured state (S1, S2); rtol 1e-12. Lag 0 returns the measurement."""
    ctrl = PredictiveLag(model=PLANT, sample_time=TS, weights=[1, 1], history=16)
    q, qd, _ = random_case()
    past = jnp.asarray(RNG.uniform(-20, 20, (16, 2)))  # most recent first
    m, h = PLANT.mass_matrix(q), PLANT.bias(q, qd)
    for n in (0, 1, 4, 9):
        qs, qds = q, qd
        for j in reversed(range(n)):  # oldest command first: u_{-n} = past[n-1]
            a = jnp.linalg.solve(m, PLANT.generalized_force(past[j]) - h)
            qs, qds = qs + TS * qds + 0.5 * TS**2 * a, qds + TS * a
        got_q, got_qd = ctrl.current_state(past, q, qd, jnp.asarray(n))
        np.testing.assert_allclose(got_q, qs, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(got_qd, qds, rtol=1e-12, atol=1e-15)


def zero_dynamics_lambda2(tip_weight):
    """Eigenvalues λ² of the linearised zero dynamics of [θ + ρ w(1)/l, u] at rest, g = 0."""
    plant = FlexibleRP(gravity=0.0)
    q = jnp.zeros(4)
    m = np.asarray(plant.mass_matrix(q))
    k = np.asarray(jax.hessian(plant.potential_energy)(q))
    c = np.asarray(plant.tracked_map(tip_weight))
    b = np.eye(4)[:, :2]
    mi = np.linalg.inv(m)
    closed = mi @ (b @ np.linalg.solve(c @ mi @ b, c @ mi @ k) - k)
    n = null_space(c)
    return np.linalg.eigvals(np.linalg.pinv(n) @ closed @ n).real


def test_the_pseudo_angle_is_non_minimum_phase_and_the_redefined_output_is_not():
    """The finding behind the scenarios: holding α = θ + w(1)/(l+u) (000 eq. 11) leaves
    zero dynamics with real eigenvalues ±156 and ±447 1/s; with ρ = 0.5 they are
    oscillatory (λ² < 0). Both to 1 %."""
    lam2 = np.sort(zero_dynamics_lambda2(1.0))
    np.testing.assert_allclose(np.sqrt(lam2), [155.8, 447.2], rtol=0.01)
    assert np.all(zero_dynamics_lambda2(0.5) < 0)


def run_json(*args):
    proc = subprocess.run(
        [sys.executable, "-m", "trackctl.cli", "run", *args, "--json"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return {c["name"]: c for c in json.loads(proc.stdout)["controllers"]}


KEYS = {"max_error_angle_rad", "max_error_length_m", "std_error_angle_rad", "std_error_length_m"}


def test_flexible_lag_runs_with_the_papers_keys_and_numbers():
    runs = run_json("flexible-lag", "--set", "duration=0.6")
    assert set(runs) == {"shuai", "predictive_lag", "shuai_redefined", "predictive_lag_redefined"}
    assert runs["predictive_lag"]["published"]["max_error_angle_rad"] == 0.0091
    # As found: both of 000's laws invert a non-minimum-phase output and diverge early.
    assert runs["shuai"]["status"] == runs["predictive_lag"]["status"] == "unstable"
    assert runs["predictive_lag"]["diverged_at"] < 0.1
    ok = runs["predictive_lag_redefined"]
    assert ok["status"] == "ok" and set(ok["metrics"]) >= KEYS
    assert ok["metrics"]["max_error_angle_rad"] < 0.02  # measured 0.0096 rad over 2 s
    assert runs["shuai_redefined"]["status"] == "unstable"


def test_flexible_lag_serious_uses_the_long_lag_window():
    runs = run_json("flexible-lag-serious", "--set", "duration=0.9")
    ok = runs["predictive_lag_redefined"]
    # 0.2 s lag from 0.80 s: the error grows inside the window (0.10 rad, against 0.0096).
    assert ok["status"] == "ok" and ok["metrics"]["max_error_angle_rad"] > 0.05
