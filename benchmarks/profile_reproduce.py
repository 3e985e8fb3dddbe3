"""Where one study's time goes in ``trackctl reproduce``: compile, design, runs, recording, report.

Run from a checkout (``PYTHONPATH=src`` so that its ``src`` is the one profiled)::

    PYTHONPATH=src python benchmarks/profile_reproduce.py flexible-lag planar2-ctc > a.jsonl
    python benchmarks/profile_reproduce.py --summarize a.jsonl  # a markdown table of them

Each named study is reproduced as ``make demo``'s worker does it (``reproduce._reproduce_part``:
the persistent JAX cache on, a store file of its own, ``reproduce_one`` with the same
options, the study pickled to go back to the parent, the part absorbed into the main store),
then its report page is written. With several names, each study runs in a fresh process of
this script (as the demo gives each study a fresh worker), one after another; with one name
(or ``--same-process``) it runs here. One JSON line per study goes to stdout.

Nothing in the package is edited: the phases are timed by wrapping, in this process only,
``scenarios.load_named`` and ``scenarios.build`` (design: the stated plan, and the plans of
the sensitivity cases; inside it each component's ``build._built``, the PSO's
``optim.pso.minimize``), ``core.batch.run`` (runs), ``Store.record``/``Store.link``/``Store.absorb``
(recording), the report's figure functions and ``write_report`` (report). Compile time comes
from ``jax.monitoring``'s events and is taken out of the phase it happened in:

* ``trace_s``: ``/jax/core/compile/jaxpr_trace_duration`` (tracing to a jaxpr) plus
  ``/jax/core/compile/jaxpr_to_mlir_module_duration`` (lowering);
* ``xla_compile_s``: ``/jax/core/compile/backend_compile_duration`` less the persistent
  cache's ``/jax/compilation_cache/cache_retrieval_time_sec`` (the backend event wraps both);
* ``cache_load_s``: ``/jax/compilation_cache/cache_retrieval_time_sec``, recorded for a hit
  only (a lookup that misses stays in ``xla_compile_s``).

A phase's ``*_s`` is its wall time with the compile time inside it taken out; the compile
time inside each phase is in ``compile_by_phase``. Time inside a phase that another timed
call opens (a design's PSO runs, closed loops run by a design) stays in the outer phase and is
also shown, inclusive, in ``inner``. The machine may be shared: ``cpu_s`` (this process's
CPU time, all threads) and the load average are printed with each study.
"""

from __future__ import annotations

import time

_PROCESS_START = time.perf_counter()

import argparse  # noqa: E402
import contextlib  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import os  # noqa: E402
import pickle  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from collections import defaultdict  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from functools import wraps  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

TRACE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
)
BACKEND_EVENT = "/jax/core/compile/backend_compile_duration"
RETRIEVAL_EVENT = "/jax/compilation_cache/cache_retrieval_time_sec"
HIT_EVENT = "/jax/compilation_cache/cache_hits"
WRITE_EVENT = "/jax/compilation_cache/cache_misses"  # recorded when an entry is written
PHASES = ("load", "design", "design_sens", "run", "record", "ipc", "figures", "report_html")


