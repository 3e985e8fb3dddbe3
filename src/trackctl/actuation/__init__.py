"""Actuation chains between the controller's command and the plant input."""

from trackctl.actuation.configs import IdealActuatorConfig, SaturationConfig
from trackctl.actuation.ideal import IdealActuator
from trackctl.actuation.saturation import Saturation

__all__ = ["IdealActuator", "IdealActuatorConfig", "Saturation", "SaturationConfig"]
