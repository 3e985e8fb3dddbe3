"""Gain tuning: PSO and projected Adam on known optima, gradients through the loop, the CLI."""

import json
import subprocess
import sys

import jax.numpy as jnp
import numpy as np
import pytest

from helpers import run_by_name
from trackctl.campaign import tune
from trackctl.optim import adam, pso
from trackctl.scenarios import load_named

CENTRE = np.array([0.3, -1.2, 2.5])
SHORT = ["duration=0.2", "metrics.final_window=0.2"]


def bowl(x):
    """A convex quadratic with its minimum 0 at CENTRE, inside the box below."""
    return np.sum((np.atleast_2d(x) - CENTRE) ** 2 * np.array([1.0, 4.0, 0.25]), axis=-1)


LOW, HIGH = np.array([-2.0, -3.0, 0.0]), np.array([2.0, 3.0, 5.0])


def test_pso_finds_the_minimum_of_a_convex_bowl():
    result = pso.minimize(bowl, LOW, HIGH, seed=1)
    np.testing.assert_allclose(result.best, CENTRE, atol=2e-3)
    assert result.best_value < 1e-5
    assert all(a >= b for a, b in zip(result.history, result.history[1:], strict=False))
    assert result.converged and result.evaluations == 30 * len(result.history)


def test_pso_stays_in_the_box_and_treats_non_finite_as_worst():
    def f(x):
        x = np.atleast_2d(x)
        return np.where(x[:, 0] > 0.5, np.nan, (x[:, 0] - 3.0) ** 2)  # best feasible: 0.5

    result = pso.minimize(f, np.array([-1.0]), np.array([1.0]), seed=0, iterations=60)
    assert -1.0 <= result.best[0] <= 0.5 and result.best[0] == pytest.approx(0.5, abs=1e-2)


def test_pso_keeps_every_particles_own_best():
    """personal_value holds each particle's best fitness and personal_best its position:
    fitness at personal_best reproduces it exactly, and the swarm's best is their minimum."""
    result = pso.minimize(bowl, LOW, HIGH, seed=2, particles=6, iterations=10)
    assert result.personal_best.shape == (6, 3) and result.personal_value.shape == (6,)
    np.testing.assert_array_equal(bowl(result.personal_best), result.personal_value)
    assert result.best_value == result.personal_value.min()


class _Swarmed:
    """A problem stand-in whose table run rejects some of the swarm's finite particles."""

    low, high = np.array([0.0]), np.array([10.0])
    rejected = (1.0,)

    def natural(self, u):
        return np.asarray(u, dtype=float)

    def evaluate_table(self, theta):
        return np.inf if float(theta[0]) in self.rejected else float(theta[0]) ** 2


def test_tuned_gains_are_the_best_particle_its_table_run_admits():
    """The swarm ranks particles 1, 2, 3 (and one +inf); the table run rejects 1 (as a
    single run that rounds past an effort limit the batch stayed under): 2 is taken, with
    its table objective, after 2 table runs. With every particle rejected, the swarm's best
    comes back with its non-finite objective after 3."""
    result = pso.PSOResult(
        best=np.array([1.0]),
        best_value=1.0,
        history=[1.0],
        evaluations=4,
        converged=False,
        personal_best=np.array([[3.0], [np.nan], [1.0], [2.0]]),
        personal_value=np.array([9.0, np.inf, 1.0, 4.0]),
    )
    theta, value, checked = tune._admissible_best(_Swarmed(), result)
    assert theta.tolist() == [2.0] and value == 4.0 and checked == 2
    every = _Swarmed()
    every.rejected = (1.0, 2.0, 3.0)
    theta, value, checked = tune._admissible_best(every, result)
    assert theta.tolist() == [1.0] and value == np.inf and checked == 3


def test_projected_adam_reaches_the_bowl_minimum_and_a_bound():
    def value_and_grad(x):
        w = jnp.array([1.0, 4.0, 0.25])
        return jnp.sum(w * (x - CENTRE) ** 2), 2 * w * (x - CENTRE)

    found = adam.descend(value_and_grad, LOW, HIGH, HIGH, iterations=400, learning_rate=0.02)
    np.testing.assert_allclose(found.best, CENTRE, atol=2e-3)
    # With the centre outside the box, the answer is the projection onto the bound.
    shifted = adam.descend(value_and_grad, LOW, np.array([2.0, -2.0, 5.0]), LOW, iterations=300)
    assert shifted.best[1] == pytest.approx(-2.0, abs=1e-6)