class Profile:
    """Wall time per phase (exclusive at the top level) and JAX's compile events per phase."""

    def __init__(self) -> None:
        self.stack: list[str] = []
        self.wall: dict[str, float] = defaultdict(float)
        self.inner: dict[str, float] = defaultdict(float)
        self.compile_in: dict[str, float] = defaultdict(float)
        self.trace = 0.0
        self.by_event: dict[str, float] = defaultdict(float)  # s per trace/lower event
        self.traced: dict[str, list[float]] = defaultdict(lambda: [0, 0.0])  # name: count, s
        self.backend = 0.0
        self.retrieval = 0.0
        self.programs = 0
        self.hits = 0
        self.writes = 0
        self._hit_now = False
        self.compiled: list[tuple[float, str]] = []  # (XLA seconds, name) of each compiled program
        self.stage = "stated"  # which of reproduce_one's runs: stated, seed, sensitivity
        self.run_by_stage: dict[str, float] = defaultdict(float)  # net of compile, s
        self.loops_by_stage: dict[str, int] = defaultdict(int)  # vmapped chunks executed

    def where(self) -> str:
        """The top-level phase now running ("other" outside every timed call)."""
        return self.stack[0] if self.stack else "other"

    @contextlib.contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Time ``name``: a top-level phase, or (inside one) an inner span of it."""
        top = not self.stack
        label = name if top else f"{self.stack[0]}/{name}"
        self.stack.append(label)
        start = time.perf_counter()
        try:
            yield
        finally:
            elapsed = time.perf_counter() - start
            self.stack.pop()
            (self.wall if top else self.inner)[label] += elapsed

    def on_duration(self, event: str, duration_secs: float, **kwargs: str | int) -> None:
        """``jax.monitoring`` duration listener: ``duration_secs`` (s) of ``event``."""
        if event in TRACE_EVENTS:
            self.trace += duration_secs
            self.by_event[event] += duration_secs
            kind = "trace" if event == TRACE_EVENTS[0] else "lower"
            entry = self.traced[f"{kind}:{kwargs.get('fun_name', '?')}"]
            entry[0] += 1
            entry[1] += duration_secs
            self.compile_in[self.where()] += duration_secs
        elif event == BACKEND_EVENT:
            self.backend += duration_secs
            self.programs += 1
            self.compile_in[self.where()] += duration_secs
            if not self._hit_now:
                self.compiled.append((duration_secs, str(kwargs.get("fun_name", "?"))))
            self._hit_now = False
        elif event == RETRIEVAL_EVENT:
            self.retrieval += duration_secs

    def on_event(self, event: str, **kwargs: str | int) -> None:
        """``jax.monitoring`` event listener: persistent-cache hits and writes."""
        if event == HIT_EVENT:
            self.hits += 1
            self._hit_now = True
        elif event == WRITE_EVENT:
            self.writes += 1


PROFILE = Profile()


def timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` with each call timed as phase ``name``."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with PROFILE.phase(name):
            return fn(*args, **kwargs)

    return wrapper


def install() -> None:
    """Register the JAX listeners and wrap the package's phase functions (this process only)."""
    import jax
    import jax.monitoring

    import trackctl.report.figures as figures
    import trackctl.report.html as html
    from trackctl import reproduce, scenarios, store
    from trackctl.core import batch
    from trackctl.optim import pso

    build_module = importlib.import_module("trackctl.scenarios.build")  # not scenarios.build

    jax.monitoring.register_event_duration_secs_listener(PROFILE.on_duration)
    jax.monitoring.register_event_listener(PROFILE.on_event)

    scenarios.load_named = timed("load", scenarios.load_named)
    original_build = scenarios.build

    @wraps(original_build)
    def build(scenario: Any, memo: dict | None = None) -> Any:
        with PROFILE.phase("design" if memo is None else "design_sens"):
            return original_build(scenario, memo)

    scenarios.build = build
    original_run = batch.run

    @wraps(original_run)
    def run(*args: Any, **kwargs: Any) -> Any:
        outer = bool(PROFILE.stack)
        before, start = sum(PROFILE.compile_in.values()), time.perf_counter()
        with PROFILE.phase("run"):
            out = original_run(*args, **kwargs)
        if not outer:  # a design's own runs stay in the design
            compiled = sum(PROFILE.compile_in.values()) - before
            PROFILE.run_by_stage[PROFILE.stage] += time.perf_counter() - start - compiled
        return out

    batch.run = run

    def blocking(fn: Callable[..., Any]) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            if PROFILE.stack and PROFILE.stack[0] == "run":
                PROFILE.loops_by_stage[PROFILE.stage] += 1
            with PROFILE.phase("loop"):
                return jax.block_until_ready(fn(*args, **kwargs))

        return call

    batch._batched = blocking(batch._batched)
    batch._batched_shared = blocking(batch._batched_shared)

    def staged(stage: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        @wraps(fn)
        def call(*args: Any, **kwargs: Any) -> Any:
            PROFILE.stage = stage
            try:
                return fn(*args, **kwargs)
            finally:
                PROFILE.stage = "stated"

        return call

    reproduce._seed_verdicts = staged("seed", reproduce._seed_verdicts)
    reproduce._sensitivity_verdicts = staged("sensitivity", reproduce._sensitivity_verdicts)
    pso.minimize = timed("pso", pso.minimize)
    original_built = build_module._built

    def built(scenario: Any, prefix: str, make: Callable[[], Any]) -> Any:
        with PROFILE.phase(prefix.split(".")[0]):  # plant, nominal, ..., controllers
            return original_built(scenario, prefix, make)

    setattr(build_module, "_built", built)  # noqa: B010 - a module found by name
    store.Store.record = timed("record", store.Store.record)
    store.Store.link = timed("record", store.Store.link)
    store.Store.absorb = timed("record", store.Store.absorb)
    figures.scenario_figures = timed("figures", figures.scenario_figures)
    figures.identification_figure = timed("figures", figures.identification_figure)
    html.write_report = timed("report_html", html.write_report)


def profile_one(name: str, seeds: int, out_dir: Path) -> dict[str, Any]:
    """Reproduce ``name`` as a demo worker does, then write its report page; the breakdown."""
    import_start = time.perf_counter()
    import jax

    import trackctl.report.html as html
    from trackctl import jax_cache, reproduce
    from trackctl import store as results_store

    install()
    imported = time.perf_counter()
    cache = jax_cache.enable()
    cpu0 = time.process_time()
    start = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    part = out_dir / f".part-{os.getpid()}.duckdb"
    with results_store.open(part) as store:
        study = reproduce.reproduce_one(name, store, out_dir, lambda _: None, seeds=seeds)
    plan = study.plan
    with PROFILE.phase("ipc"):  # the worker sends the study back pickled
        try:
            sent = len(pickle.dumps(study))
        except (TypeError, pickle.PicklingError):
            study.plan = None
            sent = len(pickle.dumps(study))
    with results_store.open(out_dir / "results.duckdb") as main:
        main.absorb(part)
    html.write_report([study], out_dir / f"report-{study.name}.html")
    total = time.perf_counter() - start
    cpu = time.process_time() - cpu0
    p = PROFILE
    compile_total = p.trace + p.backend
    net = {ph: p.wall.get(ph, 0.0) - p.compile_in.get(ph, 0.0) for ph in PHASES}
    timed_total = sum(p.wall.get(ph, 0.0) for ph in PHASES)
    other = total - timed_total
    net["other"] = other - p.compile_in.get("other", 0.0)
    slow = sorted(p.compiled, reverse=True)
    return {
        "study": study.name,
        "seeds": seeds,
        "failures": study.failures,
        "total_s": round(total, 3),
        "cpu_s": round(cpu, 3),
        "import_s": round(imported - _PROCESS_START, 3),
        "import_jax_s": round(imported - import_start, 3),
        "compile_s": round(compile_total, 3),
        "trace_s": round(p.trace, 3),
        "jaxpr_trace_s": round(p.by_event[TRACE_EVENTS[0]], 3),
        "lower_s": round(p.by_event[TRACE_EVENTS[1]], 3),
        "slowest_traces": [
            [name, int(n), round(s, 2)]
            for name, (n, s) in sorted(p.traced.items(), key=lambda kv: -kv[1][1])[:8]
        ],
        "xla_compile_s": round(p.backend - p.retrieval, 3),
        "cache_load_s": round(p.retrieval, 3),
        "programs": p.programs,
        "cache_hits": p.hits,
        "compiled": len(p.compiled),
        "compiled_over_1s": sum(1 for s, _ in p.compiled if s >= 1.0),
        "compiled_under_1s_s": round(sum(s for s, _ in p.compiled if s < 1.0), 3),
        "cache_writes": p.writes,
        "slowest_compiles": [[n, round(s, 2)] for s, n in slow[:5]],
        "design_s": round(net["design"] + net["design_sens"], 3),
        "design_stated_s": round(net["design"], 3),
        "design_sens_s": round(net["design_sens"], 3),
        "run_s": round(net["run"], 3),
        "record_s": round(net["record"], 3),
        "report_s": round(net["figures"] + net["report_html"], 3),
        "figures_s": round(net["figures"], 3),
        "report_html_s": round(net["report_html"], 3),
        "ipc_s": round(net["ipc"], 3),
        "ipc_bytes": sent,
        "load_s": round(net["load"], 3),
        "other_s": round(net["other"], 3),
        "compile_by_phase": {k: round(v, 3) for k, v in sorted(p.compile_in.items())},
        "inner": {k: round(v, 3) for k, v in sorted(p.inner.items())},
        "run_by_stage": {k: round(v, 3) for k, v in p.run_by_stage.items()},
        "loops_by_stage": dict(p.loops_by_stage),
        "controllers": len(plan.controllers) if plan is not None else 0,
        "sensitivity_cases": len(study.sensitivity),
        "plant_steps": (plan.timing.n_periods * plan.timing.substeps if plan is not None else 0),
        "cache_dir": cache,
        "loadavg": [round(x, 2) for x in os.getloadavg()],
        "jax": jax.__version__,
    }


def summarize(lines: list[dict[str, Any]]) -> str:
    """A markdown table of JSON lines (one per study) with their sum, slowest study first."""
    head = (
        "| study | total s | cpu s | compile s (trace+lower / XLA) | programs (cache hits) "
        "| cache-load s | design s | run s (stated/seed/sens) | record s | report s | other s |"
    )
    rows = [head, "|" + "---|" * 11]
    keys: tuple[str, ...] = ("total_s", "cpu_s", "compile_s", "trace_s", "xla_compile_s")
    keys += ("programs", "cache_hits", "cache_load_s", "design_s", "run_s", "record_s", "report_s")
    stages = ("stated", "seed", "sensitivity")
    total: dict[str, float] = defaultdict(float)

    def row(name: str, d: dict[str, Any], by_stage: dict[str, float]) -> str:
        split = "/".join(f"{by_stage.get(k, 0.0):.1f}" for k in stages)
        other = d["other_s"] + d["ipc_s"] + d["load_s"]
        return (
            f"| {name} | {d['total_s']:.1f} | {d['cpu_s']:.1f} | {d['compile_s']:.1f} "
            f"({d['trace_s']:.1f} / {d['xla_compile_s']:.1f}) | {d['programs']:.0f} "
            f"({d['cache_hits']:.0f}) | {d['cache_load_s']:.1f} | {d['design_s']:.1f} | "
            f"{d['run_s']:.1f} ({split}) | {d['record_s']:.1f} | {d['report_s']:.1f} | "
            f"{other:.1f} |"
        )

    by_stage_sum: dict[str, float] = defaultdict(float)
    for d in sorted(lines, key=lambda d: -d["total_s"]):
        rows.append(row(d["study"], d, d["run_by_stage"]))
        for k in (*keys, "other_s", "ipc_s", "load_s", "import_s"):
            total[k] += d[k]
        for k, v in d["run_by_stage"].items():
            by_stage_sum[k] += v
    rows.append(row(f"**sum ({len(lines)})**", total, by_stage_sum))
    loads = [d["loadavg"][0] for d in lines]
    rows.append("")
    rows.append(
        f"process start and imports, not in total: {total['import_s']:.1f} s; "
        f"1-min load average {min(loads):.2f} to {max(loads):.2f}"
    )
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """Profile the named studies; 1 if a study's process failed."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="+", help="bundled scenarios (or scenario files)")
    parser.add_argument(
        "--summarize", action="store_true", help="names are JSON-lines files: print their table"
    )
    parser.add_argument("--seeds", type=int, default=5, help="as make demo: 5")
    parser.add_argument("--out", type=Path, default=None, help="folder (default: a temporary one)")
    parser.add_argument(
        "--same-process", action="store_true", help="run every study here, one after another"
    )
    args = parser.parse_args(argv)
    if args.summarize:
        lines = [json.loads(x) for f in args.names for x in Path(f).read_text().splitlines() if x]
        print(summarize(lines))
        return 0
    with contextlib.ExitStack() as stack:
        out = args.out or Path(stack.enter_context(tempfile.TemporaryDirectory()))
        if len(args.names) == 1 or args.same_process:
            for name in args.names:
                line = profile_one(name, args.seeds, out)
                print(json.dumps(line), flush=True)
            return 0
        failed = 0
        for name in args.names:  # a fresh process per study, as the demo's workers
            command = [sys.executable, __file__, name, "--seeds", str(args.seeds)]
            failed |= subprocess.call([*command, "--out", str(out)])
        return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
