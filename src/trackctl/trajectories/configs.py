"""Scenario tables of the trajectories, and how each is built.

Positions are in rad (or with an angle unit, ``"30 deg"``); angular frequencies in rad/s
(or ``"0.5 Hz"``); times in s.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from annotated_types import Gt, MinLen

from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError
from trackctl.registry import ComponentConfig, register
from trackctl.scenarios.units import Angle, Angles, AngularFrequencies, AngularFrequency, Time
from trackctl.trajectories.one_minus_cos import OneMinusCos
from trackctl.trajectories.quintic import Quintic
from trackctl.trajectories.sinusoids import SumOfSines

AngleVector = Annotated[Angles, MinLen(1)]


class SineTerm(ComponentConfig):
    """One term ``A sin(ω t + φ)`` of a ``sum_of_sines`` trajectory."""

    amplitude: AngleVector
    angular_frequency: AngularFrequency | AngularFrequencies
    phase: Angle | Angles = 0.0


@register("trajectory", "sum_of_sines")
class SumOfSinesConfig(ComponentConfig):
    """``SumOfSines``: ``offset`` (one value per channel) and a list of ``terms``."""

    kind: Literal["sum_of_sines"] = "sum_of_sines"
    offset: AngleVector
    terms: Annotated[list[SineTerm], MinLen(1)]

    example = {
        "offset": [0.0, 0.0],
        "terms": [
            {"amplitude": [0.5236, 0.5236], "angular_frequency": 0.7854},
            {"amplitude": [-0.2618, -0.2618], "angular_frequency": 0.5236},
        ],
    }

    def build(self) -> SumOfSines:
        n = len(self.offset)
        rows = [
            (
                per_channel(f"terms[{i}].amplitude", term.amplitude, n),
                per_channel(f"terms[{i}].angular_frequency", term.angular_frequency, n),
                per_channel(f"terms[{i}].phase", term.phase, n),
            )
            for i, term in enumerate(self.terms)
        ]
        a, w, phi = (np.stack(col) for col in zip(*rows, strict=True))
        return SumOfSines(offset=self.offset, amplitude=a, angular_frequency=w, phase=phi)


@register("trajectory", "one_minus_cos")
class OneMinusCosConfig(ComponentConfig):
    """``OneMinusCos``: ``amplitude`` per channel, ``angular_frequency``, ``offset`` (default 0)."""

    kind: Literal["one_minus_cos"] = "one_minus_cos"
    amplitude: AngleVector
    angular_frequency: AngularFrequency | AngularFrequencies
    offset: Angle | Angles = 0.0

    example = {"amplitude": ["30 deg", "45 deg"], "angular_frequency": "1 Hz"}

    def build(self) -> OneMinusCos:
        n = len(self.amplitude)
        return OneMinusCos(
            offset=per_channel("offset", self.offset, n),
            amplitude=self.amplitude,
            angular_frequency=per_channel("angular_frequency", self.angular_frequency, n),
        )


@register("trajectory", "quintic")
class QuinticConfig(ComponentConfig):
    """``Quintic``: rest-to-rest from ``start`` to ``goal``, from ``t0`` over ``move_time``."""

    kind: Literal["quintic"] = "quintic"
    start: AngleVector
    goal: AngleVector
    t0: Time = 0.0
    move_time: Annotated[Time, Gt(0)] = 1.0

    example = {"start": [0.0, 0.0], "goal": [1.0, -0.5], "t0": 0.5, "move_time": 2.0}

    def build(self) -> Quintic:
        if len(self.goal) != len(self.start):
            raise FieldError(
                "goal", f"expected {len(self.start)} values (as start), got {len(self.goal)}"
            )
        return Quintic(start=self.start, goal=self.goal, t0=self.t0, move_time=self.move_time)
