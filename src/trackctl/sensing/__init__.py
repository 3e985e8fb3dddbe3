"""Measurement chains between the plant output and the controller.

Stages (each a ``Sensor``): ``Quantizer``, ``WhiteNoise``, ``AR1Noise``, ``StochasticLag``,
``VelocityEstimator``; ``SensorChain`` composes them. ``fit_ar1`` fits 001's colored-noise
model to a recorded sequence.
"""

from trackctl.sensing.chain import SensorChain
from trackctl.sensing.configs import (
    AR1NoiseConfig,
    LagConfig,
    QuantizerConfig,
    VelocityConfig,
    WhiteNoiseConfig,
)
from trackctl.sensing.lag import StochasticLag
from trackctl.sensing.noise import AR1Noise, WhiteNoise, fit_ar1
from trackctl.sensing.quantizer import Quantizer
from trackctl.sensing.velocity import VelocityEstimator

__all__ = [
    "AR1Noise",
    "AR1NoiseConfig",
    "LagConfig",
    "Quantizer",
    "QuantizerConfig",
    "SensorChain",
    "StochasticLag",
    "VelocityConfig",
    "VelocityEstimator",
    "WhiteNoise",
    "WhiteNoiseConfig",
    "fit_ar1",
]
