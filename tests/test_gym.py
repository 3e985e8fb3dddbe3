"""Gymnasium environment and the pure tracking task: Gymnasium's own checker, parity with the
scenario's closed loop (noise, lag, saturation included), the documented reward, episode
length and divergence, vmapped episodes, and one-line errors.
"""

import importlib
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import trackctl
import trackctl.gym
from trackctl.interop.extras import MissingExtraError
from trackctl.scenarios import build, load_named
from trackctl.scenarios.runs import run_plan

SHORT = {"duration": "0.05 s", "metrics.final_window": "0.01 s"}


@pytest.mark.filterwarnings("ignore:.*Box observation space (minimum|maximum) value")
def test_passes_gymnasiums_env_checker():
    # the residual form with the reference observed: every path of reset and step (the
    # direct form differs by a zero base command; the tests below step it)
    env = trackctl.gym.make("planar2-ctc", "ctc", set=SHORT, observe_reference=True)
    check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (8,)
    assert env.action_space.shape == (2,)


def test_zero_residual_reproduces_the_scenarios_run_with_noise_lag_and_saturation():
    # planar2-sensing: AR(1) noise, encoder, velocity filter, random lag, torque limit.
    # Same seed: the task splits the run key as the loop does, so the states agree
    # (to 1e-12: the same arithmetic, compiled as separate functions).
    set_ = {"duration": "0.2 s", "metrics.final_window": "0.05 s"}
    scenario = load_named("planar2-sensing", ["duration=0.2 s", "metrics.final_window=0.05 s"])
    (result,) = run_plan(build(scenario), 5, ["pid"])
    trace = result.trace()
    task = trackctl.gym.functional("planar2-sensing", "pid", set=set_)

    def episode(key):
        state, obs = task.reset(key)

        def body(s, _):
            s, o, r, term, trunc = task.step(s, jnp.zeros(2))
            return s, (s.x, o, r, term, trunc)

        _, out = jax.lax.scan(body, state, None, length=task.n_periods)
        return obs, out

    obs0, (x, obs, reward, terminated, truncated) = jax.jit(episode)(jax.random.key(5))
    n = len(trace.time)
    assert task.n_periods == n == 200
    np.testing.assert_allclose(obs0, trace.measured[0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(x[:-1], trace.state[1:], rtol=0, atol=1e-12)
    np.testing.assert_allclose(obs[:-1], trace.measured[1:], rtol=0, atol=1e-12)
    # r_k = −‖e_{k+1}‖², the error at the end of period k
    np.testing.assert_allclose(reward[:-1], -np.sum(trace.error[1:] ** 2, axis=1), atol=1e-15)
    assert not terminated.any()
    assert truncated[-1] and not truncated[:-1].any()


def test_episode_is_the_scenario_duration_and_reward_the_squared_error():
    env = trackctl.gym.make("planar2-ctc", set=SHORT, action_scale=[50.0, 20.0])
    obs, info = env.reset(seed=0)
    assert info == {"t": 0.0, "period": 0}
    task = env.task
    steps, done = 0, False
    while not done:
        action = np.array([0.3, -0.2])
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        done = terminated or truncated
        ref = task.trajectory.reference(jnp.float64(steps * 1e-3))
        assert reward == pytest.approx(-np.sum((np.asarray(ref.pos) - obs[:2]) ** 2), rel=1e-12)
    assert (steps, truncated, terminated) == (50, True, False)
    assert info["period"] == 50


def test_a_diverging_action_terminates_with_the_bound_penalty():
    env = trackctl.gym.make("planar2-ctc", set={**SHORT, "state_bound": 100.0}, action_scale=1e7)
    env.reset(seed=0)
    for _ in range(50):
        obs, reward, terminated, truncated, _ = env.step(np.ones(2))
        if terminated:
            break
    assert terminated and not truncated
    assert reward == -(100.0**2)
    assert np.all(np.isfinite(obs)) and np.all(np.abs(obs) <= 100.0)


def test_a_lost_arm_terminates_at_the_scenarios_error_bound():
    """With the scenario's ``error_bound`` (0.01 rad) a constant full action ends the episode
    at the first step whose tracking error (the observed next reference less the exactly
    measured joints) passes it, with the bound penalty and a finite state; the same actions
    without the bound run on past that step with the same rewards before it."""

    def episode(**extra):
        env = trackctl.gym.make(
            "planar2-ctc", set={**SHORT, **extra}, action_scale=50.0, observe_reference=True
        )
        env.reset(seed=0)
        rewards, errors, terminated = [], [], False
        for _ in range(50):
            obs, reward, terminated, truncated, _ = env.step(np.ones(2))
            rewards.append(reward)
            errors.append(np.abs(obs[4:6] - obs[:2]).max())
            if terminated or truncated:
                break
        return rewards, errors, terminated, obs

    free, errors, free_end, _ = episode()
    assert not free_end and len(free) == 50
    first = next(i for i, e in enumerate(errors) if e > 0.01)
    lost, _, lost_end, obs = episode(error_bound=0.01)
    assert lost_end and len(lost) == first + 1
    assert lost[-1] == -(1e6**2) and lost[:-1] == free[:first]
    assert np.all(np.isfinite(obs))


def test_functional_task_vmaps_over_keys():
    task = trackctl.gym.functional("planar2-ctc", "ctc", set=SHORT)
    keys = jax.vmap(jax.random.key)(jnp.arange(3))
    states, obs = jax.jit(jax.vmap(task.reset))(keys)
    actions = jnp.zeros((3, 2))
    states, obs, reward, terminated, truncated = jax.jit(jax.vmap(task.step))(states, actions)
    assert obs.shape == (3, 4) and reward.shape == (3,)
    # ideal sensing: every key gives the same run
    np.testing.assert_array_equal(obs[0], obs[2])


def test_bad_input_is_one_line(monkeypatch):
    with pytest.raises(ValueError, match=r"controller: planar2-ctc has no controller 'lqr'"):
        trackctl.gym.make("planar2-ctc", "lqr", set=SHORT)
    with pytest.raises(ValueError, match="action_scale: expected positive"):
        trackctl.gym.make("planar2-ctc", set=SHORT, action_scale=-1.0)
    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "trackctl.gym")
    with pytest.raises(MissingExtraError, match=r"^trackctl.gym needs gymnasium: pip install"):
        importlib.import_module("trackctl.gym")
