"""Offline identification of the time-delay control gain M̄ (001_c1e28712b1a18749.txt §3).

Along the task ``q_d(s), q̇_d(s), q̈_d(s)`` (``s = 0 … k``, one sample per control period)
the nominal model's Newton–Euler torques ``τ(s)`` and inertia ``M(q_d(s))`` are computed
(§3.2, "preliminary work"). The linearised model of eq. 12,

    τ*(s) = M̄ q̈_d(s) + C q̇_d(s) + G q_d(s) + X,                         (eq. 16)

is fitted to ``τ(s)`` by particle swarm optimisation (``trackctl.optim.pso``, with §3.2's
settings: 30 particles, 200 iterations, w = 0.7, c1 = c2 = 1.5, stop when the best fitness
changes by less than 1e-5 for 20 iterations). ``M̄`` is the gain; ``C``, ``G``, ``X`` are
auxiliary.

- **single joint** (Case 1): diagonal ``M̄, C, G`` and ``X``, identified joint after joint,
  each minimising eq. 15, ``J_i = (1/k) Σ_s |τ_i(s) − τ*_i(s)|``, under eq. 14,
  ``0 < M̄_i ≤ 2 ρ_i``.
- **multi joint** (Case 2): full ``M̄, C, G`` and ``X``, one swarm minimising eq. 17,
  ``J = Σ_i w_i (1/k) Σ_s |τ_i(s) − τ*_i(s)|``.

*Our readings of the garbled text.* The bars of eqs. 15 and 17 are lost. Read as an
absolute value (``reading = "abs"``, the first reading), ``J`` is a mean absolute error
minimised by the swarm; read as a square (``reading = "square"``), it is least squares,
whose exact minimiser ``least_squares`` computes (no swarm needed).

Eq. 14 prints "M̄_i 2ρ_i" with "ρ_i denotes the lower bound of the eigenvalues of
M(q_d(s))" (Hsia's condition, 001's ref. [43]). Our reading (``bound = "eigenvalue"``, the
default): ``ρ = min_s λ_min(M(q_d(s)))``, the same for every joint, and the lost relation is
eq. 8's strict one, ``0 < M̄_i < 2ρ``, held in the closed box ``0 < M̄_i ≤ (2 − δ) ρ``. For a
diagonal ``M̄`` that box implies eq. 8: the eigenvalues of ``M⁻¹M̄`` are those of
``M̄^½ M⁻¹ M̄^½``, which lie in ``(0, max_i M̄_i / λ_min(M)] ⊂ (0, 2 − δ]``, so
``ρ(I − M⁻¹M̄) ≤ max(1 − λ_min(M⁻¹M̄), 1 − δ) < 1`` at every sample. The margin ``δ``
(``margin``, default 0.05, ours: 001 prints none) turns the strict bound into a box the
swarm can use; at ``δ = 0`` a gain on the bound reaches ``ρ = 1`` where ``M`` is smallest.
A second reading (``bound = "diagonal"``) takes ``ρ_i = min_s M_ii(q_d(s))``, the joint's
own inertia; it does not imply eq. 8 (the Rayleigh quotient of ``M⁻¹`` along the
minimising joint's axis is ``1 / M_ii`` at most, so ``M̄_i = 2 M_ii`` gives an eigenvalue of
``M⁻¹M̄`` of at least 2 there) and is kept only as a sensitivity case.
A third, per-joint reading (``bound = "effective"``) takes ``ρ_i = min_s 1 / (M⁻¹(q_d(s)))_ii``,
the effective inertia joint ``i`` presents when the other joints are torque-free. It lies
between the other two, ``λ_min(M) ≤ 1/(M⁻¹)_ii ≤ M_ii`` (Rayleigh quotients of ``M⁻¹`` and
Cauchy–Schwarz), and it is eq. 8's exact limit for joint ``i`` alone: the Rayleigh quotient
of ``M̄^½ M⁻¹ M̄^½`` along ``e_i`` is ``M̄_i (M⁻¹)_ii``, so ``M̄_i ≥ 2/(M⁻¹)_ii`` at one sample
gives an eigenvalue of ``M⁻¹M̄`` of at least 2 there (eq. 8 broken whatever the other
gains), while ``M̄_i < 2/(M⁻¹)_ii`` for every ``i`` is necessary but not sufficient for eq. 8
when the joints are coupled (the largest eigenvalue can exceed every diagonal entry). It is
the widest per-joint box that no single joint's gain already breaks; whether a gain in it
meets eq. 8 is read off ``spectral_radius_max`` of the run.

001 prints no search box for ``C, G, X``; ours is ``±2 max|τ_i| / max|q̇_d,j|`` (``C``),
``±2 max|τ_i| / max|q_d,j|`` (``G``), ``±2 max|τ_i|`` (``X``), and for off-diagonal
``M̄`` ``±2 max_s |M_ij|`` — wide enough to hold the least-squares solution on the tasks we
ran (``tests/test_industrial_tdc.py`` compares with it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from trackctl.errors import FieldError
from trackctl.optim import pso


@dataclass(frozen=True)
class TaskSamples:
    """The task and its Newton–Euler torques, one row per sample ``s``."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    torque: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class GainFit:
    """An identified gain and how the swarm got there.

    Attributes
    ----------
    gain : np.ndarray, shape (n, n)
        ``M̄`` (diagonal for the single-joint scheme).
    auxiliary : dict
        ``C``, ``G`` (n, n) and ``X`` (n,).
    fitness : float
        Final ``J`` (N·m; the sum over joints of eq. 15 for the single-joint scheme).
    history : list of list of float
        Best fitness after each iteration, one curve per swarm (one per joint, or one).
    evaluations : int
        Fitness evaluations, all swarms together.
    fit_time : float
        Wall time of the swarms (s), compilation included.
    converged : bool
        Whether every swarm met the stopping rule before its iteration limit.
    scheme : str
        ``"single"`` (one swarm per joint) or ``"multi"`` (one swarm for all).
    """

    gain: np.ndarray
    auxiliary: dict[str, np.ndarray]
    fitness: float
    history: list[list[float]]
    evaluations: int
    fit_time: float
    converged: bool
    scheme: str


