"""001's gain condition, eq. 8, along a task (001_c1e28712b1a18749.txt §2).

Eq. 8 asks ``‖I − M(q)⁻¹ M̄‖ < 1`` for the time-delay estimate's error ε of eq. 7 to stay
bounded; 001 names no norm. We judge it in one norm of our choosing. For a symmetric
positive definite ``M̄`` the matrix ``A = I − M⁻¹M̄`` is similar to the symmetric
``I − M̄^½ M⁻¹ M̄^½``, so the eigenvalues ``λ`` of ``M⁻¹M̄`` are real and positive and, in
the ``M̄^½``-weighted norm ``‖x‖_W = ‖M̄^½ x‖₂``,

    ‖I − M⁻¹M̄‖_W = ρ(I − M⁻¹M̄) = max_i |1 − λ_i|,

the spectral radius ``ρ``. Only in that norm is eq. 8 "a spectral radius": in the plain
2-norm ``‖A‖₂`` can exceed 1 where ``ρ < 1`` (``M⁻¹M̄`` is not normal), and other norms give
other numbers. What ``ρ`` says about the delay estimate's recursion
``ε(t) ≈ A(t) ε(t − L)`` (frozen ``N``, eq. 7):

- with ``M`` constant, ``ρ(A) < 1`` is necessary and sufficient for it to contract;
- along a task ``M(q)`` varies, and ``ρ(A(t)) < 1`` at every sample is then sufficient for a
  symmetric ``M̄`` (the weighted norm does not depend on ``q``, so
  ``‖A(t_k) ⋯ A(t_1)‖_W ≤ Π ρ(A(t_j))``) but not necessary (a few samples above 1 can be
  outweighed by the rest);
- for a non-symmetric ``M̄`` (a full gain fitted by PSO) ``ρ`` comes from the general
  eigenvalues and there is no common norm: ``ρ < 1`` sample by sample is then necessary
  for a frozen ``M`` and sufficient for nothing along a varying one.

None of this is the closed loop's stability, which also involves ``N``'s change over ``L``.

For a diagonal gain ``M̄ = c D`` (``D = diag M(q₀)``, 001's single-joint gains) the
eigenvalues scale with ``c``: ``λ_i(c) = c λ_i(M⁻¹D)``, so the stable window of ``c`` over a
task is ``0 < c < 2 / max_s λ_max(M(q_s)⁻¹ D)`` in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np


def _symmetric_eigenvalues(inertia: jax.Array, gain: jax.Array) -> jax.Array:
    """Eigenvalues of ``M⁻¹M̄`` for symmetric ``M̄``: those of ``L⁻¹ M̄ L⁻ᵀ``, ``M = L Lᵀ``."""
    chol = jnp.linalg.cholesky(inertia)
    left = jax.scipy.linalg.solve_triangular(chol, gain, lower=True)
    whitened = jax.scipy.linalg.solve_triangular(chol, jnp.swapaxes(left, -1, -2), lower=True)
    return jnp.linalg.eigvalsh(0.5 * (whitened + jnp.swapaxes(whitened, -1, -2)))


def spectral_radius(inertia: Any, gain: Any) -> np.ndarray:
    """``ρ(I − M⁻¹M̄)`` (dimensionless) for each inertia matrix.

    Parameters
    ----------
    inertia : array_like, shape (..., n, n)
        ``M(q)`` (kg·m² for revolute joints), symmetric positive definite.
    gain : array_like, shape (n, n)
        ``M̄`` (same units).

    Returns
    -------
    numpy.ndarray, shape (...)
    """
    inertia = jnp.asarray(inertia, dtype=jnp.float64)
    gain = jnp.asarray(gain, dtype=jnp.float64)
    g = np.asarray(gain)
    if np.allclose(g, g.T, rtol=1e-12, atol=1e-14 * max(np.abs(g).max(), 1e-300)):
        gain = jnp.broadcast_to(gain, inertia.shape)
        lam = jax.jit(_symmetric_eigenvalues)(inertia, gain)
        return np.asarray(jnp.abs(1.0 - lam).max(-1))
    n = g.shape[0]
    step = np.eye(n) - np.linalg.solve(np.asarray(inertia), np.broadcast_to(g, inertia.shape))
    return np.abs(np.linalg.eigvals(step)).max(-1)


@dataclass(frozen=True)
class StabilityProfile:
    """Eq. 8 along a task: ``times`` (s) and ``radius`` ``ρ(I − M(q_d(t))⁻¹ M̄)``."""

    times: np.ndarray
    radius: np.ndarray

    @property
    def maximum(self) -> float:
        """The largest ``ρ`` over the task (eq. 8 holds throughout when below 1)."""
        return float(self.radius.max())


def task_inertia(model: Any, trajectory: Any, sample_time: float, duration: float) -> Any:
    """``(times, M(q_d(t)))`` over ``[0, duration]`` every ``sample_time`` (s; kg·m²)."""
    times = jnp.arange(int(round(duration / sample_time)) + 1) * sample_time
    inertia = jax.jit(jax.vmap(lambda t: model.mass_matrix(trajectory.reference(t).pos)))(times)
    return np.asarray(times), np.asarray(inertia)


def tdc_stability(
    model: Any, trajectory: Any, gain: Any, sample_time: float, duration: float
) -> StabilityProfile:
    """001 eq. 8 along the reference: ``ρ(I − M(q_d(t))⁻¹ M̄)`` every ``sample_time`` over
    ``[0, duration]`` (s), with ``model``'s inertia (the true plant's for the condition the
    loop meets, the nominal model's for what a designer can check).
    """
    times, inertia = task_inertia(model, trajectory, sample_time, duration)
    return StabilityProfile(times, spectral_radius(inertia, gain))


def diagonal_start(model: Any, trajectory: Any) -> np.ndarray:
    """``D = diag M(q_d(0))`` (n, n; kg·m²): the diagonal gain 001's single-joint scheme
    scales.
    """
    return np.diag(np.diagonal(np.asarray(model.mass_matrix(trajectory.reference(0.0).pos))))


def diagonal_scale_limit(inertia: Any, diagonal: Any) -> float:
    """The largest ``c`` with ``ρ(I − M⁻¹ c D) < 1`` at every inertia matrix:
    ``2 / max λ_max(M⁻¹ D)`` (the window is ``0 < c <`` this value).
    """
    lam = jax.jit(_symmetric_eigenvalues)(
        jnp.asarray(inertia), jnp.broadcast_to(jnp.asarray(diagonal), np.shape(inertia))
    )
    return float(2.0 / np.asarray(lam).max())
