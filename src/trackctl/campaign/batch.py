"""Evaluating a batch of campaign runs: build each case into a plan, run each controller.

A ``BatchTask`` is plain data (scenario tables, case overrides, seeds), so the same task
runs in this process, in a worker process or as a Ray task, and gives the same numbers.
Each case's scenario is validated and built into a ``Plan`` as ``trackctl run`` builds it
(the cases of a batch share one design memo, so an offline identification is fitted once);
then each controller's runs over the cases go through ``trackctl.core.batch.run``, vmapped
``size`` at a time, their indices from the loop's sums.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

from trackctl.core import batch
from trackctl.core.result import RunResult
from trackctl.errors import scenario_errors
from trackctl.scenarios.build import build
from trackctl.scenarios.load import validate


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
    memo: dict = {}
    plans = []
    for case in task.cases:
        label = f"{task.source} case {case.index}"
        with scenario_errors(label):
            plans.append(build(validate(case.scenario, label, sensitivity=False), memo))
    seeds = [case.seed for case in task.cases]
    indices = [case.index for case in task.cases]
    results = [
        batch.run(plans, name, seeds, size=task.size, cases=indices) for name in task.controllers
    ]
    runs = max(sum(r.size for r in results), 1)
    wall = (time.perf_counter() - start) / runs
    return [dataclasses.replace(r, wall_time=wall) for r in results]