def short_problem(controller="pd", keys=("kp", "kd"), bounds=((100, 3000), (5, 300))):
    params = [tune.Param(k, lo, hi) for k, (lo, hi) in zip(keys, bounds, strict=True)]
    return tune.problem_for("planar2-ctc", controller, params, tune.Objective("rms"), None, SHORT)


def test_gradient_through_the_loop_matches_central_differences():
    problem = short_problem()
    value_and_grad = problem.value_and_grad()
    theta = np.array([800.0, 60.0])
    value, gradient = value_and_grad(theta)
    # The same objective built from the scenario table (not through the gradient path).
    assert float(value) == pytest.approx(problem.evaluate_table(theta), rel=1e-12)
    assert float(value) == pytest.approx(float(problem.evaluate(theta)[0]), rel=1e-12)
    for i, h in enumerate([1e-2, 1e-3]):
        step = np.zeros(2)
        step[i] = h
        up = float(value_and_grad(theta + step)[0])
        down = float(value_and_grad(theta - step)[0])
        # Central differences: O(h²) truncation; rounding about 1e-16·f/h. Both ≪ 1e-6.
        np.testing.assert_allclose(gradient[i], (up - down) / (2 * h), rtol=1e-6)
    assert float(gradient[0]) < 0  # stiffer PD tracks better here


def test_per_channel_parameters_keep_the_other_channels():
    params = [tune.parse_param("kp[1]=50:2000"), tune.parse_param("kd=1:300")]
    assert params[0] == tune.Param("kp", 50.0, 2000.0, 1) and params[0].name == "kp[1]"
    problem = tune.problem_for("planar2-ctc", "pd", params, tune.Objective(), None, SHORT)
    assert problem.overrides(np.array([600.0, 70.0])) == {
        "controllers.pd.kd": 70.0,
        "controllers.pd.kp": [2500.0, 600.0],
    }
    # kp[1]: the scenario's own 800; kd = [150, 50] differs per joint: the middle, 150.5.
    np.testing.assert_allclose(problem.start(), [800.0, 150.5])
    value, gradient = problem.value_and_grad()(np.array([600.0, 70.0]))
    assert float(value) == pytest.approx(problem.evaluate_table(np.array([600.0, 70.0])), rel=1e-12)
    h = 1e-2
    up, down = (float(problem.value_and_grad()(np.array([600.0 + d, 70.0]))[0]) for d in (h, -h))
    np.testing.assert_allclose(gradient[0], (up - down) / (2 * h), rtol=1e-6)
    with pytest.raises(tune.TuneError, match="2 channels"):
        tune.problem_for("planar2-ctc", "pd", [tune.parse_param("kp[2]=1:2")], tune.Objective())
    with pytest.raises(tune.TuneError, match="either on every channel"):
        tune.problem_for(
            "planar2-ctc",
            "pd",
            [tune.parse_param("kp=1:2"), tune.parse_param("kp[0]=1:2")],
            tune.Objective(),
        )


def test_gradient_follows_the_design_into_derived_values():
    """PID's anti-windup time defaults to sqrt(Ti Td) = sqrt(kd / ki): tuning ki moves it too.
    The gradient through PID.design and the loop equals central differences of the objective
    built from the scenario table (rtol 1e-5), so the derived value moved with ki."""
    problem = short_problem("pid", ("ki",), ((100, 1000),))
    value_and_grad = problem.value_and_grad()
    theta = np.array([400.0])
    value, gradient = value_and_grad(theta)
    assert float(value) == pytest.approx(problem.evaluate_table(theta), rel=1e-12)
    h = 1e-2
    up, down = (problem.evaluate_table(theta + d) for d in (h, -h))
    np.testing.assert_allclose(gradient[0], (up - down) / (2 * h), rtol=1e-5)


def test_gradient_tuning_refuses_a_design_solved_on_the_host():
    """PFC's offline gains are a numpy least-squares solve: no gradient passes through them."""
    problem = tune.problem_for(
        "h4-pfc-circle",
        "pfc",
        [tune.Param("response_time", 0.01, 0.1)],
        tune.Objective("rms"),
        None,
        ["duration=0.054", "metrics.final_window=0.05"],
    )
    with pytest.raises(tune.TuneError, match="not traceable"):
        problem.value_and_grad()
    values = problem.evaluate(np.array([[0.03], [0.06]]))
    assert values.shape == (2,) and np.all(np.isfinite(values))


