"""Turning a validated ``Scenario`` into a ``Plan``: every component built and checked once."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from functools import partial
from typing import Any, TypeVar

import numpy as np

from trackctl.core.accumulators import METRIC_KEYS, cartesian_keys, error_width, rotation_key
from trackctl.core.plan import Plan
from trackctl.core.simulate import start_on_reference
from trackctl.core.timing import LoopTiming
from trackctl.errors import FieldError, ScenarioError
from trackctl.scenarios.registry import KINEMATIC, ControllerTable, DesignContext, Requirement
from trackctl.scenarios.schema import MAX_SEED, Scenario

T = TypeVar("T")


def _built(scenario: Scenario, prefix: str, make: Callable[[], T]) -> T:
    try:
        return make()
    except FieldError as exc:
        raise ScenarioError(scenario.source, f"{prefix}.{exc.key}", exc.message) from None
    except np.linalg.LinAlgError as exc:
        raise ScenarioError(
            scenario.source,
            prefix,
            f"the design's linear algebra failed ({exc}): a value "
            f"too small, too large or degenerate?",
        ) from None


def _require(
    scenario: Scenario, key: str, who: str, requirements: tuple[Requirement, ...], model: Any
) -> None:
    """Check once that ``model`` offers what ``who`` needs; one line naming ``key``."""
    for requirement in requirements:
        if not requirement.met_by(model):
            raise ScenarioError(
                scenario.source,
                key,
                f"{who} needs {requirement.what}; plant kind {scenario.nominal.kind} is not one",
            )


def timing(scenario: Scenario) -> LoopTiming:
    """The scenario's loop timing (``LoopTiming.of``), errors naming the scenario's keys.

    Raises
    ------
    ScenarioError
        On ``sample_time``, ``duration`` or ``metrics.final_window``.
    """
    ts = scenario.sample_time
    plant_step = ts if scenario.plant_step is None else scenario.plant_step
    for key, check in (
        ("sample_time", lambda: LoopTiming.of(ts, ts, plant_step)),
        ("duration", lambda: LoopTiming.of(ts, scenario.duration, plant_step)),
    ):
        try:
            check()
        except ValueError as exc:
            raise ScenarioError(scenario.source, key, str(exc)) from None
    try:
        timing = LoopTiming.of(
            ts,
            scenario.duration,
            plant_step,
            scenario.state_bound,
            scenario.metrics.window(scenario.duration),
            math.inf if scenario.error_bound is None else scenario.error_bound,
        )
    except ValueError as exc:
        raise ScenarioError(scenario.source, "metrics.final_window", str(exc)) from None
    steps = timing.n_periods * timing.substeps
    if steps > MAX_STEPS:
        raise ScenarioError(
            scenario.source,
            "duration",
            f"{scenario.duration:.6g} s is {steps:.3g} plant steps "
            f"({timing.n_periods:.3g} periods × {timing.substeps}); the limit is "
            f"{MAX_STEPS:.0e} steps per run",
        )
    return timing


MAX_STEPS = 100_000_000
"""The most plant steps one run may take (about an hour of one core per run)."""


def build(scenario: Scenario, memo: dict | None = None) -> Plan:
    """Build every component of ``scenario``, check that they fit together, and plan its run.

    Parameters
    ----------
    scenario : Scenario
    memo : dict, optional
        Shared offline design results (task samples, gain fits): a campaign passes one for
        all its cases so an identification is not repeated per case.

    Raises
    ------
    ScenarioError
        For a value that does not fit (a gain vector of the wrong length, a trajectory
        with the wrong number of channels, timing that does not divide, a controller on a
        model that lacks what it needs).
    """
    loop_timing = timing(scenario)
    ts = scenario.sample_time
    plant = _built(scenario, "plant", scenario.plant.build)
    nominal = _built(scenario, "nominal", scenario.nominal.build)
    if nominal.n_tracked != plant.n_tracked or nominal.n_input != plant.n_input:
        raise ScenarioError(
            scenario.source, "nominal", "the nominal model must have the true plant's channels"
        )
    _require(
        scenario,
        "trajectory.kind",
        scenario.trajectory.kind,
        getattr(scenario.trajectory, "requires", ()),
        nominal,
    )
    trajectory = _built(scenario, "trajectory", lambda: scenario.trajectory.build(nominal))
    if trajectory.n != plant.n_tracked:
        raise ScenarioError(
            scenario.source,
            "trajectory",
            f"has {trajectory.n} channels but the plant ({scenario.plant.kind}) tracks "
            f"{plant.n_tracked}",
        )
    check_metrics(scenario, plant)
    machine = Plan(
        name=scenario.name,
        plant=plant,
        nominal=nominal,
        trajectory=trajectory,
        sensor=_built(scenario, "sensor", lambda: scenario.sensor.build(plant, ts)),
        actuator=_built(scenario, "actuator", lambda: scenario.actuator.build(plant, ts)),
        controllers={},
        timing=loop_timing,
        x0=_initial_state(scenario, plant, trajectory),
        metrics=scenario.metrics.spec(scenario.duration, scenario.sample_time),
        seed=scenario.seed,
    )
    context = DesignContext(
        model=nominal,
        sample_time=ts,
        trajectory=trajectory,
        memo={} if memo is None else memo,
        machine=machine,
    )
    controllers: dict[str, Any] = {}
    artifacts: dict[str, dict[str, Any]] = {}
    for name, table in scenario.controllers.items():
        assert isinstance(table, ControllerTable)
        _require(scenario, f"controllers.{name}.kind", table.kind, table.requirements(), nominal)
        key = f"controllers.{name}"
        controllers[name] = _built(scenario, key, partial(table.build, context))
        extra = _built(scenario, key, partial(table.artifacts, context))
        if extra:
            artifacts[name] = extra
    return dataclasses.replace(machine, controllers=controllers, artifacts=artifacts)


def _initial_state(scenario: Scenario, plant: Any, trajectory: Any) -> Any:
    """The scenario's ``x0``, checked against the plant's state; the state on the reference
    at t = 0 when omitted.
    """
    if scenario.x0 is None:
        return start_on_reference(plant, trajectory)
    if len(scenario.x0) != plant.n_state:
        names = ", ".join(plant.signal_names()["state"])
        raise ScenarioError(
            scenario.source,
            "x0",
            f"expected {plant.n_state} values (the plant's state: {names}), got {len(scenario.x0)}",
        )
    return np.asarray(scenario.x0, dtype=float)


def check_metrics(scenario: Scenario, plant: Any) -> None:
    """Every named index's channels exist, every derived index has its source, and a
    Cartesian or rotation index has forward kinematics to map the joints with.

    Raises
    ------
    ScenarioError
        Naming the ``metrics`` key.
    """
    config = scenario.metrics
    width = error_width(plant)
    named = {f"channels.{k}": [c] for k, (_, c) in config.channels.items()}
    for table in ("averages", "lists", "groups"):
        named.update({f"{table}.{k}": c for k, (_, c) in getattr(config, table).items()})
    named.update({f"first_below.{k}": [f.channel] for k, f in config.first_below.items()})
    for key, chosen in named.items():
        missing = [c for c in chosen if c >= width]
        if missing:
            raise ScenarioError(
                scenario.source,
                f"metrics.{key}",
                f"channel {missing[0]} does not exist: the tracking error has {width} "
                f"channels (from 0)",
            )
    sizes = {"output": plant.n_output, "state": plant.n_state}
    for name, peak in config.peaks.items():
        if peak.channel >= sizes[peak.signal]:
            raise ScenarioError(
                scenario.source,
                f"metrics.peaks.{name}.channel",
                f"{peak.signal} channel {peak.channel} does not exist: the plant has "
                f"{sizes[peak.signal]} (from 0)",
            )
    known = {*METRIC_KEYS, *config.channels, *config.averages, *config.groups, *config.windows}
    known |= {*config.peaks, *config.first_below}
    if config.cartesian is not None:
        known |= set(cartesian_keys(config.cartesian))
    if config.rotation is not None:
        known.add(rotation_key(config.rotation))
    for name, (key, _) in config.derived.items():
        if key not in known:
            raise ScenarioError(
                scenario.source,
                f"metrics.derived.{name}",
                f"derives from {key!r}, which this scenario does not compute "
                f"(one of {', '.join(sorted(known))})",
            )
    for key in ("cartesian", "rotation"):
        if getattr(config, key) is not None and not KINEMATIC.met_by(plant):
            raise ScenarioError(
                scenario.source,
                f"metrics.{key}",
                f"needs forward kinematics; plant kind {scenario.plant.kind} has none",
            )


def check_seed(seed: int) -> int:
    """A run seed, checked to lie in ``[0, 2**63)`` (what a JAX key and the store hold).

    Raises
    ------
    ValueError
        Naming the seed and the range.
    """
    if not 0 <= seed <= MAX_SEED:
        raise ValueError(f"seed must be an integer in [0, 2**63), got {seed}")
    return seed
