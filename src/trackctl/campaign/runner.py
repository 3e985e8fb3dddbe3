"""Running a campaign: plan what is not yet recorded, evaluate it in batches, record each.

    >>> campaign = trackctl.campaign.spec.load(Path("examples/campaigns/planar2-payload.toml"))
    >>> summary = trackctl.campaign.runner.run(campaign, Path("out/payload"))

Rerunning the same campaign in the same folder continues where it stopped: the recorded
runs are skipped, nothing is run or recorded twice (``trackctl.campaign.record``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from trackctl import store as results
from trackctl.campaign.batch import BatchTask, CaseTask
from trackctl.campaign.executors import Executor, LocalExecutor
from trackctl.campaign.record import open_campaign, record_batch
from trackctl.campaign.spec import Campaign
from trackctl.campaign.summary import summarize

DEFAULT_BATCH = 256
"""Cases per vmapped batch. With only the varied leaves batched, the planar2 payload loop
ran 1.5× faster per arm in chunks of 256 than of 32 on the 2-core machine (the per-kernel
cost of a period is shared by more arms); a killed campaign loses at most one batch."""

DATABASE = "results.duckdb"


def plan(campaign: Campaign, done: set[tuple[int, str]], size: int) -> list[BatchTask]:
    """Batches of the runs not in ``done``: cases grouped by the controllers they still need,
    ``size`` cases per batch, in case order.

    Every batch of a group is vmapped at one width, ``size`` or the group's number of cases
    where that is smaller, so a group's batches share one compiled loop per controller (a
    last, partial batch is padded to that width) and a small campaign is not padded to
    ``size``.
    """
    by_need: dict[tuple[str, ...], list[CaseTask]] = {}
    for case in campaign.cases:
        need = tuple(c for c in campaign.controllers if (case.index, c) not in done)
        if need:
            task = CaseTask(case.index, campaign.case_scenario(case), case.seed)
            by_need.setdefault(need, []).append(task)
    return [
        BatchTask(
            source=campaign.path.name,
            controllers=need,
            cases=tuple(cases[i : i + size]),
            size=min(size, len(cases)),
        )
        for need, cases in by_need.items()
        for i in range(0, len(cases), size)
    ]


def run(
    campaign: Campaign,
    out: Path,
    executor: Executor | None = None,
    size: int = DEFAULT_BATCH,
    on_progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) ``campaign`` into ``out/results.duckdb``; return its summary.

    Parameters
    ----------
    campaign : Campaign
    out : Path
        Folder of the results database (and, from the CLI, ``campaign.html``).
    executor : Executor, optional
        Where batches run; in this process by default.
    size : int
        Cases per vmapped batch.
    on_progress : callable, optional
        Called with ``(runs recorded, runs planned)`` at the start and after each batch.

    Raises
    ------
    CampaignMismatch
        If ``out`` holds a campaign of this name started from different files.
    """
    executor = executor or LocalExecutor()
    with results.open(out / DATABASE) as store:
        done = open_campaign(store, campaign)
        count = len(done)
        if on_progress is not None:
            on_progress(count, campaign.planned)
        tasks = plan(campaign, done, size)
        for batch_results in executor.run(tasks):
            record_batch(store, campaign, batch_results)
            count += sum(r.size for r in batch_results)
            if on_progress is not None:
                on_progress(count, campaign.planned)
        return summarize(store, campaign.name, campaign.controllers)
