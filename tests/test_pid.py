"""PID: the plain discrete law when unsaturated, bounded integral in saturation."""

import jax.numpy as jnp
import numpy as np

from trackctl.controllers.pid import PID
from trackctl.core.types import Measurement, Reference


def pid(u_limit=np.inf, tt=0.05):
    return PID(
        kp=[10.0], ki=[4.0], kd=[1.0], sample_time=0.01, u_limit=[u_limit], tracking_time=[tt]
    )


def steps(ctrl, e, n):
    ref = Reference(pos=jnp.array([e]), vel=jnp.zeros(1), acc=jnp.zeros(1))
    obs = Measurement.exact(jnp.zeros(2))
    state, us = ctrl.init(None), []
    for _ in range(n):
        state, u = ctrl.step(state, obs, ref)
        us.append(float(u[0]))
    return state, us


def test_unsaturated_is_forward_euler_pid():
    """Constant error 0.5: u_k = Kp e + Ki Ts k e (integral before update), exact to 1e-12."""
    _, us = steps(pid(), 0.5, 20)
    expected = [10 * 0.5 + 4 * 0.01 * k * 0.5 for k in range(20)]
    np.testing.assert_allclose(us, expected, rtol=1e-12)


def test_back_calculation_bounds_the_integral():
    """In saturation (limit 2 < Kp e = 5) the integral settles at the fixed point
    Ki e + (u_lim − (Kp e + I)) / Tt = 0, i.e. I* = u_lim − Kp e + Tt Ki e (rtol 1e-6);
    with Tt → ∞ (no anti-windup) it grows without bound (Ki e t = 40 after 20 s)."""
    wound, _ = steps(pid(u_limit=2.0, tt=1e9), 0.5, 2000)
    limited, us = steps(pid(u_limit=2.0, tt=0.05), 0.5, 2000)
    assert max(us) <= 2.0
    assert float(wound[0]) > 35.0
    np.testing.assert_allclose(float(limited[0]), 2.0 - 5.0 + 0.05 * 4 * 0.5, rtol=1e-6)
