"""Dynamic feedforward: Newton–Euler torques on the desired trajectory plus PD
(001_c1e28712b1a18749.txt §5's baseline).

    τ = τ̂_ID(q_d, q̇_d, q̈_d) + K_p e + K_v ė

with the inverse dynamics of the nominal model evaluated on the reference only, so the
feedback is pure PD. On a matched model that starts on the reference the feedforward alone
keeps it there. ``design`` multiplies per-joint gains by two factors, ``kp_scale`` and
``kv_scale``, and the gains of a named subset of joints (``wrist``) by a second pair,
``wrist_kp_scale`` and ``wrist_kv_scale``: the design inputs a tuning swarm moves while the
joints within each group keep their ratios.
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp

from trackctl.controllers.errors import joint_errors
from trackctl.core.params import Param, param, require
from trackctl.core.protocols import MechanicalPlant
from trackctl.core.types import Measurement, Reference


class DynamicFeedforward(eqx.Module):
    """Attributes: ``model`` (nominal, with ``inverse_dynamics``), ``kp`` (N·m/rad) and
    ``kv`` (N·m·s/rad), one per joint.
    """

    model: MechanicalPlant
    kp: Param = param()
    kv: Param = param()

    @classmethod
    def design(
        cls,
        model: MechanicalPlant,
        kp: jax.Array,
        kv: jax.Array,
        *,
        kp_scale: float | jax.Array = 1.0,
        kv_scale: float | jax.Array = 1.0,
        wrist: Sequence[int] = (),
        wrist_kp_scale: float | jax.Array = 1.0,
        wrist_kv_scale: float | jax.Array = 1.0,
    ) -> DynamicFeedforward:
        """Feedforward + PD with ``K_p,i = kp_scale · w_p,i · kp_i`` (N·m/rad) and
        ``K_v,i = kv_scale · w_v,i · kv_i`` (N·m·s/rad), where ``w_p,i = wrist_kp_scale`` and
        ``w_v,i = wrist_kv_scale`` on the joints listed in ``wrist`` (0-based joint indices)
        and 1 on the others; every scale is dimensionless.

        Raises
        ------
        FieldError
            On a scale unless positive, or on a ``wrist`` index that is not a joint of ``kp``
            or is listed twice.
        """
        require("kp_scale", jnp.asarray(kp_scale) > 0, f"must be positive, got {kp_scale}")
        require("kv_scale", jnp.asarray(kv_scale) > 0, f"must be positive, got {kv_scale}")
        require(
            "wrist_kp_scale",
            jnp.asarray(wrist_kp_scale) > 0,
            f"must be positive, got {wrist_kp_scale}",
        )
        require(
            "wrist_kv_scale",
            jnp.asarray(wrist_kv_scale) > 0,
            f"must be positive, got {wrist_kv_scale}",
        )
        kp = jnp.asarray(kp, dtype=jnp.float64)
        kv = jnp.asarray(kv, dtype=jnp.float64)
        n = int(kp.size)
        indices = [int(i) for i in wrist]
        bad = [i for i in indices if not 0 <= i < n]
        require("wrist", not bad, f"joint indices must be in 0..{n - 1}, got {bad}")
        require("wrist", len(set(indices)) == len(indices), f"lists a joint twice: {indices}")
        mask = jnp.zeros(n, dtype=jnp.float64).at[jnp.asarray(indices, dtype=int)].set(1.0)
        wp = 1.0 + mask * (jnp.asarray(wrist_kp_scale, dtype=jnp.float64) - 1.0)
        wv = 1.0 + mask * (jnp.asarray(wrist_kv_scale, dtype=jnp.float64) - 1.0)
        return cls(
            model=model,
            kp=jnp.asarray(kp_scale, dtype=jnp.float64) * wp * kp,
            kv=jnp.asarray(kv_scale, dtype=jnp.float64) * wv * kv,
        )

    def init(self, key: jax.Array) -> jax.Array:
        """Initial state (``Controller.init``)."""
        return 0.0 * self.kp

    def step(self, state, obs: Measurement, ref: Reference):
        """One control period: the new state and the command (``Controller.step``)."""
        e, ed = joint_errors(obs, ref)
        tau = self.model.inverse_dynamics(ref.pos, ref.vel, ref.acc) + self.kp * e + self.kv * ed
        return state, tau
