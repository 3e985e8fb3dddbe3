"""Gain tuning: a controller's design parameters chosen to minimise a tracking index.

The objective is any scalar index the scenario reports (``rms`` by default, or a named one
such as ``rms_cartesian_mm``) of the scenario's run, or a statistic of it over a campaign's
cases (``rms:p95`` over 256 payload draws: tuning for robustness, not for one case). An
unstable run makes the objective +inf, and so, with ``effort_limit``, does a run whose peak
|command| on any channel exceeds the scenario's ``[published.effort] limit`` (a constraint on
effort beside the error index: a gain that wins by torques the actuators cannot give is
rejected, not ranked). The command, before the actuator: where the scenario models the
actuators' saturation, a gain that leans on it is rejected too; without actuators the command
is the applied input.

A tuned key is one of the controller's *design inputs* (``ControllerTable.inputs``): the
numbers its design constructor takes, so a key from which the design derives other values
(a PID's gains and its anti-windup time) moves them all.

- ``pso``: the swarm (``trackctl.optim.pso``) is evaluated as one vmapped batch of designs
  and loops per iteration.
- ``grad``: ``jax.value_and_grad`` through the design and the closed loop (projected Adam,
  ``trackctl.optim.adam``); refused, with a message, where the design is solved on the host.

Both report the objective of the scenario as written (``objective_before``) and of the
best gains written into the scenario table and built as ``trackctl run --set-file`` builds
them (``objective_after``), and that override table. The swarm's best gains are the best
particle whose table run is admissible (``_admissible_best``: a batch and a single run
round differently).
"""

from __future__ import annotations

import dataclasses
import functools
import json
import re
import time
from dataclasses import dataclass, field
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl import optim
from trackctl.core import batch
from trackctl.core.batch import loop_indices, signature, stack
from trackctl.core.plan import Plan
from trackctl.core.result import RunResult
from trackctl.scenarios.build import build
from trackctl.scenarios.load import quoted, validate, with_values
from trackctl.scenarios.registry import ControllerTable, DesignContext
from trackctl.scenarios.schema import Scenario


class TuneError(ValueError):
    """A tuning request that cannot be carried out as asked (one line, for the CLI)."""


@dataclass(frozen=True)
class Param:
    """One tuned controller key and its bounds: ``kp=10:2000`` sets one number on every
    channel, ``kp[1]=10:2000`` the entry of channel 1 (from 0) only; ``kp=10:2000:log``
    searches ``log(kp)`` uniformly (a dimensionless factor spanning decades: the swarm's
    uniform start and its moves are then relative, not absolute), bounds positive.
    """

    key: str
    low: float
    high: float
    index: int | None = None
    log: bool = False

    def searched(self, value):
        """``value`` in the search coordinate (``log`` for a log-scale key)."""
        return np.log(value) if self.log else value

    def natural(self, value):
        """A search coordinate back in the key's own units."""
        return np.exp(value) if self.log else value

    @property
    def name(self) -> str:
        """The parameter as written on the command line (``kp`` or ``kp[1]``)."""
        return self.key if self.index is None else f"{self.key}[{self.index}]"


def parse_param(text: str) -> Param:
    """``"KEY=LOW:HIGH"`` or ``"KEY[i]=LOW:HIGH"``, optionally ending ``:log``, as a
    ``Param``.

    Raises
    ------
    TuneError
        If ``text`` is not of that form, ``LOW > HIGH``, or a ``:log`` bound is not positive.
    """
    match = re.fullmatch(r"\s*([A-Za-z_]\w*)(?:\[(\d+)\])?\s*=\s*([^:]+):([^:]+?)(:log)?\s*", text)
    try:
        if match is None:
            raise ValueError
        low, high = float(match[3]), float(match[4])
    except ValueError:
        raise TuneError(
            f"--param expects KEY=LOW:HIGH or KEY[i]=LOW:HIGH, optionally :log (e.g. "
            f"kp=10:2000:log), got {text!r}"
        ) from None
    if not (np.isfinite(low) and np.isfinite(high) and low <= high):
        raise TuneError(f"--param {text!r}: needs finite LOW <= HIGH")
    log = match[5] is not None
    if log and low <= 0:
        raise TuneError(f"--param {text!r}: a log-scale box needs LOW > 0")
    return Param(match[1], low, high, None if match[2] is None else int(match[2]), log)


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
        """The objective as written: ``metric:statistic``."""
        return f"{self.metric}:{self.statistic}"


