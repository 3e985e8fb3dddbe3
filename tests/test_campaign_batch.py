"""Campaign batches: the numpy-leaf build and the varied-leaf vmap give the per-case numbers."""

from pathlib import Path

import jax
import jax.monitoring
import numpy as np
import pytest

from trackctl.campaign import batch as campaign_batch
from trackctl.campaign import runner, spec
from trackctl.campaign.batch import BatchTask, build_cases, evaluate
from trackctl.core import batch
from trackctl.core.result import RunResult
from trackctl.scenarios.build import build
from trackctl.scenarios.load import validate

PAYLOAD = """
[campaign]
name = "fast-path"
scenario = "planar2-ctc"
controllers = ["pd", "ctc"]
draws = {draws}
seed = 3

[set]
duration = "0.3 s"
"metrics.final_window" = "0.1 s"
{grid}
[draw."plant.payload"]
uniform = [0.5, 1.5]
relative = true
"""

RTOL = 1e-12
"""Fast path against per-case path: the same loop, batched over fewer leaves (rounding only)."""


def campaign_task(tmp_path: Path, draws: int, grid: str = "", size: int = 8) -> BatchTask:
    path = tmp_path / "fast.toml"
    path.write_text(PAYLOAD.format(draws=draws, grid=grid))
    (task,) = runner.plan(spec.load(path), set(), size)
    return task


def per_case(task: BatchTask) -> list[RunResult]:
    """Every case built with JAX leaves and run with every leaf batched (the plain path)."""
    plans = [build(validate(c.scenario, "case", sensitivity=False), {}) for c in task.cases]
    seeds = [c.seed for c in task.cases]
    return [batch.run(plans, name, seeds, size=task.size) for name in task.controllers]


def assert_same(fast: list[RunResult], plain: list[RunResult]) -> None:
    for a, b in zip(fast, plain, strict=True):
        assert a.controller == b.controller and a.seeds == b.seeds
        np.testing.assert_array_equal(a.diverged_at, b.diverged_at)
        assert a.metrics.keys() == b.metrics.keys() and len(a.metrics) > 5
        for key in b.metrics:
            np.testing.assert_allclose(a.metrics[key], b.metrics[key], rtol=RTOL, atol=0)
        for signal, per_key in b.per_channel.items():
            for key, value in per_key.items():
                np.testing.assert_allclose(a.per_channel[signal][key], value, rtol=RTOL, atol=0)


def leaf_types(plan, controller: str) -> set[type]:
    return {type(leaf) for leaf in jax.tree_util.tree_leaves(plan.loop_inputs(controller))}


def test_payload_draws_match_the_per_case_path(tmp_path):
    task = campaign_task(tmp_path, draws=5)
    plans = build_cases(task)
    assert all(np.ndarray in leaf_types(p, "ctc") for p in plans[1:])  # numpy-leaf builds
    assert not any(isinstance(x, np.ndarray) for x in jax.tree_util.tree_leaves(plans[0].plant))
    assert_same(evaluate(task), per_case(task))


def test_a_structure_that_differs_is_built_per_case_and_matches(tmp_path):
    # a measurement lag of one or of two possible periods: two leaf shapes, two groups
    grid = (
        '[grid]\n"sensor.lag" = [{kind = "lag", periods = [1], probabilities = [1.0]}, '
        '{kind = "lag", periods = [1, 2], probabilities = [0.5, 0.5]}]\n'
    )
    task = campaign_task(tmp_path, draws=2, grid=grid)
    calls = []
    original = campaign_batch.build

    def counting(scenario, memo=None):
        calls.append(scenario)
        return original(scenario, memo)

    campaign_batch.build = counting
    try:
        plans = build_cases(task)
    finally:
        campaign_batch.build = original
    signatures = {batch.signature(p.loop_inputs("ctc")) for p in plans}
    assert len(signatures) == 2
    # the first case twice (JAX and numpy leaves), the first case of the new shape twice
    # (numpy leaves, then JAX leaves to check that shape), every other case once
    assert len(calls) == len(task.cases) + 2
    assert_same(evaluate(task), per_case(task))


def test_a_failing_numpy_build_falls_back_to_the_jax_build(tmp_path, monkeypatch):
    task = campaign_task(tmp_path, draws=3)
    monkeypatch.setattr(campaign_batch, "_host_build", lambda scenario, memo: None)
    plans = build_cases(task)
    assert not any(np.ndarray in leaf_types(p, "ctc") for p in plans)
    assert_same(evaluate(task), per_case(task))


def test_numpy_leaves_that_disagree_turn_the_fast_build_off(tmp_path, monkeypatch):
    task = campaign_task(tmp_path, draws=3)
    monkeypatch.setattr(campaign_batch, "_same_leaves", lambda a, b, controllers: False)
    plans = build_cases(task)
    assert not any(np.ndarray in leaf_types(p, "ctc") for p in plans)


def test_numpy_leaves_that_change_a_structure_turn_the_fast_build_off(tmp_path, monkeypatch):
    grid = (
        '[grid]\n"sensor.lag" = [{kind = "lag", periods = [1], probabilities = [1.0]}, '
        '{kind = "lag", periods = [1, 2], probabilities = [0.5, 0.5]}]\n'
    )
    task = campaign_task(tmp_path, draws=3, grid=grid)
    original = campaign_batch._layout
    calls = {"n": 0}

    def layout(plan, controllers):
        # every numpy-leaf plan of the second lag table claims a structure of its own
        calls["n"] += 1
        key = original(plan, controllers)
        lag = np.shape(jax.tree_util.tree_leaves(plan.sensor)[0])
        host = any(isinstance(x, np.ndarray) for x in jax.tree_util.tree_leaves(plan.plant))
        return (key, "numpy") if host and lag != (1,) else key

    monkeypatch.setattr(campaign_batch, "_layout", layout)
    plans = build_cases(task)
    second = [p for p in plans if np.shape(jax.tree_util.tree_leaves(p.sensor)[0]) != (1,)]
    assert second and not any(np.ndarray in leaf_types(p, "ctc") for p in second)
    assert_same(evaluate(task), per_case(task))


def test_a_partial_batch_reuses_the_compiled_loop(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(PAYLOAD.format(draws=7, grid=""))
    full, partial = runner.plan(spec.load(path), set(), 4)
    assert len(full.cases) == 4 and len(partial.cases) == 3
    evaluate(full)
    compiles = []

    def listen(event, duration, **kwargs):
        if event == "/jax/core/compile/backend_compile_duration":
            compiles.append(duration)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        results = evaluate(partial)
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    assert compiles == []
    assert [r.size for r in results] == [3, 3]


@pytest.mark.parametrize(
    ("values", "varied"),
    [
        ([[1.0, 2.0], [1.0, 2.0]], False),
        ([[1.0, 2.0], [1.0, 2.5]], True),
        ([0.0, -0.0], True),
        ([np.nan, np.nan], False),
        ([3.0], False),
    ],
)
def test_varied_leaves_compare_bits(values, varied):
    assert batch.varied_leaves([np.asarray(values)]) == (varied,)
