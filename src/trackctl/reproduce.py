"""``trackctl reproduce``: rerun studies, test each verdict against its assumptions, record
every run, and write the report.

For each named scenario (by default every bundled paper scenario, i.e. one with a
``study``):

1. build its plan and run each controller at the scenario's stated values and seed,
   recorded (figures, traces in ``DIR/traces/``);
2. for a stochastic scenario and ``seeds > 1``, run seeds ``0 … seeds−1`` too (one vmapped
   batch per controller) and count on how many seeds each claim holds;
3. for each ``[[sensitivity]]`` table, run every controller at each of its values, one key
   at a time (the plans of all values vmapped together where their structure agrees), and
   judge each claim at each value;
4. with ``retune``, rerun each tuned baseline's tuning and check that its committed gains
   come out again.

Every run is recorded in ``DIR/results.duckdb`` (``study_runs`` says which study, key, value
and seed each belongs to). A scenario that cannot be built, or a run that raises, is
recorded as a failure in the report and the rest carries on: runs already recorded stay.
"""

from __future__ import annotations

import os
import pickle
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import duckdb
import numpy as np

from trackctl import scenarios
from trackctl import store as results_store
from trackctl.core import batch
from trackctl.core.plan import Plan
from trackctl.core.result import RunResult
from trackctl.scenarios.load import sensitivity_cases
from trackctl.scenarios.registry import ControllerTable
from trackctl.scenarios.runs import MEMORY_LIMIT, check_recorded_size, recorded_bytes, run_plan
from trackctl.scenarios.schema import Scenario
from trackctl.verdicts import (
    Comparison,
    SensitivityVerdict,
    effort_flag,
    judge,
    published_values,
    tally,
)


@dataclass(frozen=True)
class Retune:
    """A tuned baseline's tuning, rerun: the committed and the retuned gains and objectives.

    ``agrees`` when the retuned gains equal the committed ones to ``rtol`` (1e-3), or their
    objectives differ by less than the swarm's stopping tolerance (1e-5, relative).
    """

    controller: str
    command: str
    committed: dict[str, float]
    retuned: dict[str, float]
    objective_committed: float
    objective_retuned: float
    agrees: bool


@dataclass
class Study:
    """What ``reproduce`` made of one scenario.

    Attributes
    ----------
    name : str
    scenario, plan : Scenario, Plan
        None when it could not be built.
    seed : int
        The stated run's seed.
    results : list of RunResult
        The stated run of each controller, recorded.
    run_ids : dict
        The store's run id of each stated run.
    failures : list of str
    figures : list of Path
    comparisons : list of Comparison
        Every published claim with its verdicts (stated, per seed, per sensitivity value).
    seeds : int
        Run seeds each claim was judged on (1: the stated seed only).
    stochastic : bool
        Whether runs with different seeds can differ.
    sensitivity : list of (key, value, {controller: metrics or None})
        The sensitivity runs' composite indices, for the report's tables.
    retune : list of Retune
    wall_time : float
    """

    name: str
    scenario: Scenario | None = None
    plan: Plan | None = None
    seed: int = 0
    results: list[RunResult] = field(default_factory=list)
    run_ids: dict[str, str] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    comparisons: list[Comparison] = field(default_factory=list)
    seeds: int = 1
    stochastic: bool = False
    sensitivity: list[tuple[str, Any, dict[str, dict[str, float] | None]]] = field(
        default_factory=list
    )
    retune: list[Retune] = field(default_factory=list)
    wall_time: float = 0.0

    def to_json(self) -> dict[str, Any]:
        """The study as ``trackctl reproduce --json`` prints it."""
        out: dict[str, Any] = {
            "scenario": self.name,
            "stochastic": self.stochastic,
            "seeds": self.seeds,
            "comparisons": [c.to_json() for c in self.comparisons],
        }
        if self.failures:
            out["failures"] = self.failures
        if self.retune:
            out["retune"] = [
                {
                    "controller": r.controller,
                    "agrees": r.agrees,
                    "committed": r.committed,
                    "retuned": r.retuned,
                    "command": r.command,
                }
                for r in self.retune
            ]
        return out


def paper_scenarios() -> list[str]:
    """Bundled scenarios that reproduce a paper (those with a ``study``)."""
    return [name for name in scenarios.bundled() if scenarios.load_named(name).study]


def _failure(what: str, exc: BaseException) -> str:
    last = traceback.extract_tb(exc.__traceback__)[-1:] if exc.__traceback__ else []
    where = f" ({last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno})" if last else ""
    return f"{what}: {type(exc).__name__}: {exc}{where}"


def _judged(
    scenario: Scenario, status: dict[str, str], metrics: dict[str, dict[str, float] | None]
):
    return [judge(claim, status, metrics) for claim in scenario.published.claims]


