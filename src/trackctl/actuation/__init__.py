"""Actuation chains between the controller's command and the plant input.

Stages (each an ``Actuator``): ``Saturation``, ``RateLimit``, ``Effectiveness`` and ``Bias``
on piecewise-constant ``Schedule``s (scheduled faults); ``ActuatorChain`` composes them.
"""

from trackctl.actuation.chain import ActuatorChain
from trackctl.actuation.configs import (
    BiasConfig,
    EffectivenessConfig,
    RateLimitConfig,
    SaturationConfig,
)
from trackctl.actuation.rate_limit import RateLimit
from trackctl.actuation.saturation import Saturation
from trackctl.actuation.schedule import Bias, Effectiveness, Schedule

__all__ = [
    "ActuatorChain",
    "Bias",
    "BiasConfig",
    "Effectiveness",
    "EffectivenessConfig",
    "RateLimit",
    "RateLimitConfig",
    "Saturation",
    "SaturationConfig",
    "Schedule",
]
