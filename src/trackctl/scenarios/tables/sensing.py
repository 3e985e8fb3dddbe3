"""Scenario tables of the sensor stages, and how each is built.

A scenario's ``[sensor]`` table holds named stages applied in file order (or in the order
listed by ``sensor.order``), e.g. ``[sensor.encoder] kind = "quantizer"``. Stages act on the
plant's output vector; for mechanical plants that is ``[q, q̇]`` and the default channels of
quantizers and noise are the positions ``q``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

import numpy as np
from annotated_types import Ge, Gt, Lt, MinLen
from pydantic import model_validator

from trackctl.core.channels import select, spread
from trackctl.core.integrators import whole_periods
from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError
from trackctl.scenarios.registry import ComponentTable, register
from trackctl.scenarios.units import Angle, Angles, AngularFrequency, Time
from trackctl.sensing.lag import StochasticLag
from trackctl.sensing.noise import AR1Noise, WhiteNoise
from trackctl.sensing.quantizer import IncrementalEncoder, Quantizer
from trackctl.sensing.velocity import VelocityEstimator

Channels = list[Annotated[int, Ge(0)]] | None
NonNegative = Annotated[float, Ge(0)]


def _positions(plant: Any) -> range:
    return range(int(plant.n_tracked))


@register("sensor", "incremental_encoder")
class IncrementalEncoderTable(ComponentTable):
    """``IncrementalEncoder`` (the four-chain PKMs' motor encoders): ``counts_per_revolution``
    per channel (one value or one per channel), ``random_phase`` (true: the count edges' phase
    drawn once per run within one count; false: the plain quantizer). ``channels`` defaults
    to the tracked positions.
    """

    kind: Literal["incremental_encoder"] = "incremental_encoder"
    counts_per_revolution: Annotated[int, Gt(0)] | list[Annotated[int, Gt(0)]]
    random_phase: bool = True
    channels: Channels = None

    example = {"counts_per_revolution": 20000}

    def build(self, plant: Any, sample_time: float) -> IncrementalEncoder:
        """The sensor stage this table describes."""
        chosen = select(self.channels, int(plant.n_output), _positions(plant))
        counts = per_channel(
            "counts_per_revolution",
            np.asarray(self.counts_per_revolution, dtype=float).tolist(),
            len(chosen),
        )
        step = spread("counts_per_revolution", list(2 * math.pi / counts), chosen,
                      int(plant.n_output))  # fmt: skip
        return IncrementalEncoder(resolution=step, random_phase=self.random_phase)


@register("sensor", "quantizer")
class QuantizerTable(ComponentTable):
    """``Quantizer``: ``counts_per_revolution`` (rotary encoders) or ``resolution`` (rad or m).

    ``channels`` defaults to the tracked positions.
    """

    kind: Literal["quantizer"] = "quantizer"
    counts_per_revolution: Annotated[int, Gt(0)] | list[Annotated[int, Gt(0)]] | None = None
    resolution: Angle | Angles | None = None
    channels: Channels = None

    example = {"counts_per_revolution": 4096}

    def build(self, plant: Any, sample_time: float) -> Quantizer:
        """The sensor stage this table describes."""
        chosen = select(self.channels, int(plant.n_output), _positions(plant))
        if (self.counts_per_revolution is None) == (self.resolution is None):
            raise FieldError(
                "resolution", "give exactly one of counts_per_revolution or resolution"
            )
        if self.counts_per_revolution is not None:
            counts = per_channel(
                "counts_per_revolution",
                np.asarray(self.counts_per_revolution, dtype=float).tolist(),
                len(chosen),
            )
            step = 2 * math.pi / counts
        else:
            assert self.resolution is not None
            step = per_channel("resolution", self.resolution, len(chosen))
            if np.any(step <= 0):
                raise FieldError("resolution", "must be positive")
        return Quantizer(resolution=spread("resolution", list(step), chosen, int(plant.n_output)))


@register("sensor", "white_noise")
class WhiteNoiseTable(ComponentTable):
    """``WhiteNoise``: ``std`` per chosen channel (output units); channels default to positions."""

    kind: Literal["white_noise"] = "white_noise"
    std: NonNegative | list[NonNegative]
    channels: Channels = None

    example = {"std": 1e-4}

    def build(self, plant: Any, sample_time: float) -> WhiteNoise:
        """The sensor stage this table describes."""
        chosen = select(self.channels, int(plant.n_output), _positions(plant))
        return WhiteNoise(std=spread("std", self.std, chosen, int(plant.n_output)))


@register("sensor", "ar1_noise")
class AR1NoiseTable(ComponentTable):
    """``AR1Noise``: ``alpha`` (0 ≤ α < 1) and ``std`` of the driving noise η (001 eq. 26)."""

    kind: Literal["ar1_noise"] = "ar1_noise"
    alpha: Annotated[float, Ge(0), Lt(1)] | list[Annotated[float, Ge(0), Lt(1)]]
    std: NonNegative | list[NonNegative]
    channels: Channels = None

    example = {"alpha": 0.9, "std": 1e-4}

    def build(self, plant: Any, sample_time: float) -> AR1Noise:
        """The sensor stage this table describes."""
        chosen = select(self.channels, int(plant.n_output), _positions(plant))
        m = int(plant.n_output)
        return AR1Noise(
            alpha=spread("alpha", self.alpha, chosen, m), std=spread("std", self.std, chosen, m)
        )


class SeriousLag(ComponentTable):
    """A window ``[start, stop)`` (s) in which every sample is ``lag`` (s) old."""

    start: Annotated[Time, Ge(0)]
    stop: Annotated[Time, Gt(0)]
    lag: Annotated[Time, Ge(0)]


@register("sensor", "lag")
class LagTable(ComponentTable):
    """``StochasticLag``: ``periods`` (lags in control periods) with ``probabilities``.

    000 Table 2: ``periods = [1, 2, 3, 4, 5, 6]``, ``probabilities = [0.1, 0.1, 0.2, 0.3,
    0.2, 0.1]``. ``serious`` lists windows of serious lag (000: start 0.80 s, stop 0.82 s,
    lag 0.2 s). Times must be whole control periods.
    """

    kind: Literal["lag"] = "lag"
    periods: Annotated[list[Annotated[int, Ge(0)]], MinLen(1)]
    probabilities: Annotated[list[NonNegative], MinLen(1)]
    serious: list[SeriousLag] = []

    example = {
        "periods": [1, 2, 3, 4, 5, 6],
        "probabilities": [0.1, 0.1, 0.2, 0.3, 0.2, 0.1],
        "serious": [{"start": 0.8, "stop": 0.82, "lag": 0.2}],
    }

    @model_validator(mode="after")
    def _distribution(self):
        problems = []
        total = sum(self.probabilities)
        if abs(total - 1.0) > 1e-9:
            problems.append(f"probabilities must sum to 1, they sum to {total:.6g}")
        if len(self.periods) != len(self.probabilities):
            problems.append(
                f"periods has {len(self.periods)} values but probabilities has "
                f"{len(self.probabilities)} (one probability per lag)"
            )
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def build(self, plant: Any, sample_time: float) -> StochasticLag:
        """The sensor stage this table describes."""
        windows = []
        for i, w in enumerate(self.serious):
            start = _periods(w.start, sample_time, f"serious[{i}].start")
            stop = _periods(w.stop, sample_time, f"serious[{i}].stop")
            if stop <= start:
                raise FieldError(f"serious[{i}].stop", "must be later than start")
            windows.append((start, stop, _periods(w.lag, sample_time, f"serious[{i}].lag")))
        starts, stops, lags = (np.array([w[j] for w in windows], dtype=np.int32) for j in range(3))
        with np.errstate(divide="ignore"):
            log_p = np.log(np.asarray(self.probabilities, dtype=float))
        return StochasticLag(
            periods=np.asarray(self.periods, dtype=np.int32),
            log_probabilities=log_p,
            window_start=starts,
            window_stop=stops,
            window_lag=lags,
            depth=max([*self.periods, *lags.tolist()]) + 1,
            channels=int(plant.n_output),
        )


def _periods(value: float, sample_time: float, key: str) -> int:
    """A time (s) as a whole number of control periods (0 stays 0)."""
    if value == 0:
        return 0
    try:
        return whole_periods(value, sample_time, key)
    except ValueError as exc:
        raise FieldError(key, str(exc)) from None


@register("sensor", "velocity")
class VelocityTable(ComponentTable):
    """``VelocityEstimator``: ``method`` backward | central | lowpass, ``cutoff`` for lowpass;
    ``start`` ``at_rest`` (the memory at the first position: the first estimate 0) or
    ``moving`` (the memory along the first sample's rates: a differentiator that was
    already running on a machine in motion at ``t = 0``).
    """

    kind: Literal["velocity"] = "velocity"
    method: Literal["backward", "central", "lowpass"]
    cutoff: Annotated[AngularFrequency, Gt(0)] | None = None
    start: Literal["at_rest", "moving"] = "at_rest"

    example = {"method": "lowpass", "cutoff": "50 Hz"}

    def build(self, plant: Any, sample_time: float) -> VelocityEstimator:
        """The sensor stage this table describes."""
        n = int(plant.n_tracked)
        if int(plant.n_output) < 2 * n:
            raise FieldError("method", "the plant's output has no rate channels to estimate")
        smoothing = 0.0
        if self.method == "lowpass":
            if self.cutoff is None:
                raise FieldError("cutoff", "the lowpass method needs a cutoff (rad/s or Hz)")
            nyquist = math.pi / sample_time
            if self.cutoff >= nyquist:
                raise FieldError(
                    "cutoff",
                    f"{self.cutoff:.6g} rad/s is at or above the Nyquist frequency of the "
                    f"control period ({nyquist:.6g} rad/s = {nyquist / (2 * math.pi):.6g} Hz)",
                )
            smoothing = math.exp(-self.cutoff * sample_time)
        elif self.cutoff is not None:
            raise FieldError("cutoff", f"only the lowpass method takes a cutoff, not {self.method}")
        return VelocityEstimator(
            method=self.method,
            n=n,
            sample_time=sample_time,
            smoothing=smoothing,
            moving=self.start == "moving",
        )