def parse_objective(text: str) -> Objective:
    """``"rms"`` or ``"rms:p95"`` as an ``Objective``.

    Raises
    ------
    TuneError
        For an unknown index or statistic.
    """
    metric, _, stat = text.partition(":")
    if not metric:
        raise TuneError("--objective: name an index, e.g. rms or rms_cartesian_mm:p95")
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
        """The ``trackctl tune --json`` object."""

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
class Case:
    """One case a tuning problem is judged on: its scenario, its built plan, run seed, and
    the tuned controller's table with its design context and design inputs.
    """

    scenario: Scenario
    plan: Plan
    seed: int
    table: ControllerTable
    context: DesignContext
    inputs: dict[str, Any]


@dataclass
class Problem:
    """A controller's tuning problem: the cases it is judged on and the objective.

    Each case is built once; a parameter vector ``θ`` sets the tuned design inputs and the
    controller's design constructor turns them into a controller (no scenario table is
    read again). Where the design is traceable, every particle of a swarm and every case
    run as one vmapped, compiled batch of designs and loops, and a gradient flows through
    the design into every value derived from a tuned input; otherwise (a design solved on
    the host, as PFC's offline gains) each particle is designed on the host and the loops
    still run as one vmapped batch.

    Attributes
    ----------
    source : str
        Names the scenario (and campaign) in messages.
    scenario_name, controller : str
    params : tuple of Param
    cases : tuple of Case
        The scenario itself, or a campaign's cases.
    objective : Objective
    size : int
        Runs per vmapped batch on the host-design path.
    effort_limit : numpy.ndarray, optional
        Peak |input| allowed, one value or one per input channel (input units); a run above
        it on any channel scores +inf. None: no constraint.
    """

    source: str
    scenario_name: str
    controller: str
    params: tuple[Param, ...]
    cases: tuple[Case, ...]
    objective: Objective
    size: int = 64
    effort_limit: np.ndarray | None = None

    @property
    def low(self) -> np.ndarray:
        """Lower bounds of the tuned parameters."""
        return np.array([p.low for p in self.params])

    @property
    def high(self) -> np.ndarray:
        """Upper bounds of the tuned parameters."""
        return np.array([p.high for p in self.params])

    def searched(self, theta: np.ndarray) -> np.ndarray:
        """Parameter vectors (rows) in the search coordinates (``log`` where a key is)."""
        theta = np.asarray(theta, dtype=float)
        return np.stack([p.searched(theta[..., i]) for i, p in enumerate(self.params)], -1)

    def natural(self, u: np.ndarray) -> np.ndarray:
        """Search coordinates (rows) back as parameter vectors in the keys' own units."""
        u = np.asarray(u, dtype=float)
        return np.stack([p.natural(u[..., i]) for i, p in enumerate(self.params)], -1)

    def set_inputs(self, inputs: dict[str, Any], theta: Any) -> dict[str, Any]:
        """The design inputs with the tuned ones set from ``theta`` (numpy or traced)."""
        out = dict(inputs)
        for p, value in zip(self.params, theta, strict=True):
            current = jnp.asarray(out[p.key], dtype=jnp.float64)
            if p.index is None:
                out[p.key] = jnp.broadcast_to(value, current.shape)
            else:
                out[p.key] = current.at[p.index].set(value)
        return out

    def overrides(self, theta: np.ndarray) -> dict[str, Any]:
        """The dotted scenario keys of one parameter vector (``--set-file`` values)."""
        out: dict[str, Any] = {}
        base = self.cases[0].inputs
        for p, v in zip(self.params, theta, strict=True):
            if p.index is None:
                out[f"controllers.{quoted(self.controller)}.{p.key}"] = float(v)
        for key in {p.key for p in self.params if p.index is not None}:
            values = [float(x) for x in np.asarray(base[key], dtype=float)]
            for p, v in zip(self.params, theta, strict=True):
                if p.key == key and p.index is not None:
                    values[p.index] = float(v)
            out[f"controllers.{quoted(self.controller)}.{key}"] = values
        return out

    def _admissible(self, diverged_at, peak, xp=np):
        """Stable runs, and with ``effort_limit`` a peak command within it on every input
        channel.
        """
        ok = xp.isinf(diverged_at)
        if self.effort_limit is not None:
            ok = ok & xp.all(peak <= xp.asarray(self.effort_limit), axis=-1)
        return ok

    def _objective_of(self, result: RunResult) -> np.ndarray:
        values = result.metrics[self.objective.metric]
        peak = np.asarray(result.per_channel["command"]["peak_abs_command"])
        return np.where(self._admissible(result.diverged_at, peak), values, np.inf)

    def evaluate_as_written(self) -> float:
        """The objective of the scenario's own controller (as written)."""
        plans = [c.plan for c in self.cases]
        result = batch.run(plans, self.controller, [c.seed for c in self.cases])
        return float(self.objective.reduce(self._objective_of(result)))

    def evaluate_table(self, theta: np.ndarray) -> float:
        """The objective of ``theta`` written into each case's scenario table and built as
        ``trackctl run --set-file`` would build it.
        """
        values = self.overrides(theta)
        plans = []
        for c in self.cases:
            scenario = validate(with_values(c.scenario.resolved, values, self.source), self.source)
            plans.append(build(scenario))
        result = batch.run(plans, self.controller, [c.seed for c in self.cases])
        return float(self.objective.reduce(self._objective_of(result)))

    def start_values(self) -> np.ndarray:
        """The scenario's own value of each tuned key (the committed gains).

        Raises
        ------
        TuneError
            If a key tuned on every channel holds different values per channel.
        """
        base = self.cases[0].inputs
        out = []
        for p in self.params:
            own = np.asarray(base[p.key], dtype=float)
            v = np.unique(own if p.index is None else own[p.index])
            if v.size != 1:
                raise TuneError(
                    f"controllers.{self.controller}.{p.key}: tuned on every channel, but its "
                    f"committed values differ per channel ({own.tolist()})"
                )
            out.append(float(v[0]))
        return np.array(out)

    def start(self) -> np.ndarray:
        """The scenario's own value of each key where it is one number in the bounds, else
        the middle of the bounds (the gradient method's starting point).
        """
        base = self.cases[0].inputs
        out = []
        for p in self.params:
            own = np.asarray(base[p.key], dtype=float)
            v = np.unique(own if p.index is None else own[p.index])
            ok = v.size == 1 and p.low <= v[0] <= p.high
            out.append(float(v[0]) if ok else (p.low + p.high) / 2)
        return np.array(out)

    def _traced_loss(self):
        """``(θ (k,), stacked cases, keys) -> losses (C,)`` with the design traced, or None
        when the cases differ in structure or the design cannot be traced.
        """
        first = self.cases[0]
        parts = [
            (c.plan.plant, c.plan.trajectory, c.plan.sensor, c.plan.actuator, c.plan.x0,
             c.context.model, c.inputs)
            for c in self.cases
        ]  # fmt: skip
        if (
            len({signature(part) for part in parts}) != 1
            or len({(c.plan.timing, c.plan.metrics) for c in self.cases}) != 1
        ):
            return None
        dynamic, static = stack(parts)
        timing, metrics, ts = first.plan.timing, first.plan.metrics, first.context.sample_time
        table, metric = first.table, self.objective.metric

        def losses(theta, dynamic, keys):
            def one(d, key):
                plant, traj, sensor, act, x0, model, inputs = eqx.combine(d, static)
                context = DesignContext(model=model, sample_time=ts, trajectory=traj)
                controller = table.design(context, self.set_inputs(inputs, theta))
                diverged_at, indices, _ = loop_indices(
                    (plant, controller, traj, sensor, act, x0), key, timing, metrics
                )
                peak = indices.per_channel["command"]["peak_abs_command"]
                ok = self._admissible(diverged_at, peak, xp=jnp)
                return jnp.where(ok, indices.composite[metric], jnp.inf)

            return jax.vmap(one)(dynamic, keys)

        keys = jax.vmap(jax.random.key)(jnp.asarray([c.seed for c in self.cases]))
        try:
            jax.eval_shape(losses, jnp.asarray(self.start()), dynamic, keys)
        except jax.errors.JAXTypeError:
            return None
        return losses, dynamic, keys

    def evaluate(self, thetas: np.ndarray) -> np.ndarray:
        """Objective of each parameter vector (rows of ``thetas``), through the design."""
        thetas = np.atleast_2d(np.asarray(thetas, dtype=float))
        traced = self._traced
        if traced is not None:
            losses, dynamic, keys = traced
            values = np.asarray(_swarm(losses, jnp.asarray(thetas), dynamic, keys))
            return self.objective.reduce(values)
        plans, seeds = [], []
        for theta in thetas:
            for c in self.cases:
                controller = c.table.design(c.context, self.set_inputs(c.inputs, theta))
                plan = dataclasses.replace(c.plan, controllers={self.controller: controller})
                plans.append(plan)
                seeds.append(c.seed)
        result = batch.run(plans, self.controller, seeds, size=min(self.size, len(plans)))
        values = self._objective_of(result).reshape(len(thetas), len(self.cases))
        return self.objective.reduce(values)

    @functools.cached_property
    def _traced(self):
        return self._traced_loss()

    def value_and_grad(self):
        """``θ -> (objective, gradient)`` through the designs and the vmapped closed loops.

        Raises
        ------
        TuneError
            If the cases differ in structure or timing, or the controller's design is not
            traceable (solved on the host), so no gradient can pass through it.
        """
        traced = self._traced
        if traced is None:
            keys = ", ".join(p.key for p in self.params)
            raise TuneError(
                f"controllers.{self.controller}: {keys} cannot be tuned by gradient: the "
                f"cases differ in structure, or the {self.cases[0].table.kind} design is "
                f"solved on the host (not traceable); use --method pso"
            )
        losses, dynamic, keys = traced
        objective = self.objective

        def loss(theta, dynamic, keys):
            return objective.reduce(losses(theta, dynamic, keys), xp=jnp)

        step = jax.jit(jax.value_and_grad(loss))
        return lambda theta: step(jnp.asarray(theta), dynamic, keys)