def task_samples(model, trajectory, sample_time: float, duration: float) -> TaskSamples:
    """The task sampled every ``sample_time`` over ``[0, duration]``, with the nominal
    model's inverse dynamics (N·m) and inertia matrices (kg·m²).
    """
    times = jnp.arange(int(round(duration / sample_time)) + 1) * sample_time

    def at(t):
        ref = trajectory.reference(t)
        return (
            ref.pos,
            ref.vel,
            ref.acc,
            model.inverse_dynamics(ref.pos, ref.vel, ref.acc),
            model.mass_matrix(ref.pos),
        )

    return TaskSamples(*(np.asarray(a) for a in jax.jit(jax.vmap(at))(times)))


EQ14_MARGIN = 0.05
"""``δ`` of our reading of eq. 14, ``M̄_i ≤ (2 − δ) ρ`` (dimensionless; ours, 001 prints none)."""


def inertia_lower_bound(samples: TaskSamples, bound: str = "eigenvalue") -> np.ndarray:
    """Eq. 14's ``ρ_i`` per joint (kg·m²): ``min_s λ_min(M(q_d(s)))`` for every joint
    (``bound = "eigenvalue"``, 001's text), ``min_s M_ii(q_d(s))`` (``"diagonal"``, a
    second reading that does not imply eq. 8) or ``min_s 1 / (M(q_d(s))⁻¹)_ii``
    (``"effective"``, the per-joint effective inertia: eq. 8's exact limit for each joint
    alone, necessary but not sufficient for eq. 8; see the module).
    """
    n = samples.inertia.shape[-1]
    if bound == "eigenvalue":
        return np.full(n, np.linalg.eigvalsh(samples.inertia)[..., 0].min())
    if bound == "diagonal":
        return np.diagonal(samples.inertia, axis1=1, axis2=2).min(0)
    if bound == "effective":
        inverse = np.linalg.inv(samples.inertia)
        return (1.0 / np.diagonal(inverse, axis1=1, axis2=2)).min(0)
    raise FieldError(
        "identification.bound",
        f"expected 'eigenvalue', 'diagonal' or 'effective', got {bound!r}",
    )


def gain_bound(samples: TaskSamples, bound: str = "eigenvalue", margin: float = EQ14_MARGIN):
    """Eq. 14's upper bound ``(2 − δ) ρ_i`` on each ``M̄_i`` (kg·m²), ``δ = margin``."""
    if not 0.0 <= margin < 2.0:
        raise FieldError("identification.margin", f"expected 0 <= margin < 2, got {margin}")
    return (2.0 - margin) * inertia_lower_bound(samples, bound)


