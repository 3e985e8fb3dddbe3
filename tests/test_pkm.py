"""The four-chain PKMs (H4, VELOCE): geometric models, Jacobian, dynamics."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from trackctl.core.integrators import hold_and_integrate
from trackctl.core.types import Measurement, Reference
from trackctl.scenarios.tables.plants import H4Table, VeloceTable

MACHINES = {"h4": H4Table, "veloce": VeloceTable}

# Compiled once for both machines (the model is an argument: same structure, other leaves).
fgm_batch = jax.jit(lambda m, q: jax.vmap(m.forward_geometric)(q))
igm_batch = jax.jit(lambda m, x: jax.vmap(m.inverse_geometric)(x))
derivative = jax.jit(lambda m, x, u: jax.vmap(lambda s: m.dynamics(0.0, s, u))(x))


@jax.jit
def jacobians(m, x):
    """``J(x)``, ``∂IGM/∂x`` and ``det J_x`` at poses ``x`` (n, 4)."""

    def one(x):
        jx, _ = m.jacobian_matrices(x, m.inverse_geometric(x))
        return m.jacobian(x), jax.jacfwd(m.inverse_geometric)(x), jnp.linalg.det(jx)

    return jax.vmap(one)(x)


@jax.jit
def joint_accelerations(m, x, tau):
    """``q̈`` of the pose dynamics along ``ẋ`` and ``forward_dynamics(q, q̇, τ)`` at ``x``."""

    def one(x):
        q, qd = m.joint_state(x)
        xdot = m.dynamics(0.0, x, tau)
        _, qdd = jax.jvp(lambda s: m.joint_state(s)[1], (x,), (xdot,))
        return qdd, m.forward_dynamics(q, qd, tau)

    return jax.vmap(one)(x)


@jax.jit
def energy_rate_and_power(m, x):
    """``dE/dt`` along the unforced dynamics and ``−q̇ᵀτ_f`` at states ``x``."""

    def one(x):
        rate = jax.jvp(m.energy, (x,), (m.dynamics(0.0, x, jnp.zeros(4)),))[1]
        _, qd = m.joint_state(x)
        return rate, -(qd @ m.joint_friction(qd))

    return jax.vmap(one)(x)


@jax.jit
def energies(m, x0):
    """Energy after each of 500 unforced RK4 steps of 0.1 ms (0.5 s), from ``x0``."""

    def step(x, _):
        x = hold_and_integrate(m, 0.0, x, jnp.zeros(4), 1e-4, 10)
        return x, m.energy(x)

    return jnp.concatenate([m.energy(x0)[None], jax.lax.scan(step, x0, None, 500)[1]])


def moving_state(m):
    return jnp.concatenate([jnp.asarray(m.home) + jnp.array([0.01, -0.01, 0.005, 0.1]),
                            jnp.array([0.05, 0.08, -0.03, 0.5])])  # fmt: skip


def poses(machine, count=20, seed=0, reach=(0.05, 0.05, 0.04, 0.4)):
    rng = np.random.default_rng(seed)
    return np.asarray(machine.home) + rng.uniform(-1, 1, (count, 4)) * np.asarray(reach)


@pytest.mark.parametrize("name", MACHINES)
def test_forward_model_inverts_the_inverse_model(name):
    """IGM∘FGM and FGM∘IGM are the identity to 1e-10 over ±50 mm, ±40 mm in z, ±0.4 rad."""
    m = MACHINES[name]().build()
    x = jnp.asarray(poses(m))
    q = igm_batch(m, x)
    np.testing.assert_allclose(fgm_batch(m, q), x, atol=1e-10)
    np.testing.assert_allclose(igm_batch(m, fgm_batch(m, q)), q, atol=1e-10)


@pytest.mark.parametrize("name", MACHINES)
def test_eq_2_jacobian_is_the_inverse_of_the_igm_derivative(name):
    """J = J_x⁻¹ J_q (002 eqs. 2–4) equals (∂IGM/∂x)⁻¹ from jax.jacfwd, to 1e-9 relative;
    |det J_x| stays away from zero over the sampled workspace (no singularity)."""
    m = MACHINES[name]().build()
    j, k, det = jacobians(m, jnp.asarray(poses(m, 8, seed=1)))
    np.testing.assert_allclose(j @ k, np.broadcast_to(np.eye(4), j.shape), atol=1e-9)
    assert float(jnp.min(jnp.abs(det))) > 1e-4


@pytest.mark.parametrize("name", MACHINES)
def test_energy_is_conserved_without_torque_or_gravity(name):
    """Zero torque, gravity and friction off: RK4 at 0.1 ms over 0.5 s keeps the energy to 1e-8
    relative (RK4's error at this step)."""
    m = MACHINES[name](gravity=[0.0, 0.0, 0.0], friction_scale=0.0).build()
    e = np.asarray(energies(m, moving_state(m)))
    assert abs(e[-1] - e[0]) < 1e-8 * e[0]


@pytest.mark.parametrize("name", MACHINES)
def test_pose_dynamics_and_joint_space_model_agree(name):
    """The plant integrates the pose; controllers use M(q) q̈ + N = Γ. The joint
    acceleration of the pose dynamics equals forward_dynamics(q, q̇, Γ) to 1e-9."""
    m = MACHINES[name]().build()
    x = jnp.asarray(m.sample_states(4, seed=2))
    qdd, model = joint_accelerations(m, x, jnp.array([0.3, -0.2, 0.1, 0.05]))
    np.testing.assert_allclose(qdd, model, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", MACHINES)
def test_friction_scale_zero_is_the_frictionless_model(name):
    """friction_scale = 0 with the cited f_c, f_v gives the state derivative of the model
    with f_c = f_v = 0, to 1e-12 (what --set plant.friction_scale=0 builds); scale 1 differs."""
    off = MACHINES[name](friction_scale=0.0).build()
    none = MACHINES[name](friction_coulomb=0.0, friction_viscous=0.0).build()
    cited = MACHINES[name]().build()
    tau = jnp.array([0.3, -0.2, 0.1, 0.05])
    x = jnp.asarray(off.sample_states(4, seed=3))
    f_off, f_none, f_cited = (derivative(m, x, tau) for m in (off, none, cited))
    np.testing.assert_allclose(f_off, f_none, rtol=0, atol=1e-12)
    assert float(jnp.min(jnp.max(jnp.abs(f_cited - f_none), axis=1))) > 1e-3


@pytest.mark.parametrize("name", MACHINES)
def test_friction_dissipates_energy_at_the_rate_of_its_power(name):
    """Zero torque, gravity off, friction doubled: dE/dt along the dynamics equals
    −q̇ᵀτ_f(q̇) to 1e-9 (relative to |q̇ᵀτ_f|) at sampled states, and RK4 at 0.1 ms over 0.5 s
    never lets the energy rise (by more than 1e-12 J a step) and takes off over 10 %."""
    m = MACHINES[name](gravity=[0.0, 0.0, 0.0], friction_scale=2.0).build()
    states = jnp.asarray(m.sample_states(4, seed=4))
    rate, power = (np.asarray(v) for v in energy_rate_and_power(m, states))
    assert np.all(power < 0)
    assert np.all(np.abs(rate - power) <= 1e-9 * np.abs(power))
    energy = np.asarray(energies(m, moving_state(m)))
    assert np.all(np.diff(energy) <= 1e-12) and energy[-1] < 0.9 * energy[0]


def test_hold_preload_is_the_torque_the_true_h4_needs_on_the_moving_start():
    """PID's preloaded integral drives the true H4, on the circle's start (moving at 2 rad/s),
    with the reference's acceleration: forward_dynamics(q_d, q̇_d, I₀) = q̈_d(0) to 1e-8
    rad/s² (gravity, friction and inertia included); CTC's command at zero error with its
    preloaded ∫e is the same torque to 1e-9 N·m."""
    from types import SimpleNamespace

    from trackctl.scenarios import load_named
    from trackctl.scenarios.registry import DesignContext

    scenario = load_named("h4-pfc-circle")
    plant, nominal = scenario.plant.build(), scenario.nominal.build()
    trajectory = scenario.trajectory.build(nominal)
    context = DesignContext(nominal, scenario.sample_time, trajectory,
                            machine=SimpleNamespace(plant=plant))  # fmt: skip
    ref = trajectory.reference(0.0)
    integral = scenario.controllers["pid"].build(context).integral0
    assert float(jnp.max(jnp.abs(plant.joint_friction(ref.vel)))) > 0.5  # moving start
    ctc = scenario.controllers["ctc"].build(context)
    obs = Measurement(value=jnp.concatenate([ref.pos, ref.vel]), age=jnp.zeros((), jnp.int32))

    @jax.jit
    def check(plant, ctc, obs, ref, integral):
        qdd = plant.forward_dynamics(ref.pos, ref.vel, integral)
        return qdd, ctc.step(ctc.init(jax.random.key(0)), obs, ref)[1]

    qdd, tau = check(plant, ctc, obs, ref, integral)
    np.testing.assert_allclose(qdd, ref.acc, atol=1e-8)
    np.testing.assert_allclose(tau, integral, atol=1e-9)


def test_hold_preload_without_a_machine_names_its_key():
    """preload = "hold" with no machine in the design context raises FieldError on preload
    (it used to return zeros)."""
    from trackctl.errors import FieldError
    from trackctl.scenarios.registry import DesignContext
    from trackctl.scenarios.tables.controllers import PIDTable

    m = H4Table().build()
    table = PIDTable(kp=500.0, ki=5000.0, kd=6.0, preload="hold")

    class Still:
        def reference(self, t):
            z = jnp.zeros(4)
            return Reference(z, z, z)

    with pytest.raises(FieldError, match="preload"):
        table.inputs(DesignContext(model=m, sample_time=1.5e-3, trajectory=Still()))


def test_encoder_phase_is_one_draw_within_a_count_and_reads_within_half_a_count():
    """The incremental encoder's phase is drawn once per run in [−r/2, r/2) (different keys,
    different phases), its reading is within r/2 of the angle (exact bound, 1e-15 slack) and
    a multiple of r away from the phase; without random_phase it is the plain quantizer."""
    from trackctl.core.types import Sample
    from trackctl.sensing.quantizer import IncrementalEncoder, Quantizer

    r = 2 * np.pi / 20000
    res = jnp.array([r, r, r, r, 0.0, 0.0, 0.0, 0.0])
    enc = IncrementalEncoder(resolution=res)
    phases = [enc.init(jax.random.key(k)) for k in range(3)]
    assert all(float(jnp.max(jnp.abs(p[:4]))) <= r / 2 for p in phases)
    assert float(jnp.abs(phases[0][0] - phases[1][0])) > 0 and float(jnp.max(phases[0][4:])) == 0
    y = jnp.asarray(np.random.default_rng(6).uniform(-1, 1, 8))
    _, out = enc.step(phases[0], Sample.exact(y), 0.0, None)
    err = np.asarray(out.value - y)
    assert np.all(np.abs(err[:4]) <= r / 2 + 1e-15) and np.all(err[4:] == 0)
    counts = np.asarray((out.value - phases[0])[:4] / r)
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    plain = IncrementalEncoder(resolution=res, random_phase=False)
    _, a = plain.step(plain.init(jax.random.key(0)), Sample.exact(y), 0.0, None)
    _, b = Quantizer(resolution=res).step(None, Sample.exact(y), 0.0, None)
    np.testing.assert_array_equal(a.value, b.value)
