"""Computed torque on a matched model reproduces the designed error dynamics.

With M̂ = M and N̂ = N, continuous-time CTC gives ë + Kv ė + Kp e = 0. Critically damped
(Kv = 2ω, Kp = ω²) from e(0) = e0, ė(0) = 0 the closed form is e(t) = e0 (1 + ωt) e^(−ωt).
Under a zero-order hold the torque is frozen over each period, so the sampled loop departs
from the closed form by O(Ts): the test checks both the size of the departure and that it
halves when Ts halves.
"""

import jax.numpy as jnp
import numpy as np

from trackctl.controllers.ctc import ComputedTorque
from trackctl.core.simulate import simulate
from trackctl.plants.planar2 import Planar2
from trackctl.trajectories.sinusoids import SumOfSines

OMEGA = 10.0
E0 = np.array([0.05, -0.08])
ARM = Planar2(payload=0.8, gravity=9.81, friction=(0.2, 0.1))
REF = SumOfSines(
    offset=jnp.array([0.2, 0.5]),
    amplitude=jnp.array([[jnp.pi / 6, jnp.pi / 6], [-jnp.pi / 12, -jnp.pi / 12]]),
    angular_frequency=jnp.array([[jnp.pi / 4, jnp.pi / 4], [jnp.pi / 6, jnp.pi / 6]]),
    phase=jnp.zeros((2, 2)),
)


def deviation(ts: float) -> float:
    ctc = ComputedTorque(
        model=ARM,
        kp=jnp.full(2, OMEGA**2),
        kv=jnp.full(2, 2 * OMEGA),
        ki=jnp.zeros(2),
        sample_time=ts,
    )
    r0 = REF.reference(jnp.float64(0.0))
    x0 = jnp.concatenate([r0.pos - E0, r0.vel])
    trace = simulate(ARM, ctc, REF, sample_time=ts, duration=2.0, x0=x0)
    t = trace.time[:, None]
    closed_form = E0 * (1 + OMEGA * t) * np.exp(-OMEGA * t)
    return float(np.max(np.abs(trace.error - closed_form)))


def test_matched_ctc_follows_closed_form_error_dynamics():
    """Tolerance: max deviation below 2 % of |e0| at Ts = 1 ms (measured ≈ 0.5 %),
    and the ratio of deviations at Ts and Ts/2 in 2 ± 0.2 (first order in Ts)."""
    d1, d2 = deviation(1e-3), deviation(5e-4)
    assert d1 < 0.02 * np.max(np.abs(E0)), d1
    assert 1.8 < d1 / d2 < 2.2, (d1, d2)


def test_matched_ctc_with_integral_converges():
    """With Ki > 0 (002 eq. 26) on a matched model the error still decays to below 1e-4 rad."""
    ctc = ComputedTorque(
        model=ARM,
        kp=jnp.full(2, 300.0),
        kv=jnp.full(2, 30.0),
        ki=jnp.full(2, 1000.0),
        sample_time=1e-3,
    )
    r0 = REF.reference(jnp.float64(0.0))
    trace = simulate(
        ARM, ctc, REF, sample_time=1e-3, duration=3.0, x0=jnp.concatenate([r0.pos - E0, r0.vel])
    )
    assert np.max(np.abs(trace.error[-500:])) < 1e-4
