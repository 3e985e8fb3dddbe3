"""Gain tuning: a controller's parameters chosen to minimise a tracking index.

The objective is one composite index (``rms`` by default) of the scenario's run, or a
statistic of it over a campaign's cases (``rms:p95`` over 256 payload draws: tuning for
robustness, not for one case). An unstable run makes the objective +inf.

- ``pso``: the swarm (``trackctl.campaign.pso``) is evaluated as one vmapped batch per
  iteration; each particle's gains are set in the scenario and built as ``trackctl run``
  builds them, so any controller key can be tuned.
- ``grad``: ``jax.value_and_grad`` through the closed loop (``trackctl.campaign.grad``).
  The gains are written into the built controller's field of the same name, so a key can
  be tuned by gradient only if the controller's build copies it into that field and
  derives nothing else from it; this is checked, and refused with a message otherwise.

Both report the objective of the scenario as written (``objective_before``) and of the
best gains (``objective_after``), each evaluated the same way (built from the scenario
table), and the override table that ``trackctl run NAME --set-file FILE`` accepts.
"""

from __future__ import annotations

import json
import re
import time
from dataclasses import dataclass, field
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.campaign import grad, pso
from trackctl.campaign.batch import (
    BatchTask,
    CaseTask,
    evaluate,
    initial_state,
    loop_inputs,
    loop_metrics,
    signature,
    stack,
    timing_of,
)
from trackctl.campaign.spec import with_values
from trackctl.metrics import METRIC_KEYS
from trackctl.scenarios.build import build
from trackctl.scenarios.load import validate


class TuneError(ValueError):
    """A tuning request that cannot be carried out as asked (one line, for the CLI)."""


@dataclass(frozen=True)
class Param:
    """One tuned controller key and its bounds: ``kp=10:2000`` sets one number on every
    channel, ``kp[1]=10:2000`` the entry of channel 1 (from 0) only."""

    key: str
    low: float
    high: float
    index: int | None = None

    @property
    def name(self) -> str:
        return self.key if self.index is None else f"{self.key}[{self.index}]"


def parse_param(text: str) -> Param:
    """``"KEY=LOW:HIGH"`` or ``"KEY[i]=LOW:HIGH"`` as a ``Param``.

    Raises
    ------
    TuneError
        If ``text`` is not of that form or ``LOW > HIGH``.
    """
    match = re.fullmatch(r"\s*([A-Za-z_]\w*)(?:\[(\d+)\])?\s*=\s*([^:]+):(.+)", text)
    try:
        if match is None:
            raise ValueError
        low, high = float(match[3]), float(match[4])
    except ValueError:
        raise TuneError(
            f"--param expects KEY=LOW:HIGH or KEY[i]=LOW:HIGH (e.g. kp=10:2000), got {text!r}"
        ) from None
    if not (np.isfinite(low) and np.isfinite(high) and low <= high):
        raise TuneError(f"--param {text!r}: needs finite LOW <= HIGH")
    return Param(match[1], low, high, None if match[2] is None else int(match[2]))


STATISTIC = re.compile(r"mean|max|p(\d{1,2}(\.\d+)?)")


@dataclass(frozen=True)
class Objective:
    """A composite index and the statistic taken over the cases (``mean``, ``max``, ``pNN``)."""

    metric: str = "rms"
    statistic: str = "mean"

    def reduce(self, values, xp=np):
        """The statistic of ``values`` over the last axis (numpy or ``jax.numpy``)."""
        if self.statistic == "mean":
            return xp.mean(values, axis=-1)
        if self.statistic == "max":
            return xp.max(values, axis=-1)
        return xp.percentile(values, float(self.statistic[1:]), axis=-1)

    def __str__(self) -> str:
        return f"{self.metric}:{self.statistic}"


def parse_objective(text: str) -> Objective:
    """``"rms"`` or ``"rms:p95"`` as an ``Objective``.

    Raises
    ------
    TuneError
        For an unknown index or statistic.
    """
    metric, _, stat = text.partition(":")
    if metric not in METRIC_KEYS:
        raise TuneError(f"--objective: unknown index {metric!r}; one of {', '.join(METRIC_KEYS)}")
    stat = stat or "mean"
    if STATISTIC.fullmatch(stat) is None:
        raise TuneError(f"--objective: unknown statistic {stat!r}; use mean, max or pNN (p95)")
    return Objective(metric, stat)


