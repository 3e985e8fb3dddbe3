"""Gymnasium environments over trackctl scenarios.

    import trackctl.gym
    env = trackctl.gym.make("planar2-ctc")                     # the learner commands τ
    env = trackctl.gym.make("planar2-ctc", controller="ctc")   # a residual on computed torque
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The scenario's true plant, reference, sensing and actuation chains and timing make the
environment; one ``step`` is one control period (``trackctl.interop.task`` states the
order, the observation, the reward ``−‖e‖²`` and the episode). Actions live in ``[-1, 1]``
per input channel and are scaled by ``action_scale`` (input units per unit action).

``reset(seed=s)`` runs with the run key of seed ``s``, as ``trackctl run NAME --seed s``;
``reset()`` on a fresh environment uses the scenario's seed, later ones draw a seed from
the environment's generator. ``functional(...)`` gives the pure ``TrackingTask`` itself
(``reset(key)``, ``step(state, action)`` on pytrees) for JAX learners that ``jit`` and
``vmap`` whole episodes. Gymnasium is an optional extra (``trackctl[interop]``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from trackctl.interop.extras import require
from trackctl.interop.task import NoController, TrackingTask

require("gymnasium", "gymnasium", "trackctl.gym")  # one line naming the extra, if missing
import gymnasium  # noqa: E402
from gymnasium import spaces  # noqa: E402


def _plan(name: str, values: Mapping[str, Any] | None) -> Any:
    from trackctl.errors import scenario_errors
    from trackctl.scenarios import build, find
    from trackctl.scenarios.load import read_toml, validate, with_values

    path = find(name)
    values = dict(values or {})
    with scenario_errors(path.name):
        raw = with_values(read_toml(path), values, f"{path.name} set")
    source = path.name + "".join(f" set[{k!r}]={v!r}" for k, v in values.items())
    scenario = validate(raw, source)
    return scenario, build(scenario)


def _scale(scenario: Any, n_input: int, action_scale: Any) -> np.ndarray:
    if action_scale is None:
        effort = scenario.published.effort
        action_scale = 1.0 if effort is None else effort.limit
    scale = np.broadcast_to(np.asarray(action_scale, dtype=float), (n_input,)).copy()
    if not np.all(np.isfinite(scale) & (scale > 0)):
        raise ValueError(f"action_scale: expected positive input units per action, got {scale}")
    return scale


def _build(
    scenario: str,
    controller: str | None = None,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's word: trackctl run --set
    action_scale: float | Sequence[float] | None = None,
    observe_reference: bool = False,
) -> tuple[Any, TrackingTask]:
    """A scenario and its pure, jittable tracking task (``trackctl.interop.task``).

    Parameters
    ----------
    scenario : str
        A bundled scenario name or a path to a scenario file.
    controller : str, optional
        A controller of the scenario whose command the action adds to (residual); None:
        the action is the plant input.
    set : mapping, optional
        Overrides by dotted key, as ``trackctl.run`` takes them.
    action_scale : float or sequence of float, optional
        Input per unit action (plant input units), one or one per channel; default the
        scenario's ``[published.effort] limit``, else 1.
    observe_reference : bool
        Append the next period's ``[ref.pos, ref.vel]`` to the observation.

    Raises
    ------
    ScenarioError
        For an unknown scenario or a bad override (one line).
    ValueError
        For an unknown controller or a bad ``action_scale``.
    """
    scen, plan = _plan(scenario, set)
    if controller is not None and controller not in plan.controllers:
        raise ValueError(
            f"controller: {scen.name} has no controller {controller!r} "
            f"(it has: {', '.join(plan.controllers)})"
        )
    timing = plan.timing
    base = NoController(plan.plant.n_input) if controller is None else plan.controllers[controller]
    return scen, TrackingTask(
        plant=plan.plant,
        trajectory=plan.trajectory,
        sensor=plan.sensor,
        actuator=plan.actuator,
        controller=base,
        x0=plan.x0,
        scale=_scale(scen, plan.plant.n_input, action_scale),
        sample_time=timing.sample_time,
        substeps=timing.substeps,
        n_periods=timing.n_periods,
        state_bound=timing.state_bound,
        error_bound=timing.error_bound,
        observes_reference=observe_reference,
    )


def functional(
    scenario: str,
    controller: str | None = None,
    *,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's word: trackctl run --set
    action_scale: float | Sequence[float] | None = None,
    observe_reference: bool = False,
) -> TrackingTask:
    """The pure, jittable tracking task of a scenario (``trackctl.interop.task``);
    parameters as ``make``.
    """
    return _build(scenario, controller, set, action_scale, observe_reference)[1]


class TrackingEnv(gymnasium.Env):
    """A ``gymnasium.Env`` stepping a ``TrackingTask`` one control period at a time.

    Parameters
    ----------
    task : TrackingTask
    seed : int
        The run seed of the first ``reset()`` without a seed (the scenario's).
    name : str
        For ``repr``.
    """

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, task: TrackingTask, seed: int = 0, name: str = "trackctl"):
        self.task = task
        self.name = name
        self._default_seed = seed
        n_obs, n_in = task.n_observation, task.plant.n_input
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, (n_in,), np.float64)
        self._reset = eqx.filter_jit(lambda t, key: t.reset(key))
        self._step = eqx.filter_jit(lambda t, s, a: t.step(s, a))
        self._state: Any = None

    def _info(self) -> dict[str, Any]:
        k = int(self._state.k)
        return {"t": k * self.task.sample_time, "period": k}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` is the run seed (``trackctl run --seed``)."""
        if seed is None and self._np_random is None:
            seed = self._default_seed
        super().reset(seed=seed)
        run_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self._state, obs = self._reset(self.task, jax.random.key(run_seed))
        return np.asarray(obs, dtype=np.float64), self._info()

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control period under ``action`` (clipped to ``[-1, 1]``)."""
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        a = jnp.asarray(np.asarray(action, dtype=np.float64).reshape(self.task.plant.n_input))
        self._state, obs, reward, terminated, truncated = self._step(self.task, self._state, a)
        return (
            np.asarray(obs, dtype=np.float64),
            float(reward),
            bool(terminated),
            bool(truncated),
            self._info(),
        )

    def __repr__(self) -> str:
        """``<TrackingEnv NAME>``."""
        return f"<TrackingEnv {self.name}>"


def make(
    scenario: str,
    controller: str | None = None,
    *,
    set: Mapping[str, Any] | None = None,  # noqa: A002 - the CLI's word: trackctl run --set
    action_scale: float | Sequence[float] | None = None,
    observe_reference: bool = False,
) -> TrackingEnv:
    """A Gymnasium environment of a scenario; parameters as ``functional``.

    Returns
    -------
    TrackingEnv
        Observation ``Box(n_output,)`` (``+ 2 n_tracked`` with the reference), float64;
        action ``Box(-1, 1, (n_input,))``; reward ``−‖e‖²``; ``truncated`` after the
        scenario's duration, ``terminated`` on divergence.
    """
    scen, task = _build(scenario, controller, set, action_scale, observe_reference)
    return TrackingEnv(task, seed=scen.seed, name=scen.name)