def _by_controller(results: list[RunResult], i: int = 0):
    status = {r.controller: r.status(i) for r in results}
    metrics = {r.controller: r.metrics_of(i) for r in results}
    return status, metrics


def _peaks(results: list[RunResult], i: int = 0) -> dict[str, list[float] | None]:
    """Each controller's per-input peak applied input in run ``i``."""
    return {
        r.controller: r.per_channel_of(i).get("command", {}).get("peak_abs_input") for r in results
    }


def _record_all(
    store: results_store.Store,
    study: str,
    kind: str,
    cases: list[tuple[str, Any, Scenario]],
    results: list[RunResult],
) -> None:
    """Record unrecorded runs: run ``i`` of each result is case ``i``."""
    for result in results:
        for i, (key, value, case) in enumerate(cases):
            run_id = store.record(case, result, i)
            store.link(study, kind, key, value, result.seeds[i], run_id)


def _seed_verdicts(
    study: Study,
    store: results_store.Store,
    seeds: int,
    record: bool,
    on_event: Callable[[str], None],
) -> None:
    assert study.scenario is not None and study.plan is not None
    scenario, plan = study.scenario, study.plan
    if not plan.stochastic or seeds <= 1:
        return
    on_event(f"{scenario.name}: {seeds} seeds")
    runs = [
        batch.run(
            [plan] * seeds, c, list(range(seeds)), size=_chunk(seeds), record=record, traces=False
        )
        for c in plan.controllers
    ]
    cases = [("seed", s, scenario) for s in range(seeds)]
    _record_all(store, scenario.name, "seed", cases, runs)
    study.seeds = seeds
    units = plan.plant.signal_units()["input"]
    for s in range(seeds):
        peaks = _peaks(runs, s)
        for comparison, verdict in zip(
            study.comparisons, _judged(scenario, *_by_controller(runs, s)), strict=True
        ):
            comparison.seeds.append(verdict)
            comparison.seed_effort.append(
                effort_flag(verdict.claim, verdict, scenario.published.effort, peaks, units)
            )


def _label(name: str) -> str:
    """The name a study is reported under before its scenario is loaded: a file's stem."""
    return Path(name).stem if name.endswith(".toml") else name


def _chunk(seeds: int) -> int:
    """Runs per vmapped chunk of the seed and sensitivity runs: the seed count (8 without
    seed runs). A chunk is padded to this size, so small chunks waste little.
    """
    return seeds if seeds > 1 else 8


def _shared_chunk(scenario: Scenario, plan: Plan, seeds: int) -> int | None:
    """The chunk size of the stated runs when seed or sensitivity runs follow, else None.

    Compiling a closed loop costs far more than running it here, so each controller's
    stated run, seed runs and sensitivity runs (where a value changes only numbers) are
    one compiled loop: a recorded chunk of ``_chunk(seeds)`` runs, the stated run padded to
    it and the others' traces dropped. Chunks whose traces would pass the memory limit
    keep the unrecorded loop for the seed and sensitivity runs.
    """
    follows = (plan.stochastic and seeds > 1) or bool(scenario.sensitivity)
    size = _chunk(seeds)
    if not follows or size * recorded_bytes(plan) > MEMORY_LIMIT:
        return None
    return size


def _sensitivity_verdicts(
    study: Study,
    store: results_store.Store,
    seeds: int,
    record: bool,
    on_event: Callable[[str], None],
) -> None:
    assert study.scenario is not None and study.plan is not None
    scenario = study.scenario
    cases = sensitivity_cases(scenario)
    if not cases:
        return
    on_event(f"{scenario.name}: {len(cases)} sensitivity cases")
    memo: dict = {}
    plans = [scenarios.build(case, memo) for _, _, case in cases]
    run_seeds = [scenario.seed] * len(plans)
    runs = [
        batch.run(plans, c, run_seeds, size=_chunk(seeds), record=record, traces=False)
        for c in study.plan.controllers
    ]
    _record_all(store, scenario.name, "sensitivity", cases, runs)
    units = study.plan.plant.signal_units()["input"]
    for i, (key, value, _) in enumerate(cases):
        status, metrics = _by_controller(runs, i)
        peaks = _peaks(runs, i)
        study.sensitivity.append((key, value, metrics))
        for comparison, verdict in zip(
            study.comparisons, _judged(scenario, status, metrics), strict=True
        ):
            effort = effort_flag(verdict.claim, verdict, scenario.published.effort, peaks, units)
            comparison.sensitivity.append(SensitivityVerdict(key, value, verdict, effort))