@dataclass(frozen=True)
class TuneResult:
    """What ``trackctl tune --json`` prints (``to_json``)."""

    scenario: str
    controller: str
    method: str
    objective: str
    best: dict[str, float]
    start: dict[str, float]
    objective_before: float
    objective_after: float
    history: list[float]
    evaluations: int
    cases: int
    wall_time: float
    overrides: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        def finite(x: float) -> float | None:
            return x if np.isfinite(x) else None

        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "method": self.method,
            "objective": self.objective,
            "best": self.best,
            "start": self.start,
            "objective_before": finite(self.objective_before),
            "objective_after": finite(self.objective_after),
            "history": [finite(h) for h in self.history],
            "evaluations": self.evaluations,
            "cases": self.cases,
            "wall_time": self.wall_time,
            "improved": bool(self.objective_after < self.objective_before),
        }


@dataclass(frozen=True)
class Problem:
    """A controller's tuning problem: the cases it is judged on and the objective.

    Attributes
    ----------
    source : str
        Names the scenario (and campaign) in messages.
    scenario_name : str
    controller : str
    params : tuple of Param
    cases : tuple of CaseTask
        Complete scenario tables and run seeds: one case (the scenario and its seed) or
        a campaign's cases.
    objective : Objective
    base : dict
        For each key tuned by channel (``kp[1]``), the built controller's values on every
        channel; the entries not tuned keep these.
    size : int
        Runs per vmapped batch.
    """

    source: str
    scenario_name: str
    controller: str
    params: tuple[Param, ...]
    cases: tuple[CaseTask, ...]
    objective: Objective
    base: dict[str, list[float]] = field(default_factory=dict)
    size: int = 64

    @property
    def low(self) -> np.ndarray:
        return np.array([p.low for p in self.params])

    @property
    def high(self) -> np.ndarray:
        return np.array([p.high for p in self.params])

    def overrides(self, theta: np.ndarray) -> dict[str, float]:
        """The dotted scenario keys of one parameter vector."""
        vectors = {key: list(values) for key, values in self.base.items()}
        out: dict[str, Any] = {}
        for p, v in zip(self.params, theta, strict=True):
            if p.index is None:
                out[f"controllers.{self.controller}.{p.key}"] = float(v)
            else:
                vectors[p.key][p.index] = float(v)
        for key, values in vectors.items():
            out[f"controllers.{self.controller}.{key}"] = values
        return out

    def evaluate(self, thetas: np.ndarray | None) -> np.ndarray:
        """Objective of each parameter vector (rows of ``thetas``); of the scenario as
        written when ``thetas`` is None. Every run is built from its scenario table."""
        rows = [None] if thetas is None else list(np.atleast_2d(thetas))
        tasks = []
        for r, theta in enumerate(rows):
            values = {} if theta is None else self.overrides(theta)
            for c, case in enumerate(self.cases):
                scenario = with_values(case.scenario, values, self.source)
                tasks.append(CaseTask(r * len(self.cases) + c, scenario, case.seed))
        batch = BatchTask(
            source=self.source,
            controllers=(self.controller,),
            cases=tuple(tasks),
            size=min(self.size, len(tasks)),
        )
        metric = np.full(len(tasks), np.inf)
        for outcome in evaluate(batch):
            if outcome.status == "ok":
                metric[outcome.case] = outcome.metrics[self.objective.metric]
        return self.objective.reduce(metric.reshape(len(rows), len(self.cases)))

    def start(self) -> np.ndarray:
        """The scenario's own value of each key where it is one number in the bounds, else
        the middle of the bounds (the gradient method's starting point)."""
        config = validate(self.cases[0].scenario, self.source).controllers[self.controller]
        values = config.model_dump()
        out = []
        for p in self.params:
            own = self.base[p.key][p.index] if p.index is not None else values.get(p.key, np.nan)
            v = np.unique(np.asarray(own, dtype=float))
            ok = v.size == 1 and p.low <= v[0] <= p.high
            out.append(float(v[0]) if ok else (p.low + p.high) / 2)
        return np.array(out)

    def _built(self, theta: np.ndarray | None):
        """The built components of every case, with ``theta`` set (None: as written)."""
        values = {} if theta is None else self.overrides(theta)
        built = []
        for case in self.cases:
            scenario = validate(with_values(case.scenario, values, self.source), self.source)
            parts = build(scenario)
            built.append((scenario, loop_inputs(parts, self.controller, initial_state(parts))))
        return built

    def check_fields(self) -> None:
        """Check that each key is a field of the built controller that its build copies and
        derives nothing else from (what gradient tuning needs).

        Raises
        ------
        TuneError
            Naming the key and what goes wrong.
        """
        low = self._built(self.low)[0][1][1]
        high = self._built(self.high)[0][1][1]
        moved = low
        for p in self.params:
            value = getattr(low, p.key, None)
            if not eqx.is_array(value):
                raise TuneError(
                    f"controllers.{self.controller}.{p.key}: the built controller has no array "
                    f"field {p.key!r}, so it cannot be tuned by gradient; use --method pso"
                )
            current = getattr(moved, p.key)
            if p.index is None:
                target = jnp.broadcast_to(jnp.asarray(p.high, dtype=value.dtype), value.shape)
            else:
                target = current.at[p.index].set(p.high)
            moved = eqx.tree_at(lambda c, k=p.key: getattr(c, k), moved, target)
        same = jax.tree_util.tree_map(
            lambda a, b: bool(np.array_equal(np.asarray(a), np.asarray(b))),
            eqx.filter(moved, eqx.is_array),
            eqx.filter(high, eqx.is_array),
        )
        if not all(jax.tree_util.tree_leaves(same)):
            keys = ", ".join(p.key for p in self.params)
            raise TuneError(
                f"controllers.{self.controller}: its build derives other values from {keys} "
                f"(e.g. a PID's anti-windup tracking time), which gradient tuning cannot "
                f"follow; write those values in the scenario, or use --method pso"
            )

    def value_and_grad(self):
        """``θ -> (objective, gradient)`` through the vmapped closed loops of the cases."""
        self.check_fields()
        built = self._built(None)
        timing = timing_of(built[0][0])
        inputs = [b[1] for b in built]
        if len({(signature(i), timing_of(s)) for s, i in built}) != 1:
            raise TuneError(
                f"{self.source}: the cases differ in structure or timing; gradient tuning "
                f"needs them to share one loop (use --method pso)"
            )
        dynamic, static = stack(inputs)
        keys = jax.vmap(jax.random.key)(jnp.asarray([c.seed for c in self.cases]))
        params, metric, objective = self.params, self.objective.metric, self.objective

        def loss(theta, dynamic, keys):
            def one(d, k):
                plant, ctrl, traj, sensor, act, x0 = eqx.combine(d, static)
                for i, p in enumerate(params):
                    current = getattr(ctrl, p.key)
                    if p.index is None:
                        new = jnp.broadcast_to(theta[i], current.shape)
                    else:
                        new = current.at[p.index].set(theta[i])
                    ctrl = eqx.tree_at(lambda c, k=p.key: getattr(c, k), ctrl, new)
                diverged_at, composite, _ = loop_metrics(
                    (plant, ctrl, traj, sensor, act, x0), k, timing
                )
                return jnp.where(jnp.isinf(diverged_at), composite[metric], jnp.inf)

            return objective.reduce(jax.vmap(one)(dynamic, keys), xp=jnp)

        step = jax.jit(jax.value_and_grad(loss))
        return lambda theta: step(jnp.asarray(theta), dynamic, keys)


