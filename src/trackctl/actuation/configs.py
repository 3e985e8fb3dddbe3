"""Scenario tables of the actuation chains, and how each is built."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np

from trackctl.actuation.ideal import IdealActuator
from trackctl.actuation.saturation import Saturation
from trackctl.core.vectors import per_channel
from trackctl.errors import FieldError
from trackctl.registry import ComponentConfig, register
from trackctl.scenarios.units import Torque, Torques


@register("actuator", "ideal")
class IdealActuatorConfig(ComponentConfig):
    """``IdealActuator``: inputs applied as commanded."""

    kind: Literal["ideal"] = "ideal"

    def build(self, plant: Any, sample_time: float) -> IdealActuator:
        return IdealActuator()


@register("actuator", "saturation")
class SaturationConfig(ComponentConfig):
    """``Saturation``: ``limit`` per input channel (N·m), or one value for all."""

    kind: Literal["saturation"] = "saturation"
    limit: Torque | Torques

    example = {"limit": [50.0, 20.0]}

    def build(self, plant: Any, sample_time: float) -> Saturation:
        limit = per_channel("limit", self.limit, int(plant.n_input), "input")
        if np.any(limit <= 0):
            raise FieldError("limit", "must be positive (N·m)")
        return Saturation(limit=limit)
