"""001 eq. 8 as a spectral radius (``trackctl.identification.tdc_stability``) and the
least-squares reading of eq. 15 (``tdc_gain.least_squares``), against numpy oracles."""

import numpy as np
import pytest
import scipy.linalg

from trackctl.identification import tdc_gain, tdc_stability


def random_spd(rng, n, size):
    """``size`` random symmetric positive definite n×n matrices, condition up to ~1e3."""
    a = rng.normal(size=(size, n, n))
    q, _ = np.linalg.qr(a)
    eig = 10.0 ** rng.uniform(-1.5, 1.5, size=(size, n))
    return np.einsum("sij,sj,skj->sik", q, eig, q)


@pytest.mark.parametrize("n", [2, 5, 6])
def test_spectral_radius_equals_numpy_eigenvalues_on_random_spd_pairs(n):
    """ρ(I − M⁻¹M̄) from the whitened symmetric problem equals max |eig| of the unsymmetric
    I − M⁻¹M̄ by numpy.linalg.eigvals (rtol 1e-9), for 200 random SPD pairs; and equals
    the M̄^½-weighted 2-norm of I − M⁻¹M̄ (rtol 1e-8), which is what eq. 8 bounds."""
    rng = np.random.default_rng(n)
    inertia = random_spd(rng, n, 200)
    for gain in random_spd(rng, n, 5):
        ours = tdc_stability.spectral_radius(inertia, gain)
        step = np.eye(n) - np.linalg.solve(inertia, np.broadcast_to(gain, inertia.shape))
        oracle = np.abs(np.linalg.eigvals(step)).max(-1)
        np.testing.assert_allclose(ours, oracle, rtol=1e-9)
        root = np.real(scipy.linalg.sqrtm(gain))
        weighted = np.linalg.norm(root @ step @ np.linalg.inv(root), 2, axis=(1, 2))
        np.testing.assert_allclose(ours, weighted, rtol=1e-8)


def test_spectral_radius_of_a_non_symmetric_gain_uses_the_general_eigenvalues():
    """A non-symmetric M̄ (a PSO fit) goes through the general eigenvalues: equal to numpy's
    to 1e-12 relative."""
    rng = np.random.default_rng(7)
    inertia = random_spd(rng, 3, 50)
    gain = random_spd(rng, 3, 1)[0] + np.triu(rng.normal(size=(3, 3)), 1)
    step = np.eye(3) - np.linalg.solve(inertia, np.broadcast_to(gain, inertia.shape))
    np.testing.assert_allclose(
        tdc_stability.spectral_radius(inertia, gain),
        np.abs(np.linalg.eigvals(step)).max(-1),
        rtol=1e-12,
    )


def test_diagonal_scale_limit_is_where_the_spectral_radius_crosses_one():
    """For M̄ = c D the limit c* = 2 / max λ_max(M⁻¹D): ρ < 1 just below it at every
    sample, ρ > 1 somewhere just above it (±0.1 %), and ρ < 1 for small c."""
    rng = np.random.default_rng(3)
    inertia = random_spd(rng, 4, 100)
    diagonal = np.diag(np.diagonal(inertia[0]))
    limit = tdc_stability.diagonal_scale_limit(inertia, diagonal)
    assert tdc_stability.spectral_radius(inertia, 0.999 * limit * diagonal).max() < 1.0
    assert tdc_stability.spectral_radius(inertia, 1.001 * limit * diagonal).max() > 1.0
    assert tdc_stability.spectral_radius(inertia, 0.01 * limit * diagonal).max() < 1.0


def coupled_samples(seed=0, n=3, k=2000):
    """A task with torques from a coupled M and friction, not exactly eq. 16 (rad, N·m); the
    inertias handed to eq. 14 are 3 M, so its bound 2ρ sits well above the fit."""
    rng = np.random.default_rng(seed)
    t = np.arange(k) * 0.002
    q = 0.5 * np.sin(np.outer(t, rng.uniform(0.5, 1.5, n))) + 0.1 * np.cos(np.outer(t, [2.7] * n))
    qd = np.gradient(q, t, axis=0)
    qdd = np.gradient(qd, t, axis=0)
    m = random_spd(rng, n, 1)[0] + 2 * np.eye(n)
    torque = qdd @ m.T + 0.3 * qd + np.sin(q) * 5.0 + 0.5 * np.tanh(50 * qd)
    inertia = np.broadcast_to(3.0 * m, (k, n, n)) * (1.0 + 0.1 * np.sin(t))[:, None, None]
    return tdc_gain.TaskSamples(q, qd, qdd, torque, inertia)


