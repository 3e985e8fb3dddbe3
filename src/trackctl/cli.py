"""The ``trackctl`` command line.

    trackctl list
    trackctl run NAME [--set KEY=VALUE]... [--set-file FILE] [--seed N] [--out DIR] [--json]
    trackctl reproduce [NAME]... [--out DIR]
    trackctl bench [--quick] [--json]
    trackctl campaign SPEC.toml [--out DIR] [--executor local|ray] [--workers N] [--json]
    trackctl tune NAME --controller C --param KEY=LOW:HIGH... [--method pso|grad] [--json]

Bad input (an unknown scenario, key, unit or shape) exits with status 2 and one line on
stderr naming the file, the key and what was expected.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__.split("\n\n")[0])
stderr = Console(stderr=True)
stdout = Console()


@app.callback()
def _setup() -> None:
    """Every command compiles through JAX's persistent cache in the user's cache folder."""
    from trackctl import jax_cache

    jax_cache.enable()


def _fail(message: str) -> None:
    """Print one line ``error: MESSAGE`` on stderr (the message as written) and exit 2."""
    stderr.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(2)


def _say(console: Console, text: str) -> None:
    """Print ``text`` as written: user text is never read as markup, never wrapped."""
    console.print(text, markup=False, highlight=False, soft_wrap=True)


@app.command("list")
def list_scenarios() -> None:
    """List the bundled scenarios."""
    from trackctl.scenarios import bundled, load

    table = Table("scenario", "description")
    for name, path in bundled().items():
        table.add_row(escape(name), escape(load(path).description.split(". ")[0]))
    stdout.print(table)


def _fmt(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:.3g}"


@app.command("run")
def run_scenario(
    name: Annotated[str, typer.Argument(help="Bundled scenario name or path to a .toml file.")],
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Override a scenario value: KEY=VALUE (dotted KEY, TOML VALUE)."
        ),
    ] = None,
    set_file: Annotated[
        Path | None,
        typer.Option(
            "--set-file", help="Override file (TOML tables of scenario keys, from `tune`)."
        ),
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Run seed (default: the scenario's).")] = None,
    out: Annotated[
        Path | None,
        typer.Option(help="Folder for figures and results.duckdb (figures default: out/NAME)."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
) -> None:
    """Run every controller of a scenario and print its tracking indices."""
    from trackctl.errors import ScenarioError
    from trackctl.scenarios import load_named, run, to_json
    from trackctl.scenarios.build import check_seed
    from trackctl.store import StoreError, prepare_folder

    if seed is not None:
        try:
            check_seed(seed)
        except ValueError as exc:
            _fail(str(exc))
    try:
        if out is not None:
            prepare_folder(out)
        scenario = load_named(name, set_ or [], set_file)
        run_seed = scenario.seed if seed is None else seed
        if as_json:
            plan, results = run(scenario, seed)
        else:
            with stderr.status(f"running {scenario.name} ..."):
                plan, results = run(
                    scenario,
                    seed,
                    on_run=lambda r: _say(
                        stderr, f"  {r.controller}: {r.status()} ({r.wall_time:.2f} s)"
                    ),
                )
    except (ScenarioError, StoreError) as exc:
        _fail(str(exc))
        return
    figures: list[Path] = []
    try:
        if out is not None or not as_json:
            from trackctl.report.figures import scenario_figures

            folder = out or Path("out") / scenario.name
            prepare_folder(folder)
            figures = scenario_figures(scenario.name, results, folder)
        if out is not None:
            from trackctl import store

            with store.open(out / "results.duckdb") as db:
                for r in results:
                    db.record(scenario, r)
    except StoreError as exc:
        _fail(str(exc))
    if as_json:
        sys.stdout.write(
            json.dumps(
                to_json(scenario, run_seed, results, plan), allow_nan=False, default=_json_default
            )
            + "\n"
        )
        return
    keys = ["rms", "max", "mean", "final_max", "peak_abs_input", "control_rms", "chattering"]
    headers = ["rms", "max", "mean", "final max", "peak |u|", "u rms", "I4"]
    table = Table(
        title=f"{scenario.name} (seed {run_seed}): errors and inputs in the plant's units"
    )
    table.add_column("controller")
    table.add_column("status")
    for header in headers:
        table.add_column(header, justify="right", no_wrap=True)
    for r in results:
        m = r.metrics_of() or {}
        status = r.status() if r.ok() else f"unstable at {r.diverged():.3f} s"
        table.add_row(escape(r.controller), status, *(_fmt(m.get(k)) for k in keys))
    stdout.print(table)
    for path in figures:
        _say(stdout, f"figure: {path}")


@app.command("reproduce")
def reproduce_studies(
    names: Annotated[
        list[str] | None,
        typer.Argument(help="Scenarios to reproduce (default: every paper scenario)."),
    ] = None,
    out: Annotated[
        Path, typer.Option(help="Folder for report.html, results.duckdb, traces/.")
    ] = Path("out/report"),
    seeds: Annotated[
        int, typer.Option(help="Judge each stochastic study's claims on seeds 0 … N−1.")
    ] = 1,
    retune: Annotated[
        bool,
        typer.Option("--retune", help="Rerun each tuned baseline's tuning; check its gains."),
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object of the verdicts, nothing else.")
    ] = False,
    jobs: Annotated[
        int, typer.Option(help="Scenarios reproduced at once, each in its own process.")
    ] = 1,
) -> None:
    """Rerun studies, test each verdict against its assumptions, record every run, report."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from trackctl.errors import ScenarioError
    from trackctl.reproduce import paper_scenarios, reproduce, to_json
    from trackctl.scenarios import find, load
    from trackctl.store import StoreError, open_store_checked

    if seeds < 1:
        _fail("--seeds must be at least 1")
    if jobs < 1:
        _fail("--jobs must be at least 1")
    selected = list(names or []) or paper_scenarios()
    if not selected:
        _fail("no paper scenario has landed yet; name scenarios to reproduce (trackctl list)")
    try:
        for name in selected:
            load(find(name))  # every bad input (a sensitivity key too) before any run
        open_store_checked(out / "results.duckdb")  # the target, before any run
    except (ScenarioError, StoreError) as exc:
        _fail(str(exc))
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed} steps"),
        TimeElapsedColumn(),
        console=stderr,
        transient=as_json,
    ) as progress:
        task = progress.add_task("reproducing", total=None)

        def on_event(message: str) -> None:
            progress.update(task, advance=1, description=escape(message))

        studies, report = reproduce(selected, out, on_event, seeds=seeds, retune=retune, jobs=jobs)
    summary = to_json(studies)
    failures = [f for s in studies for f in s.failures]
    for failure in failures:
        stderr.print(f"[bold red]failed:[/] {escape(failure)}", highlight=False, soft_wrap=True)
    if as_json:
        sys.stdout.write(json.dumps(summary, allow_nan=False, default=_json_default) + "\n")
    else:
        counts = summary["summary"]
        total = sum(counts.values())
        _say(
            stdout,
            f"{len(studies)} studies, {sum(len(s.results) for s in studies)} runs; "
            f"{counts['hold']} of {total} published comparisons hold, {counts['fail']} do "
            f"not, {counts['unjudged']} cannot be judged",
        )
        _say(stdout, f"report: {report}")
    if failures:
        raise typer.Exit(1)


