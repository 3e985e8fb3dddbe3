"""A sensor chain: stages applied in order, itself a ``Sensor``."""

from __future__ import annotations

import equinox as eqx
import jax

from trackctl.core.types import Measurement


class SensorChain(eqx.Module):
    """Apply ``stages`` in order; an empty chain is the ideal sensor (exact, age 0).

    Each stage gets its own key, ``fold_in(key, i)`` for stage ``i``, so adding a stage
    does not change the draws of the others.

    Attributes
    ----------
    stages : tuple of Sensor
        The stages, first applied first.
    """

    stages: tuple = ()

    def init(self, key: jax.Array) -> tuple:
        return tuple(s.init(jax.random.fold_in(key, i)) for i, s in enumerate(self.stages))

    def step(self, state: tuple, meas: Measurement, t: jax.Array, key: jax.Array):
        new = []
        for i, (stage, s) in enumerate(zip(self.stages, state, strict=True)):
            s, meas = stage.step(s, meas, t, jax.random.fold_in(key, i))
            new.append(s)
        return tuple(new), meas
