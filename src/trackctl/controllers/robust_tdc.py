"""Robust time-delay control on the improved state observer (001_c1e28712b1a18749.txt §4).

Only joint positions are measured, corrupted by noise ``W``. Per joint (all matrices are
diagonal across joints, so everything below is elementwise):

**Model-reference observer** (eqs. 20–23). The reference model is the injected error
dynamics of eq. 7, ``ẋ_d − ẋ = A_m (x_d − x)`` with ``A_m = [[0, I], [−K_p, −K_v]]``; the
observer adds output injection with ``F = [F_1, F_2]`` (eq. 22), giving eq. 23:

    ż₁ = z₂ + F₁ (z₁ − q)
    ż₂ = q̈_d − K_v (z₂ − q̇_d) − K_p (z₁ − q_d) + F₂ (z₁ − q)

discretised by forward Euler as eq. 25 does. 001 prints no ``F``; ours places the
observer error's poles (``[[F₁, 1], [F₂ − K_p, −K_v]]``) at a double ``−ω_o``:
``F₁ = K_v − 2ω_o``, ``F₂ = K_p − F₁ K_v − ω_o²``.

**Kalman filter with AR(1)-augmented colored noise** (eqs. 24–27). The observer's state
equation (eq. 24) in Euler form (eq. 25), with the noise ``W[k+1] = α W[k] + η[k]``
(eq. 26) appended as a state (eq. 27):

    [z₁; z₂; W][k+1] = [[1, T, 0], [0, 1, 0], [0, 0, α]] [z₁; z₂; W][k]
                       + [0; T; 0] ż₂[k] + [0; 0; 1] η[k]

and the measurement ``q_m = z₁ + W (+ white noise)``. The filtered ``ẑ = [ẑ₁, ẑ₂]`` is
taken as the state ``x = [q, q̇]``. (*Our reading:* eq. 27 prints no process noise on
``z``; a filter with none would ignore the measurement once converged, so ``z₁, z₂`` get
small process noises ``process_std``, a tuning choice stated in each scenario.)

**Control law** (eq. 28):

    τ(t) = M̄ (q̈_d + K_v (q̇_d − ẑ₂) + K_p (q_d − ẑ₁)) + τ(t − L) − M̄ ż̂₂(t − L)

with ``L = T`` and ``ż̂₂(t − L) = (ẑ₂(t) − ẑ₂(t − L)) / T``, the forward-Euler derivative
of eq. 25 at ``t − L``. As in ``TimeDelayControl`` a cold start runs the first two
periods without the delay estimate, the observer and the filter starting at rest on the
first measurement; preloaded (a ``TDCPreload``), they start on the reference's position
and velocity, ``τ(t − L)`` at the torque the machine needed there, and the delay estimate
runs from the first period. With a ``torque_limit`` (the drive's, N·m) the held ``τ(t − L)``
is the command clipped to it, the torque applied (``trackctl.controllers.tdc.within``); the
command goes out unclipped.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.controllers.tdc import TDCPreload, scaled_gains, within
from trackctl.core.params import Param, param
from trackctl.core.types import Measurement, Reference


class RobustTDCState(eqx.Module):
    """Observer ``z`` (2, n), filter estimate ``x`` (3, n) and covariance ``P`` (n, 3, 3),
    last command ``τ(t − L)``, last filtered velocity ``ẑ₂(t − L)``, periods seen.
    """

    z: jax.Array
    x: jax.Array
    P: jax.Array
    tau: jax.Array
    z2_prev: jax.Array
    count: jax.Array


class RobustTDC(eqx.Module):
    """001 eq. 28 on the observer of eqs. 20–23 and the filter of eqs. 24–27.

    Attributes
    ----------
    gain : jax.Array, shape (n, n)
        ``M̄`` (kg·m²).
    kp, kv : jax.Array, shape (n,)
        ``K_p`` (1/s²), ``K_v`` (1/s): injected error dynamics and reference model.
    f1, f2 : jax.Array, shape (n,)
        Observer output-injection gains ``F₁`` (1/s), ``F₂`` (1/s²).
    alpha : jax.Array, shape (n,)
        AR(1) coefficient of the colored measurement noise (eq. 26).
    noise_std : jax.Array, shape (n,)
        Standard deviation ``σ`` of the AR(1) driving noise ``η`` (rad).
    white_std : jax.Array, shape (n,)
        Standard deviation of white measurement noise on top (rad).
    process_std : jax.Array, shape (2,)
        Process-noise standard deviations of ``z₁`` (rad) and ``z₂`` (rad/s) per period.
    sample_time : jax.Array
        ``T = L`` (s).
    preload : TDCPreload or None
        How it starts (None: ``TDCPreload.cold``).
    torque_limit : jax.Array or None, shape (n,)
        The drive's limit (N·m): ``τ(t − L)`` is the command clipped to it, the torque
        applied; None: the command as computed.
    """

    gain: Param = param()
    kp: Param = param()
    kv: Param = param()
    f1: Param = param()
    f2: Param = param()
    alpha: Param = param()
    noise_std: Param = param()
    white_std: Param = param()
    process_std: Param = param()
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
        observer_bandwidth: float = 50.0,
        noise_alpha: float = 0.8,
        noise_std: float = 1e-4,
        white_std: float = 0.0,
        process_std: tuple[float, float] | jax.Array = (1e-6, 1e-1),
        scale: float | jax.Array = 1.0,
        kp_scale: float | jax.Array = 1.0,
        kv_scale: float | jax.Array = 1.0,
        preload: TDCPreload | None = None,
        torque_limit: jax.Array | None = None,
    ) -> RobustTDC:
        """Eq. 28 with gain ``M̄ = scale · gain`` (n, n; kg·m²), ``K_p = kp_scale · kp``
        (1/s²) and ``K_v = kv_scale · kv`` (1/s) (``scale``, ``kp_scale``, ``kv_scale``
        dimensionless, default 1: design inputs a tuning swarm moves), the observer's poles
        at a double ``−observer_bandwidth`` (rad/s): ``F₁ = K_v − 2ω_o``,
        ``F₂ = K_p − F₁K_v − ω_o²`` (with the scaled ``K_p``, ``K_v``), and the noise model
        the filter assumes: AR(1)
        ``noise_alpha`` and ``noise_std`` (rad), ``white_std`` (rad), process noises
        ``process_std`` of z₁ (rad) and z₂ (rad/s) per period; ``preload`` how it starts
        (None: ``TDCPreload.cold``); ``torque_limit`` the drive's limit per joint (N·m), to
        which the held ``τ(t − L)`` is clipped (None: the command as computed). Traceable.
        """
        gain, kp, kv = scaled_gains(gain, kp, kv, scale, kp_scale, kv_scale)
        w = observer_bandwidth
        f1 = kv - 2.0 * w
        n = kp.shape[0]
        return cls(
            gain=gain,
            kp=kp,
            kv=kv,
            f1=f1,
            f2=kp - f1 * kv - w**2,
            alpha=jnp.full(n, noise_alpha),
            noise_std=jnp.full(n, noise_std),
            white_std=jnp.full(n, white_std),
            process_std=jnp.asarray(process_std, dtype=jnp.float64),
            sample_time=sample_time,
            preload=preload,
            torque_limit=torque_limit,
        )

    def init(self, key: jax.Array) -> RobustTDCState:
        """Initial state (``Controller.init``): empty (the count at 0; the first period
        starts the observer and the filter on its measurement), or preloaded on the
        reference (the count at 2).
        """
        n = self.kp.shape[0]
        zero = jnp.zeros(n)
        stationary = self.noise_std**2 / (1.0 - self.alpha**2)
        P = jnp.zeros((n, 3, 3)).at[:, 2, 2].set(stationary)
        start, ts = TDCPreload.given(self.preload, n), self.sample_time
        pos, vel = zero + start.on(start.pos), zero + start.on(start.vel)
        return RobustTDCState(
            z=jnp.stack([pos, vel]),
            x=jnp.stack([pos, vel, zero]),
            P=P,
            tau=zero + start.on(start.torque),
            z2_prev=zero + start.on(start.velocity(1, ts)),
            count=start.count(2),
        )

    def _matrices(self):
        """Per joint: ``A`` (n, 3, 3), ``Q`` (n, 3, 3) of eq. 27."""
        n = self.kp.shape[0]
        T = self.sample_time
        A = jnp.broadcast_to(
            jnp.array([[1.0, T, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]), (n, 3, 3)
        )
        A = A.at[:, 2, 2].set(self.alpha)
        q_diag = jnp.stack(
            [
                jnp.full(n, self.process_std[0] ** 2),
                jnp.full(n, self.process_std[1] ** 2),
                self.noise_std**2,
            ],
            axis=1,
        )
        return A, jax.vmap(jnp.diag)(q_diag)

    def step(self, state: RobustTDCState, obs: Measurement, ref: Reference):
        """One control period: the new state and the command (``Controller.step``)."""
        n = ref.pos.shape[0]
        q_m = obs.value[:n]
        T = self.sample_time
        first = state.count == 0
        # start the observer and the filter on the first measurement, at rest
        z = jnp.where(first, jnp.stack([q_m, jnp.zeros(n)]), state.z)
        x = jnp.where(first, jnp.stack([q_m, jnp.zeros(n), jnp.zeros(n)]), state.x)
        # Kalman correction with q_m = z₁ + W + v (eq. 27's measurement)
        c = jnp.array([1.0, 0.0, 1.0])
        P = state.P
        s = jnp.einsum("i,nij,j->n", c, P, c) + self.white_std**2
        k = jnp.einsum("nij,j->ni", P, c) / s[:, None]  # (n, 3)
        innovation = q_m - (x[0] + x[2])
        x = x + (k * innovation[:, None]).T
        i_kc = jnp.eye(3)[None] - k[:, :, None] * c[None, None, :]
        P = (
            jnp.einsum("nij,njk,nlk->nil", i_kc, P, i_kc)
            + (self.white_std**2)[:, None, None] * k[:, :, None] * k[:, None, :]
        )
        z1_hat, z2_hat = x[0], x[1]
        # control law (eq. 28)
        injection = ref.acc + self.kv * (ref.vel - z2_hat) + self.kp * (ref.pos - z1_hat)
        acceleration = (z2_hat - state.z2_prev) / T
        estimate = state.tau - self.gain @ acceleration
        ready = state.count >= 2
        tau = self.gain @ injection + jnp.where(ready, estimate, 0.0)
        # observer (eq. 23), forward Euler (eq. 25)
        z1, z2 = z
        miss = z1 - q_m
        z1_dot = z2 + self.f1 * miss
        z2_dot = ref.acc - self.kv * (z2 - ref.vel) - self.kp * (z1 - ref.pos) + self.f2 * miss
        z = jnp.stack([z1 + T * z1_dot, z2 + T * z2_dot])
        # Kalman prediction with the observer's ż₂ as input (eq. 27)
        A, Q = self._matrices()
        x = jnp.einsum("nij,jn->in", A, x) + jnp.stack([jnp.zeros(n), T * z2_dot, jnp.zeros(n)])
        P = jnp.einsum("nij,njk,nlk->nil", A, P, A) + Q
        held = within(tau, self.torque_limit)
        new = RobustTDCState(z=z, x=x, P=P, tau=held, z2_prev=z2_hat, count=state.count + 1)
        return new, tau
