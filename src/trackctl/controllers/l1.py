"""L1 adaptive control of a parallel manipulator in joint space (004_bf06b69dff1ccaf8.txt
§III, eqs. 6–15; Hovakimyan & Cao 2010).

Per joint, with the combined error ``r = (q̇ − q̇_d) + Λ (q − q_d)`` (eq. 6):

- control ``τ = A_m r + τ_ad`` (eq. 7), ``A_m`` Hurwitz (with ``τ_ad = 0`` this is 004's PD,
  eq. 16: ``K_p = −A_m Λ``, ``K_d = −A_m``);
- state predictor (eq. 12) ``r̂̇ = A_m r̂ + τ_ad − (θ̂ ‖r_t‖_L∞ + σ̂) − K r̃``,
  ``r̃ = r̂ − r``, where ``‖r_t‖_L∞`` is the truncated L∞ norm: the largest ``|r_i|`` met
  up to now (eq. 10);
- adaptation (eqs. 13–14) ``θ̂̇ = Γ Proj(θ̂, P r̃ ‖r_t‖_L∞)``, ``σ̂̇ = Γ Proj(σ̂, P r̃)``
  with ``P`` from ``A_mᵀ P + P A_m = −Q`` (Q = I) and Hovakimyan & Cao's projection
  operator (tolerance ε) on each joint's bound ``θ_max``, ``σ_max``;
- ``τ_ad = C(s) η̂``, ``η̂ = θ̂ ‖r_t‖_L∞ + σ̂`` (eq. 15), with 004's
  ``C(s) = ω² / (s² + 2ζω s + ω²)`` (144 / (s² + 21.6 s + 144): ω = 12 rad/s, ζ = 0.9).

Discretisation (004 runs at 10 kHz and does not say how): ``C(s)`` exactly (zero-order
hold); the predictor either by forward Euler over the control period (``"euler"``, the
literal reading) or by its zero-order hold (``"zoh_predictor"``): with ``r``, ``τ_ad`` and
``η̂`` held over the period, eq. 12 is the scalar linear system
``r̂̇ = a r̂ + K r + b (τ_ad − η̂)`` per joint with ``a = b A_m − K``, whose exact
discretisation is

    r̂⁺ = e^(aT) r̂ + (e^(aT) − 1)/a · (K r + b (τ_ad − η̂)).

With ``A_m − K = −6006 /s`` and ``T = 0.1 ms`` Euler's factor is ``1 + aT = 0.399`` against
the exact ``e^(aT) = 0.549``. Only the predictor is exact: the coupled system is not. The
adaptation laws (eqs. 13–14) are still stepped by forward Euler from the period's start
(their right-hand side, ``r̃`` and ``‖r_t‖``, is evaluated once per period and held), and
``η̂`` is held over the period although ``θ̂`` and ``σ̂`` move within it. A forward-Euler step
with ``Γ T = 100`` can step past the projection's sphere, so each estimate is also clipped
to its bound after the step: the discrete form of "the estimates never exceed their
bounds".

``input_gain`` ``b`` (ours, default 1 as 004's eqs. 8 and 12 have it): the predictor's gain
on the control, ``r̂̇ = b (A_m r̂ + τ_ad − η̂) − K r̃``; ``b = 1/M̂_ii`` is the gain the joint
dynamics ``M q̈ + N = τ`` give ``ṙ``. It exists to test whether 004's unit gain limits L1.
With it the reference model is ``ṙ = b A_m r``, whose Lyapunov solution is
``P_b = −1/(2 b A_m)``, and Hovakimyan & Cao's adaptation gradient is ``P_b b r̃ = P r̃`` with
``P = −1/(2A_m)``: the laws below, which use ``P``, are already the consistent ones for any
``b``; only ``Γ`` stays Table II's.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.controllers.errors import joint_errors
from trackctl.core.params import Param, param, require
from trackctl.core.types import Measurement, Reference
from trackctl.errors import FieldError


def lowpass(
    frequency: jax.Array | float, damping: jax.Array | float, sample_time: float
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """ZOH state-space ``(A, B, C)`` of ``ω² / (s² + 2ζω s + ω²)`` (traceable in ω, ζ)."""
    w = jnp.asarray(frequency, dtype=jnp.float64)
    a = jnp.array([[0.0, 1.0], [-(w**2), -2.0 * damping * w]])
    b = jnp.stack([0.0, w**2])
    block = jnp.zeros((3, 3)).at[:2, :2].set(a).at[:2, 2].set(b)
    discrete = jax.scipy.linalg.expm(block * sample_time)
    return discrete[:2, :2], discrete[:2, 2], jnp.array([1.0, 0.0])


def project(theta: jax.Array, y: jax.Array, bound: jax.Array, tolerance: float) -> jax.Array:
    """Hovakimyan & Cao's ``Proj(θ, y)``, elementwise: with
    ``f = ((ε + 1) θ² − θ_max²) / (ε θ_max²)``, ``y (1 − f)`` where ``f > 0`` and
    ``θ y > 0`` (leaving the allowed set), else ``y``.
    """
    f = ((tolerance + 1.0) * theta**2 - bound**2) / (tolerance * bound**2)
    return jnp.where((f > 0) & (theta * y > 0), y * (1.0 - f), y)


class L1State(eqx.Module):
    """Predictor ``r̂``, estimates ``θ̂``, ``σ̂``, filter states (2, n), running ``‖r‖_∞``."""

    r_hat: jax.Array
    theta: jax.Array
    sigma: jax.Array
    filter_state: jax.Array
    r_peak: jax.Array
    started: jax.Array


class L1Adaptive(eqx.Module):
    """004's L1 adaptive controller.

    Attributes
    ----------
    lam : jax.Array, shape (n,)
        ``Λ`` (1/s).
    am : jax.Array, shape (n,)
        Diagonal ``A_m`` (1/s, negative; N·m·s/rad as a feedback gain).
    k : jax.Array, shape (n,)
        Predictor gain ``K`` (1/s).
    gamma : jax.Array
        Adaptation gain ``Γ``.
    p : jax.Array, shape (n,)
        Diagonal ``P`` of the Lyapunov equation.
    theta_max, sigma_max : jax.Array
        Projection bounds.
    tolerance : jax.Array
        Projection tolerance ``ε``.
    filter_a, filter_b, filter_c : jax.Array
        ZOH realisation of ``C(s)`` (zeros with ``filtered`` false: C(s) = 1).
    filtered : bool
        Whether ``C(s)`` is a filter (static).
    adapt : bool
        Whether the estimates adapt (static; False freezes them, for tests).
    exact : bool
        Predictor discretisation (static): zero-order hold of eq. 12 alone (True) or
        forward Euler (False); the adaptation laws are forward Euler either way.
    input_gain : jax.Array, shape (n,) or ()
        ``b`` of the predictor (rad/s² per N·m; 1 in 004).
    sample_time : jax.Array
        (s).
    """

    lam: Param = param()
    am: Param = param()
    k: Param = param()
    gamma: Param = param()
    p: Param = param()
    theta_max: Param = param()
    sigma_max: Param = param()
    tolerance: Param = param()
    filter_a: Param = param()
    filter_b: Param = param()
    filter_c: Param = param()
    sample_time: Param = param()
    theta0: Param = param(0.0)
    sigma0: Param = param(0.0)
    input_gain: Param = param(1.0)
    filtered: bool = eqx.field(static=True, default=True)
    exact: bool = eqx.field(static=True, default=False)
    adapt: bool = eqx.field(static=True, default=True)

    @classmethod
    def design(
        cls,
        lam: jax.Array,
        am: jax.Array,
        k: jax.Array,
        sample_time: float,
        *,
        theta_max: float = 50.0,
        sigma_max: float = 30.0,
        gamma: float = 1e6,
        filter_frequency: float | None = 12.0,
        filter_damping: float = 0.9,
        tolerance: float = 0.1,
        theta0: float = 0.0,
        sigma0: float = 0.0,
        adapt: bool = True,
        discretisation: str = "euler",
        input_gain: jax.Array | float = 1.0,
    ) -> L1Adaptive:
        """004's L1 controller from Table II's parameters: ``lam`` Λ (1/s), diagonal ``am``
        A_m (1/s, negative), predictor gain ``k`` (1/s), projection bounds ``theta_max`` and
        ``sigma_max``, adaptation gain ``gamma`` Γ, ``C(s)`` of ``filter_frequency`` ω
        (rad/s; None: C(s) = 1) and ``filter_damping`` ζ, projection ``tolerance`` ε,
        predictor ``discretisation`` (``"euler"`` or ``"zoh_predictor"``: eq. 12 alone under a
        zero-order hold) and ``input_gain`` b.

        ``P`` solves ``A_mᵀP + PA_m = −I`` (diagonal: ``P = −1/(2A_m)``) and ``C(s)`` is
        discretised exactly under a zero-order hold. Traceable in every number.

        Raises
        ------
        FieldError
            On ``am`` unless every entry is negative (A_m Hurwitz), on ``discretisation``
            unless "euler" or "zoh_predictor", on ``input_gain`` unless positive.
        """
        am = jnp.asarray(am, dtype=jnp.float64)
        require("am", am < 0, "A_m must be Hurwitz: every diagonal entry negative")
        if discretisation not in ("euler", "zoh_predictor"):
            raise FieldError(
                "discretisation", f"expected 'euler' or 'zoh_predictor', not {discretisation!r}"
            )
        require("input_gain", jnp.asarray(input_gain) > 0, "must be positive")
        if filter_frequency is None:
            fa, fb, fc = jnp.zeros((2, 2)), jnp.zeros(2), jnp.zeros(2)
        else:
            fa, fb, fc = lowpass(filter_frequency, filter_damping, sample_time)
        return cls(
            lam=lam,
            am=am,
            k=k,
            gamma=gamma,
            p=-1.0 / (2.0 * am),  # A_mᵀP + PA_m = −I for a diagonal A_m
            theta_max=theta_max,
            sigma_max=sigma_max,
            tolerance=tolerance,
            filter_a=fa,
            filter_b=fb,
            filter_c=fc,
            sample_time=sample_time,
            theta0=theta0,
            sigma0=sigma0,
            input_gain=input_gain,
            filtered=filter_frequency is not None,
            adapt=adapt,
            exact=discretisation == "zoh_predictor",
        )

    def init(self, key: jax.Array) -> L1State:
        """Initial state (``Controller.init``)."""
        n = self.lam.shape[0]
        zero = jnp.zeros(n)
        return L1State(
            r_hat=zero,
            theta=zero + self.theta0,
            sigma=zero + self.sigma0,
            filter_state=jnp.zeros((2, n)),
            r_peak=jnp.zeros(()),
            started=jnp.zeros((), dtype=bool),
        )

    def predict(self, r_hat: jax.Array, r: jax.Array, drive: jax.Array) -> jax.Array:
        """Eq. 12 over one period: ``r̂`` at the next period from ``r̂``, the measured ``r``
        and ``drive = τ_ad − η̂``, all held over the period.
        """
        a = self.input_gain * self.am - self.k
        forcing = self.k * r + self.input_gain * drive
        if self.exact:
            phi = jnp.exp(a * self.sample_time)
            return phi * r_hat + (phi - 1.0) / a * forcing
        return r_hat + self.sample_time * (a * r_hat + forcing)

    def step(self, state: L1State, obs: Measurement, ref: Reference):
        """One control period: the new state and the command (``Controller.step``)."""
        e, ed = joint_errors(obs, ref)  # q_d − q, q̇_d − q̇
        r = -(ed + self.lam * e)  # eq. 6: (q̇ − q̇_d) + Λ (q − q_d)
        r_hat = jnp.where(state.started, state.r_hat, r)  # r̂(0) = r(0)
        peak = jnp.maximum(state.r_peak, jnp.max(jnp.abs(r)))  # ‖r_t‖_L∞
        eta_hat = state.theta * peak + state.sigma
        if self.filtered:
            tau_ad = self.filter_c @ state.filter_state
            filter_next = self.filter_a @ state.filter_state + self.filter_b[:, None] * eta_hat
        else:
            tau_ad, filter_next = eta_hat, state.filter_state
        tau = self.am * r + tau_ad  # eq. 7
        r_tilde = r_hat - r
        T = self.sample_time
        r_hat_next = self.predict(r_hat, r, tau_ad - eta_hat)
        if self.adapt:
            y_theta = self.p * r_tilde * peak
            y_sigma = self.p * r_tilde
            theta = state.theta + T * self.gamma * project(
                state.theta, y_theta, self.theta_max, self.tolerance
            )
            sigma = state.sigma + T * self.gamma * project(
                state.sigma, y_sigma, self.sigma_max, self.tolerance
            )
            theta = jnp.clip(theta, -self.theta_max, self.theta_max)
            sigma = jnp.clip(sigma, -self.sigma_max, self.sigma_max)
        else:
            theta, sigma = state.theta, state.sigma
        new = L1State(
            r_hat=r_hat_next,
            theta=theta,
            sigma=sigma,
            filter_state=filter_next,
            r_peak=peak,
            started=jnp.ones((), dtype=bool),
        )
        return new, tau
