"""Time-delay control (001_c1e28712b1a18749.txt §2, eq. 6; Hsia's formulation, eqs. 2–5).

The manipulator ``τ = M(q) q̈ + V q̇ + G + F`` is written ``τ = M̄ q̈ + N`` (eq. 2) with a
constant gain matrix ``M̄`` and ``N`` holding everything else. Over one sampling period
``L = Ts``, ``N(t) ≈ N(t − L) = τ(t − L) − M̄ q̈(t − L)`` (eqs. 4–5), so (eq. 6)

    τ(t) = M̄ (q̈_d + K_v ė + K_p e)(t) + τ(t − L) − M̄ q̈(t − L)

and the error obeys ``ë + K_v ė + K_p e = ε`` with ``ε = M̄⁻¹ (N(t − L) − N(t))`` (eq. 7),
small for small ``L`` when ``‖I − M⁻¹ M̄‖ < 1`` (eq. 8, in no norm 001 names): in the norm
weighted by ``M̄^½`` (our choice) and for a symmetric positive definite ``M̄`` that is the
spectral radius ``ρ(I − M⁻¹M̄) < 1``, computed along a task by
``trackctl.identification.tdc_stability`` (whose docstring says what it does and does not
imply). The delayed acceleration comes from
the measured positions by the central difference 001 quotes (Wang et al., its ref. [30]):
``q̈(t − L) = (q(t) − 2 q(t − L) + q(t − 2L)) / L²``. ``τ(t − L)`` is the controller's own
last command; with a ``torque_limit`` (the drive's, N·m) it holds that command clipped to the
limit, the torque the saturated drive applied, which eqs. 4–5 assume, not a command the plant
never received (without one, a saturating drive leaves the held command winding up). The
command itself goes out unclipped, so what the law asked for stays visible beside what the
drive gave.

*Start-up (not in 001):* cold (``preload`` None), the position history starts filled with
the first measurement and the last command with zero, so the first two periods run without
the delay estimate; preloaded (a ``TDCPreload``), the controller starts as one that was
already servoing along the reference: ``τ(t − L)`` the torque the machine needed there and
the history on the reference, so the delay estimate runs from the first period.
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.controllers.errors import joint_errors, measured_joints
from trackctl.core.params import Param, bool_param, param
from trackctl.core.types import Measurement, Reference
from trackctl.errors import FieldError


def gain_matrix(gain: jax.Array, n: int, scale: float = 1.0) -> jax.Array:
    """``M̄`` (n, n; kg·m²) from one value per joint (diagonal) or a full matrix, times
    ``scale`` (001's 0.8 M̄, 1.2 M̄).

    Raises
    ------
    FieldError
        On ``gain`` for a wrong shape or a singular matrix (001 eq. 8 needs M̄⁻¹).
    """
    gain = jnp.asarray(gain, dtype=jnp.float64)
    if gain.ndim == 1:
        if gain.shape != (n,):
            raise FieldError("gain", f"expected {n} values (one per joint), got {gain.size}")
        gain = jnp.diag(gain)
    if gain.shape != (n, n):
        raise FieldError("gain", f"expected {n} values or an {n}×{n} matrix, got {gain.shape}")
    if not isinstance(gain, jax.core.Tracer) and np.linalg.matrix_rank(np.asarray(gain)) < n:
        raise FieldError("gain", "M̄ must be invertible (001 eq. 8)")
    return scale * gain


def task_mean_inertia(
    model: Any, trajectory: Any, sample_time: float, duration: float
) -> jax.Array:
    """The nominal ``M(q_d(s))`` averaged over the task's first ``duration`` s, sampled every
    ``sample_time`` (kg·m²): a full ``M̄`` that keeps the joints' coupling.
    """
    times = jnp.arange(int(round(duration / sample_time)) + 1) * sample_time
    positions = jax.vmap(lambda t: trajectory.reference(t).pos)(times)
    return jax.vmap(model.mass_matrix)(positions).mean(0)


def scaled_gains(
    gain, kp, kv, scale=1.0, kp_scale=1.0, kv_scale=1.0
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``(scale · M̄, kp_scale · K_p, kv_scale · K_v)`` in float64: a time-delay controller's
    gain (kg·m²) and injected error dynamics (1/s², 1/s) times their dimensionless factors.
    """

    def times(factor, value):
        return jnp.asarray(factor, dtype=jnp.float64) * jnp.asarray(value, dtype=jnp.float64)

    return times(scale, gain), times(kp_scale, kp), times(kv_scale, kv)


class TDCPreload(eqx.Module):
    """How a time-delay controller starts. Servoing: as one that was already servoing along
    the reference at ``t = 0``, with its last command and the reference's start, from which
    the past samples it holds are extrapolated (``q_d(−kL) ≈ q_d − kL q̇_d + (kL)²/2 q̈_d``,
    exact to O(L³)). Not servoing (``cold``): empty, every value ignored. Both are leaves,
    so a cold and a preloaded controller share one compiled loop.

    Attributes
    ----------
    torque : jax.Array, shape (n,)
        ``τ(t − L)`` (N·m): the torque the machine needed on the reference's start.
    pos, vel, acc : jax.Array, shape (n,)
        ``q_d(0)`` (rad), ``q̇_d(0)`` (rad/s), ``q̈_d(0)`` (rad/s²).
    servoing : jax.Array
        Whether the controller starts preloaded (bool).
    """

    torque: Param = param()
    pos: Param = param()
    vel: Param = param()
    acc: Param = param()
    servoing: Param = bool_param()

    @classmethod
    def cold(cls, n: int) -> TDCPreload:
        """An empty start for ``n`` joints (not servoing)."""
        zero = np.zeros(n)
        return cls(torque=zero, pos=zero, vel=zero, acc=zero, servoing=False)

    @classmethod
    def given(cls, preload: TDCPreload | None, n: int) -> TDCPreload:
        """``preload``, or the cold start for ``n`` joints where it is None."""
        return cls.cold(n) if preload is None else preload

    @classmethod
    def hold(cls, torque: Any, pos: Any, vel: Any, acc: Any) -> TDCPreload:
        """A start already servoing: ``torque`` (N·m) on the reference's ``pos`` (rad),
        ``vel`` (rad/s) and ``acc`` (rad/s²) at ``t = 0``.
        """
        return cls(torque=torque, pos=pos, vel=vel, acc=acc, servoing=True)

    def on(self, value: jax.Array) -> jax.Array:
        """``value`` where servoing, else zero."""
        return jnp.where(self.servoing, value, jnp.zeros_like(value))

    def count(self, periods: int) -> jax.Array:
        """The periods a controller counts as seen at its start: ``periods`` where servoing,
        else 0 (int32).
        """
        return jnp.where(self.servoing, periods, 0).astype(jnp.int32)

    def position(self, periods: int, sample_time: jax.Array) -> jax.Array:
        """``q_d(−periods · L)`` (rad), by the second-order Taylor expansion at ``t = 0``."""
        h = periods * sample_time
        return self.pos - h * self.vel + 0.5 * h**2 * self.acc

    def velocity(self, periods: int, sample_time: jax.Array) -> jax.Array:
        """``q̇_d(−periods · L)`` (rad/s), by the first-order Taylor expansion at ``t = 0``."""
        return self.vel - periods * sample_time * self.acc


def within(tau: jax.Array, limit: jax.Array | None) -> jax.Array:
    """``τ`` clipped to ``[−limit, limit]`` (N·m) per joint, or ``τ`` where ``limit`` is None:
    the torque a saturated drive applies, the one a time-delay controller holds as
    ``τ(t − L)``.
    """
    return tau if limit is None else jnp.clip(tau, -limit, limit)


def central_acceleration(q, q1, q2, sample_time) -> jax.Array:
    """``q̈(t − L)`` from ``q(t), q(t − L), q(t − 2L)``: ``(q − 2 q₁ + q₂) / L²``."""
    return (q - 2.0 * q1 + q2) / sample_time**2


class TimeDelayControl(eqx.Module):
    """001 eq. 6 with ``L = Ts``.

    Attributes
    ----------
    gain : jax.Array, shape (n, n)
        ``M̄`` (kg·m² for revolute joints): the control gain matrix.
    kp, kv : jax.Array, shape (n,)
        Injected error dynamics ``K_p`` (1/s²) and ``K_v`` (1/s).
    sample_time : jax.Array
        ``L = Ts`` (s).
    preload : TDCPreload or None
        How it starts (None: ``TDCPreload.cold``).
    torque_limit : jax.Array or None, shape (n,)
        The drive's limit (N·m): ``τ(t − L)`` is the command clipped to it, the torque
        applied; None: the command as computed.
    """

    gain: Param = param()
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
        kp_scale: float | jax.Array = 1.0,
        kv_scale: float | jax.Array = 1.0,
        preload: TDCPreload | None = None,
        torque_limit: jax.Array | None = None,
    ) -> TimeDelayControl:
        """Eq. 6 with ``M̄ = scale · gain`` (n, n; kg·m²), ``K_p = kp_scale · kp`` (1/s²) and
        ``K_v = kv_scale · kv`` (1/s); ``scale``, ``kp_scale``, ``kv_scale`` are dimensionless
        factors (default 1, the table's own values), design inputs a tuning swarm moves;
        ``preload`` how it starts (None: ``TDCPreload.cold``); ``torque_limit`` the drive's
        limit per joint (N·m), to which the held ``τ(t − L)`` is clipped (None: the command as
        computed). Traceable.
        """
        gain, kp, kv = scaled_gains(gain, kp, kv, scale, kp_scale, kv_scale)
        return cls(
            gain=gain,
            kp=kp,
            kv=kv,
            sample_time=sample_time,
            preload=preload,
            torque_limit=torque_limit,
        )

    def init(self, key: jax.Array):
        """``(τ(t − L), q(t − L), q(t − 2L), periods seen)``: empty (the count at 0), or
        preloaded on the reference (the count at 2, the delay estimate ready).
        """
        n = self.kp.shape[0]
        zero = jnp.zeros(n)
        start, ts = TDCPreload.given(self.preload, n), self.sample_time
        return (
            zero + start.on(start.torque),
            zero + start.on(start.position(1, ts)),
            zero + start.on(start.position(2, ts)),
            start.count(2),
        )

    def step(self, state, obs: Measurement, ref: Reference):
        """One control period: the new state and the command (``Controller.step``)."""
        tau_prev, q1, q2, count = state
        n = ref.pos.shape[0]
        q, _ = measured_joints(obs, n)
        q1 = jnp.where(count == 0, q, q1)
        q2 = jnp.where(count <= 1, q1, q2)
        e, ed = joint_errors(obs, ref)
        injection = ref.acc + self.kv * ed + self.kp * e
        estimate = tau_prev - (
            self.gain * central_acceleration(q, q1, q2, self.sample_time)[None, :]
        ).sum(-1)
        ready = count >= 2
        tau = (self.gain * injection[None, :]).sum(-1) + jnp.where(ready, estimate, 0.0)
        return (within(tau, self.torque_limit), q, q1, count + 1), tau
