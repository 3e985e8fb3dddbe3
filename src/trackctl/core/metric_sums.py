"""Tracking indices accumulated inside the loop, so a batch of runs needs no traces.

``trackctl.metrics`` computes the indices from a recorded ``Trace`` (numpy, on the host).
Campaigns and tuning run thousands of loops with ``record=False``; there the loop carries
``MetricSums`` and ``finish`` turns them into the same indices, as JAX arrays (vmappable and
differentiable). The definitions are those of ``trackctl.metrics``; with ``N`` periods:

- ``rms``         sqrt(Σ e² / N), composite sqrt(Σ ‖e‖² / N)
- ``max``         max |e|, composite max ‖e‖
- ``mean``        Σ |e| / N, composite Σ ‖e‖ / N
- ``std``         sqrt(Σ e² / N − (Σ e / N)²), composite the root-sum-square of the channels
- ``final_max``   max |e| over periods ``k >= final_from``, composite max ‖e‖ there
- ``control_rms`` sqrt(Σ u² / N), composite sqrt(Σ ‖u‖² / N)
- ``chattering``  sqrt(Σ Δu² / (N − 1)) / control_rms, composite with ‖Δu‖ and ‖u‖

``tests/test_metric_sums.py`` checks that these equal ``trackctl.metrics`` on recorded traces.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from trackctl.metrics import final_window_mask


class MetricSums(NamedTuple):
    """Running sums over the valid periods of one run (channel axis last).

    ``u_prev`` is the previous period's applied input, for ``Δu``.
    """

    count: jax.Array
    error_sum: jax.Array
    error_sq_sum: jax.Array
    error_abs_sum: jax.Array
    error_abs_max: jax.Array
    norm_sum: jax.Array
    norm_max: jax.Array
    final_abs_max: jax.Array
    final_norm_max: jax.Array
    command_sq_sum: jax.Array
    delta_sq_sum: jax.Array
    u_prev: jax.Array


def zeros(n_tracked: int, n_input: int) -> MetricSums:
    """Sums before the first period."""
    e = jnp.zeros(n_tracked)
    u = jnp.zeros(n_input)
    scalar = jnp.zeros(())
    return MetricSums(scalar, e, e, e, e, scalar, scalar, e, scalar, u, u, u)


def update(
    sums: MetricSums, error: jax.Array, command: jax.Array, valid: jax.Array, in_final: jax.Array
) -> MetricSums:
    """Add one period's tracking error ``error`` (n_tracked,) and applied input ``command``.

    Periods with ``valid`` false (after a divergence) add nothing; ``in_final`` marks the
    periods of the final window.
    """
    zero = jnp.zeros_like(error)
    e = jnp.where(valid, error, zero)
    abs_e = jnp.abs(e)
    norm = jnp.sqrt(jnp.sum(e**2))
    first = sums.count == 0
    du = jnp.where(valid & jnp.logical_not(first), command - sums.u_prev, 0.0)
    final = valid & in_final
    return MetricSums(
        count=sums.count + valid,
        error_sum=sums.error_sum + e,
        error_sq_sum=sums.error_sq_sum + e**2,
        error_abs_sum=sums.error_abs_sum + abs_e,
        error_abs_max=jnp.maximum(sums.error_abs_max, abs_e),
        norm_sum=sums.norm_sum + norm,
        norm_max=jnp.maximum(sums.norm_max, norm),
        final_abs_max=jnp.maximum(sums.final_abs_max, jnp.where(final, abs_e, 0.0)),
        final_norm_max=jnp.maximum(sums.final_norm_max, jnp.where(final, norm, 0.0)),
        command_sq_sum=sums.command_sq_sum + jnp.where(valid, command**2, 0.0),
        delta_sq_sum=sums.delta_sq_sum + du**2,
        u_prev=jnp.where(valid, command, sums.u_prev),
    )


def _safe_sqrt(x: jax.Array) -> jax.Array:
    """``sqrt`` with a finite gradient at 0 (a channel with no error or no input)."""
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def _ratio(num: jax.Array, den: jax.Array) -> jax.Array:
    return jnp.where(den > 0, num / jnp.where(den > 0, den, 1.0), 0.0)


def finish(sums: MetricSums) -> tuple[dict[str, jax.Array], dict[str, dict[str, jax.Array]]]:
    """The composite and per-channel indices of ``sums`` (leading batch axes allowed).

    Returns
    -------
    composite : dict
        One array per key of ``trackctl.metrics.METRIC_KEYS``, in that order.
    per_channel : dict
        ``{"error": {key: (..., n_tracked)}, "command": {key: (..., n_input)}}``.
    """
    n = sums.count[..., None]
    mean_e = sums.error_sum / n
    mean_sq = sums.error_sq_sum / n
    var = jnp.maximum(mean_sq - mean_e**2, 0.0)
    u_ms = sums.command_sq_sum / n
    du_ms = sums.delta_sq_sum / jnp.maximum(n - 1, 1)
    per_error = {
        "rms": _safe_sqrt(mean_sq),
        "max": sums.error_abs_max,
        "mean": sums.error_abs_sum / n,
        "std": _safe_sqrt(var),
        "final_max": sums.final_abs_max,
    }
    per_command = {
        "control_rms": _safe_sqrt(u_ms),
        "chattering": _ratio(_safe_sqrt(du_ms), _safe_sqrt(u_ms)),
    }
    l2u = _safe_sqrt(jnp.sum(u_ms, axis=-1))
    composite = {
        "rms": _safe_sqrt(jnp.sum(mean_sq, axis=-1)),
        "max": sums.norm_max,
        "mean": sums.norm_sum / sums.count,
        "std": _safe_sqrt(jnp.sum(var, axis=-1)),
        "final_max": sums.final_norm_max,
        "control_rms": l2u,
        "chattering": _ratio(_safe_sqrt(jnp.sum(du_ms, axis=-1)), l2u),
    }
    return composite, {"error": per_error, "command": per_command}


def final_from(n_periods: int, sample_time: float, final_window: float) -> int:
    """First period of the final window, chosen exactly as ``trackctl.metrics`` does."""
    return int(np.argmax(final_window_mask(np.arange(n_periods) * sample_time, final_window)))