def test_an_unknown_key_or_index_is_refused():
    with pytest.raises(tune.TuneError, match="not a tunable design input of pd"):
        short_problem("pd", ("kv",), ((1, 2),))
    with pytest.raises(tune.TuneError, match="'rmse' is not an index of planar2-ctc"):
        tune.problem_for(
            "planar2-ctc", "pd", [tune.Param("kp", 1, 2)], tune.Objective("rmse"), None
        )


@pytest.mark.parametrize(
    ("text", "message"),
    [("kp", "KEY=LOW:HIGH"), ("kp=3:1", "LOW <= HIGH"), ("kp=a:b", "KEY=LOW:HIGH")],
)
def test_bad_params_are_refused(text, message):
    with pytest.raises(tune.TuneError, match=message):
        tune.parse_param(text)


def test_objectives_parse_and_reduce():
    assert tune.parse_objective("rms") == tune.Objective("rms", "mean")
    objective = tune.parse_objective("max:p95")
    assert objective.reduce(np.arange(101.0)) == pytest.approx(95.0)
    assert tune.parse_objective("rms_cartesian_mm:p95") == tune.Objective("rms_cartesian_mm", "p95")
    with pytest.raises(tune.TuneError, match="name an index"):
        tune.parse_objective(":p95")
    with pytest.raises(tune.TuneError, match="unknown statistic"):
        tune.parse_objective("rms:median")


@pytest.mark.parametrize("method", ["pso", "grad"])
def test_cli_tune_improves_and_writes_a_set_file(tmp_path, method):
    set_file = tmp_path / f"pd-{method}.toml"
    cmd = [
        sys.executable, "-m", "trackctl.cli", "tune", "planar2-ctc", "--controller", "pd",
        "--param", "kp=10:2000", "--param", "kd=1:200", "--method", method,
        "--set", "duration=1", "--set", "metrics.final_window=1",
        "--iterations", "8", "--particles", "8",
        "--out", str(set_file), "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert set(result["best"]) == {"kp", "kd"}
    assert result["objective_after"] < result["objective_before"]
    scenario = load_named("planar2-ctc", ["duration=1", "metrics.final_window=1"], set_file)
    pd = run_by_name(scenario)["pd"]
    assert pd.metrics_of()["rms"] == pytest.approx(result["objective_after"], rel=1e-9)


def test_cli_tune_on_a_campaign_statistic(tmp_path):
    spec = tmp_path / "payload.toml"
    spec.write_text(
        '[campaign]\nname = "p"\nscenario = "planar2-ctc"\ndraws = 4\n'
        '[set]\nduration = "0.5 s"\n"metrics.final_window" = "0.5 s"\n'
        '[draw."plant.payload"]\nuniform = [0.5, 1.5]\nrelative = true\n'
    )
    cmd = [
        sys.executable, "-m", "trackctl.cli", "tune", "planar2-ctc", "--controller", "ctc",
        "--param", "kp=50:1000", "--method", "grad", "--campaign", str(spec),
        "--objective", "rms:p95", "--iterations", "5", "--out", str(tmp_path / "o.toml"),
        "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["cases"] == 4 and result["objective"] == "rms:p95"
    assert result["objective_after"] < result["objective_before"]


def test_cli_tune_bad_input_exits_2():
    cmd = [sys.executable, "-m", "trackctl.cli", "tune", "planar2-ctc", "--controller", "lqr",
           "--param", "kp=1:2"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "no controller 'lqr'" in proc.stderr


def test_cli_tunes_a_named_cartesian_index(tmp_path):
    """tune accepts any index the scenario reports: robust TDC's kp on 001's circle against
    its composite Cartesian RMS (mm)."""
    cmd = [
        sys.executable, "-m", "trackctl.cli", "tune", "industrial-tdc-circle",
        "--controller", "robust_tdc", "--param", "kp=100:900",
        "--objective", "rms_cartesian_mm", "--set", "duration=0.2",
        "--set", "metrics.final_window=0.1", "--iterations", "2", "--particles", "3",
        "--out", str(tmp_path / "o.toml"), "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["objective"] == "rms_cartesian_mm:mean"
    assert result["objective_after"] <= result["objective_before"]
