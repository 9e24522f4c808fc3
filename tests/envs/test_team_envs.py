"""The team environments (Gymnasium and PettingZoo): the APIs' own checkers, the model's
steps draw for draw, the pair's masks and steps for one human and one robot, start states
and refusals."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import taskstream.envs  # noqa: F401  (registers the env ids)
from taskstream.conveyor import ConveyorModel, TeamState, make_arrivals
from taskstream.conveyor.masks import action_masks
from taskstream.envs import (
    TEAM_ENV_ID,
    ConveyorEnv,
    TeamConveyorEnv,
    TeamConveyorParallelEnv,
)

TEAMS = [(1, 1), (2, 1), (1, 2), (3, 3)]
TRAITS = {"human_traits": [{}, {"lr_bias": 3, "fatigue_rate": 0.5}]}


def _fields(humans, robots, **more):
    fields = {"n": 5, "humans": humans, "robots": robots, "horizon": 20, **more}
    if humans >= 2:
        fields.update(TRAITS)
    return fields


@pytest.mark.parametrize(("humans", "robots"), TEAMS)
def test_the_apis_checkers_pass(humans, robots):
    check_env(TeamConveyorEnv(**_fields(humans, robots)), skip_render_check=True)
    parallel_api_test(TeamConveyorParallelEnv(**_fields(humans, robots)), num_cycles=30)


@pytest.mark.parametrize("preset", [None, "boxpusher"])
@pytest.mark.parametrize(("humans", "robots"), [(2, 1), (1, 2), (3, 3)])
def test_an_episode_is_the_models_team_steps(humans, robots, preset):
    fields = _fields(humans, robots, **({"preset": preset} if preset else {}))
    env = gymnasium.make(TEAM_ENV_ID, **fields).unwrapped
    config = env.config
    model = ConveyorModel(config)
    seed = 7
    obs, info = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    bits = make_arrivals("bernoulli", config.p_arrival).draw(config.horizon, rng)
    state = TeamState.initial(config)
    chooser = np.random.default_rng(1)
    done = False
    while not done:
        masks = env.action_masks().reshape(len(env.agent_names), -1)
        actions = [int(chooser.choice(np.flatnonzero(m))) for m in masks]
        obs, reward, terminated, done, info = env.step(actions)
        state, expected, step_info = model.team_step(
            state, actions, rng, arrival=int(bits[state.time_step])
        )
        assert env.team_state == state and reward == expected and not terminated
        assert info["robot_yielded"] == step_info.robot_yielded
        assert obs["packed"] == state.packed and list(obs["belt"]) == list(state.belt)
        assert list(obs["human_time_since_rest"]) == [h.time_since_rest for h in state.humans]
        assert env.observation_space.contains(obs)
    assert state.time_step == config.horizon


def test_one_and_one_is_the_pairs_env():
    """The team env of a pair: the pair env's masks, rewards and states, draw for draw."""
    team = TeamConveyorEnv(n=5, horizon=25)
    pair = ConveyorEnv(n=5, horizon=25)
    team.reset(seed=3)
    pair.reset(seed=3)
    chooser = np.random.default_rng(0)
    for _ in range(25):
        row = pair.core.row
        expected = action_masks(row, pair.core.params)
        masks = team.action_masks().reshape(2, -1)
        assert (masks == expected.astype(bool)).all()  # robot, then human: the pair's order
        joint = [int(chooser.integers(9)), int(chooser.integers(9))]
        _, r_team, _, done_team, _ = team.step(joint)
        _, r_pair, _, done_pair, _ = pair.step(joint)
        assert r_team == r_pair and done_team == done_pair
        assert team.team_state == TeamState.from_pair(pair.conveyor_state)


def test_the_parallel_env_follows_the_gym_env():
    fields = _fields(2, 2)
    gym_env, pz_env = TeamConveyorEnv(**fields), TeamConveyorParallelEnv(**fields)
    gym_env.reset(seed=5)
    observations, _ = pz_env.reset(seed=5)
    assert pz_env.possible_agents == ["robot_0", "robot_1", "human_0", "human_1"]
    chooser = np.random.default_rng(2)
    while pz_env.agents:
        actions = {a: int(chooser.integers(9)) for a in pz_env.agents}
        observations, rewards, _, _, _ = pz_env.step(actions)
        _, reward, _, _, _ = gym_env.step([actions[a] for a in gym_env.agent_names])
        assert rewards["human_1"] == reward and pz_env.team_state == gym_env.team_state
        masks = gym_env.action_masks().reshape(4, -1)
        assert (observations["robot_1"]["action_mask"] == masks[1]).all()


def test_start_states_and_refusals():
    env = TeamConveyorEnv(**_fields(2, 1))
    start = TeamState.initial(env.config).to_dict()
    start.update(time_step=4, packed=1, belt=[0, 1, 0, 0, 1])
    obs, _ = env.reset(seed=0, options={"state": start})
    assert obs["time_step"] == 4 and list(obs["belt"]) == [0, 1, 0, 0, 1]
    with pytest.raises(ValueError, match=r"^action: actions: got 2 actions; allowed: 3, one an "):
        env.step([0, 1])
    with pytest.raises(ValueError, match=r"^action: human_1: "):
        env.step(["rest", "rest", "jump"])
    too_many = dict(start, packed=4)
    with pytest.raises(ValueError, match=r"^options\['state'\]: packed \+ missed \+ boxes"):
        env.reset(options={"state": too_many})
    with pytest.raises(ValueError, match=r"^render_mode: got 'rgb_array'; allowed: None, 'ansi'"):
        TeamConveyorEnv(render_mode="rgb_array", **_fields(2, 1))
    text = TeamConveyorEnv(render_mode="ansi", **_fields(2, 1))
    text.reset(seed=0)
    assert "human_1@home" in text.render()
