"""Scenario tables of the joint-space controllers, and how each is built.

Gains are a number (the same on every joint) or a list with one value per joint.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from annotated_types import Ge, Gt, Le

from trackctl.controllers.ctc import ComputedTorque
from trackctl.controllers.feedforward import DynamicFeedforward
from trackctl.controllers.pd import PD, PDGravity
from trackctl.controllers.pid import PID
from trackctl.controllers.predictive_lag import PredictiveLag
from trackctl.controllers.tdc import TimeDelayControl
from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError
from trackctl.registry import ComponentConfig, register

Gains = float | list[float]


def _joints(model: Any) -> int:
    return int(model.n_tracked)


def _rigid_model(model: Any, kind: str) -> None:
    """Model-based joint controllers need a fully actuated rigid model (``n_dof == n_input``).

    Raises
    ------
    FieldError
        On ``kind`` for a model with more coordinates than inputs (a flexible link).
    """
    n_dof = int(getattr(model, "n_dof", model.n_tracked))
    if n_dof != model.n_input:
        raise FieldError(
            "kind",
            f"{kind} needs a fully actuated rigid model; this one has {n_dof} coordinates "
            f"and {model.n_input} inputs",
        )


@register("controller", "pd")
class PDConfig(ComponentConfig):
    """``PD``: ``kp`` (N·m/rad), ``kd`` (N·m·s/rad)."""

    kind: Literal["pd"] = "pd"
    kp: Gains
    kd: Gains

    example = {"kp": [400.0, 200.0], "kd": [40.0, 20.0]}

    def build(self, model: Any, sample_time: float) -> PD:
        n = _joints(model)
        return PD(
            kp=per_channel("kp", self.kp, n, "joint"), kd=per_channel("kd", self.kd, n, "joint")
        )


@register("controller", "pd_gravity")
class PDGravityConfig(ComponentConfig):
    """``PDGravity``: PD gains as in ``pd``, gravity from the nominal model."""

    kind: Literal["pd_gravity"] = "pd_gravity"
    kp: Gains
    kd: Gains

    example = {"kp": [400.0, 200.0], "kd": [40.0, 20.0]}

    def build(self, model: Any, sample_time: float) -> PDGravity:
        _rigid_model(model, "pd_gravity")
        n = _joints(model)
        return PDGravity(
            model=model,
            kp=per_channel("kp", self.kp, n, "joint"),
            kd=per_channel("kd", self.kd, n, "joint"),
        )


@register("controller", "pid")
class PIDConfig(ComponentConfig):
    """``PID``: ``kp``, ``ki``, ``kd``; ``u_limit`` (N·m) and ``tracking_time`` (s) for anti-windup.

    ``tracking_time`` defaults per joint to ``sqrt(Ti Td)`` (``Ti = kp/ki``, ``Td = kd/kp``)
    where ``ki`` and ``kd`` are non-zero, else to ``Ti`` (Åström & Hägglund's rule of thumb).
    """

    kind: Literal["pid"] = "pid"
    kp: Gains
    ki: Gains
    kd: Gains
    u_limit: Gains = math.inf
    tracking_time: Gains | None = None

    example = {"kp": [400.0, 200.0], "ki": [200.0, 100.0], "kd": [40.0, 20.0], "u_limit": 50.0}

    def build(self, model: Any, sample_time: float) -> PID:
        n = _joints(model)
        kp = per_channel("kp", self.kp, n, "joint")
        ki = per_channel("ki", self.ki, n, "joint")
        kd = per_channel("kd", self.kd, n, "joint")
        u_limit = per_channel("u_limit", self.u_limit, n, "joint")
        if np.any(u_limit <= 0):
            raise FieldError("u_limit", "must be positive (N·m)")
        if self.tracking_time is None:
            with np.errstate(divide="ignore", invalid="ignore"):
                ti = np.where(ki > 0, kp / ki, np.inf)
                td = kd / kp
                tt = np.where((ki > 0) & (kd > 0), np.sqrt(ti * td), ti)
            tt = np.where(np.isfinite(tt) & (tt > 0), tt, 1.0)
        else:
            tt = per_channel("tracking_time", self.tracking_time, n, "joint")
            if np.any(tt <= 0):
                raise FieldError("tracking_time", "must be positive (s)")
        return PID(kp=kp, ki=ki, kd=kd, sample_time=sample_time, u_limit=u_limit, tracking_time=tt)


@register("controller", "ctc")
class CTCConfig(ComponentConfig):
    """``ComputedTorque``: ``kp`` (1/s²), ``kv`` (1/s), ``ki`` (1/s³, default 0)."""

    kind: Literal["ctc"] = "ctc"
    kp: Gains
    kv: Gains
    ki: Gains = 0.0

    example = {"kp": 100.0, "kv": 20.0, "ki": 0.0}

    def build(self, model: Any, sample_time: float) -> ComputedTorque:
        _rigid_model(model, "ctc")
        n = _joints(model)
        return ComputedTorque(
            model=model,
            kp=per_channel("kp", self.kp, n, "joint"),
            kv=per_channel("kv", self.kv, n, "joint"),
            ki=per_channel("ki", self.ki, n, "joint"),
            sample_time=sample_time,
        )


def _flexible_model(model: Any, kind: str) -> None:
    if not all(hasattr(model, a) for a in ("tracked_map", "coordinates", "bias")):
        raise FieldError(
            "kind",
            f"{kind} needs a flexible-link model (flexible_rp); this one has no "
            "pseudo-coordinate map",
        )


@register("controller", "predictive_lag")
class PredictiveLagConfig(ComponentConfig):
    """000's predictive end-point controller: ``horizon`` H_p (5), ``weights`` diag P (1 per
    tracked output), ``history`` past commands kept for lag compensation (periods),
    ``tip_weight`` ρ of the controlled output (1: 000's pseudo angle)."""

    kind: Literal["predictive_lag"] = "predictive_lag"
    horizon: Annotated[int, Ge(1)] = 5
    weights: Gains = 1.0
    history: Annotated[int, Ge(1)] = 256
    tip_weight: Annotated[float, Ge(0), Le(1)] = 1.0

    example = {"horizon": 5}

    def build(self, model: Any, sample_time: float) -> PredictiveLag:
        return _predictive(self, model, sample_time, self.horizon, self.history, True)


@register("controller", "shuai")
class ShuaiConfig(ComponentConfig):
    """Shuai et al. (2010) as 000 describes it: the one-step predictive law, fed back from
    the measurement as if it were current. ``weights`` as in ``predictive_lag``."""

    kind: Literal["shuai"] = "shuai"
    weights: Gains = 1.0
    tip_weight: Annotated[float, Ge(0), Le(1)] = 1.0

    def build(self, model: Any, sample_time: float) -> PredictiveLag:
        return _predictive(self, model, sample_time, horizon=1, history=1, compensate=False)


def _predictive(config, model: Any, sample_time: float, horizon, history, compensate):
    """A ``PredictiveLag`` from a ``predictive_lag`` or ``shuai`` table."""
    _flexible_model(model, config.kind)
    weights = per_channel("weights", config.weights, _joints(model), "tracked output")
    if np.any(weights <= 0):
        raise FieldError("weights", "must be positive")
    return PredictiveLag(
        model=model,
        sample_time=sample_time,
        weights=weights,
        horizon=horizon,
        history=history,
        compensate_lag=compensate,
        tip_weight=config.tip_weight,
    )


@register("controller", "tdc")
class TDCConfig(ComponentConfig):
    """``TimeDelayControl`` (001 eq. 6): ``gain`` M̄ as one value per joint (diagonal) or a
    full matrix (kg·m²), ``scale`` multiplying it (001's 0.8 M̄, 1.2 M̄), ``kp`` (1/s²),
    ``kv`` (1/s)."""

    kind: Literal["tdc"] = "tdc"
    gain: list[float] | list[list[float]]
    scale: Annotated[float, Gt(0)] = 1.0
    kp: Gains
    kv: Gains

    example = {"gain": [2.0, 0.5], "kp": 100.0, "kv": 20.0}

    def build(self, model: Any, sample_time: float) -> TimeDelayControl:
        n = _joints(model)
        gain = np.asarray(self.gain, dtype=float)
        if gain.ndim == 1:
            gain = np.diag(per_channel("gain", list(gain), n, "joint"))
        if gain.shape != (n, n):
            raise FieldError("gain", f"expected {n} values or an {n}×{n} matrix, got {gain.shape}")
        if np.linalg.matrix_rank(gain) < n:
            raise FieldError("gain", "M̄ must be invertible (001 eq. 8)")
        return TimeDelayControl(
            gain=self.scale * gain,
            kp=per_channel("kp", self.kp, n, "joint"),
            kv=per_channel("kv", self.kv, n, "joint"),
            sample_time=sample_time,
        )


@register("controller", "feedforward")
class FeedforwardConfig(ComponentConfig):
    """``DynamicFeedforward``: nominal Newton–Euler torques on the reference plus PD with
    ``kp`` (N·m/rad) and ``kv`` (N·m·s/rad)."""

    kind: Literal["feedforward"] = "feedforward"
    kp: Gains
    kv: Gains

    example = {"kp": [400.0, 200.0], "kv": [40.0, 20.0]}

    def build(self, model: Any, sample_time: float) -> DynamicFeedforward:
        _rigid_model(model, "feedforward")
        n = _joints(model)
        return DynamicFeedforward(
            model=model,
            kp=per_channel("kp", self.kp, n, "joint"),
            kv=per_channel("kv", self.kv, n, "joint"),
        )
