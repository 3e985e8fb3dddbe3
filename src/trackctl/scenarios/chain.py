"""Sensor and actuator tables: chains of named stages."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from trackctl.errors import FieldError
from trackctl.registry import ComponentConfig


@dataclass(frozen=True)
class ChainConfig:
    """A validated ``[sensor]`` or ``[actuator]`` table: its stages, in the order applied.

    Attributes
    ----------
    kind : str
        ``"sensor"`` or ``"actuator"``.
    stages : tuple of (str, ComponentConfig)
        Stage names and configs; empty for the ideal sensor or actuator.
    """

    kind: str
    stages: tuple[tuple[str, ComponentConfig], ...] = ()

    def build(self, plant: Any, sample_time: float):
        """The ``SensorChain`` or ``ActuatorChain`` of the built stages."""
        from trackctl.actuation.chain import ActuatorChain
        from trackctl.sensing.chain import SensorChain

        built = []
        for name, config in self.stages:
            try:
                built.append(config.build(plant, sample_time))
            except FieldError as exc:
                raise FieldError(f"{name}.{exc.key}", exc.message) from None
        chain = SensorChain if self.kind == "sensor" else ActuatorChain
        return chain(stages=tuple(built))

    def describe(self) -> str:
        """One line per stage, ``name (kind)``, for reports."""
        return ", ".join(f"{name} ({cfg.kind})" for name, cfg in self.stages) or "ideal"