def _scale(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``2 num / den``, with a tiny box where the task never moves (``den = 0``)."""
    return np.where(den > 0, 2.0 * num / np.where(den > 0, den, 1.0), 1e-9)


def identify_single(
    samples: TaskSamples,
    seed: int = 0,
    bound: str = "eigenvalue",
    margin: float = EQ14_MARGIN,
    **settings,
) -> GainFit:
    """Case 1: diagonal ``M̄`` joint by joint (eqs. 14–15), ``0 < M̄_i ≤ (2 − δ) ρ_i`` with
    ``bound`` and ``margin`` δ of ``gain_bound``; ``settings`` go to the PSO.
    """
    n = samples.q.shape[1]
    start = time.perf_counter()
    tau_max = np.abs(samples.torque).max(0)
    cap = gain_bound(samples, bound, margin)
    fits = []
    for i in range(n):
        columns = jnp.stack(
            [samples.qdd[:, i], samples.qd[:, i], samples.q[:, i], jnp.ones(len(samples.q))], 1
        )
        target = jnp.asarray(samples.torque[:, i])

        @jax.jit
        def fitness(x, columns=columns, target=target):
            return jnp.mean(jnp.abs(x @ columns.T - target[None, :]), axis=1)  # eq. 15

        width = np.array(
            [
                cap[i],
                _scale(tau_max[i], np.abs(samples.qd[:, i]).max()),
                _scale(tau_max[i], np.abs(samples.q[:, i]).max()),
                2.0 * tau_max[i],
            ]
        )
        low = np.array([1e-6 * cap[i], -width[1], -width[2], -width[3]])  # eq. 14: 0 < M̄_i
        fits.append(pso.minimize(fitness, low, width, seed=seed + i, **settings))
    best = np.stack([f.best for f in fits])
    return GainFit(
        gain=np.diag(best[:, 0]),
        auxiliary={"C": np.diag(best[:, 1]), "G": np.diag(best[:, 2]), "X": best[:, 3]},
        fitness=float(sum(f.best_value for f in fits)),
        history=[f.history for f in fits],
        evaluations=sum(f.evaluations for f in fits),
        fit_time=time.perf_counter() - start,
        converged=all(f.converged for f in fits),
        scheme="single",
    )


def identify_multi(
    samples: TaskSamples,
    weights: np.ndarray | list[float] | None = None,
    seed: int = 0,
    **settings,
) -> GainFit:
    """Case 2: full ``M̄, C, G`` and ``X`` in one swarm (eqs. 16–17); ``weights`` ``w_i``
    (1 each by default); ``settings`` go to the PSO.
    """
    n = samples.q.shape[1]
    w = jnp.ones(n) if weights is None else jnp.asarray(weights, float)
    start = time.perf_counter()
    tau_max = np.abs(samples.torque).max(0)
    m_max = np.abs(samples.inertia).max(0)
    regressors = jnp.asarray(
        np.concatenate([samples.qdd, samples.qd, samples.q, np.ones((len(samples.q), 1))], 1)
    )
    target = jnp.asarray(samples.torque)

    def unpack(x):
        m, c, g = (
            x[..., j * n * n : (j + 1) * n * n].reshape(*x.shape[:-1], n, n) for j in range(3)
        )
        return m, c, g, x[..., 3 * n * n :]

    @jax.jit
    def fitness(x):
        m, c, g, xc = unpack(x)
        coefficients = jnp.concatenate([m, c, g, xc[..., None]], axis=-1)  # (P, n, 3n + 1)
        fitted = jnp.einsum("pij,sj->psi", coefficients, regressors)
        return jnp.sum(w * jnp.mean(jnp.abs(fitted - target[None]), axis=1), axis=-1)  # eq. 17

    m_box = 2.0 * m_max
    c_box = _scale(tau_max[:, None], np.abs(samples.qd).max(0)[None, :])
    g_box = _scale(tau_max[:, None], np.abs(samples.q).max(0)[None, :])
    high = np.concatenate([m_box.ravel(), c_box.ravel(), g_box.ravel(), 2.0 * tau_max])
    low = -high
    diagonal = np.arange(n) * (n + 1)
    low[diagonal] = 1e-6 * np.diagonal(m_max)  # a positive diagonal: M̄ must be invertible
    result = pso.minimize(fitness, low, high, seed=seed, **settings)
    m, c, g, xc = (np.asarray(a) for a in unpack(result.best))
    return GainFit(
        gain=m,
        auxiliary={"C": c, "G": g, "X": xc},
        fitness=result.best_value,
        history=[result.history],
        evaluations=result.evaluations,
        fit_time=time.perf_counter() - start,
        converged=result.converged,
        scheme="multi",
    )


def _lstsq_qr(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``argmin ‖a x − b‖₂`` by a reduced QR factorisation (``a`` of full column rank)."""
    q, r = np.linalg.qr(a)
    return scipy.linalg.solve_triangular(r, q.T @ b)


def check_rank(a: np.ndarray, what: str) -> None:
    """Raise ``FieldError("identification", ...)`` unless the regressors ``a`` (k, p) have
    full column rank ``p`` (numpy's SVD rank, its default tolerance): eq. 16 is then not
    identifiable by least squares on this task (a joint that never moves makes ``q_d`` a
    multiple of the constant column, ``q̇_d`` and ``q̈_d`` zero).
    """
    rank = int(np.linalg.matrix_rank(a))
    if rank < a.shape[1]:
        raise FieldError(
            "identification",
            f"{what}: the task's regressors have rank {rank} < {a.shape[1]} columns, so eq. 16 "
            "is not identifiable by least squares on this task (a joint that never moves, or "
            "motions that are multiples of each other)",
        )


def _regressors_single(samples: TaskSamples, i: int) -> np.ndarray:
    """Joint ``i``'s columns ``[q̈_d,i, q̇_d,i, q_d,i, 1]`` of eq. 16 (single-joint scheme)."""
    ones = np.ones(len(samples.q))
    return np.column_stack([samples.qdd[:, i], samples.qd[:, i], samples.q[:, i], ones])


def regressors_multi(samples: TaskSamples) -> np.ndarray:
    """The columns ``[q̈_d, q̇_d, q_d, 1]`` (k, 3n + 1) of eq. 16 (multi-joint scheme)."""
    ones = np.ones((len(samples.q), 1))
    return np.concatenate([samples.qdd, samples.qd, samples.q, ones], 1)


def least_squares(
    samples: TaskSamples,
    scheme: str = "single",
    bound: str = "eigenvalue",
    margin: float = EQ14_MARGIN,
) -> GainFit:
    """Eq. 16 fitted with eq. 15's (or 17's) lost bars read as a square: least squares.

    - ``"single"``: per joint ``i``, ``[M̄_i, C_i, G_i, X_i] = argmin Σ_s (τ_i(s) − τ*_i(s))²``
      under eq. 14, ``0 < M̄_i ≤ (2 − δ)ρ_i`` (``gain_bound``). The problem is convex; where
      the unconstrained minimiser's ``M̄_i`` leaves the box, ``M̄_i`` is held at the bound it
      crossed (``(2 − δ)ρ_i``, or ``1e-6`` of it as the swarm's lower edge) and the other
      three are refitted.
    - ``"multi"``: full ``M̄, C, G`` and ``X`` by unconstrained least squares on all joints
      (eq. 17 with equal weights; weights do not change a per-row least-squares fit).

    Solved by QR, not by the swarm: the exact minimiser, the oracle ``numpy.linalg.lstsq``
    checks in the tests. ``fitness`` is the mean squared residual summed over joints (N²·m²).

    Raises
    ------
    FieldError
        ``identification`` when the regressors are rank deficient (``check_rank``).
    """
    start = time.perf_counter()
    n = samples.q.shape[1]
    if scheme == "multi":
        a = regressors_multi(samples)
        check_rank(a, "multi-joint least squares on [q̈_d, q̇_d, q_d, 1]")
        coefficients = _lstsq_qr(a, samples.torque).T  # (n, 3n + 1)
        residual = samples.torque - a @ coefficients.T
        m, c, g = (coefficients[:, j * n : (j + 1) * n] for j in range(3))
        return GainFit(
            gain=m, auxiliary={"C": c, "G": g, "X": coefficients[:, 3 * n]},
            fitness=float(np.mean(residual**2, 0).sum()), history=[], evaluations=0,
            fit_time=time.perf_counter() - start, converged=True, scheme="multi",
        )  # fmt: skip
    cap = gain_bound(samples, bound, margin)
    rows, fitness = [], 0.0
    for i in range(n):
        a = _regressors_single(samples, i)
        check_rank(a, f"joint {i}'s least squares on [q̈_d, q̇_d, q_d, 1]")
        b = samples.torque[:, i]
        x = _lstsq_qr(a, b)
        held = np.clip(x[0], 1e-6 * cap[i], cap[i])
        if held != x[0]:  # eq. 14 active: M̄_i at its bound, the rest refitted
            x = np.concatenate([[held], _lstsq_qr(a[:, 1:], b - held * a[:, 0])])
        rows.append(x)
        fitness += float(np.mean((b - a @ x) ** 2))
    best = np.stack(rows)
    return GainFit(
        gain=np.diag(best[:, 0]),
        auxiliary={"C": np.diag(best[:, 1]), "G": np.diag(best[:, 2]), "X": best[:, 3]},
        fitness=fitness, history=[], evaluations=0, fit_time=time.perf_counter() - start,
        converged=True, scheme="single",
    )  # fmt: skip
