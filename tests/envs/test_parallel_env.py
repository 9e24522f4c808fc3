"""The PettingZoo env: the ecosystem's tests, and the same dynamics as the Gymnasium env."""

import warnings

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402
from pettingzoo.test.state_test import test_parallel_env as state_api_test  # noqa: E402
from pettingzoo.test.state_test import test_state_space as state_space_test  # noqa: E402

from taskstream.conveyor import ConveyorConfig  # noqa: E402
from taskstream.conveyor.actions import location_index  # noqa: E402
from taskstream.conveyor.masks import HUMAN, ROBOT, action_masks  # noqa: E402
from taskstream.envs import ConveyorEnv, ConveyorParallelEnv  # noqa: E402
from tests.envs.start_states import bad_states, reachable_state  # noqa: E402

CONFIGS = [{}, {"n": 1, "horizon": 6, "arrivals": "paper"}, {"n": 9, "lr_bias": 4}]


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_parallel_api_test_passes_without_warnings(kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(ConveyorParallelEnv(**kwargs), num_cycles=1000)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_parallel_seed_test_passes(kwargs):
    parallel_seed_test(lambda: ConveyorParallelEnv(**kwargs))


def _parallel_trajectory(env, actions, seed):
    observations, _ = env.reset(seed=seed)
    steps = [(observations, None, None)]
    for ra, ha in actions:
        observations, rewards, terminations, truncations, infos = env.step(
            {"robot": int(ra), "human": int(ha)}
        )
        steps.append((observations, rewards, truncations))
    return steps


def test_same_trajectory_as_the_gymnasium_env_for_the_same_seed_and_actions():
    actions = np.random.default_rng(1).integers(9, size=(30, 2))
    par, gym_env = ConveyorParallelEnv(), ConveyorEnv()
    steps = _parallel_trajectory(par, actions, seed=21)
    obs, _ = gym_env.reset(seed=21)
    for k, (observations, rewards, truncations) in enumerate(steps):
        if k:
            obs, reward, _, truncated, _ = gym_env.step(actions[k - 1])
            assert rewards == {"robot": reward, "human": reward}
            assert truncations == {"robot": truncated, "human": truncated}
        for agent in ("robot", "human"):
            seen = observations[agent]["observation"]
            assert all(np.array_equal(seen[key], obs[key]) for key in obs)
    assert truncations == {"robot": True, "human": True} and par.agents == []


def test_reset_with_a_seed_twice_gives_the_same_trajectory():
    actions = np.random.default_rng(3).integers(9, size=(30, 2))
    env = ConveyorParallelEnv()
    first = [(o["robot"]["observation"], r) for o, r, _ in _parallel_trajectory(env, actions, 4)]
    second = [(o["robot"]["observation"], r) for o, r, _ in _parallel_trajectory(env, actions, 4)]
    for (obs_a, r_a), (obs_b, r_b) in zip(first, second, strict=True):
        assert r_a == r_b
        assert all(np.array_equal(obs_a[key], obs_b[key]) for key in obs_a)


def test_each_agent_sees_its_own_mask():
    env = ConveyorParallelEnv(arrivals="paper")
    observations, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    while env.agents:
        want = action_masks(env.core.row, env.core.params)
        assert observations["robot"]["action_mask"].tolist() == want[ROBOT].tolist()
        assert observations["human"]["action_mask"].tolist() == want[HUMAN].tolist()
        actions = {
            a: int(rng.choice(np.flatnonzero(observations[a]["action_mask"]))) for a in env.agents
        }
        observations, *_ = env.step(actions)


def test_a_missing_action_names_the_agent_and_a_finished_episode_refuses_steps():
    env = ConveyorParallelEnv(horizon=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="no action for human"):
        env.step({"robot": 0})
    env.step({"robot": 0, "human": "rest"})
    with pytest.raises(RuntimeError, match="reset"):
        env.step({"robot": 0, "human": 1})


def test_render_modes():
    env = ConveyorParallelEnv(render_mode="ansi")
    env.reset(seed=0)
    assert env.render().startswith("t=0")
    env = ConveyorParallelEnv(render_mode="rgb_array", n=3)
    env.reset(seed=0)
    assert env.render().shape == (128, 96, 3)


@pytest.mark.parametrize("kwargs", [{}, {"n": 9, "lr_bias": 4}])
def test_state_passes_pettingzoos_state_tests_without_warnings(kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        state_space_test(ConveyorParallelEnv(**kwargs))
        state_api_test(ConveyorParallelEnv(**kwargs))
    assert [str(w.message) for w in caught] == []


def test_state_is_the_documented_vector_at_every_step():
    env = ConveyorParallelEnv(n=6, lr_bias=2, arrivals="paper")
    env.reset(seed=2)
    assert env.state_space.shape == (6 + 10,)
    rng = np.random.default_rng(5)
    while True:
        vector, state = env.state(), env.conveyor_state
        assert vector in env.state_space and vector.dtype == np.float64
        human, robot = state.human, state.robot
        want = [
            *state.belt,
            location_index(human.pos, 6),
            human.has_box,
            human.tiredness,
            human.time_since_rest,
            2,
            location_index(robot.pos, 6),
            robot.has_box,
            state.packed,
            state.missed,
            state.time_step,
        ]
        assert vector.tolist() == want
        if not env.agents:
            break
        env.step({agent: int(rng.integers(10)) for agent in env.agents})


def test_reset_from_a_state_gives_the_gymnasium_envs_trajectory():
    start = reachable_state(ConveyorConfig(), 9, seed=4)
    actions = np.random.default_rng(6).integers(9, size=(21, 2))
    par, gym_env = ConveyorParallelEnv(), ConveyorEnv()
    observations, _ = par.reset(seed=13, options={"state": start})
    assert par.conveyor_state.to_dict() == start
    gym_env.reset(seed=13, options={"state": start})
    for ra, ha in actions:
        observations, rewards, _, truncations, _ = par.step({"robot": int(ra), "human": int(ha)})
        obs, reward, _, truncated, _ = gym_env.step((ra, ha))
        assert rewards == {"robot": reward, "human": reward}
        assert truncations == {"robot": truncated, "human": truncated}
        assert all(np.array_equal(observations["human"]["observation"][k], obs[k]) for k in obs)
    assert par.agents == [] and par.conveyor_state == gym_env.conveyor_state


def test_reset_rejects_bad_states_and_unknown_option_keys():
    env = ConveyorParallelEnv()
    good = reachable_state(env.config, 5, seed=1)
    for bad, field in bad_states(good, env.config.horizon):
        with pytest.raises(ValueError, match=r"^options\['state'\]: " + field):
            env.reset(seed=0, options={"state": bad})
    with pytest.raises(ValueError, match=r"unknown key\(s\) 'seed'; allowed: 'state'"):
        env.reset(options={"seed": 3})
    env.reset(options={"options": 1})  # PettingZoo's own API test passes this; it is ignored
    assert env.conveyor_state == ConveyorEnv().conveyor_state