def _retune(study: Study, path: Path, on_event: Callable[[str], None]) -> None:
    """Rerun each tuned baseline's tuning on its training seed; compare with what is committed."""
    from trackctl.campaign import tune

    assert study.scenario is not None
    scenario = study.scenario
    for name, table in scenario.controllers.items():
        if not isinstance(table, ControllerTable) or table.tuned is None:
            continue
        tuned = table.tuned
        on_event(f"{scenario.name}/{name}: retuning ({tuned.budget} evaluations)")
        params = [tune.parse_param(text) for text in tuned.param_texts()]
        problem = tune.problem_for(
            str(path),
            name,
            params,
            tune.parse_objective(tuned.objective),
            None,
            [f"seed={tuned.seed}"],
            effort_limit=tuned.effort_limit,
        )
        found = tune.tune(
            problem,
            tuned.method,
            seed=tuned.seed,
            iterations=tuned.iterations(),
            particles=tuned.particles,
        )
        committed_theta = problem.start_values()
        committed = {p.name: float(v) for p, v in zip(params, committed_theta, strict=True)}
        objective_committed = problem.evaluate_table(committed_theta)
        same_gains = np.allclose(
            list(found.best.values()), list(committed.values()), rtol=1e-3, atol=0.0
        )
        scale = max(abs(objective_committed), 1e-300)
        same_objective = abs(found.objective_after - objective_committed) <= 1e-5 * scale
        command = (
            f"trackctl tune {scenario.name} --controller {name} "
            + " ".join(f"--param {text}" for text in tuned.param_texts())
            + f" --method {tuned.method} --particles {tuned.particles}"
            f" --iterations {tuned.iterations()} --seed {tuned.seed} --set seed={tuned.seed}"
            f" --objective {tuned.objective}" + (" --effort-limit" if tuned.effort_limit else "")
        )
        study.retune.append(
            Retune(
                name,
                command,
                committed,
                found.best,
                objective_committed,
                found.objective_after,
                bool(same_gains or same_objective),
            )
        )


def reproduce_one(
    name: str,
    store: results_store.Store,
    out_dir: Path,
    on_event: Callable[[str], None],
    seeds: int = 1,
    retune: bool = False,
) -> Study:
    """Run, record and judge one scenario; never raises for a failing run.

    ``name`` is a bundled scenario or a path to a scenario file; files are written under
    the scenario's validated ``name``, never under the path given.
    """
    from trackctl.report.figures import identification_figure, scenario_figures

    label = _label(name)
    study = Study(name=label)
    start = time.perf_counter()
    try:
        scenario = scenarios.load_named(name)
        plan = scenarios.build(scenario)
        check_recorded_size(scenario, plan)
    except Exception as exc:  # a broken scenario is reported, the others still run
        study.failures.append(_failure(f"{label} could not be built", exc))
        return study
    study.name, study.scenario, study.plan = scenario.name, scenario, plan
    study.seed, study.stochastic = scenario.seed, plan.stochastic
    shared = _shared_chunk(scenario, plan, seeds)
    recorded = shared is not None
    for controller in plan.controllers:
        try:
            (result,) = run_plan(plan, scenario.seed, [controller], size=shared)
            study.run_ids[controller] = store.record(scenario, result)
        except Exception as exc:
            study.failures.append(_failure(f"{controller} failed", exc))
            on_event(f"{scenario.name}/{controller}: failed")
            continue
        study.results.append(result)
        on_event(f"{scenario.name}/{controller}: {result.status()} ({result.wall_time:.2f} s)")
    if study.results:
        figures_dir = out_dir / "figures" / scenario.name
        study.figures = scenario_figures(scenario.name, study.results, figures_dir)
        identification = identification_figure(scenario.name, plan, figures_dir)
        if identification is not None:
            study.figures.append(identification)
    status, metrics = _by_controller(study.results)
    peaks = _peaks(study.results)
    units = plan.plant.signal_units()["input"]
    for verdict in _judged(scenario, status, metrics):
        study.comparisons.append(
            Comparison(
                claim=verdict.claim,
                stated=verdict,
                published=published_values(verdict.claim, scenario.published.values),
                effort=effort_flag(verdict.claim, verdict, scenario.published.effort, peaks, units),
            )
        )
    for step, what in (
        (lambda: _seed_verdicts(study, store, seeds, recorded, on_event), "the seed runs"),
        (
            lambda: _sensitivity_verdicts(study, store, seeds, recorded, on_event),
            "the sensitivity runs",
        ),
        (lambda: _retune(study, scenarios.find(name), on_event) if retune else None, "retuning"),
    ):
        try:
            step()
        except Exception as exc:
            study.failures.append(_failure(f"{what} failed", exc))
    if retune and any(not r.agrees for r in study.retune):
        bad = [r.controller for r in study.retune if not r.agrees]
        study.failures.append(f"retuning does not reproduce the committed gains of {bad}")
    study.wall_time = time.perf_counter() - start
    return study


