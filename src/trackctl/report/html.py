"""The reproduction report: one self-contained HTML page (figures embedded as base64)."""

from __future__ import annotations

import base64
import html
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import jinja2

import trackctl
from trackctl.core.accumulators import METRIC_KEYS
from trackctl.report.figures import channel_labels, figure_axes
from trackctl.store import git_revision
from trackctl.verdicts import tally

UNITS = {"control_rms": "N·m", "chattering": "–"}


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    return str(value)


def _with_unit(config, key: str, value: Any) -> str:
    """``value`` as the report prints it, followed by the unit its table declares for
    ``key`` (values are stored in SI).
    """
    unit = config.unit_of(key)
    return _fmt(value) if unit is None or value is None else f"{_fmt(value)} {unit}"


def _params(config, skip: tuple[str, ...] = ()) -> list[tuple[str, str]]:
    return [
        (k, _with_unit(config, k, v))
        for k, v in config.model_dump().items()
        if k != "kind" and k not in skip
    ]


def model_error(scenario) -> list[tuple[str, str, str]]:
    """``(parameter, true value, nominal value)`` for every parameter that differs."""
    true, nominal = scenario.plant.model_dump(), scenario.nominal.model_dump()
    return [
        (k, _with_unit(scenario.plant, k, true.get(k)), _with_unit(scenario.plant, k, nominal[k]))
        for k in nominal
        if true.get(k) != nominal[k]
    ]


def _measured(result) -> dict[str, Any] | None:
    """A run's scalar indices and named lists in one mapping; None if it diverged."""
    metrics = result.metrics_of()
    return None if metrics is None else {**metrics, **result.lists_of()}


def _keys(scenario, results) -> tuple[str, ...]:
    """The composite indices, then the scenario's named indices and lists, in run order."""
    named = {k: None for r in results if r.ok() for k in _measured(r) or {}}
    return (*METRIC_KEYS, *(k for k in named if k not in METRIC_KEYS))


def _value(value) -> str:
    """A measured or published index: a number, or a list of numbers."""
    if value is None:
        return "—"
    if isinstance(value, list):
        return ", ".join(f"{v:.4g}" for v in value)
    return f"{value:.4g}"


def _study_view(study) -> dict[str, Any]:
    s = study.scenario
    view: dict[str, Any] = {
        "name": study.name,
        "failures": study.failures,
        "wall_time": study.wall_time,
    }
    if s is None:
        return view
    measured = {r.controller: r for r in study.results}
    first = study.results[0].trace() if study.results else None
    axes = figure_axes(first) if first is not None else {}
    rows = []
    for name in s.controllers:
        r = measured.get(name)
        published = s.published.values.get(name, {})
        cells = []
        for key in _keys(s, study.results):
            values = None if r is None else _measured(r)
            value = None if values is None else values.get(key)
            cells.append(
                {
                    "measured": _value(value),
                    "published": None if key not in published else _value(published[key]),
                }
            )
        rows.append(
            {
                "name": name,
                "status": "failed" if r is None else r.status(),
                "diverged_at": None if r is None else r.diverged(),
                "cells": cells,
            }
        )
    view.update(
        scenario=s,
        study_file=s.study,
        description=s.description,
        timing=[
            ("sample time", f"{s.sample_time * 1e3:g} ms"),
            ("plant step (RK4)", f"{(s.plant_step or s.sample_time) * 1e3:g} ms"),
            ("duration", f"{s.duration:g} s"),
            ("seed", str(study.seed)),
        ],
        plant_kind=s.plant.kind,
        plant=_params(s.plant),
        model_error=model_error(s),
        trajectory_kind=s.trajectory.kind,
        trajectory=_params(s.trajectory),
        sensor=[(name, cfg.kind, _params(cfg)) for name, cfg in s.sensor.stages],
        actuator=[(name, cfg.kind, _params(cfg)) for name, cfg in s.actuator.stages],
        controllers=[
            (
                name,
                cfg.kind,
                _params(cfg, skip=("tuned", "gains_source")) + _design_figures(study, name),
                _gains(name, cfg, s),
            )
            for name, cfg in s.controllers.items()
        ],
        assumptions=s.assumptions,
        figures=[
            (p.stem, base64.b64encode(p.read_bytes()).decode("ascii"), axes.get(p.stem, []))
            for p in study.figures
        ],
        signals=_signals(first),
        metric_keys=_keys(s, study.results),
        rows=rows,
        source=s.published.source,
        comparisons=study.comparisons,
        stochastic=study.stochastic,
        seeds=study.seeds,
        sensitivity=_sensitivity_view(study),
        effort=None
        if s.published.effort is None
        else (_fmt(s.published.effort.limit), s.published.effort.source),
        retune=study.retune,
    )
    return view