@app.command("bench")
def bench(
    quick: Annotated[bool, typer.Option("--quick", help="Shorter runs and fewer repeats.")] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
) -> None:
    """Measure loop speed against reference loops and peer tools, in one process."""
    from trackctl import bench as benchmark

    with stderr.status("benchmarking (single runs, compile, batch, latency, anchors) ..."):
        r = benchmark.measure(quick=quick)
    if as_json:
        sys.stdout.write(benchmark.to_json(r) + "\n")
        return
    table = Table(
        title=f"trackctl bench{' --quick' if quick else ''} ({r['device']}, jax {r['jax']})"
    )
    for col in ("measure", "median", "min", "max"):
        table.add_column(col, justify="left" if col == "measure" else "right")
    for name, v in r["single_steps_per_s"].items():
        if v is not None:
            table.add_row(f"{name}, steps/s", *(f"{v[k]:.3g}" for k in ("median", "min", "max")))
    for name, v in r["batch_arm_steps_per_s"].items():
        if v is not None:
            table.add_row(
                f"{name} batch of {v['arms']}, arm-steps/s",
                *(f"{v[k]:.3g}" for k in ("median", "min", "max")),
            )
    for name, v in r["step_latency_us"].items():
        table.add_row(
            f"{name} step from Python ({v['plant']}, Ts {v['sample_time_us']:.3g} µs), µs",
            f"{v['median']:.3g}",
            "",
            f"p99 {v['p99']:.3g}",
        )
    for name, v in r["compile_s"].items():
        table.add_row(f"{name} compile cold / warm, s", f"{v['cold']:.2f}", "", f"{v['warm']:.2f}")
    c = r["campaign"]
    table.add_row(
        f"campaign planar2-ctc, {c['runs']} runs: wall s / arm-steps/s",
        f"{c['wall_s']:.1f}",
        "",
        f"{c['arm_steps_per_s']:.3g}",
    )
    for name, v in r["anchors"].items():
        table.add_row(f"anchor {name}", "—" if v is None else f"{v:.3g}", "", "")
    for name, v in r["ratios"].items():
        table.add_row(f"ratio {name}", "—" if v is None else f"{v:.3g}", "", "")
    stdout.print(table)
    for name, t in r["targets"].items():
        mark = "[green]met[/]" if t["met"] else "[red]missed[/]"
        stdout.print(f"target {name}: {t['achieved']:.3g} vs {t['target']:.3g} {mark}")
    _say(stdout, f"persistent compilation cache: {r['compile_s']['planar2_ctc']['cache_dir']}")
    _say(stdout, r["null_entries"])


