"""Speed of the planar2-ctc closed loop against a plain numpy Python loop, in one process.

    python -m trackctl.bench [--repeats N]

Reports the compile time (first call, tracing + XLA compilation), the steps/s of the jitted
loop after compilation (median and min–max over repeats), the steps/s of the same loop
written as a numpy Python loop (``numpy_ctc_loop``), and the cost of the sensing and
actuation chain (planar2-sensing with and without it). The numpy loop computes the same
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


def loop_rate(scenario, controller: str, repeats: int) -> tuple[float, list[float]]:
    """Compile time (s) and steps/s of each repeat of one controller's jitted loop.

    The loop is the scenario's own: its plant, trajectory, sensor and actuator chains.
    """
    parts = build(scenario)
    n = round(scenario.duration / scenario.sample_time)
    substeps = round(scenario.sample_time / (scenario.plant_step or scenario.sample_time))
    x0 = parts.plant.initial_state(parts.trajectory.reference(0.0))

    def once():
        out = _closed_loop_jit(
            parts.plant,
            parts.controllers[controller],
            parts.trajectory,
            parts.sensor,
            parts.actuator,
            x0,
            jax.random.key(0),
            sample_time=scenario.sample_time,
            n_periods=n,
            substeps=substeps,
        )
        jax.block_until_ready(out)

    start = time.perf_counter()
    once()
    compile_s = time.perf_counter() - start
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        once()
        rates.append(n / (time.perf_counter() - start))
    return compile_s, rates


def measure(repeats: int = 5) -> dict[str, dict[str, float]]:
    """The planar2-ctc CTC loop jitted and in numpy; planar2-sensing with and without sensing.

    Returns
    -------
    dict
        Per case: ``compile_s``, ``median``, ``min``, ``max`` (steps/s); the numpy anchor
        has ``median`` only.
    """
    results = {}
    demo = load_named("planar2-ctc")
    cases = {
        "planar2-ctc ctc (jitted)": (demo, "ctc"),
        "planar2-sensing ctc, sensing + actuation chain": (load_named("planar2-sensing"), "ctc"),
        "planar2-sensing ctc, ideal sensor and actuator": (
            load_named("planar2-sensing", ["sensor={}", "actuator={}"]),
            "ctc",
        ),
    }
    for label, (scenario, controller) in cases.items():
        compile_s, rates = loop_rate(scenario, controller, repeats)
        results[label] = {
            "compile_s": compile_s,
            "median": statistics.median(rates),
            "min": min(rates),
            "max": max(rates),
        }
    start = time.perf_counter()
    numpy_ctc_loop(demo)
    results["planar2-ctc ctc (numpy loop)"] = {
        "median": round(demo.duration / demo.sample_time) / (time.perf_counter() - start)
    }
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = measure(args.repeats)
    print("10 s at 1 kHz (10000 steps); steps/s, median (min-max) over repeats")
    for label, r in results.items():
        spread = f" ({r['min']:.3g}-{r['max']:.3g})" if "min" in r else ""
        compile_s = f", compile {r['compile_s']:.2f} s" if "compile_s" in r else ""
        print(f"  {label:48s} {r['median']:.3g}{spread}{compile_s}")
    jitted = results["planar2-ctc ctc (jitted)"]["median"]
    anchor = results["planar2-ctc ctc (numpy loop)"]["median"]
    with_chain = results["planar2-sensing ctc, sensing + actuation chain"]["median"]
    without = results["planar2-sensing ctc, ideal sensor and actuator"]["median"]
    print(f"  jitted / numpy loop: {jitted / anchor:.0f}x")
    print(f"  sensing + actuation chain costs {100 * (1 - with_chain / without):.0f} % of the rate")


if __name__ == "__main__":
    main()
