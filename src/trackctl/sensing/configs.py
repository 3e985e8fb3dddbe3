"""Scenario tables of the sensor chains, and how each is built."""

from __future__ import annotations

from typing import Any, Literal

from trackctl.registry import ComponentConfig, register
from trackctl.sensing.ideal import IdealSensor


@register("sensor", "ideal")
class IdealSensorConfig(ComponentConfig):
    """``IdealSensor``: the controller sees the true output, undelayed."""

    kind: Literal["ideal"] = "ideal"

    def build(self, plant: Any, sample_time: float) -> IdealSensor:
        return IdealSensor()
