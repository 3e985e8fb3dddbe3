"""Evaluating a batch of campaign runs: build each case into a plan, run each controller.

A ``BatchTask`` is plain data (scenario tables, case overrides, seeds), so the same task
runs in this process, in a worker process or as a Ray task, and gives the same numbers.
Each case's scenario is validated and built into a ``Plan`` as ``trackctl run`` builds it
(the cases of a batch share one design memo, so an offline identification is fitted once);
then each controller's runs over the cases go through ``trackctl.core.batch.run``, vmapped
``size`` at a time, their indices from the loop's sums.

Cases that differ only in numbers are built cheaply: the first case is built as ``trackctl
run`` builds it, and again with numpy leaves (``trackctl.core.params.host_leaves``); when the
two agree bit for bit, the other cases are built with numpy leaves too, and each is kept only
if its structure (tree, shapes, dtypes, static fields, timing, indices) is one a JAX-leaf
build was seen to give; any other case is built as ``trackctl run`` builds it (and if that
build's structure is not the numpy one's, the rest of the batch is built so too). The runs are
vmapped over the leaves that differ between cases only (``shared_leaves``).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import jax
import numpy as np

from trackctl.core import batch
from trackctl.core.params import host_leaves
from trackctl.core.plan import Plan
from trackctl.core.result import RunResult
from trackctl.errors import scenario_errors
from trackctl.scenarios.build import build
from trackctl.scenarios.load import validate
from trackctl.scenarios.schema import Scenario


@dataclass(frozen=True)
class CaseTask:
    """One case of a batch: its index, its complete scenario table and its run seed."""

    index: int
    scenario: dict[str, Any]
    seed: int


@dataclass(frozen=True)
class BatchTask:
    """Cases to run, each with every controller listed, vmapped ``size`` at a time."""

    source: str
    controllers: tuple[str, ...]
    cases: tuple[CaseTask, ...]
    size: int


def evaluate(task: BatchTask) -> list[RunResult]:
    """Run every case of ``task`` with every controller; one ``RunResult`` per controller,
    its runs in case order (``RunResult.cases`` holds the case indices).

    Raises
    ------
    ScenarioError
        If a case's scenario does not validate or build (naming the case).
    """
    start = time.perf_counter()
    plans = build_cases(task)
    seeds = [case.seed for case in task.cases]
    indices = [case.index for case in task.cases]
    results = [
        batch.run(plans, name, seeds, size=task.size, cases=indices, shared_leaves=True)
        for name in task.controllers
    ]
    runs = max(sum(r.size for r in results), 1)
    wall = (time.perf_counter() - start) / runs
    return [dataclasses.replace(r, wall_time=wall) for r in results]


def _layout(plan: Plan, controllers: tuple[str, ...]) -> tuple:
    """What must agree for two builds to be interchangeable in a batch: each controller's
    ``trackctl.core.batch.group_key``.
    """
    return tuple(batch.group_key(plan, c) for c in controllers)


def _same_leaves(a: Plan, b: Plan, controllers: tuple[str, ...]) -> bool:
    """Whether every loop leaf of ``a`` and ``b`` holds the same bits."""
    for c in controllers:
        left = jax.tree_util.tree_leaves(a.loop_inputs(c))
        right = jax.tree_util.tree_leaves(b.loop_inputs(c))
        if len(left) != len(right):
            return False
        for x, y in zip(left, right, strict=True):
            x, y = np.asarray(x), np.asarray(y)
            if x.dtype != y.dtype or x.shape != y.shape or x.tobytes() != y.tobytes():
                return False
    return True


def _host_build(scenario: Scenario, memo: dict) -> Plan | None:
    """``build`` with numpy leaves; None where that fails (the case is then built as
    ``trackctl run`` builds it, which reports a real error properly).
    """
    try:
        with host_leaves():
            return build(scenario, memo)
    except Exception:
        return None


def build_cases(task: BatchTask) -> list[Plan]:
    """Every case of ``task`` built into a ``Plan``, in case order (module docstring).

    Raises
    ------
    ScenarioError
        If a case's scenario does not validate or build (naming the case).
    """
    memo: dict = {}
    plans: list[Plan] = []
    trusted: set[tuple] = set()
    host = False
    for case in task.cases:
        label = f"{task.source} case {case.index}"
        with scenario_errors(label):
            scenario = validate(case.scenario, label, sensitivity=False)
            if not plans:
                plan = build(scenario, memo)
                cheap = _host_build(scenario, memo)
                host = cheap is not None and _same_leaves(plan, cheap, task.controllers)
                if host:
                    trusted.add(_layout(plan, task.controllers))
                plans.append(plan)
                continue
            cheap = _host_build(scenario, memo) if host else None
            if cheap is not None and _layout(cheap, task.controllers) in trusted:
                plans.append(cheap)
                continue
            plan = build(scenario, memo)
            if cheap is not None:
                layout = _layout(plan, task.controllers)
                if layout == _layout(cheap, task.controllers):
                    trusted.add(layout)
                else:  # numpy leaves change this scenario's structure: stop trying them
                    host = False
            plans.append(plan)
    return plans
