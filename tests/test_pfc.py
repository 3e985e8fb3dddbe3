"""Predictive functional control (002 §3 and appendix)."""

import jax
import jax.numpy as jnp
import numpy as np

from trackctl.controllers.pfc import alpha_of, base_responses, internal_model, offline_gains


def brute_force_u(f, g, points, n_base, alpha, x_m, c, cm, y_p, e, em):
    """Minimise eq. 11 directly: predicted output at each h_j against the reference
    trajectory, by least squares over μ; return u(n) = μ_1."""
    yb = base_responses(f, g, list(points), n_base)
    rows, rhs = [], []
    for j, h in enumerate(points):
        free = np.array([1.0, 0.0]) @ np.linalg.matrix_power(f, h) @ x_m
        e_hat = e + sum(em[m] * h ** (m + 1) for m in range(len(em)))
        c_h = c + sum(cm[m] * h ** (m + 1) for m in range(len(cm)))
        y_ref = c_h - alpha**h * (c - y_p)
        rows.append(yb[j])
        rhs.append(y_ref - free - e_hat)
    mu = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
    return mu[0]


def test_offline_gains_equal_a_brute_force_least_squares_of_eq_11():
    """Eq. 20 with the appendix's gains equals the direct minimiser of eq. 11 to 1e-9
    relative, for random states, set points and errors (3 base functions, 4 points)."""
    f, g = internal_model(70.0, 0.0015)
    points, n_base = [3, 8, 15, 25], 3
    alpha = alpha_of(0.04, 0.0015)
    k0, km, vx, _ = offline_gains(f, g, points, n_base, alpha, degree=2)
    rng = np.random.default_rng(0)
    for _ in range(5):
        x_m, (c, y_p), cm, em = (rng.normal(size=2) for _ in range(4))
        e = y_p - x_m[0]
        expected = brute_force_u(f, g, points, n_base, alpha, x_m, c, cm, y_p, e, em)
        got = k0 * (c - y_p) + km @ (cm - em) + vx @ x_m
        np.testing.assert_allclose(got, expected, rtol=1e-9)


def test_internal_model_is_the_zero_order_hold_of_kv_over_s_s_plus_kv():
    """F_M, G_M against python-control's c2d of K_v / (s (s + K_v)), 1e-12."""
    import control

    f, g = internal_model(70.0, 0.0015)
    sys = control.c2d(control.ss([[0, 1], [0, -70.0]], [[0], [70.0]], [[1, 0]], [[0]]), 0.0015)
    np.testing.assert_allclose(f, sys.A, atol=1e-12)
    np.testing.assert_allclose(g, sys.B[:, 0], atol=1e-12)


def test_pfc_tracks_a_ramp_on_a_matched_double_integrator_without_lag():
    """On an exactly linearised axis (q̈ = w), PFC with d_c = 2 follows a ramp with a
    steady error below 1e-9 rad after 0.6 s (the set-point polynomial cancels the lag)."""
    from trackctl.controllers.pfc import PFC
    from trackctl.core.types import Measurement, Reference

    class Unit:
        n_tracked = 1

        def inverse_dynamics(self, q, qd, qdd):
            return qdd

    f, g = internal_model(70.0, 0.0015)
    k0, km, vx, ku = offline_gains(f, g, [5, 10, 20], 2, alpha_of(0.05, 0.0015), 2)
    ctrl = PFC(model=Unit(), f=f, g=g, k0=k0, km=km, vx=vx, ku=ku, velocity_gain=70.0,
               sample_time=0.0015)  # fmt: skip
    state = ctrl.init(jax.random.key(0))
    step = jax.jit(lambda s, o, r: ctrl.step(s, o, r))
    q, qd, T = jnp.zeros(1), jnp.zeros(1), 0.0015
    for k in range(400):
        ref = Reference(pos=jnp.array([0.1 * k * T]), vel=jnp.array([0.1]), acc=jnp.zeros(1))
        state, w = step(state, Measurement.exact(jnp.concatenate([q, qd])), ref)
        q, qd = q + T * qd + 0.5 * T**2 * w, qd + T * w
    # q is the state after 400 periods, so it is compared with the ramp at t = 400 T
    assert abs(float(0.1 * 400 * T - q[0])) < 1e-9
