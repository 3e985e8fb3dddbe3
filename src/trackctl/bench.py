"""Speed of the planar2-ctc closed loop against a plain numpy Python loop, in one process.

    python -m trackctl.bench [--repeats N]

Reports the compile time (first call, tracing + XLA compilation), the steps/s of the jitted
loop after compilation (median and min–max over repeats), and the steps/s of the same loop
written as a numpy Python loop (``numpy_ctc_loop``). The numpy loop computes the same
thing: ``tests/test_bench.py`` checks that both give the same trajectory. The full
benchmark suite (issue 8) builds on this module.
"""

from __future__ import annotations

import argparse
import statistics
import time

import jax
import numpy as np

from trackctl.core.simulate import _closed_loop_jit
from trackctl.scenarios import build, load_named


def _planar2_numpy(p: dict[str, float]):
    """Closed-form planar2 dynamics in numpy (the same equations as ``Planar2``)."""
    a2 = p["I2"] + p["m2"] * p["lc2"] ** 2 + p["payload"] * p["l2"] ** 2
    sx = p["m2"] * p["lc2"] * np.cos(p["delta2"]) + p["payload"] * p["l2"]
    sy = p["m2"] * p["lc2"] * np.sin(p["delta2"])
    a1 = p["I1"] + p["m1"] * p["lc1"] ** 2 + (p["m2"] + p["payload"]) * p["l1"] ** 2 + a2
    a3, a4, g = p["l1"] * sx, p["l1"] * sy, p["gravity"]
    g1c = g * (p["m1"] * p["lc1"] + (p["m2"] + p["payload"]) * p["l1"])
    fric = np.asarray(p["friction"])

    def mass_bias(q, qd):
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        m = np.array(
            [[a1 + 2 * a3 * c2 + 2 * a4 * s2, a2 + a3 * c2 + a4 * s2], [a2 + a3 * c2 + a4 * s2, a2]]
        )
        h = a3 * s2 - a4 * c2
        q12 = q[0] + q[1]
        g2 = g * (sx * np.cos(q12) + sy * np.sin(q12))
        bias = np.array(
            [
                -h * qd[1] * qd[0] - h * (qd[0] + qd[1]) * qd[1] + g1c * np.cos(q[0]) + g2,
                h * qd[0] ** 2 + g2,
            ]
        )
        return m, bias + fric * qd

    return mass_bias


def numpy_ctc_loop(scenario, controller: str = "ctc") -> np.ndarray:
    """The planar2 computed-torque loop as a numpy Python loop; returns the states (N, 4).

    Same plant, nominal model, 1 − cos reference, CTC law (002 eq. 26) and RK4 step under
    zero-order hold as the jitted loop; one plant step per control period.
    """
    true = _planar2_numpy(scenario.plant.model_dump())
    model = _planar2_numpy(scenario.nominal.model_dump())
    ctc = scenario.controllers[controller]
    kp, kv, ki = (np.broadcast_to(np.asarray(v, float), (2,)) for v in (ctc.kp, ctc.kv, ctc.ki))
    traj = scenario.trajectory
    a, w = np.asarray(traj.amplitude), np.broadcast_to(np.asarray(traj.angular_frequency), (2,))
    off = np.broadcast_to(np.asarray(traj.offset, float), (2,))
    ts = scenario.sample_time
    n = round(scenario.duration / ts)

    def f(x, u):
        m, bias = true(x[:2], x[2:])
        return np.concatenate([x[2:], np.linalg.solve(m, u - bias)])

    x = np.concatenate([off, np.zeros(2)])
    integral = np.zeros(2)
    states = np.empty((n, 4))
    for k in range(n):
        t = k * ts
        pos, vel, acc = (
            off + a * (1 - np.cos(w * t)),
            a * w * np.sin(w * t),
            a * w**2 * np.cos(w * t),
        )
        states[k] = x
        e, ed = pos - x[:2], vel - x[2:]
        m, bias = model(x[:2], x[2:])
        u = m @ (acc + kv * ed + kp * e + ki * integral) + bias
        integral = integral + ts * e
        k1 = f(x, u)
        k2 = f(x + ts / 2 * k1, u)
        k3 = f(x + ts / 2 * k2, u)
        k4 = f(x + ts * k3, u)
        x = x + ts / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return states


def measure(repeats: int = 5, scenario_name: str = "planar2-ctc") -> dict[str, float]:
    """Compile time and steps/s of the jitted CTC loop, and steps/s of the numpy loop."""
    from trackctl.actuation.ideal import IdealActuator
    from trackctl.sensing.ideal import IdealSensor

    scenario = load_named(scenario_name)
    parts = build(scenario)
    n = round(scenario.duration / scenario.sample_time)
    x0 = parts.plant.initial_state(parts.trajectory.reference(0.0))

    def once():
        out = _closed_loop_jit(
            parts.plant,
            parts.controllers["ctc"],
            parts.trajectory,
            IdealSensor(),
            IdealActuator(),
            x0,
            jax.random.key(0),
            sample_time=scenario.sample_time,
            n_periods=n,
            substeps=1,
        )
        jax.block_until_ready(out)

    start = time.perf_counter()
    once()
    compile_s = time.perf_counter() - start
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        once()
        times.append(time.perf_counter() - start)
    start = time.perf_counter()
    numpy_ctc_loop(scenario)
    numpy_s = time.perf_counter() - start
    jax_rate = n / statistics.median(times)
    return {
        "steps": n,
        "compile_s": compile_s,
        "jax_steps_per_s_median": jax_rate,
        "jax_steps_per_s_min": n / max(times),
        "jax_steps_per_s_max": n / min(times),
        "numpy_steps_per_s": n / numpy_s,
        "ratio": jax_rate / (n / numpy_s),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    r = measure(args.repeats)
    print(f"planar2-ctc, {r['steps']} steps (10 s at 1 kHz), computed torque")
    print(f"  compile (first call)       {r['compile_s']:.2f} s")
    print(
        f"  jitted lax.scan            {r['jax_steps_per_s_median']:.3g} steps/s "
        f"(min {r['jax_steps_per_s_min']:.3g}, max {r['jax_steps_per_s_max']:.3g})"
    )
    print(f"  numpy Python loop          {r['numpy_steps_per_s']:.3g} steps/s")
    print(f"  ratio                      {r['ratio']:.0f}x")


if __name__ == "__main__":
    main()
