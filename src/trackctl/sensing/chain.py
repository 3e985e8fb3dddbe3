"""A sensor chain: stages applied in order, itself a ``Sensor``."""

from __future__ import annotations

import equinox as eqx
import jax

from trackctl.core.types import Measurement


class SensorChain(eqx.Module):
    """Apply ``stages`` in order; an empty chain is the ideal sensor (exact, age 0).

    Each period the key is split once, ``split(key, len(stages))[i]`` for stage ``i``: with
    JAX's partitionable threefry (the default) key ``i`` does not depend on the number of
    stages, so appending a stage does not change the draws of the others. One split per
    period costs one hash; a ``fold_in`` per stage cost one each and halved the chain's
    rate.

    Attributes
    ----------
    stages : tuple of Sensor
        The stages, first applied first.
    """

    stages: tuple = ()

    def init(self, key: jax.Array) -> tuple:
        return tuple(s.init(jax.random.fold_in(key, i)) for i, s in enumerate(self.stages))

    def step(self, state: tuple, meas: Measurement, t: jax.Array, key: jax.Array):
        if not self.stages:
            return state, meas
        keys = jax.random.split(key, len(self.stages))
        new = []
        for stage, s, k in zip(self.stages, state, keys, strict=True):
            s, meas = stage.step(s, meas, t, k)
            new.append(s)
        return tuple(new), meas