def tune(
    problem: Problem,
    method: str,
    *,
    seed: int = 0,
    iterations: int | None = None,
    particles: int = 30,
    learning_rate: float = 0.05,
) -> TuneResult:
    """Tune ``problem`` by ``method`` (``"pso"`` or ``"grad"``).

    Parameters
    ----------
    problem : Problem
    method : str
    seed : int
        Seeds the swarm (PSO).
    iterations : int, optional
        PSO iterations (default 200, stopping early on convergence) or gradient steps
        (default 40).
    particles : int
        Swarm size (PSO).
    learning_rate : float
        Adam step in the unit box (grad).

    Raises
    ------
    TuneError
        For an unknown method, or a key gradient tuning cannot follow.
    """
    start_time = time.perf_counter()
    before = float(problem.evaluate(None)[0])
    start = problem.start()
    if method == "pso":
        result = pso.minimize(
            problem.evaluate,
            problem.low,
            problem.high,
            seed=seed,
            particles=particles,
            iterations=200 if iterations is None else iterations,
            initial=start,
        )
        best, history, evaluations = result.best, result.history, result.evaluations
    elif method == "grad":
        found = grad.descend(
            problem.value_and_grad(),
            problem.low,
            problem.high,
            start,
            iterations=40 if iterations is None else iterations,
            learning_rate=learning_rate,
        )
        best, history, evaluations = found.best, found.history, found.evaluations
    else:
        raise TuneError(f"unknown --method {method!r}; use pso or grad")
    after = float(problem.evaluate(best)[0])
    best_values = {p.name: float(v) for p, v in zip(problem.params, best, strict=True)}
    return TuneResult(
        scenario=problem.scenario_name,
        controller=problem.controller,
        method=method,
        objective=str(problem.objective),
        best=best_values,
        start={p.name: float(v) for p, v in zip(problem.params, start, strict=True)},
        objective_before=before,
        objective_after=after,
        history=[float(h) for h in history],
        evaluations=evaluations,
        cases=len(problem.cases),
        wall_time=time.perf_counter() - start_time,
        overrides={"controllers": {problem.controller: _nested(problem.overrides(best))}},
    )


