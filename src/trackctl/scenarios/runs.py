"""Running a scenario: every controller on the same plant, reference and seed.

Each controller's run is a recorded batch of one (``trackctl.core.batch.run``); its indices
come from the loop's sums, like every run's.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np

from trackctl.core import batch
from trackctl.core.accumulators import error_width
from trackctl.core.plan import Plan
from trackctl.core.result import RunResult
from trackctl.errors import ScenarioError
from trackctl.scenarios.build import build, check_seed
from trackctl.scenarios.schema import Scenario

MEMORY_LIMIT = float(os.environ.get("TRACKCTL_MEMORY_LIMIT", 4e9))
"""Bytes a recorded run may take (its trace on the device, on the host and as arrays);
set ``TRACKCTL_MEMORY_LIMIT`` to change it."""


def recorded_bytes(plan: Plan) -> int:
    """The memory a recorded run of ``plan`` needs: one float64 row per period (reference,
    output, measurement, noise, age, state, inputs, flag, error), held three times over.
    """
    p = plan.plant
    row = 3 * p.n_output + 2 * p.n_input + p.n_state + p.n_tracked + 2 + error_width(p)
    return 3 * 8 * row * plan.timing.n_periods


def check_recorded_size(scenario: Scenario, plan: Plan) -> None:
    """Refuse a recorded run larger than ``MEMORY_LIMIT``, with the estimate.

    Raises
    ------
    ScenarioError
        On ``duration``.
    """
    needed = recorded_bytes(plan)
    if needed > MEMORY_LIMIT:
        raise ScenarioError(
            scenario.source,
            "duration",
            f"a recorded run of {scenario.duration:.6g} s needs about {needed / 1e9:.3g} GB "
            f"for its trace; the limit is {MEMORY_LIMIT / 1e9:.3g} GB "
            f"(TRACKCTL_MEMORY_LIMIT): shorten the run",
        )


def run_plan(
    plan: Plan,
    seed: int,
    controllers: list[str] | None = None,
    on_run: Callable[[RunResult], None] | None = None,
    size: int | None = None,
) -> list[RunResult]:
    """Run ``controllers`` of ``plan`` (default: all) with ``seed``, recorded.

    ``size`` pads the run to a vmapped chunk of that many (copies, discarded), so that it
    reuses the compiled loop of recorded chunks of that size (``reproduce``'s seed runs).
    """
    results = []
    for name in controllers or list(plan.controllers):
        result = batch.run([plan], name, [seed], record=True, size=size)
        results.append(result)
        if on_run is not None:
            on_run(result)
    return results


def run(
    scenario: Scenario,
    seed: int | None = None,
    on_run: Callable[[RunResult], None] | None = None,
) -> tuple[Plan, list[RunResult]]:
    """Build ``scenario`` and run every controller with ``seed`` (default: the scenario's).

    Returns
    -------
    plan : Plan
    results : list of RunResult
        One recorded run per controller, in the scenario's order.
    """
    seed = scenario.seed if seed is None else check_seed(seed)
    plan = build(scenario)
    check_recorded_size(scenario, plan)
    return plan, run_plan(plan, seed, on_run=on_run)


def _plain(value: Any) -> bool:
    """Whether ``value`` is a number, a string or a (nested) list of numbers: JSON as it is."""
    if isinstance(value, bool | int | float | str):
        return not isinstance(value, float) or np.isfinite(value)
    return isinstance(value, list | tuple) and all(_plain(v) for v in value)


ENTRY_FIGURES = ("spectral_radius_max",)
"""Design figures a controller's ``--json`` entry also carries at its top level (a TDC's
eq. 8 spectral radius along the task), besides ``artifacts``."""


def to_json(
    scenario: Scenario, seed: int, results: list[RunResult], plan: Plan | None = None
) -> dict[str, Any]:
    """The ``trackctl run --json`` object (ARCHITECTURE.md, "Scenarios and results"); with
    ``plan``, each controller's plain design artifacts too (a learning curve over trials).
    """
    published = scenario.published
    entries = []
    for r in results:
        entry = {**r.to_json(), "published": published.values.get(r.controller, {})}
        artifacts = {} if plan is None else plan.artifacts.get(r.controller, {})
        plain = {
            k: list(v) if isinstance(v, tuple) else v for k, v in artifacts.items() if _plain(v)
        }
        if plain:
            entry["artifacts"] = plain
        entry.update({k: plain[k] for k in ENTRY_FIGURES if k in plain})
        entries.append(entry)
    return {
        "scenario": scenario.name,
        "seed": seed,
        "sample_time": scenario.sample_time,
        "duration": scenario.duration,
        "controllers": entries,
    }
