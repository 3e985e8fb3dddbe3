"""Measurement chains between the plant output and the controller."""

from trackctl.sensing.configs import IdealSensorConfig
from trackctl.sensing.ideal import IdealSensor

__all__ = ["IdealSensor", "IdealSensorConfig"]
