"""Scenario tables of the controllers: what each table accepts, and the design it calls.

Gains are a number (the same on every joint) or a list with one value per joint. Each table
turns its keys into the design's inputs (``inputs``: per-channel arrays, gain matrices,
identified gains), and its law's design constructor (``design``) builds the controller from
them; the design maths (anti-windup defaults, observer gains, Lyapunov solutions,
discretisations) lives beside each law, in ``trackctl.controllers``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import equinox as eqx
import jax
import numpy as np
from annotated_types import Ge, Gt, Le, Len, Lt, MinLen

from trackctl.actuation.saturation import Saturation
from trackctl.controllers.adaptive_tdc import AdaptiveTDC
from trackctl.controllers.ctc import ComputedTorque
from trackctl.controllers.feedforward import DynamicFeedforward
from trackctl.controllers.l1 import L1Adaptive
from trackctl.controllers.pd import PD, PDGravity
from trackctl.controllers.pfc import PFC
from trackctl.controllers.pid import PID
from trackctl.controllers.predictive_lag import PredictiveLag
from trackctl.controllers.robust_tdc import RobustTDC
from trackctl.controllers.tdc import (
    TDCPreload,
    TimeDelayControl,
    gain_matrix,
    task_mean_inertia,
)
from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError
from trackctl.identification import tdc_gain, tdc_stability
from trackctl.scenarios.registry import (
    FLEXIBLE,
    RIGID,
    ComponentTable,
    ControllerTable,
    DesignContext,
    Requirement,
    register,
)
from trackctl.scenarios.units import Time

Gains = float | list[float]


def _joints(context: DesignContext) -> int:
    return int(context.model.n_tracked)


def _gains(context: DesignContext, **values: Gains) -> dict[str, np.ndarray]:
    """Each named gain broadcast to one value per joint (``FieldError`` on a wrong length)."""
    n = _joints(context)
    return {key: per_channel(key, value, n, "joint") for key, value in values.items()}


@register("controller", "pd")
class PDTable(ControllerTable):
    """``PD``: ``kp`` (N·m/rad), ``kd`` (N·m·s/rad)."""

    kind: Literal["pd"] = "pd"
    kp: Gains
    kd: Gains

    example = {"kp": [400.0, 200.0], "kd": [40.0, 20.0]}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return _gains(context, kp=self.kp, kd=self.kd)

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PD:
        """The controller designed from ``inputs``."""
        return PD(**inputs)


@register("controller", "pd_gravity")
class PDGravityTable(ControllerTable):
    """``PDGravity``: PD gains as in ``pd``, gravity from the nominal model."""

    kind: Literal["pd_gravity"] = "pd_gravity"
    kp: Gains
    kd: Gains

    requires = (RIGID,)
    example = {"kp": [400.0, 200.0], "kd": [40.0, 20.0]}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return _gains(context, kp=self.kp, kd=self.kd)

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PDGravity:
        """The controller designed from ``inputs``."""
        return PDGravity(model=context.model, **inputs)


def _holding_torque(context: DesignContext) -> np.ndarray:
    """The torque (N·m) the true machine needs to follow the reference at its start: its
    inverse dynamics ``M(q_d) q̈_d + N(q_d, q̇_d)`` at ``t = 0`` (gravity, the friction of the
    starting rate and the inertial terms), where the integrator of a machine that was
    already servoing along the reference has settled.

    Raises
    ------
    FieldError
        On ``preload`` when the design context has no machine (the true plant) or the plant
        has no inverse dynamics.
    """
    plant = getattr(context.machine, "plant", None)
    if plant is None:
        raise FieldError("preload", "hold needs the machine (the true plant) to preload from")
    if not hasattr(plant, "inverse_dynamics"):
        raise FieldError("preload", "hold needs a plant with inverse dynamics")
    ref = context.trajectory.reference(0.0)
    return np.asarray(plant.inverse_dynamics(ref.pos, ref.vel, ref.acc))


def _drive_limit(context: DesignContext) -> np.ndarray:
    """The per-joint torque limit (N·m) of the scenario's actuator chain: the tightest of its
    saturation stages, the torque the drive applies for any larger command.

    Raises
    ------
    FieldError
        On ``held_torque`` when no machine is at hand, or its actuator chain is not made of
        saturation stages only (another stage would change the torque after the clip).
    """
    chain = getattr(context.machine, "actuator", None)
    stages = getattr(chain, "stages", ())
    if not stages or not all(isinstance(s, Saturation) for s in stages):
        raise FieldError(
            "held_torque",
            "applied needs the scenario's actuator chain to be saturation stages only",
        )
    n = _joints(context)
    limits = [np.broadcast_to(np.asarray(s.limit, dtype=float), (n,)) for s in stages]
    return np.min(limits, axis=0)


@register("controller", "pid")
class PIDTable(ControllerTable):
    """``PID``: ``kp``, ``ki``, ``kd``; ``u_limit`` (N·m) and ``tracking_time`` (s) for
    anti-windup (``PID.design``'s rule of thumb when omitted); ``preload = "hold"`` starts
    the integral at the torque the true machine needs on the reference's start (gravity,
    friction and inertia there), where the integral of a PID that was already servoing
    along it settles (``"none"``: an empty integrator, a cold start).
    """

    kind: Literal["pid"] = "pid"
    kp: Gains
    ki: Gains
    kd: Gains
    u_limit: Gains = math.inf
    tracking_time: Gains | None = None
    preload: Literal["none", "hold"] = "none"

    example = {"kp": [400.0, 200.0], "ki": [200.0, 100.0], "kd": [40.0, 20.0], "u_limit": 50.0}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        out = _gains(context, kp=self.kp, ki=self.ki, kd=self.kd, u_limit=self.u_limit)
        if self.tracking_time is not None:
            out.update(_gains(context, tracking_time=self.tracking_time))
        if self.preload == "hold":
            out["integral0"] = _holding_torque(context)
        return out

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PID:
        """The controller designed from ``inputs``."""
        return PID.design(sample_time=context.sample_time, **inputs)


@register("controller", "ctc")
class CTCTable(ControllerTable):
    """``ComputedTorque``: ``kp`` (1/s²), ``kv`` (1/s), ``ki`` (1/s³, default 0);
    ``preload = "hold"`` starts ``∫e`` where computed torque that was already servoing
    along the reference settles at its start, ``M̂ Ki ∫e = τ − τ̂`` with ``τ`` the true
    machine's inverse dynamics there and ``τ̂`` the nominal model's (``"none"``: zero, a
    cold start).
    """

    kind: Literal["ctc"] = "ctc"
    kp: Gains
    kv: Gains
    ki: Gains = 0.0
    preload: Literal["none", "hold"] = "none"

    requires = (RIGID,)
    example = {"kp": 100.0, "kv": 20.0, "ki": 0.0}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        out = _gains(context, kp=self.kp, kv=self.kv, ki=self.ki)
        if self.preload == "hold":
            ref = context.trajectory.reference(0.0)
            nominal = context.model.inverse_dynamics(ref.pos, ref.vel, ref.acc)
            gap = _holding_torque(context) - np.asarray(nominal)
            ki = np.where(out["ki"] > 0, out["ki"], 1.0)
            integral = np.linalg.solve(np.asarray(context.model.mass_matrix(ref.pos)), gap) / ki
            out["integral0"] = np.where(out["ki"] > 0, integral, 0.0)
        return out

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> ComputedTorque:
        """The controller designed from ``inputs``."""
        return ComputedTorque(model=context.model, sample_time=context.sample_time, **inputs)


@register("controller", "predictive_lag")
class PredictiveLagTable(ControllerTable):
    """000's predictive end-point controller: ``horizon`` H_p (5), ``weights`` diag P (1 per
    tracked output), ``history`` past commands kept for lag compensation (periods),
    ``tip_weight`` ρ of the controlled output (1: 000's pseudo angle), ``reading`` of eqs.
    20–25 (``constant_move``: one move held over the horizon; ``lemma1``: Lemma 1's rows 1
    and 2), ``input_limit`` (N·m, N: the command is clipped; none: 000's unlimited law).
    """

    kind: Literal["predictive_lag"] = "predictive_lag"
    horizon: Annotated[int, Ge(1), Le(1000)] = 5
    weights: Gains = 1.0
    history: Annotated[int, Ge(1), Le(100_000)] = 256
    tip_weight: Annotated[float, Ge(0), Le(1)] = 1.0
    reading: Literal["constant_move", "lemma1"] = "constant_move"
    input_limit: Annotated[float, Gt(0)] | list[Annotated[float, Gt(0)]] | None = None

    requires = (FLEXIBLE,)
    example_plant = "flexible_rp"
    example = {"horizon": 5, "reading": "lemma1", "input_limit": [30.0, 25.0]}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return self.flexible_inputs(context, self, 0.0)

    @staticmethod
    def flexible_inputs(context: DesignContext, table: Any, torque_weight: Gains) -> dict:
        """``weights`` (one per tracked output), ``torque_weight`` and ``input_limit`` (one
        per input; ``inf`` when none) of a ``predictive_lag`` or ``shuai`` table, validated.
        """
        n_input = int(context.model.n_input)
        limit = math.inf if table.input_limit is None else table.input_limit
        return {
            "weights": per_channel("weights", table.weights, _joints(context), "tracked output"),
            "tip_weight": table.tip_weight,
            "torque_weight": per_channel("torque_weight", torque_weight, n_input, "input"),
            "input_limit": per_channel("input_limit", limit, n_input, "input"),
        }

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PredictiveLag:
        """The controller designed from ``inputs``."""
        return PredictiveLag.design(
            context.model, context.sample_time, horizon=self.horizon, history=self.history,
            compensate_lag=True, reading=self.reading, **inputs,
        )  # fmt: skip


@register("controller", "shuai")
class ShuaiTable(ControllerTable):
    """Shuai et al. (2010) as 000 describes it: the predictive law on Yim's index
    ``Σ e_kᵀ P e_k + uᵀ R u``, fed back from the measurement as if it were current.
    ``horizon`` (1: the single step 000 describes), ``torque_weight`` diag R (one per input,
    rad²/(N·m)² and m²/N²; 000 prints no value: 0), ``weights``, ``tip_weight`` and
    ``input_limit`` as in ``predictive_lag``.
    """

    kind: Literal["shuai"] = "shuai"
    horizon: Annotated[int, Ge(1), Le(1000)] = 1
    weights: Gains = 1.0
    tip_weight: Annotated[float, Ge(0), Le(1)] = 1.0
    torque_weight: Annotated[float, Ge(0)] | list[Annotated[float, Ge(0)]] = 0.0
    input_limit: Annotated[float, Gt(0)] | list[Annotated[float, Gt(0)]] | None = None

    requires = (FLEXIBLE,)
    example_plant = "flexible_rp"
    example = {"torque_weight": [1e-14, 1e-15], "horizon": 2}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return PredictiveLagTable.flexible_inputs(context, self, self.torque_weight)

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PredictiveLag:
        """The controller designed from ``inputs``."""
        return PredictiveLag.design(
            context.model, context.sample_time, horizon=self.horizon, history=1,
            compensate_lag=False, **inputs,
        )  # fmt: skip


class Identification(ComponentTable):
    """How to identify M̄ offline (``trackctl.identification.tdc_gain``): ``scheme``
    ``single`` (diagonal, 001 Case 1) or ``multi`` (full, Case 2), over the task's first
    ``duration`` seconds sampled every control period; ``weights`` w_i of eq. 17; ``seed``
    of the swarm; ``reading`` of eq. 15's lost bars: ``abs`` (mean absolute error, by PSO)
    or ``square`` (least squares, solved exactly); eq. 14's ``bound`` ρ_i, ``eigenvalue``
    (the smallest eigenvalue of M along the task, 001's text), ``diagonal`` (min M_ii, a
    second reading) or ``effective`` (min 1/(M⁻¹)_ii, the per-joint effective inertia), and
    its ``margin`` δ: ``M̄_i ≤ (2 − δ) ρ_i`` (single-joint scheme). A scenario-level
    ``[identification]`` table sits under every time-delay controller's own.
    """

    scheme: Literal["single", "multi"] = "single"
    reading: Literal["abs", "square"] = "abs"
    bound: Literal["eigenvalue", "diagonal", "effective"] = "eigenvalue"
    margin: Annotated[float, Ge(0), Lt(2)] = tdc_gain.EQ14_MARGIN
    duration: Annotated[Time, Gt(0)]
    weights: list[Annotated[float, Gt(0)]] | None = None
    seed: Annotated[int, Ge(0)] = 0


class DiagonalGain(ComponentTable):
    """``M̄ = c · diag M(q_d(0))`` of the nominal model: ``diagonal_scale`` c (dimensionless),
    001's diagonal gain at the task's start pose.
    """

    diagonal_scale: Annotated[float, Gt(0)]


GainSpec = (
    list[float] | list[list[float]] | Literal["identified", "task_mean_inertia"] | DiagonalGain
)

MAX_TASK_SAMPLES = 1_000_000
"""Most task samples an offline identification takes (2000 s at a 2 ms period)."""


def _check_span(identification: Identification, context: DesignContext) -> None:
    samples = identification.duration / context.sample_time
    if not samples <= MAX_TASK_SAMPLES:
        raise FieldError(
            "identification.duration",
            f"{identification.duration:g} s is {samples:.3g} control periods; an "
            f"identification takes at most {MAX_TASK_SAMPLES:,} task samples",
        )


def content_key(*trees: Any) -> tuple:
    """A hashable key of pytrees' structure (static fields included) and array values: equal
    models and tasks share one offline identification in a design memo.
    """
    leaves, treedef = jax.tree_util.tree_flatten(eqx.filter(trees, eqx.is_array))
    return treedef, tuple(np.asarray(leaf).tobytes() for leaf in leaves)


def task_memo(context: DesignContext, what: str, model: Any, duration: float, make) -> Any:
    """``make()``, once per design memo for ``what`` on ``model``'s run of the task over
    ``duration`` (s): keyed by the model's and the trajectory's content and the period.
    """
    key = (what, content_key(model, context.trajectory), context.sample_time, duration)
    if key not in context.memo:
        context.memo[key] = make()
    return context.memo[key]


def _task(identification: Identification | None, context: DesignContext) -> Any:
    """The task samples an ``identification`` table asks for, once per design memo."""
    if identification is None:
        raise FieldError("identification", "a gain from the task needs an identification table")
    if context.trajectory is None:
        raise FieldError("gain", "a gain from the task needs the scenario's task trajectory")
    _check_span(identification, context)
    duration = identification.duration
    return task_memo(
        context,
        "task",
        context.model,
        duration,
        lambda: tdc_gain.task_samples(
            context.model, context.trajectory, context.sample_time, duration
        ),
    )


def identified_gain(identification: Identification, context: DesignContext) -> Any:
    """The ``GainFit`` of an ``identification`` table on the task (nominal model); the same
    table on the same task is fitted once per design memo (the swarm is seeded).
    """
    samples = _task(identification, context)
    n = _joints(context)
    if identification.weights is not None and len(identification.weights) != n:
        raise FieldError(
            "identification.weights",
            f"expected {n} values (one per joint), got {len(identification.weights)}",
        )
    key = (
        "fit",
        content_key(context.model, context.trajectory),
        context.sample_time,
        identification.model_dump_json(),
    )
    if key not in context.memo:
        bound, margin = identification.bound, identification.margin
        if identification.reading == "square":
            fit = tdc_gain.least_squares(samples, identification.scheme, bound, margin)
        elif identification.scheme == "single":
            fit = tdc_gain.identify_single(
                samples, seed=identification.seed, bound=bound, margin=margin
            )
        else:
            fit = tdc_gain.identify_multi(samples, identification.weights, seed=identification.seed)
        context.memo[key] = fit
    return context.memo[key]


class TDCGains(ControllerTable):
    """What every time-delay controller's table has: ``gain`` M̄ (one value per joint, a
    full matrix in kg·m², ``"identified"`` by 001 §3.2, ``"task_mean_inertia"``: the
    nominal ``M(q_d(s))`` averaged over the task, a full matrix, or ``{diagonal_scale = c}``:
    ``c · diag M(q_d(0))``), its ``identification``
    table naming the task span, ``scale`` multiplying it (001's 0.8 M̄, 1.2 M̄), and the
    injected error dynamics ``kp`` (1/s²) and ``kv`` (1/s), times ``kp_scale`` and
    ``kv_scale`` (dimensionless, default 1). ``scale``, ``kp_scale`` and ``kv_scale`` are
    design inputs, so a tuning swarm moves M̄ and the error dynamics of eq. 7 together.
    ``preload = "hold"`` starts the controller as one that was already servoing along the
    reference: ``τ(t − L)`` at the torque the true machine needs on the reference's start
    (its inverse dynamics there: gravity, payload, friction of the starting rates, inertia)
    and its position history (and robust TDC's observer and filter) on the reference
    (``"none"``: a cold start, ``τ(t − L) = 0`` and the first periods without the delay
    estimate). ``held_torque = "applied"`` holds as ``τ(t − L)`` the command clipped to the
    scenario's actuator saturation, the torque the drive applied (``"commanded"``, the
    default: the command as computed, which a saturating drive never delivered).
    """

    gain: GainSpec
    identification: Identification | None = None
    scale: Annotated[float, Gt(0)] = 1.0
    kp: Gains
    kv: Gains
    kp_scale: Annotated[float, Gt(0)] = 1.0
    kv_scale: Annotated[float, Gt(0)] = 1.0
    preload: Literal["none", "hold"] = "none"
    held_torque: Literal["commanded", "applied"] = "commanded"

    example = {"gain": [2.0, 0.5], "kp": 100.0, "kv": 20.0}

    def requirements(self) -> tuple[Requirement, ...]:
        """A gain from the task needs the nominal rigid model's inverse dynamics and inertia."""
        return (RIGID,) if isinstance(self.gain, str | DiagonalGain) else ()

    def gain_matrix(self, context: DesignContext, scaled: bool = True) -> np.ndarray:
        """``M̄`` (n, n) of the table, times ``scale`` (unless ``scaled`` is False)."""
        n = _joints(context)
        gain: Any
        if isinstance(self.gain, DiagonalGain):
            if context.trajectory is None:
                raise FieldError(
                    "gain", "a gain from the task needs the scenario's task trajectory"
                )
            start = tdc_stability.diagonal_start(context.model, context.trajectory)
            gain = self.gain.diagonal_scale * start
        elif self.gain == "identified":
            gain = identified_gain(self._identification(), context).gain
        elif self.gain == "task_mean_inertia":
            identification = self._identification()
            if context.trajectory is None:
                raise FieldError(
                    "gain", "a gain from the task needs the scenario's task trajectory"
                )
            _check_span(identification, context)
            duration = identification.duration
            gain = task_memo(
                context,
                "task_mean_inertia",
                context.model,
                duration,
                lambda: np.asarray(
                    task_mean_inertia(
                        context.model, context.trajectory, context.sample_time, duration
                    )
                ),
            )
        else:
            gain = np.asarray(self.gain, dtype=float)
        return np.asarray(gain_matrix(gain, n, self.scale if scaled else 1.0))

    def _identification(self) -> Identification:
        if self.identification is None:
            raise FieldError("identification", "a gain from the task needs an identification table")
        return self.identification

    def artifacts(self, context: DesignContext) -> dict[str, Any]:
        """``spectral_radius_max``: 001 eq. 8's ``ρ(I − M⁻¹M̄)`` at its largest along the
        reference over the run, with the true plant's inertia (the nominal model's where no
        machine is at hand); ``gain``: M̄ as used (the start for adaptive TDC); for a
        ``diagonal_scale`` gain, ``diagonal_scale_limit``: the largest stable c on the task;
        for a swarm-identified gain, its ``gain_fit`` (convergence curves, fit time).
        """
        out: dict[str, Any] = {}
        if context.trajectory is None:
            return out
        gain = self.gain_matrix(context)
        machine = context.machine
        plant = context.model if machine is None else machine.plant
        duration = (
            machine.timing.n_periods * context.sample_time
            if machine is not None
            else getattr(self.identification, "duration", context.sample_time)
        )
        inertia = task_memo(
            context,
            "task_inertia",
            plant,
            duration,
            lambda: tdc_stability.task_inertia(
                plant, context.trajectory, context.sample_time, duration
            )[1],
        )
        out["spectral_radius_max"] = float(tdc_stability.spectral_radius(inertia, gain).max())
        out["gain"] = np.asarray(gain).round(6).tolist()
        if isinstance(self.gain, DiagonalGain):
            start = tdc_stability.diagonal_start(context.model, context.trajectory)
            out["diagonal_scale_limit"] = tdc_stability.diagonal_scale_limit(inertia, start)
        if self.gain == "identified" and self._identification().reading == "abs":
            out["gain_fit"] = identified_gain(self._identification(), context)
        return out

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated): M̄ unscaled, with ``scale``,
        ``kp_scale`` and ``kv_scale`` beside it.
        """
        out = {
            "gain": self.gain_matrix(context, scaled=False),
            "scale": self.scale,
            **_gains(context, kp=self.kp, kv=self.kv),
            "kp_scale": self.kp_scale,
            "kv_scale": self.kv_scale,
        }
        if self.preload == "hold":
            if context.trajectory is None:
                raise FieldError("preload", "hold needs the scenario's task trajectory")
            ref = context.trajectory.reference(0.0)
            out["preload"] = TDCPreload.hold(_holding_torque(context), ref.pos, ref.vel, ref.acc)
        else:
            out["preload"] = TDCPreload.cold(_joints(context))
        if self.held_torque == "applied":
            out["torque_limit"] = _drive_limit(context)
        return out


@register("controller", "tdc")
class TDCTable(TDCGains):
    """``TimeDelayControl`` (001 eq. 6) with the gains of ``TDCGains``."""

    kind: Literal["tdc"] = "tdc"

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> TimeDelayControl:
        """The controller designed from ``inputs``."""
        return TimeDelayControl.design(sample_time=context.sample_time, **inputs)


@register("controller", "robust_tdc")
class RobustTDCTable(TDCGains):
    """``RobustTDC`` (001 eq. 28 on the observer of eqs. 20–27): the gains of ``TDCGains``;
    ``observer_bandwidth`` ω_o (rad/s) of the model-reference observer; the noise model the
    filter assumes: ``noise_alpha`` α and ``noise_std`` σ of the AR(1) driving noise (rad),
    ``white_std`` (rad); ``process_std`` of z₁ (rad) and z₂ (rad/s) per period.
    """

    kind: Literal["robust_tdc"] = "robust_tdc"
    observer_bandwidth: Annotated[float, Gt(0)] = 50.0
    noise_alpha: Annotated[float, Ge(0), Lt(1)] = 0.8
    noise_std: Annotated[float, Gt(0)] = 1e-4
    white_std: Annotated[float, Ge(0)] = 0.0
    process_std: Annotated[list[Annotated[float, Gt(0)]], Len(2, 2)] = [1e-6, 1e-1]

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return {
            **super().inputs(context),
            "observer_bandwidth": self.observer_bandwidth,
            "noise_alpha": self.noise_alpha,
            "noise_std": self.noise_std,
            "white_std": self.white_std,
            "process_std": np.asarray(self.process_std),
        }

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> RobustTDC:
        """The controller designed from ``inputs``."""
        return RobustTDC.design(sample_time=context.sample_time, **inputs)


@register("controller", "adaptive_tdc")
class AdaptiveTDCTable(TDCGains):
    """``AdaptiveTDC`` (eq. 6 with the normalised MIT rule on a diagonal M̄): the gains of
    ``TDCGains`` (the start, ``gain`` times ``scale``: a tuned design input; only its
    diagonal adapts), ``bounds`` [low, high] as factors
    of the start diagonal, ``rate`` γ as a multiple of the start per second (1/s),
    ``acceleration_scale`` φ₀ (rad/s²).
    """

    kind: Literal["adaptive_tdc"] = "adaptive_tdc"
    bounds: Annotated[list[Annotated[float, Gt(0)]], Len(2, 2)] = [0.2, 5.0]
    rate: Annotated[float, Ge(0)] = 1.0
    acceleration_scale: Annotated[float, Gt(0)] = 1.0

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return {
            **super().inputs(context),
            "bounds": np.asarray(self.bounds),
            "rate": self.rate,
            "acceleration_scale": self.acceleration_scale,
        }

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> AdaptiveTDC:
        """The controller designed from ``inputs``."""
        return AdaptiveTDC.design(sample_time=context.sample_time, **inputs)


@register("controller", "feedforward")
class FeedforwardTable(ControllerTable):
    """``DynamicFeedforward``: nominal Newton–Euler torques on the reference plus PD with
    ``kp`` (N·m/rad) and ``kv`` (N·m·s/rad), each times ``kp_scale`` / ``kv_scale`` (dimensionless;
    the design inputs a tuning swarm moves); the joints listed in ``wrist`` (0-based joint
    indices, default none) have their gains further times ``wrist_kp_scale`` /
    ``wrist_kv_scale`` (dimensionless, default 1).
    """

    kind: Literal["feedforward"] = "feedforward"
    kp: Gains
    kv: Gains
    kp_scale: Annotated[float, Gt(0)] = 1.0
    kv_scale: Annotated[float, Gt(0)] = 1.0
    wrist: list[int] = []
    wrist_kp_scale: Annotated[float, Gt(0)] = 1.0
    wrist_kv_scale: Annotated[float, Gt(0)] = 1.0

    requires = (RIGID,)
    example = {"kp": [400.0, 200.0], "kv": [40.0, 20.0]}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        n = _joints(context)
        bad = [i for i in self.wrist if not 0 <= i < n]
        if bad:
            raise FieldError("wrist", f"joint indices must be in 0..{n - 1}, got {bad}")
        if len(set(self.wrist)) != len(self.wrist):
            raise FieldError("wrist", f"lists a joint twice: {self.wrist}")
        return {
            **_gains(context, kp=self.kp, kv=self.kv),
            "kp_scale": self.kp_scale,
            "kv_scale": self.kv_scale,
            "wrist": tuple(self.wrist),
            "wrist_kp_scale": self.wrist_kp_scale,
            "wrist_kv_scale": self.wrist_kv_scale,
        }

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> DynamicFeedforward:
        """The controller designed from ``inputs``."""
        return DynamicFeedforward.design(context.model, **inputs)


@register("controller", "pfc")
class PFCTable(ControllerTable):
    """``PFC`` (002 §3, §4.D): ``response_time`` CLTR (s) setting α, ``coincidence`` points
    h_j (control periods), ``base_functions`` n_B (polynomials i^0 … i^(n_B−1)),
    ``setpoint_degree`` d_c (≤ 2), ``error_degree`` d_e (≤ 2), ``smoothing`` λ of eq. 13,
    ``velocity_gain`` K_v (1/s) of the inner loop.
    """

    kind: Literal["pfc"] = "pfc"
    response_time: Annotated[Time, Gt(0)]
    coincidence: Annotated[list[Annotated[int, Ge(1)]], MinLen(1)]
    base_functions: Annotated[int, Ge(1), Le(3)] = 2
    setpoint_degree: Annotated[int, Ge(0), Le(2)] = 2
    error_degree: Annotated[int, Ge(0), Le(2)] = 1
    smoothing: Annotated[float, Ge(0)] = 0.0
    velocity_gain: Annotated[float, Gt(0)] = 70.0

    requires = (RIGID,)
    example = {"response_time": 0.05, "coincidence": [5, 10, 20]}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        return {
            "response_time": self.response_time,
            "smoothing": self.smoothing,
            "velocity_gain": self.velocity_gain,
        }

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> PFC:
        """The controller designed from ``inputs``."""
        return PFC.design(
            context.model,
            context.sample_time,
            coincidence=list(self.coincidence),
            base_functions=self.base_functions,
            setpoint_degree=self.setpoint_degree,
            error_degree=self.error_degree,
            **{k: float(v) for k, v in inputs.items()},
        )


@register("controller", "l1")
class L1Table(ControllerTable):
    """``L1Adaptive`` (004 eqs. 6–15, Table II): ``lam`` Λ (1/s), ``am`` diagonal A_m
    (negative), ``theta_max``, ``sigma_max``, ``gamma`` Γ, ``k`` K, ``filter_frequency`` ω
    (rad/s) and ``filter_damping`` ζ of C(s) (no ``filter_frequency``: C(s) = 1),
    ``tolerance`` ε of the projection, ``adapt`` (false freezes the estimates at
    ``theta0``, ``sigma0``), ``discretisation`` of the predictor (``"euler"``: 004 read
    literally; ``"zoh_predictor"``: eq. 12 alone under a zero-order hold, the adaptation
    laws still forward Euler) and ``input_gain`` b of the predictor (1 as in
    004, a number, or ``"nominal_inertia"``: ``1/M̂_ii`` of the nominal model at the
    reference's start).
    """

    kind: Literal["l1"] = "l1"
    lam: Gains = 650.0
    am: Gains = -6.0
    theta_max: Annotated[float, Gt(0)] = 50.0
    sigma_max: Annotated[float, Gt(0)] = 30.0
    gamma: Annotated[float, Ge(0)] = 1e6
    k: Gains = 6000.0
    filter_frequency: Annotated[float, Gt(0)] | None = 12.0
    filter_damping: Annotated[float, Gt(0)] = 0.9
    tolerance: Annotated[float, Gt(0)] = 0.1
    adapt: bool = True
    theta0: float = 0.0
    sigma0: float = 0.0
    discretisation: Literal["euler", "zoh_predictor"] = "euler"
    input_gain: Annotated[float, Gt(0)] | Literal["nominal_inertia"] = 1.0

    example = {"lam": 650.0, "am": -6.0}

    def inputs(self, context: DesignContext) -> dict[str, Any]:
        """The design's inputs from this table (validated)."""
        out: dict[str, Any] = _gains(context, lam=self.lam, am=self.am, k=self.k)
        out.update(
            theta_max=self.theta_max,
            sigma_max=self.sigma_max,
            gamma=self.gamma,
            filter_damping=self.filter_damping,
            tolerance=self.tolerance,
            theta0=self.theta0,
            sigma0=self.sigma0,
        )
        if self.filter_frequency is not None:
            out["filter_frequency"] = self.filter_frequency
        if self.input_gain == "nominal_inertia":
            q0 = context.trajectory.reference(0.0).pos
            if not hasattr(context.model, "mass_matrix"):
                raise FieldError("input_gain", "nominal_inertia needs a model with a mass matrix")
            out["input_gain"] = 1.0 / np.diag(np.asarray(context.model.mass_matrix(q0)))
        else:
            out["input_gain"] = self.input_gain
        return out

    def design(self, context: DesignContext, inputs: dict[str, Any]) -> L1Adaptive:
        """The controller designed from ``inputs``."""
        inputs = {"filter_frequency": None, **inputs}
        return L1Adaptive.design(
            sample_time=context.sample_time,
            adapt=self.adapt,
            discretisation=self.discretisation,
            **inputs,
        )
