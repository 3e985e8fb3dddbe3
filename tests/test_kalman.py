"""Kalman filter against a straightforward numpy reference and python-control's dlqe."""

import control
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.estimators.kalman import KalmanFilter, ar1_augmented
from trackctl.sensing.noise import fit_ar1

TS = 1e-3
A = np.array([[1.0, TS], [0.0, 1.0]])  # 001 eq. 25: Euler-discretised double integrator
B = np.array([[0.0], [TS]])
C = np.array([[1.0, 0.0]])
Q = np.diag([1e-8, 1e-4])
R = np.array([[1e-6]])


def numpy_kalman(zs, us, x0, P0):
    x, P, out = x0.copy(), P0.copy(), []
    for z, u in zip(zs, us, strict=True):
        S = C @ P @ C.T + R
        K = P @ C.T @ np.linalg.inv(S)
        x = x + K @ (z - C @ x)
        P = (np.eye(2) - K @ C) @ P
        out.append(x.copy())
        x = A @ x + B @ u
        P = A @ P @ A.T + Q
    return np.array(out), P


def run_filter(kf, zs, us, x0, P0):
    def body(s, zu):
        post = kf.correct(s, zu[0])
        return kf.predict(post, zu[1]), post.x

    last, xs = jax.lax.scan(body, kf.init(x0, P0), (jnp.asarray(zs), jnp.asarray(us)))
    return np.asarray(xs), np.asarray(last.P)


def test_matches_numpy_reference():
    """Estimates along 500 random measurements agree to 1e-10 (relative and absolute)."""
    rng = np.random.default_rng(0)
    zs, us = rng.normal(size=(500, 1)), rng.normal(size=(500, 1))
    x0, P0 = np.array([0.1, -0.2]), np.eye(2)
    kf = KalmanFilter(A=A, B=B, C=C, Q=Q, R=R)
    ours, P_ours = run_filter(kf, zs, us, x0, P0)
    ref, P_ref = numpy_kalman(zs, us, x0, P0)
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(P_ours, P_ref, rtol=1e-10, atol=1e-16)


def test_steady_state_gain_matches_dlqe():
    """After convergence: prior covariance = dlqe's P and A K = dlqe's L (rtol 1e-10)."""
    kf = KalmanFilter(A=A, B=B, C=C, Q=Q, R=R)
    state = kf.init(np.zeros(2), np.eye(2))
    for _ in range(20000):
        state = kf.predict(kf.correct(state, jnp.zeros(1)), jnp.zeros(1))
    L, P, _ = control.dlqe(A, np.eye(2), C, Q, R)
    np.testing.assert_allclose(np.asarray(state.P), P, rtol=1e-10)
    np.testing.assert_allclose(A @ np.asarray(kf.gain(state)), L, rtol=1e-10)


def test_ar1_augmented_filter_beats_white_noise_assumption():
    """Position measured through AR(1) noise (α = 0.8) on a well-modelled plant (Q small):
    the augmented filter (001 eq. 27) estimates position with a lower RMS error than a
    filter that takes the noise as white with the same variance. Measured with this seed:
    5.95e-4 vs 8.03e-4 rad (ratio 0.74; raw measurement 3.2e-3), asserted ratio < 0.85.
    With larger process noise the model says less and the gain shrinks (ratio 0.95 at
    Q = diag(1e-8, 1e-4))."""
    Q = np.diag([1e-12, 1e-8])
    rng = np.random.default_rng(1)
    n, alpha, sigma = 5000, 0.8, 2e-3
    x, w, xs, zs = np.zeros(2), 0.0, [], []
    for k in range(n):
        x = A @ x + B @ [np.sin(2 * np.pi * k * TS)] + rng.multivariate_normal(np.zeros(2), Q)
        w = alpha * w + sigma * rng.normal()
        xs.append(x.copy())
        zs.append([x[0] + w])
    xs, zs, us = np.array(xs), np.array(zs), np.sin(2 * np.pi * np.arange(n) * TS)[:, None]
    a_hat, s_hat = fit_ar1(zs[:, 0] - xs[:, 0])
    aug = ar1_augmented(A, B, C, Q, [a_hat], [s_hat])
    white = KalmanFilter(A=A, B=B, C=C, Q=Q, R=[[s_hat**2 / (1 - a_hat**2)]])
    est_aug, _ = run_filter(aug, zs, us, np.zeros(3), np.eye(3) * 1e-4)
    est_white, _ = run_filter(white, zs, us, np.zeros(2), np.eye(2) * 1e-4)
    err_aug = np.sqrt(np.mean((est_aug[1000:, 0] - xs[1000:, 0]) ** 2))
    err_white = np.sqrt(np.mean((est_white[1000:, 0] - xs[1000:, 0]) ** 2))
    err_raw = np.sqrt(np.mean((zs[1000:, 0] - xs[1000:, 0]) ** 2))
    assert aug.A.shape == (3, 3) and aug.C.shape == (1, 3)
    assert err_aug < 0.85 * err_white < 0.85 * err_raw, (err_aug, err_white, err_raw)
