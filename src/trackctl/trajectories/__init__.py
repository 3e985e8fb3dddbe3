"""Analytic references: position, velocity and acceleration in closed form."""

from trackctl.trajectories.configs import OneMinusCosConfig, QuinticConfig, SumOfSinesConfig
from trackctl.trajectories.one_minus_cos import OneMinusCos
from trackctl.trajectories.quintic import Quintic
from trackctl.trajectories.sinusoids import SumOfSines

__all__ = [
    "OneMinusCos",
    "OneMinusCosConfig",
    "Quintic",
    "QuinticConfig",
    "SumOfSines",
    "SumOfSinesConfig",
]