def test_least_squares_single_joint_equals_numpy_lstsq_on_the_same_regressors():
    """Reading eq. 15 as a square: each joint's [M̄_i, C_i, G_i, X_i] equals
    numpy.linalg.lstsq on [q̈_d,i, q̇_d,i, q_d,i, 1] to 1e-8 relative (bound inactive)."""
    samples = coupled_samples()
    fit = tdc_gain.least_squares(samples, "single")
    ones = np.ones(len(samples.q))
    for i in range(samples.q.shape[1]):
        a = np.column_stack([samples.qdd[:, i], samples.qd[:, i], samples.q[:, i], ones])
        x = np.linalg.lstsq(a, samples.torque[:, i], rcond=None)[0]
        assert x[0] < tdc_gain.gain_bound(samples)[i]
        ours = [fit.gain[i, i], fit.auxiliary["C"][i, i], fit.auxiliary["G"][i, i]]
        np.testing.assert_allclose([*ours, fit.auxiliary["X"][i]], x, rtol=1e-8)


def test_least_squares_holds_eq_14_by_refitting_at_the_bound():
    """With the bound (2 − δ)ρ below the unconstrained M̄_i, M̄_i sits on it and the other
    three equal lstsq of the torque less that M̄_i q̈_d,i on the remaining columns (1e-8)."""
    s = coupled_samples(seed=1)
    capped = tdc_gain.TaskSamples(s.q, s.qd, s.qdd, s.torque, 0.05 * s.inertia)
    fit = tdc_gain.least_squares(capped, "single")
    cap = tdc_gain.gain_bound(capped)
    ones = np.ones(len(s.q))
    for i in range(s.q.shape[1]):
        assert fit.gain[i, i] == pytest.approx(cap[i], rel=1e-15)
        a = np.column_stack([s.qd[:, i], s.q[:, i], ones])
        x = np.linalg.lstsq(a, s.torque[:, i] - cap[i] * s.qdd[:, i], rcond=None)[0]
        ours = [fit.auxiliary["C"][i, i], fit.auxiliary["G"][i, i], fit.auxiliary["X"][i]]
        np.testing.assert_allclose(ours, x, rtol=1e-8)


