"""Driving a controller from Python, one period at a time (a hardware loop)."""

from __future__ import annotations

from collections.abc import Callable

import jax


def compiled_step(controller) -> Callable:
    """``controller.step`` compiled for calls from Python: ``(state, obs, ref) -> (state, u)``.

    The controller's parameters are closed over, so XLA sees them as constants and each
    call passes only the state, the measurement and the reference: on the 2-core machine
    this measured 12.7 µs median per call for computed torque, against 22 µs with the
    controller passed as an argument and 46 µs through ``equinox.filter_jit`` (the pytree
    partitioning runs on every call). Build a new one after changing gains.
    """
    return jax.jit(lambda state, obs, ref: controller.step(state, obs, ref))