def _nested(overrides: dict[str, Any]) -> dict[str, Any]:
    """``{"controllers.pd.kp": v}`` as ``{"kp": v}`` (the keys of one controller's table)."""
    return {key.rsplit(".", 1)[1]: value for key, value in overrides.items()}


def override_table(result: TuneResult) -> str:
    """The TOML override file of the best gains (``trackctl run --set-file``)."""
    import tomli_w

    header = (
        f"# trackctl tune {result.scenario} --controller {result.controller} "
        f"--method {result.method}: {result.objective} {result.objective_before:.6g} -> "
        f"{result.objective_after:.6g}\n"
    )
    return header + tomli_w.dumps(json.loads(json.dumps(result.overrides)))


def problem_for(
    scenario_name: str,
    controller: str,
    params: list[Param],
    objective: Objective,
    campaign_path=None,
    overrides: list[str] | None = None,
) -> Problem:
    """The tuning problem of a scenario's controller, on the scenario's own run or on every
    case of a campaign file (whose ``[set]``, grid and draws apply to this scenario).

    Raises
    ------
    ScenarioError
        For a bad scenario, campaign file or override.
    TuneError
        For a controller the scenario does not have, or no parameter.
    """
    from trackctl.campaign import spec
    from trackctl.scenarios import find, load

    path = find(scenario_name)
    scenario = load(path, list(overrides or []))
    raw = scenario.resolved
    if controller not in scenario.controllers:
        raise TuneError(
            f"{path.name}: no controller {controller!r}; it has {', '.join(scenario.controllers)}"
        )
    if not params:
        raise TuneError("give at least one --param KEY=LOW:HIGH")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise TuneError(f"each --param once; got {names}")
    by_channel = {p.key for p in params if p.index is not None}
    if by_channel & {p.key for p in params if p.index is None}:
        raise TuneError("a key is tuned either on every channel (kp) or by channel (kp[0])")
    base: dict[str, list[float]] = {}
    if by_channel:
        built = build(scenario).controllers[controller]
        for key in sorted(by_channel):
            values = getattr(built, key, None)
            if not eqx.is_array(values):
                raise TuneError(f"controllers.{controller}.{key}: not a per-channel value")
            base[key] = [float(v) for v in np.atleast_1d(np.asarray(values))]
        for p in params:
            if p.index is not None and p.index >= len(base[p.key]):
                raise TuneError(
                    f"--param {p.name}: {p.key} has {len(base[p.key])} channels (from 0)"
                )
    if campaign_path is None:
        cases = (CaseTask(0, raw, scenario.seed),)
        source = scenario.source
    else:
        campaign = spec.load(campaign_path, scenario_name=str(path))
        if overrides:
            raise TuneError("--set cannot be combined with --campaign; put the values in [set]")
        cases = tuple(CaseTask(c.index, campaign.case_scenario(c), c.seed) for c in campaign.cases)
        source = f"{campaign_path.name} on {path.name}"
    return Problem(
        source=source,
        scenario_name=scenario.name,
        controller=controller,
        params=tuple(params),
        cases=cases,
        objective=objective,
        base=base,
    )
