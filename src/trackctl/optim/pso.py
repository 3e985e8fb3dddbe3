"""Particle swarm optimisation in a box, the whole swarm evaluated in one call.

The global-best PSO of Kennedy & Eberhart with inertia weight (Shi & Eberhart 1998), as
001_c1e28712b1a18749.txt §3.2 uses it: for particle i in iteration k,

    v_i ← w v_i + c1 r1 (p_i − x_i) + c2 r2 (g − x_i),    x_i ← clip(x_i + v_i, low, high)

with r1, r2 ~ U(0, 1) per coordinate, p_i the particle's best position and g the swarm's.
Velocities are clipped to the box width. The defaults are 001's: 30 particles, 200
iterations, w = 0.7, c1 = c2 = 1.5, stopping when the best fitness changes by less than
1e-5 for 20 iterations in a row. A non-finite fitness (an unstable closed loop) counts as
+inf. ``fitness`` takes all particles at once, so a swarm of closed loops is one vmapped
batch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PSOResult:
    """Best position and fitness, the best fitness after each iteration, the count of
    fitness evaluations (particles × iterations, the initial swarm included), and each
    particle's own best position (particles, n) and fitness (particles,).
    """

    best: np.ndarray
    best_value: float
    history: list[float]
    evaluations: int
    converged: bool
    personal_best: np.ndarray
    personal_value: np.ndarray


def minimize(
    fitness: Callable[[np.ndarray], np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
    *,
    seed: int = 0,
    particles: int = 30,
    iterations: int = 200,
    w: float = 0.7,
    c1: float = 1.5,
    c2: float = 1.5,
    tol: float = 1e-5,
    patience: int = 20,
    initial: np.ndarray | None = None,
) -> PSOResult:
    """Minimise ``fitness`` over the box ``[low, high]``.

    Parameters
    ----------
    fitness : callable
        ``(particles, n) -> (particles,)``.
    low, high : np.ndarray, shape (n,)
        Bounds of the box.
    seed : int
        Seeds the initial swarm (uniform in the box) and the random factors.
    particles, iterations, w, c1, c2, tol, patience
        Swarm size, iteration limit, inertia, cognitive and social factors, and the
        stopping rule (best fitness changes by less than ``tol`` for ``patience``
        iterations).
    initial : np.ndarray, shape (n,), optional
        A position placed in the initial swarm (e.g. the current gains).
    """
    low = np.asarray(low, dtype=float)
    high = np.asarray(high, dtype=float)
    if low.shape != high.shape or np.any(high < low):
        raise ValueError(f"PSO needs low <= high of one shape, got {low} and {high}")
    rng = np.random.default_rng(seed)
    width = high - low
    x = low + rng.uniform(size=(particles, low.size)) * width
    if initial is not None:
        x[0] = np.clip(initial, low, high)
    v = np.zeros_like(x)

    def evaluate(positions: np.ndarray) -> np.ndarray:
        values = np.asarray(fitness(positions), dtype=float)
        return np.where(np.isfinite(values), values, np.inf)

    f = evaluate(x)
    p, pf = x.copy(), f.copy()
    g = int(np.argmin(pf))
    history = [float(pf[g])]
    evaluations = particles
    still = 0
    converged = False
    for _ in range(iterations):
        r1, r2 = rng.uniform(size=(2, *x.shape))
        v = w * v + c1 * r1 * (p - x) + c2 * r2 * (p[g] - x)
        v = np.clip(v, -width, width)
        x = np.clip(x + v, low, high)
        f = evaluate(x)
        evaluations += particles
        better = f < pf
        p[better], pf[better] = x[better], f[better]
        g = int(np.argmin(pf))
        history.append(float(pf[g]))
        still = still + 1 if abs(history[-2] - history[-1]) < tol else 0
        if still >= patience:
            converged = True
            break
    return PSOResult(
        best=p[g].copy(),
        best_value=float(pf[g]),
        history=history,
        evaluations=evaluations,
        converged=converged,
        personal_best=p.copy(),
        personal_value=pf.copy(),
    )