def test_least_squares_multi_joint_equals_numpy_lstsq():
    """The full (Case 2) least-squares M̄, C, G, X equal numpy.linalg.lstsq on
    [q̈_d, q̇_d, q_d, 1] to 1e-8 relative."""
    s = coupled_samples(seed=2)
    fit = tdc_gain.least_squares(s, "multi")
    n = s.q.shape[1]
    a = np.concatenate([s.qdd, s.qd, s.q, np.ones((len(s.q), 1))], 1)
    x = np.linalg.lstsq(a, s.torque, rcond=None)[0].T
    np.testing.assert_allclose(fit.gain, x[:, :n], rtol=1e-8)
    np.testing.assert_allclose(fit.auxiliary["C"], x[:, n : 2 * n], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(fit.auxiliary["G"], x[:, 2 * n : 3 * n], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(fit.auxiliary["X"], x[:, 3 * n], rtol=1e-8)


@pytest.mark.parametrize("margin", [0.0, 0.05, 0.2])
def test_eq_14_bound_is_the_smallest_eigenvalue_and_implies_eq_8(margin):
    """Eq. 14 read with ρ the eigenvalues' lower bound: the bound equals (2 − δ) times the
    smallest eigenvalue over the task by numpy.linalg.eigvals (rtol 1e-12); 100 random
    diagonal M̄ with entries in (0, bound] all have ρ(I − M⁻¹M̄) ≤ 1 − δ or below 1 (numpy
    eigenvalues, 1e-9): the eigenvalues 1 − λ of I − M⁻¹M̄ lie in [−(1 − δ), 1); and
    M̄ = bound·I reaches 1 − λ = −(1 − δ) (to 1e-9) at the minimising sample."""
    rng = np.random.default_rng(11)
    inertia = random_spd(rng, 3, 80)
    samples = tdc_gain.TaskSamples(*(np.zeros((80, 3)),) * 4, inertia)
    lam_min = np.real(np.linalg.eigvals(inertia)).min()
    bound = tdc_gain.gain_bound(samples, margin=margin)
    np.testing.assert_allclose(bound, (2.0 - margin) * lam_min, rtol=1e-12)
    for _ in range(100):
        gain = np.diag(rng.uniform(1e-3, 1.0, 3) * bound)
        step = np.eye(3) - np.linalg.solve(inertia, np.broadcast_to(gain, inertia.shape))
        eig = np.real(np.linalg.eigvals(step))
        assert eig.max() < 1.0 and eig.min() >= -(1.0 - margin) - 1e-9
    on_bound = np.diag(bound)
    step = np.eye(3) - np.linalg.solve(inertia, np.broadcast_to(on_bound, inertia.shape))
    assert np.real(np.linalg.eigvals(step)).min() == pytest.approx(-(1.0 - margin), abs=1e-9)


def test_the_diagonal_reading_of_eq_14_can_break_eq_8():
    """The second reading, ρ_i = min_s M_ii: on a coupled M (off-diagonal 0.9 of the
    diagonal), M̄ at its bound 2·diag M has ρ(I − M⁻¹M̄) > 1 (numpy eigenvalues), while the
    eigenvalue reading's bound keeps it below 1."""
    inertia = np.array([[[2.0, 0.9 * np.sqrt(2.0)], [0.9 * np.sqrt(2.0), 1.0]]])
    samples = tdc_gain.TaskSamples(*(np.zeros((1, 2)),) * 4, inertia)
    for reading, above in (("diagonal", True), ("eigenvalue", False)):
        gain = np.diag(tdc_gain.gain_bound(samples, reading, margin=0.0))
        radius = np.abs(np.linalg.eigvals(np.eye(2) - np.linalg.solve(inertia[0], gain))).max()
        assert bool(radius > 1.0 + 1e-6) is above, reading


def test_effective_reading_of_eq_14_is_the_per_joint_inverse_inertia():
    """The per-joint reading ρ_i = min_s 1/(M(q_s)⁻¹)_ii equals numpy.linalg.inv's over 60
    random SPD samples (rtol 1e-12) and lies between the eigenvalue and the diagonal
    readings, λ_min ≤ ρ_i ≤ min_s M_ii; it is eq. 8's limit for each joint alone: at the
    minimising sample a gain with only M̄_i = 2ρ_i (others 1e-9 ρ) gives an eigenvalue of
    I − M⁻¹M̄ of −1 (1e-6), and 1.01 × that breaks eq. 8 (ρ > 1)."""
    rng = np.random.default_rng(7)
    inertia = random_spd(rng, 4, 60)
    samples = tdc_gain.TaskSamples(*(np.zeros((60, 4)),) * 4, inertia)
    rho = tdc_gain.inertia_lower_bound(samples, "effective")
    inverse = np.linalg.inv(inertia)
    expected = np.array([(1.0 / inverse[:, i, i]).min() for i in range(4)])
    np.testing.assert_allclose(rho, expected, rtol=1e-12)
    lam_min = np.linalg.eigvalsh(inertia)[:, 0].min()
    diag_min = np.diagonal(inertia, axis1=1, axis2=2).min(0)
    assert np.all(rho >= lam_min * (1 - 1e-12)) and np.all(rho <= diag_min * (1 + 1e-12))
    for i in range(4):
        s_min = int(np.argmin(1.0 / inverse[:, i, i]))
        for factor, broken in ((1.0, False), (1.01, True)):
            gain = np.full(4, 1e-9 * rho[i])
            gain[i] = 2.0 * rho[i] * factor
            step = np.eye(4) - np.linalg.solve(inertia[s_min], np.diag(gain))
            eig = np.real(np.linalg.eigvals(step))
            if broken:
                assert np.abs(eig).max() > 1.0 + 1e-4, i
            else:
                assert eig.min() == pytest.approx(-1.0, abs=1e-6), i
    with pytest.raises(Exception, match="effective"):
        tdc_gain.inertia_lower_bound(samples, "bogus")


def test_least_squares_refuses_rank_deficient_regressors():
    """A joint that never moves makes [q̈_d, q̇_d, q_d, 1] rank deficient: both schemes raise
    one FieldError naming ``identification`` instead of returning a meaningless fit."""
    from trackctl.errors import FieldError

    s = coupled_samples(seed=3)
    still = [a.copy() for a in (s.q, s.qd, s.qdd)]
    still[0][:, 1], still[1][:, 1], still[2][:, 1] = 0.3, 0.0, 0.0
    frozen = tdc_gain.TaskSamples(*still, s.torque, s.inertia)
    for scheme in ("single", "multi"):
        with pytest.raises(FieldError, match="rank") as info:
            tdc_gain.least_squares(frozen, scheme)
        assert info.value.key == "identification"


def test_a_product_along_a_varying_inertia_contracts_in_the_weighted_norm():
    """Why ρ < 1 at every sample suffices for a symmetric M̄: in the M̄^½-weighted norm
    ‖A_k ⋯ A_1‖_W ≤ Π ρ(A_k) for A_k = I − M_k⁻¹M̄ (numpy norms, 1e-9 slack), with M_k
    varying; the plain 2-norm of a single A_k exceeds its ρ (not normal)."""
    rng = np.random.default_rng(5)
    inertia = random_spd(rng, 4, 40) + 3 * np.eye(4)
    gain = np.diag(tdc_gain.gain_bound(tdc_gain.TaskSamples(*(np.zeros((40, 4)),) * 4, inertia)))
    gain = gain @ np.diag([0.9, 0.5, 0.7, 0.3])  # unequal entries: A_k is not normal
    root = np.real(scipy.linalg.sqrtm(gain))
    product, bound = np.eye(4), 1.0
    for m in inertia:
        a = np.eye(4) - np.linalg.solve(m, gain)
        product, bound = a @ product, bound * np.abs(np.linalg.eigvals(a)).max()
    weighted = np.linalg.norm(root @ product @ np.linalg.inv(root), 2)
    assert weighted <= bound * (1 + 1e-9) and bound < 1.0
    a0 = np.eye(4) - np.linalg.solve(inertia[0], gain)
    assert np.linalg.norm(a0, 2) > np.abs(np.linalg.eigvals(a0)).max()
