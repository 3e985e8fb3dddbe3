"""Four-chain 3T1R parallel kinematic machines (H4, VELOCE): 002_d28e304496bdd0df.txt §2 and
004_bf06b69dff1ccaf8.txt §II.

Each chain ``i`` has a motor at ``P_i`` on the base turning a lever ``P_iB_i`` (length ``l``,
002's "forearm") about the axis ``u_i``, and a parallelogram bar ``B_iA_i`` (length ``L``,
002's "arm") to the point ``A_i = D + R_z(θ) c_i`` of the platform (002's nacelle, 004's
traveling plate), whose pose is ``x = [D_x, D_y, D_z, θ]``. The parallelograms keep the
platform horizontal, so four chains give three translations and one rotation about z.

*Our simplification (stated in the scenarios):* the articulated nacelle of the H4 and the
amplified plate of VELOCE are modelled as one rigid platform whose attachment points turn
with ``θ``; 002's Jacobian (eqs. 3–4), whose fourth column is ``(DC_i × A_iB_i)_z``, is
exactly this model's.

**Inverse geometric model** (closed form). ``|B_i(q_i) − A_i(x)| = L`` with
``B_i = P_i + l (cos q_i v_i + sin q_i w_i)``, ``w_i = u_i × v_i``, is
``a cos q_i + b sin q_i = c`` with ``a = 2 l d·v_i``, ``b = 2 l d·w_i``,
``c = L² − |d|² − l²``, ``d = P_i − A_i``:
``q_i = atan2(b, a) + s_i acos(c / √(a² + b²))`` on the branch ``s_i = ±1``.

**Jacobian** (eqs. 2–4): ``J_x q̇``-rows ``[A_iB_i, (DC_i × A_iB_i)_z]`` and
``J_q = diag((P_iB_i × A_iB_i) · u_i)`` give ``ẋ = J q̇`` with ``J = J_x⁻¹ J_q``.

**Forward geometric model**: Newton's iteration of eq. 1, ``x ← x + J (q − IGM(x))``.

**Dynamics** (002 eqs. 5–8; 004 eqs. 1–5 have the same structure):

    Γ = I q̈ + Jᵀ M (ẍ − G),    ẍ = J q̈ + J̇ q̇

with ``I`` the diagonal joint inertias (motor, lever and the forearm share) and
``M = diag(m, m, m, I_z)`` the platform. The plant integrates the platform pose: with
``K = J⁻¹ = ∂q/∂x`` and ``q̈ = K ẍ + h`` (``h`` the second-order term of the IGM along
``ẋ``), ``(M + Kᵀ I K) ẍ = Kᵀ Γ − Kᵀ I h + M G``. The joint-space form for controllers is
``M(q) q̈ + N(q, q̇) = Γ`` with ``M(q) = I + JᵀMJ`` and ``N = −JᵀM(J h + G)``, evaluated at
the pose given by the forward model.

**Joint friction** (not in 002's or 004's models; 004 calls its joints' friction negligible,
002 says nothing, so it is a stated assumption of the scenarios): each motor joint
has a smooth Coulomb plus viscous torque opposing its rate,

    τ_f = s (f_c tanh(q̇ / v_s) + f_v q̇)

with ``s`` the ``friction_scale`` a sweep varies. It enters as ``Γ − τ_f`` in the pose
dynamics and as part of ``N(q, q̇)`` in the joint-space model, so a nominal model with
``s = 0`` does not know it. Its power is ``−q̇ᵀτ_f ≤ 0``: it only dissipates.

**Encoders**: both machines read their motors with incremental encoders (002 §2: "an
incremental position encoder"; 004 §IV: 5000 pulses per revolution), modelled by
``trackctl.sensing.quantizer.IncrementalEncoder``: the count, with the count edges at a
phase of the joint angle drawn once per run (the only random element of the default
sensing).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.core.params import Param, param
from trackctl.core.types import Reference


def _rz(theta: jax.Array) -> jax.Array:
    c, s = jnp.cos(theta), jnp.sin(theta)
    return jnp.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class Delta4(eqx.Module):
    """A four-chain 3T1R PKM; plant state ``[x, ẋ]`` (pose, m and rad), input motor torques
    (N·m), output ``[q, q̇]`` (rad).

    Attributes
    ----------
    motor_position : jax.Array, shape (4, 3)
        ``P_i`` (m, base frame).
    motor_axis : jax.Array, shape (4, 3)
        Unit ``u_i``.
    lever_zero : jax.Array, shape (4, 3)
        Unit lever direction ``v_i`` at ``q_i = 0`` (perpendicular to ``u_i``).
    lever_length, bar_length : jax.Array
        ``l`` and ``L`` (m).
    attachment : jax.Array, shape (4, 3)
        ``c_i`` = DC_i, the bar ends on the platform in its frame (m).
    branch : jax.Array, shape (4,)
        ``s_i = ±1``, the IGM's elbow branch.
    joint_inertia : jax.Array, shape (4,)
        ``I`` (kg·m²).
    platform_mass, platform_inertia : jax.Array
        ``m`` (kg) and ``I_z`` (kg·m²).
    gravity : jax.Array, shape (3,)
        ``G`` (m/s², base frame); zero to neglect it as 004 does.
    home : jax.Array, shape (4,)
        Pose that starts the forward model's Newton iteration.
    friction_coulomb : jax.Array, shape (4,)
        ``f_c`` per joint (N·m); zero by default.
    friction_viscous : jax.Array, shape (4,)
        ``f_v`` per joint (N·m·s/rad); zero by default.
    friction_velocity : jax.Array
        ``v_s`` of the smooth sign (rad/s).
    friction_scale : jax.Array
        ``s``, the factor on both friction terms (1: the values above, 0: frictionless).
    newton_iterations : int
        Iterations of eq. 1 (static).
    """

    motor_position: Param = param()
    motor_axis: Param = param()
    lever_zero: Param = param()
    lever_length: Param = param()
    bar_length: Param = param()
    attachment: Param = param()
    branch: Param = param()
    joint_inertia: Param = param()
    platform_mass: Param = param()
    platform_inertia: Param = param()
    gravity: Param = param()
    home: Param = param()
    friction_coulomb: Param = param(0.0)
    friction_viscous: Param = param(0.0)
    friction_velocity: Param = param(0.05)
    friction_scale: Param = param(1.0)
    newton_iterations: int = eqx.field(static=True, default=8)

    n_dof = 4
    n_state = 8
    n_input = 4
    n_output = 8
    n_tracked = 4

    # --- geometry -------------------------------------------------------------------------
    def elbows(self, q: jax.Array) -> jax.Array:
        """``B_i`` (4, 3)."""
        w = jnp.cross(self.motor_axis, self.lever_zero)
        c, s = jnp.cos(q)[:, None], jnp.sin(q)[:, None]
        return self.motor_position + self.lever_length * (c * self.lever_zero + s * w)

    def platform_points(self, x: jax.Array) -> jax.Array:
        """``A_i = D + R_z(θ) c_i`` (4, 3)."""
        rot = _rz(x[3])
        return x[:3] + (rot[None] * self.attachment[:, None, :]).sum(-1)

    def inverse_geometric(self, x: jax.Array) -> jax.Array:
        """Joint positions ``q`` (rad) of the pose ``x`` (closed form)."""
        d = self.motor_position - self.platform_points(x)
        w = jnp.cross(self.motor_axis, self.lever_zero)
        a = 2.0 * self.lever_length * (d * self.lever_zero).sum(-1)
        b = 2.0 * self.lever_length * (d * w).sum(-1)
        c = self.bar_length**2 - (d * d).sum(-1) - self.lever_length**2
        ratio = jnp.clip(c / jnp.sqrt(a**2 + b**2), -1.0, 1.0)
        return jnp.arctan2(b, a) + self.branch * jnp.arccos(ratio)

    def jacobian_matrices(self, x: jax.Array, q: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``J_x`` (4, 4) and the diagonal of ``J_q`` (4,) of 002 eqs. 3–4 at ``(x, q)``."""
        a = self.platform_points(x)
        b = self.elbows(q)
        ab = b - a
        dc = (_rz(x[3])[None] * self.attachment[:, None, :]).sum(-1)
        moment = dc[:, 0] * ab[:, 1] - dc[:, 1] * ab[:, 0]
        jx = jnp.concatenate([ab, moment[:, None]], axis=1)
        pb = b - self.motor_position
        jq = (jnp.cross(pb, ab) * self.motor_axis).sum(-1)
        return jx, jq

    def jacobian(self, x: jax.Array) -> jax.Array:
        """``J = J_x⁻¹ J_q`` (eq. 2): ``ẋ = J q̇`` at the pose ``x``."""
        jx, jq = self.jacobian_matrices(x, self.inverse_geometric(x))
        return jnp.linalg.solve(jx, jnp.diag(jq))

    def forward_geometric(self, q: jax.Array) -> jax.Array:
        """The pose ``x`` of joint positions ``q``: eq. 1's Newton iteration from ``home``."""

        def newton(_, x):
            q_n = self.inverse_geometric(x)
            jx, jq = self.jacobian_matrices(x, q_n)
            return x + jnp.linalg.solve(jx, jq * (q - q_n))

        return jax.lax.fori_loop(0, self.newton_iterations, newton, self.home)

    def forward_kinematics(self, q: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Platform rotation (3, 3) and position (3,) (m) from joint positions, as the
        papers compute the measured pose from the encoders.
        """
        x = self.forward_geometric(q)
        return _rz(x[3]), x[:3]

    # --- dynamics -------------------------------------------------------------------------
    def _platform_matrix(self) -> jax.Array:
        m = self.platform_mass
        return jnp.diag(jnp.stack([m, m, m, self.platform_inertia]))

    def _second_order(self, x, xd) -> tuple[jax.Array, jax.Array]:
        """``K ẋ`` (= q̇) and ``h`` with ``q̈ = K ẍ + h`` along ``ẋ``."""

        def qdot(x):
            return jax.jvp(self.inverse_geometric, (x,), (xd,))[1]

        return jax.jvp(qdot, (x,), (xd,))

    def _generalised_gravity(self) -> jax.Array:
        return jnp.concatenate([self.gravity, jnp.zeros(1)])

    def joint_friction(self, qd: jax.Array) -> jax.Array:
        """``τ_f = s (f_c tanh(q̇/v_s) + f_v q̇)`` (N·m) at the joint rates ``qd`` (rad/s)."""
        coulomb = self.friction_coulomb * jnp.tanh(qd / self.friction_velocity)
        return self.friction_scale * (coulomb + self.friction_viscous * qd)

    def pose_acceleration(self, x, xd, tau) -> jax.Array:
        """``ẍ`` of the platform for motor torques ``tau`` (the joints' friction opposing)."""
        k = jax.jacfwd(self.inverse_geometric)(x)
        qd, h = self._second_order(x, xd)
        tau = tau - self.joint_friction(qd)
        ik = self.joint_inertia[:, None] * k
        m = self._platform_matrix()
        lhs = m + k.T @ ik
        rhs = k.T @ (tau - self.joint_inertia * h) + m @ self._generalised_gravity()
        return jnp.linalg.solve(lhs, rhs)

    def energy(self, x: jax.Array) -> jax.Array:
        """Kinetic energy plus gravity potential (J) of the state ``[x, ẋ]``."""
        pose, rate = x[:4], x[4:]
        qd = jax.jvp(self.inverse_geometric, (pose,), (rate,))[1]
        kinetic = (
            0.5 * (self.joint_inertia * qd**2).sum() + 0.5 * rate @ self._platform_matrix() @ rate
        )
        return kinetic - self.platform_mass * (self.gravity @ pose[:3])

    def dynamics(self, t, x, u) -> jax.Array:
        """State derivative at ``t`` for input ``u`` (``Plant.dynamics``)."""
        return jnp.concatenate([x[4:], self.pose_acceleration(x[:4], x[4:], u)])

    def output(self, x) -> jax.Array:
        """The output the sensors see (``Plant.output``)."""
        q, qd = jax.jvp(self.inverse_geometric, (x[:4],), (x[4:],))
        return jnp.concatenate([q, qd])

    def initial_state(self, ref: Reference) -> jax.Array:
        """The state sitting on ``ref`` (``Plant.initial_state``)."""
        pose = self.forward_geometric(ref.pos)
        return jnp.concatenate([pose, self.jacobian(pose) @ ref.vel])

    def signal_names(self) -> dict[str, list[str]]:
        """Names of the state, input and output channels."""
        q = [f"q{i + 1}" for i in range(4)]
        return {
            "state": ["x", "y", "z", "theta", "x_dot", "y_dot", "z_dot", "theta_dot"],
            "input": [f"tau{i + 1}" for i in range(4)],
            "output": q + [f"{name}_dot" for name in q],
        }

    def signal_units(self) -> dict[str, list[str]]:
        """Units of the state, input and output channels."""
        return {
            "state": ["m", "m", "m", "rad", "m/s", "m/s", "m/s", "rad/s"],
            "input": ["N·m"] * 4,
            "output": ["rad"] * 4 + ["rad/s"] * 4,
        }

    def joint_state(self, x: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``(q, q̇)`` of the state ``[x, ẋ]``."""
        y = self.output(x)
        return y[:4], y[4:]

    def sample_states(self, n: int, seed: int = 0):
        """``n`` states near ``home``: ±20 mm, ±0.2 rad, rates ±0.1 (m/s, rad/s)."""
        rng = np.random.default_rng(seed)
        pose = np.asarray(self.home) + rng.uniform(-1, 1, (n, 4)) * [0.02, 0.02, 0.02, 0.2]
        return np.concatenate([pose, rng.uniform(-0.1, 0.1, (n, 4))], axis=1)

    # --- joint-space model for controllers -----------------------------------------------
    def mass_matrix(self, q: jax.Array) -> jax.Array:
        """``M(q) = I + JᵀMJ`` (kg·m²)."""
        j = self.jacobian(self.forward_geometric(q))
        return jnp.diag(self.joint_inertia) + j.T @ self._platform_matrix() @ j

    def bias(self, q: jax.Array, qd: jax.Array) -> jax.Array:
        """``N(q, q̇) = JᵀM(J̇q̇ − G) + τ_f(q̇)`` (N·m), with ``J̇q̇ = −J h``."""
        x = self.forward_geometric(q)
        j = self.jacobian(x)
        _, h = self._second_order(x, j @ qd)
        inertial = j.T @ self._platform_matrix() @ (-(j @ h) - self._generalised_gravity())
        return inertial + self.joint_friction(qd)

    def forward_dynamics(self, q, qd, tau) -> jax.Array:
        """``q̈ = M(q)⁻¹ (Γ − N(q, q̇))``."""
        return jnp.linalg.solve(self.mass_matrix(q), tau - self.bias(q, qd))

    def inverse_dynamics(self, q, qd, qdd) -> jax.Array:
        """``Γ = M(q) q̈ + N(q, q̇)`` (eq. 5)."""
        return self.mass_matrix(q) @ qdd + self.bias(q, qd)

    def gravity_torque(self, q: jax.Array) -> jax.Array:
        """Generalised gravity forces ``G(q)`` at rest (friction is zero at rest)."""
        return self.bias(q, jnp.zeros(4))
