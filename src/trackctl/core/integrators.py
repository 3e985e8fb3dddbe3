"""Fixed-step integration of the plant under a zero-order-hold input."""

from __future__ import annotations

import jax

from trackctl.core.protocols import Plant


def rk4_step(plant: Plant, t: jax.Array, x: jax.Array, u: jax.Array, h: jax.Array) -> jax.Array:
    """One classical 4th-order Runge–Kutta step of ``ẋ = plant.dynamics(t, x, u)``.

    Parameters
    ----------
    plant : Plant
        The plant whose dynamics are integrated.
    t : jax.Array
        Time at the start of the step (s).
    x : jax.Array
        State at ``t``.
    u : jax.Array
        Input, held constant over the step.
    h : jax.Array
        Step length (s).

    Returns
    -------
    jax.Array
        State at ``t + h``.
    """
    k1 = plant.dynamics(t, x, u)
    k2 = plant.dynamics(t + h / 2, x + h / 2 * k1, u)
    k3 = plant.dynamics(t + h / 2, x + h / 2 * k2, u)
    k4 = plant.dynamics(t + h, x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def hold_and_integrate(
    plant: Plant, t: jax.Array, x: jax.Array, u: jax.Array, h: jax.Array, substeps: int
) -> jax.Array:
    """Integrate over one control period of ``substeps`` RK4 steps of length ``h`` with ``u`` held.

    Parameters
    ----------
    substeps : int
        Plant steps per control period (static).
    """
    if substeps == 1:
        return rk4_step(plant, t, x, u, h)

    def body(i, x_i):
        return rk4_step(plant, t + i * h, x_i, u, h)

    return jax.lax.fori_loop(0, substeps, body, x, unroll=min(substeps, 8))


def steps_per_period(sample_time: float, plant_step: float) -> int:
    """Number of plant steps in a control period, checked to be a whole number.

    Raises
    ------
    ValueError
        If ``sample_time`` is not a positive integer multiple of ``plant_step``; the message
        names both numbers.
    """
    if not (plant_step > 0 and sample_time > 0):
        raise ValueError(
            f"sample_time ({sample_time} s) and plant_step ({plant_step} s) must both be positive"
        )
    ratio = sample_time / plant_step
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"control sample_time ({sample_time} s) must be an integer multiple of the plant "
            f"step plant_step ({plant_step} s); their ratio is {ratio:.6g}"
        )
    return n


def whole_periods(duration: float, sample_time: float, what: str = "duration") -> int:
    """Number of control periods in ``duration``, checked to be a whole number.

    Raises
    ------
    ValueError
        If ``duration`` is not a positive whole number of control periods.
    """
    ratio = duration / sample_time
    n = round(ratio)
    if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
        raise ValueError(
            f"{what} ({duration} s) must be a whole number of control periods "
            f"(sample_time {sample_time} s); their ratio is {ratio:.6g}"
        )
    return n


__all__ = ["rk4_step", "hold_and_integrate", "steps_per_period", "whole_periods"]
