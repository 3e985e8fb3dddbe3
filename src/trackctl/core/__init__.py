"""Protocols, the closed-loop simulation and its trace."""

from trackctl.core.integrators import hold_and_integrate, rk4_step, steps_per_period
from trackctl.core.protocols import Actuator, Controller, Plant, Sensor, Trajectory
from trackctl.core.simulate import DEFAULT_STATE_BOUND, closed_loop, simulate
from trackctl.core.trace import Trace
from trackctl.core.types import Measurement, Reference

__all__ = [
    "Actuator",
    "Controller",
    "DEFAULT_STATE_BOUND",
    "Measurement",
    "Plant",
    "Reference",
    "Sensor",
    "Trace",
    "Trajectory",
    "closed_loop",
    "hold_and_integrate",
    "rk4_step",
    "simulate",
    "steps_per_period",
]