DESIGN_FIGURES = ("spectral_radius_max", "diagonal_scale_limit")
"""Scalar design artifacts the setup table shows beside a controller's parameters (a TDC's
eq. 8 spectral radius along the task, the stable limit of a diagonal gain's scale)."""


def _design_figures(study, name: str) -> list[tuple[str, str]]:
    artifacts = {} if study.plan is None else study.plan.artifacts.get(name, {})
    return [(k, _fmt(artifacts[k])) for k in DESIGN_FIGURES if k in artifacts]


def _signals(trace) -> list[tuple[str, list[str]]]:
    """The plant's declared inputs and outputs, ``(signal, ["name [unit]", ...])``."""
    if trace is None:
        return []
    return [
        (signal, channel_labels(trace, signal, len(trace.names[signal])))
        for signal in ("input", "output")
        if trace.names.get(signal)
    ]


def _gains(name: str, cfg: Any, scenario: Any) -> str:
    """Where a controller's gains come from: the paper, a stated choice, or tuning."""
    tuned = getattr(cfg, "tuned", None)
    if tuned is not None:
        params = " ".join(f"--param {text}" for text in tuned.param_texts())
        return (
            f"tuned: {tuned.method}, budget {tuned.budget} evaluations, objective "
            f"{tuned.objective}, training seed {tuned.seed} (trackctl tune {scenario.name} "
            f"--controller {name} {params} --method {tuned.method} --particles "
            f"{tuned.particles} --iterations {tuned.iterations()} --seed {tuned.seed} "
            f"--set seed={tuned.seed} --objective {tuned.objective}"
            f"{' --effort-limit' if tuned.effort_limit else ''})"
        )
    return getattr(cfg, "gains_source", None) or "as written in the scenario"


def _sensitivity_view(study) -> list[dict[str, Any]]:
    """Per sensitivity key: its reason, its values, and each claim's verdict at each value."""
    s = study.scenario
    tables = []
    for table in s.sensitivity:
        rows = []
        for comparison in study.comparisons:
            cells = [v for v in comparison.sensitivity if v.key == table.key]
            rows.append(
                {
                    "text": comparison.claim.text,
                    "cells": [
                        (v.verdict.word, f"{v.verdict.detail}{'; ' + v.effort if v.effort else ''}")
                        for v in cells
                    ],
                    "holding": sum(v.verdict.holds is True for v in cells),
                    "count": len(cells),
                }
            )
        values = [v for k, v, _ in study.sensitivity if k == table.key]
        tables.append({"key": table.key, "reason": table.reason, "settings": values, "rows": rows})
    return tables


def render(studies) -> str:
    """The report page for a list of ``reproduce.Study``."""
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("trackctl.report", "templates"),
        autoescape=jinja2.select_autoescape(["html", "j2"]),
        undefined=jinja2.StrictUndefined,
    )
    counts = tally([c for s in studies for c in s.comparisons])
    return env.get_template("report.html.j2").render(
        studies=[_study_view(s) for s in studies],
        holding=counts["hold"],
        failing=counts["fail"],
        undecided=counts["unjudged"],
        total=sum(counts.values()),
        failures=sum(len(s.failures) for s in studies),
        generated=datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        version=trackctl.__version__,
        revision=git_revision(),
        escape=html.escape,
    )


def write_report(studies, path: Path) -> Path:
    """Write the report to ``path`` and return it."""
    path.write_text(render(studies), encoding="utf-8")
    return path