def reproduce(
    names: list[str] | None,
    out_dir: Path,
    on_event: Callable[[str], None] = lambda _: None,
    seeds: int = 1,
    retune: bool = False,
    jobs: int = 1,
) -> tuple[list[Study], Path]:
    """Reproduce ``names`` (default: every paper scenario) into ``out_dir``.

    Parameters
    ----------
    names : list of str, optional
    out_dir : Path
    on_event : callable
        Called with a line of progress.
    seeds : int
        Run seeds ``0 … seeds−1`` of each stochastic scenario's claims.
    retune : bool
        Rerun each tuned baseline's tuning and check its committed gains.
    jobs : int
        Scenarios reproduced at once, each in its own process (1: all in this one). A worker
        records into a store file of its own beside ``results.duckdb``, moved into it when
        the scenario is done; the studies come back in the order of ``names``. The runs of
        a stopped run's workers are moved in at the next start.

    Returns
    -------
    studies : list of Study
    report : Path
        The written ``report.html``.
    """
    from trackctl.report.html import write_report

    out_dir.mkdir(parents=True, exist_ok=True)
    names = paper_scenarios() if not names else names
    with results_store.open(out_dir / "results.duckdb") as store:
        for part in sorted(out_dir.glob(".part-*.duckdb")):  # a stopped run's workers' runs
            try:
                store.absorb(part)
            except (duckdb.Error, results_store.StoreError) as exc:
                on_event(f"{part.name}: left in place, could not be moved in ({exc})")
        if jobs <= 1 or len(names) <= 1:
            studies = [
                reproduce_one(name, store, out_dir, on_event, seeds=seeds, retune=retune)
                for name in names
            ]
        else:
            studies = _reproduce_in_workers(names, store, out_dir, on_event, seeds, retune, jobs)
    return studies, write_report(studies, out_dir / "report.html")


def _reproduce_in_workers(
    names: list[str],
    store: results_store.Store,
    out_dir: Path,
    on_event: Callable[[str], None],
    seeds: int,
    retune: bool,
    jobs: int,
) -> list[Study]:
    """``reproduce_one`` of each name in ``jobs`` worker processes (spawned: a forked child
    would inherit JAX's threads mid-flight), a fresh one for each study; each finished part
    is moved into ``store``.

    A worker kept for study after study holds every loop it compiled: the whole demo in two
    long-lived workers ran out of memory for LLVM's code sections after 11 min, 19 studies
    in, and the broken pool took the remaining 12 studies with it.
    """
    import concurrent.futures
    import multiprocessing

    studies: dict[int, Study] = {}
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(
        jobs, mp_context=context, max_tasks_per_child=1
    ) as pool:
        futures = {
            pool.submit(_reproduce_part, name, out_dir, seeds, retune): i
            for i, name in enumerate(names)
        }
        try:
            for future in concurrent.futures.as_completed(futures):
                i = futures[future]
                try:
                    study, part, events = future.result()
                    store.absorb(part)
                except Exception as exc:  # a lost worker is one study's failure
                    label = _label(names[i])
                    study = Study(name=label, failures=[_failure(f"{label}'s worker failed", exc)])
                    events = [f"{label}: failed"]
                for event in events:
                    on_event(event)
                studies[i] = study
        except BaseException:  # interrupted: start no other scenario; the next run absorbs
            pool.shutdown(wait=False, cancel_futures=True)  # what the workers recorded
            raise
    return [studies[i] for i in range(len(names))]


def _exit_with_parent(parent: int, every: float = 1.0) -> None:
    """End this worker once its parent is gone (a killed ``reproduce`` would otherwise leave
    it running its scenario to the end); what it recorded stays in its store file, which the
    next ``reproduce`` into the folder moves in.
    """
    while os.getppid() == parent:
        time.sleep(every)
    os._exit(1)


def _reproduce_part(
    name: str, out_dir: Path, seeds: int, retune: bool
) -> tuple[Study, Path, list[str]]:
    """One worker's scenario: its study, the store file it recorded into, its progress."""
    import threading
    import uuid

    from trackctl import jax_cache

    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    jax_cache.enable()
    events: list[str] = []
    part = out_dir / f".part-{uuid.uuid4().hex}.duckdb"
    with results_store.open(part) as store:
        study = reproduce_one(name, store, out_dir, events.append, seeds=seeds, retune=retune)
    try:
        pickle.dumps(study.plan)
    except (TypeError, pickle.PicklingError):  # a plant holding a library's handles (MuJoCo)
        study.plan = None  # stays here; the report then shows no design artifacts for it
    return study, part, events


def to_json(studies: list[Study]) -> dict[str, Any]:
    """``{"studies": [...], "summary": {"hold", "fail", "unjudged"}}``."""
    return {
        "studies": [s.to_json() for s in studies],
        "summary": tally([c for s in studies for c in s.comparisons]),
    }
