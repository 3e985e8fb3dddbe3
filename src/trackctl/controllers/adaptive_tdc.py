"""Time-delay control with an online-adapted diagonal gain M̄ (001_c1e28712b1a18749.txt §5's
baseline "adaptive time-delay control … through online adjustment of the control gain M̄",
its ref. [42]).

001 does not give [42]'s law, and no adaptive-TDC paper is in this project's library, so
the adaptation here is the classical normalised MIT rule (Whitaker 1958; Åström &
Wittenmark, *Adaptive Control*, 2nd ed., 1995, §5.2–5.3) applied to the gain of eq. 6, and
named as such. Per joint ``i``, with the injected acceleration ``u = q̈_d + K_v ė + K_p e``
of eq. 6 and the measured acceleration ``q̈`` (central difference, as in
``TimeDelayControl``):

- the *miss* of the last period is ``ξ_i = u_i(t − L) − q̈_i(t − L)``: what eq. 7 asks to
  be zero;
- the sensitivity of ``q̈_i(t − L)`` to ``M̄_i`` is, from eq. 6 with ``M q̈ ≈ τ − N``,
  proportional to ``φ_i = u_i(t − L) − q̈_i(t − 2L)``, the acceleration increment that
  period asked for;
- the gradient step on ``ξ_i² / 2``, normalised (§5.3) so that its size does not depend on
  the excitation, and projected onto ``[M̄_min, M̄_max]``:

      M̄_i ← clip(M̄_i + γ_i T ξ_i φ_i / (1 + φ_i² / φ₀²) / φ₀², M̄_min,i, M̄_max,i)

  with ``φ₀`` (rad/s²) the normalising acceleration scale.

*Noise.* ``ξ`` and ``φ`` are built from overlapping samples: both central differences use
``q(t − L)`` and ``q(t − 2L)``. With white position noise of standard deviation ``σ`` their
noise parts correlate, ``E[q̈(t − L) q̈(t − 2L)] = −4σ²/L⁴``, which enters ``ξφ`` whatever
``M̄`` is: at σ = 1e-5 rad and L = 2 ms that is −25 (rad/s²)², against ``φ₀² = 1``, and the
noise acceleration itself has a standard deviation of ``√6 σ/L² ≈ 6`` rad/s². On the 001
circle (``industrial-tdc-circle``, seed 0) the update diverges with the scenarios' noise at
``γ = 0.5``, ``2`` and ``10`` /s and stays stable without it (where it still tracks worse
than ``γ = 0``). The law is kept as the MIT rule states it; the noise-free case is a
sensitivity case of the 001 scenarios.

The torque is eq. 6 with the current ``M̄``: the adapted diagonal plus fixed off-diagonal
``coupling`` terms (the start gain's, zero for a diagonal start). Eq. 8 is a condition on
the spectral radius of ``I − M⁻¹M̄`` (``trackctl.identification.tdc_stability``): a
diagonal ``M̄`` meets it when it is small enough, a full one keeps more margin on an arm
whose joints couple strongly. The starting gain (``gain`` times ``scale``), the bounds and
the rate come from the scenario.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.controllers.errors import joint_errors, measured_joints
from trackctl.controllers.tdc import TDCPreload, central_acceleration, scaled_gains, within
from trackctl.core.params import Param, param, require
from trackctl.core.types import Measurement, Reference


class AdaptiveTDCState(eqx.Module):
    """``M̄`` diagonal, last command, last injection ``u(t − L)``, positions ``q(t − L)``,
    ``q(t − 2L)``, ``q(t − 3L)``, and the periods seen.
    """

    gain: jax.Array
    tau: jax.Array
    u_prev: jax.Array
    q1: jax.Array
    q2: jax.Array
    q3: jax.Array
    count: jax.Array


class AdaptiveTDC(eqx.Module):
    """Eq. 6 with a diagonal ``M̄`` adapted by the normalised MIT rule.

    Attributes
    ----------
    coupling : jax.Array, shape (n, n)
        Fixed off-diagonal part of ``M̄`` (kg·m², zero diagonal).
    initial_gain : jax.Array, shape (n,)
        Starting ``M̄`` diagonal (kg·m²).
    low, high : jax.Array, shape (n,)
        Projection bounds of ``M̄`` (kg·m²), ``0 < low ≤ high``.
    rate : jax.Array, shape (n,)
        Adaptation rate ``γ`` (kg·m²/s).
    scale : jax.Array
        Normalising acceleration ``φ₀`` (rad/s²).
    kp, kv : jax.Array, shape (n,)
        ``K_p`` (1/s²), ``K_v`` (1/s).
    sample_time : jax.Array
        ``L = T`` (s).
    preload : TDCPreload or None
        How it starts (None: ``TDCPreload.cold``).
    torque_limit : jax.Array or None, shape (n,)
        The drive's limit (N·m): ``τ(t − L)`` is the command clipped to it, the torque
        applied; None: the command as computed.
    """

    coupling: Param = param()
    initial_gain: Param = param()
    low: Param = param()
    high: Param = param()
    rate: Param = param()
    scale: Param = param()
    kp: Param = param()
    kv: Param = param()
    sample_time: Param = param()
    preload: TDCPreload | None = None
    torque_limit: Param | None = None

    @classmethod
    def design(
        cls,
        gain: jax.Array,
        kp: jax.Array,
        kv: jax.Array,
        sample_time: float,
        *,
        scale: float | jax.Array = 1.0,
        bounds: tuple[float, float] | jax.Array = (0.2, 5.0),
        rate: float = 1.0,
        acceleration_scale: float = 1.0,
        kp_scale: float | jax.Array = 1.0,
        kv_scale: float | jax.Array = 1.0,
        preload: TDCPreload | None = None,
        torque_limit: jax.Array | None = None,
    ) -> AdaptiveTDC:
        """Adaptive TDC starting from ``M̄ = scale · gain`` (n, n; kg·m²; ``scale``
        dimensionless, a tuned design input): its diagonal adapts within
        ``bounds`` = [low, high] factors of the start, at ``rate`` times the start per second,
        normalised by ``acceleration_scale`` φ₀ (rad/s²); the off-diagonal part stays.
        The injected error dynamics are ``K_p = kp_scale · kp`` (1/s²) and
        ``K_v = kv_scale · kv`` (1/s) (``kp_scale``, ``kv_scale`` dimensionless, default 1:
        design inputs a tuning swarm moves); ``preload`` how it starts (None:
        ``TDCPreload.cold``; servoing, it adapts from the first period); ``torque_limit``
        the drive's limit per joint (N·m), to which the held ``τ(t − L)`` is clipped (None:
        the command as computed; the update's ``u(t − L)`` is the injection either way).

        Raises
        ------
        FieldError
            On ``bounds`` unless they bracket 1, on ``gain`` unless its diagonal is positive.
        """
        require("scale", jnp.asarray(scale) > 0, f"must be positive, got {scale}")
        gain, kp, kv = scaled_gains(gain, kp, kv, scale, kp_scale, kv_scale)
        low, high = bounds[0], bounds[1]
        require(
            "bounds",
            (low <= 1.0) & (high >= 1.0),
            f"must bracket 1 (the start), got {list(bounds)}",
        )
        start = jnp.diagonal(gain)
        require("gain", start > 0, "the adapted M̄ diagonal must start positive")
        return cls(
            coupling=gain - jnp.diag(start),
            initial_gain=start,
            low=low * start,
            high=high * start,
            rate=rate * start,
            scale=acceleration_scale,
            kp=kp,
            kv=kv,
            sample_time=sample_time,
            preload=preload,
            torque_limit=torque_limit,
        )

    def init(self, key: jax.Array) -> AdaptiveTDCState:
        """Initial state (``Controller.init``): empty (the count at 0), or preloaded on the
        reference, ``u(t − L) = q̈_d`` as when tracking it exactly (the count at 3: the delay
        estimate and the adaptation run from the first period).
        """
        zero = jnp.zeros_like(self.kp)
        start, ts = TDCPreload.given(self.preload, zero.shape[0]), self.sample_time
        return AdaptiveTDCState(
            self.initial_gain,
            zero + start.on(start.torque),
            zero + start.on(start.acc),
            zero + start.on(start.position(1, ts)),
            zero + start.on(start.position(2, ts)),
            zero + start.on(start.position(3, ts)),
            start.count(3),
        )

    def step(self, state: AdaptiveTDCState, obs: Measurement, ref: Reference):
        """One control period: the new state and the command (``Controller.step``)."""
        n = ref.pos.shape[0]
        q, _ = measured_joints(obs, n)
        c = state.count
        q1 = jnp.where(c == 0, q, state.q1)
        q2 = jnp.where(c <= 1, q1, state.q2)
        q3 = jnp.where(c <= 2, q2, state.q3)
        acc1 = central_acceleration(q, q1, q2, self.sample_time)  # q̈(t − L)
        acc2 = central_acceleration(q1, q2, q3, self.sample_time)  # q̈(t − 2L)
        miss = state.u_prev - acc1
        phi = state.u_prev - acc2
        phi0 = self.scale
        step = self.rate * self.sample_time * miss * phi / (phi0**2 + phi**2)
        adapting = c >= 3
        gain = jnp.clip(state.gain + jnp.where(adapting, step, 0.0), self.low, self.high)
        e, ed = joint_errors(obs, ref)
        u = ref.acc + self.kv * ed + self.kp * e
        ready = c >= 2
        m_bar = self.coupling + jnp.diag(gain)
        tau = m_bar @ u + jnp.where(ready, state.tau - m_bar @ acc1, 0.0)
        held = within(tau, self.torque_limit)
        return AdaptiveTDCState(gain, held, u, q, q1, q2, c + 1), tau

    def final_indices(self, state: AdaptiveTDCState, plant: object) -> dict[str, jax.Array]:
        """``gain_change``: the adapted diagonal's mean ratio to its start at the end of the run,
        less 1, and ``gain_ratio_min``: its smallest ratio (``FinalIndices``; dimensionless).
        """
        ratio = state.gain / self.initial_gain
        return {"gain_change": jnp.mean(ratio) - 1.0, "gain_ratio_min": jnp.min(ratio)}