@app.command("campaign")
def campaign(
    spec: Annotated[Path, typer.Argument(help="Campaign file (.toml).")],
    out: Annotated[
        Path | None,
        typer.Option(help="Folder for results.duckdb and campaign.html (default out/NAME)."),
    ] = None,
    executor: Annotated[str, typer.Option(help="Where batches run: local or ray.")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray cluster address (default: a local Ray instance).")
    ] = None,
    workers: Annotated[int, typer.Option(help="Local worker processes (1: this one).")] = 1,
    batch: Annotated[
        int | None,
        typer.Option(help="Cases per vmapped batch [default: runner.DEFAULT_BATCH, 256]."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
) -> None:
    """Run (or resume) a Monte Carlo / grid campaign and summarise it per controller."""
    import time

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from trackctl.campaign import runner
    from trackctl.campaign import spec as campaign_spec
    from trackctl.campaign.executors import executor as make_executor
    from trackctl.campaign.record import CampaignMismatch
    from trackctl.errors import ScenarioError
    from trackctl.report.campaign import write_campaign_report
    from trackctl.store import StoreError, open_store_checked
    from trackctl.store import open as open_store

    batch = runner.DEFAULT_BATCH if batch is None else batch
    if batch < 1 or workers < 1:
        _fail("--batch and --workers must be at least 1")
    try:
        plan = campaign_spec.load(spec)
        chosen = make_executor(executor, workers=workers, address=address)
    except (ScenarioError, ValueError) as exc:
        _fail(str(exc))
        return
    folder = out or Path("out") / plan.name
    try:
        open_store_checked(folder / runner.DATABASE)
    except StoreError as exc:
        _fail(str(exc))
    start = time.perf_counter()
    columns = (
        TextColumn(escape(f"{plan.name} ({chosen.name})")),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("runs · {task.fields[rate]} runs/s · ETA"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=stderr, transient=as_json) as progress:
        task = progress.add_task("runs", total=plan.planned, rate="—")
        first: list[int] = []

        def on_progress(done: int, total: int) -> None:
            if not first:
                first.append(done)
            elapsed = time.perf_counter() - start
            new = done - first[0]
            rate = f"{new / elapsed:.3g}" if new and elapsed > 0 else "—"
            progress.update(task, completed=done, rate=rate)
            if not stderr.is_terminal:
                _say(stderr, f"recorded {done} of {total} runs")

        try:
            summary = runner.run(plan, folder, chosen, batch, on_progress)
        except (ScenarioError, CampaignMismatch, StoreError) as exc:
            _fail(str(exc))
            return
    wall = time.perf_counter() - start
    with open_store(folder / runner.DATABASE) as store:
        page = write_campaign_report(store, plan, summary, folder / "campaign.html", wall)
    if as_json:
        sys.stdout.write(json.dumps(summary, default=_json_default) + "\n")
        return
    table = Table(title=escape(f"campaign {plan.name}: {summary['runs']} runs in {wall:.1f} s"))
    for col in ("controller", "runs", "failure rate", "rms mean", "rms std", "rms p50"):
        table.add_column(col, justify="left" if col == "controller" else "right")
    for col in ("rms p95", "rms max", "max p95", "u rms mean"):
        table.add_column(col, justify="right")
    for c in summary["controllers"]:
        m = c["metrics"]
        table.add_row(
            escape(c["name"]),
            str(c["runs"]),
            f"{c['failure_rate']:.3f}",
            *(_fmt(m["rms"][s]) for s in ("mean", "std", "p50", "p95", "max")),
            _fmt(m["max"]["p95"]),
            _fmt(m["control_rms"]["mean"]),
        )
    stdout.print(table)
    _say(stdout, f"results: {folder / runner.DATABASE}")
    _say(stdout, f"report: {page}")


@app.command("tune")
def tune_gains(
    name: Annotated[str, typer.Argument(help="Bundled scenario name or path to a .toml file.")],
    controller: Annotated[str, typer.Option(help="The scenario's controller to tune.")],
    param: Annotated[
        list[str],
        typer.Option(help="A tuned key and its bounds: KEY=LOW:HIGH, KEY=LOW:HIGH:log (repeat)."),
    ],
    method: Annotated[str, typer.Option(help="pso (swarm) or grad (gradient).")] = "pso",
    objective: Annotated[
        str, typer.Option(help="Composite index, with a statistic over a campaign: rms, rms:p95.")
    ] = "rms",
    campaign_file: Annotated[
        Path | None,
        typer.Option("--campaign", help="Judge the gains on every case of this campaign file."),
    ] = None,
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Override a scenario value: KEY=VALUE.")
    ] = None,
    iterations: Annotated[
        int | None, typer.Option(help="PSO iterations (200) or gradient steps (40).")
    ] = None,
    particles: Annotated[int, typer.Option(help="Swarm size (PSO).")] = 30,
    learning_rate: Annotated[float, typer.Option(help="Adam step in the unit box (grad).")] = 0.05,
    seed: Annotated[int, typer.Option(help="Seeds the swarm.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option(help="Override file to write (default out/tune/NAME-CONTROLLER-METHOD.toml)."),
    ] = None,
    effort_limit: Annotated[
        bool,
        typer.Option(
            "--effort-limit",
            help=(
                "Reject gains whose peak |input| exceeds the limit of the scenario's "
                "published.effort table."
            ),
        ),
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object, nothing else.")
    ] = False,
) -> None:
    """Tune a controller's gains by swarm or by gradient through the closed loop."""
    from trackctl.campaign import tune
    from trackctl.errors import ScenarioError
    from trackctl.store import StoreError, prepare_folder

    if particles < 2 or (iterations is not None and iterations < 1):
        _fail("--particles must be at least 2 and --iterations at least 1")
    try:
        problem = tune.problem_for(
            name,
            controller,
            [tune.parse_param(p) for p in param],
            tune.parse_objective(objective),
            campaign_file,
            set_ or [],
            effort_limit=effort_limit,
        )
        with stderr.status(f"tuning {controller} of {name} by {method} ..."):
            result = tune.tune(
                problem,
                method,
                seed=seed,
                iterations=iterations,
                particles=particles,
                learning_rate=learning_rate,
            )
    except (ScenarioError, tune.TuneError) as exc:
        _fail(str(exc))
        return
    path = out or Path("out") / "tune" / f"{result.scenario}-{controller}-{method}.toml"
    try:
        prepare_folder(path.parent)
        if path.is_dir():
            raise StoreError(f"{path}: --out must name a file, and this is a folder")
        path.write_text(tune.override_table(result), encoding="utf-8")
    except (StoreError, OSError) as exc:
        _fail(str(exc) if isinstance(exc, StoreError) else f"{path}: cannot be written")
    if as_json:
        sys.stdout.write(json.dumps({**result.to_json(), "set_file": str(path)}) + "\n")
        return
    _say(
        stdout,
        f"{result.scenario} / {controller} by {method}: {result.objective} "
        f"{_fmt(result.objective_before)} (as written) -> {_fmt(result.objective_after)} "
        f"in {result.evaluations} evaluations over {result.cases} case(s), "
        f"{result.wall_time:.1f} s",
    )
    for key, value in result.best.items():
        _say(stdout, f"  {key} = {value:.6g}")
    if not result.objective_after < result.objective_before:
        stderr.print(
            "[yellow]note:[/] the best gains found in the bounds are no better than the "
            "scenario's own; its gains may lie outside the bounds or differ per channel, "
            "while each --param sets one number on every channel"
        )
    _say(stdout, f"override file: {path}  (trackctl run {name} --set-file {path})")


def _json_default(value):
    raise TypeError(f"not JSON serialisable: {value!r}")


def main() -> None:  # pragma: no cover - console entry point
    """Run the ``trackctl`` command line."""
    app()


if __name__ == "__main__":  # pragma: no cover
    main()
