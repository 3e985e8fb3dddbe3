"""An actuation chain: stages applied in order, itself an ``Actuator``."""

from __future__ import annotations

import equinox as eqx
import jax


class ActuatorChain(eqx.Module):
    """Apply ``stages`` to the command in order; an empty chain applies it unchanged.

    Attributes
    ----------
    stages : tuple of Actuator
        The stages, first applied first (e.g. saturation, rate limit, effectiveness, bias).
    """

    stages: tuple = ()

    def init(self, key: jax.Array) -> tuple:
        return tuple(s.init(jax.random.fold_in(key, i)) for i, s in enumerate(self.stages))

    def apply(self, state: tuple, u: jax.Array, t: jax.Array):
        new = []
        for stage, s in zip(self.stages, state, strict=True):
            s, u = stage.apply(s, u, t)
            new.append(s)
        return tuple(new), u