@functools.partial(jax.jit, static_argnums=0)
def _swarm(losses, thetas, dynamic, keys):
    """Every particle's losses over the cases, one compiled vmap: ``(P, C)``."""
    return jax.vmap(lambda theta: losses(theta, dynamic, keys))(thetas)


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
    before = problem.evaluate_as_written()
    start = problem.start()
    if method == "pso":
        result = optim.minimize(
            lambda u: problem.evaluate(problem.natural(u)),
            problem.searched(problem.low),
            problem.searched(problem.high),
            seed=seed,
            particles=particles,
            iterations=200 if iterations is None else iterations,
            initial=problem.searched(start),
        )
        best, after, checked = _admissible_best(problem, result)
        history, evaluations = result.history, result.evaluations + checked
    elif method == "grad":
        if any(p.log for p in problem.params):
            raise TuneError("a :log box is searched by --method pso only")
        found = optim.descend(
            problem.value_and_grad(),
            problem.low,
            problem.high,
            start,
            iterations=40 if iterations is None else iterations,
            learning_rate=learning_rate,
        )
        best, history, evaluations = found.best, found.history, found.evaluations
        after = problem.evaluate_table(best)
    else:
        raise TuneError(f"unknown --method {method!r}; use pso or grad")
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


def _admissible_best(problem: Problem, result: optim.PSOResult) -> tuple[np.ndarray, float, int]:
    """The swarm's best position that also passes when written into the scenario and run as
    ``trackctl run`` runs it, its objective there, and the table runs that took (counted in
    the tuning's evaluations).

    The swarm evaluates its particles in one vmapped batch, the scenario runs alone; the two
    round differently, and a closed loop that amplifies rounding (a quantizer's counts, a
    loop near its stability or effort edge) can then pass in one and fail in the other. The
    particles' own bests are tried from the best down; the first whose table run is
    admissible (finite: stable and, with an effort limit, within it) is taken. Where none
    is, the swarm's best is returned with its non-finite table objective (``objective_after``
    null in the JSON: no admissible gains were found).
    """
    order = np.argsort(result.personal_value, kind="stable")
    first = None
    checked = 0
    for i in order:
        if not np.isfinite(result.personal_value[i]):
            break
        theta = np.clip(problem.natural(result.personal_best[i]), problem.low, problem.high)
        value = problem.evaluate_table(theta)
        checked += 1
        if first is None:
            first = (theta, value)
        if np.isfinite(value):
            return theta, value, checked
    if first is not None:
        return first[0], first[1], checked
    theta = np.clip(problem.natural(result.best), problem.low, problem.high)
    return theta, problem.evaluate_table(theta), checked + 1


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
    effort_limit: bool = False,
) -> Problem:
    """The tuning problem of a scenario's controller, on the scenario's own run or on every
    case of a campaign file (whose ``[set]``, grid and draws apply to this scenario); with
    ``effort_limit``, a candidate whose peak command exceeds the scenario's
    ``[published.effort] limit`` on any input channel scores +inf.

    Raises
    ------
    ScenarioError
        For a bad scenario, campaign file or override.
    TuneError
        For a controller the scenario does not have, no parameter, a key that is not one of
        the controller's design inputs, an index the scenario does not compute, or
        ``effort_limit`` on a scenario without ``[published.effort]``.
    """
    from trackctl.campaign import spec
    from trackctl.scenarios import find, load

    path = find(scenario_name)
    scenario = load(path, list(overrides or []))
    if controller not in scenario.controllers:
        raise TuneError(
            f"{path.name}: no controller {controller!r}; it has {', '.join(scenario.controllers)}"
        )
    limit = None
    if effort_limit:
        effort = scenario.published.effort
        if effort is None:
            raise TuneError(
                f"{path.name}: --effort-limit needs a [published.effort] limit in the scenario"
            )
        limit = np.asarray(effort.limit, dtype=float)
    if not params:
        raise TuneError("give at least one --param KEY=LOW:HIGH")
    names = [p.name for p in params]
    if len(set(names)) != len(names):
        raise TuneError(f"each --param once; got {names}")
    by_channel = {p.key for p in params if p.index is not None}
    if by_channel & {p.key for p in params if p.index is None}:
        raise TuneError("a key is tuned either on every channel (kp) or by channel (kp[0])")
    if campaign_path is None:
        scenarios = [(scenario, scenario.seed)]
        source = scenario.source
    else:
        campaign = spec.load(campaign_path, scenario_name=str(path))
        if overrides:
            raise TuneError("--set cannot be combined with --campaign; put the values in [set]")
        source = f"{campaign_path.name} on {path.name}"
        scenarios = [(validate(campaign.case_scenario(c), source), c.seed) for c in campaign.cases]
    memo: dict = {}
    cases = []
    for case_scenario, seed in scenarios:
        plan = build(case_scenario, memo)
        table = case_scenario.controllers[controller]
        assert isinstance(table, ControllerTable)
        machine = dataclasses.replace(plan, controllers={})
        context = DesignContext(
            plan.nominal, case_scenario.sample_time, plan.trajectory, memo, machine=machine
        )
        inputs = table.inputs(context)
        cases.append(Case(case_scenario, plan, seed, table, context, inputs))
    first = cases[0]
    _check_params(first, controller, params)
    known = first.plan.metrics.scalar_keys()
    if objective.metric not in known:
        raise TuneError(
            f"--objective: {objective.metric!r} is not an index of {scenario.name}; one of "
            f"{', '.join(known)}"
        )
    return Problem(
        source=source,
        scenario_name=scenario.name,
        controller=controller,
        params=tuple(params),
        cases=tuple(cases),
        objective=objective,
        effort_limit=limit,
    )


def _check_params(case: Case, controller: str, params: list[Param]) -> None:
    """Every tuned key is a numeric design input of the controller, with that channel.

    Raises
    ------
    TuneError
        Naming the key and the design inputs there are.
    """
    numeric = {
        k: np.asarray(v)
        for k, v in case.inputs.items()
        if isinstance(v, int | float | np.ndarray) and not isinstance(v, bool)
    }
    tunable = [k for k, v in numeric.items() if v.ndim <= 1]
    for p in params:
        where = f"controllers.{controller}.{p.key}"
        if p.key not in numeric or numeric[p.key].ndim > 1:
            raise TuneError(
                f"{where}: not a tunable design input of {case.table.kind} (a number or one "
                f"per channel); its inputs are {', '.join(tunable)}"
            )
        if p.index is not None:
            width = numeric[p.key].size if numeric[p.key].ndim == 1 else 0
            if p.index >= width:
                raise TuneError(f"--param {p.name}: {p.key} has {width} channels (from 0)")
