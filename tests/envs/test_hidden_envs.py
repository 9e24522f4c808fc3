"""The hidden-human envs: the ecosystem's checkers, what is seen and what is kept back."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402
from pettingzoo.test.state_test import test_parallel_env as state_api_test  # noqa: E402
from pettingzoo.test.state_test import test_state_space as state_space_test  # noqa: E402
from scipy import stats  # noqa: E402

from taskstream.conveyor import ConveyorConfig, ConveyorModel, make_arrivals  # noqa: E402
from taskstream.conveyor.actions import location_index  # noqa: E402
from taskstream.envs import (  # noqa: E402
    HIDDEN_ENV_ID,
    ConveyorHiddenEnv,
    ConveyorHiddenParallelEnv,
)
from taskstream.hidden import BeliefFilter, Observation, TraitPrior  # noqa: E402

PRIOR = {"lr_bias": "cells", "fatigue_rate": [0.1, 0.2, 0.4]}
CONFIGS = [
    {"prior": PRIOR},
    {"prior": {"lr_bias": [0, 2]}, "n": 3, "horizon": 6, "arrivals": "paper", "belief": True},
    {"prior": {"human_follow_prob": [0.5, 0.9], "fatigue_rate": [0.1, 0.3]}, "n": 9},
    {"prior": {"lr_bias": "cells"}, "preset": "boxpusher", "n": 5, "arrivals": "boxpusher"},
    {"prior": {"lr_bias": [1, 3]}, "n": 4, "human": {"model": "three_compartment"}},
]
SEEN_KEYS = {
    "belt",
    "human_has_box",
    "human_pos",
    "human_time_since_rest",
    "missed",
    "packed",
    "robot_has_box",
    "robot_pos",
    "time_step",
    "last_robot_action",
    "last_human_action",
    "human_no_effect",
}


def _actions(n, steps, seed):
    return np.random.default_rng(seed).integers(n + 4, size=(steps, 2))


def _run(env, actions, seed):
    """(observations, infos, states, rewards) from reset(seed) through `actions`."""
    obs, info = env.reset(seed=seed)
    observations, infos = [obs], [info]
    states, rewards = [env.unwrapped.conveyor_state], []
    for action in actions:
        obs, reward, _, _, info = env.step(action)
        observations.append(obs)
        infos.append(info)
        states.append(env.unwrapped.conveyor_state)
        rewards.append(reward)
    return observations, infos, states, rewards


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_check_env_passes_without_warnings(kwargs):
    env = gym.make(HIDDEN_ENV_ID, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("kwargs", CONFIGS[:3])
def test_parallel_api_and_seed_tests_pass_without_warnings(kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(ConveyorHiddenParallelEnv(**kwargs), num_cycles=200)
        parallel_seed_test(lambda: ConveyorHiddenParallelEnv(**kwargs))
        state_space_test(ConveyorHiddenParallelEnv(**kwargs))
        state_api_test(ConveyorHiddenParallelEnv(**kwargs))
    assert [str(w.message) for w in caught] == []


def test_the_observation_is_the_true_states_visible_part_and_holds_no_tiredness():
    env = ConveyorHiddenEnv(prior=PRIOR, n=6)
    actions = _actions(6, 30, seed=4)
    observations, infos, states, _ = _run(env, actions, seed=1)
    previous = None
    for t, (obs, info, state) in enumerate(zip(observations, infos, states, strict=True)):
        assert set(obs) == SEEN_KEYS and obs in env.observation_space
        assert obs["belt"].tolist() == list(state.belt)
        assert obs["human_pos"] == location_index(state.human.pos, 6)
        assert obs["robot_pos"] == location_index(state.robot.pos, 6)
        assert (obs["human_has_box"], obs["robot_has_box"]) == (
            state.human.has_box,
            state.robot.has_box,
        )
        assert obs["human_time_since_rest"] == state.human.time_since_rest
        assert (obs["packed"], obs["missed"], obs["time_step"]) == (
            state.packed,
            state.missed,
            state.time_step,
        )
        joint = None if t == 0 else (int(actions[t - 1][0]), int(actions[t - 1][1]))
        assert (obs["last_robot_action"], obs["last_human_action"]) == (joint or (-1, -1))
        model = ConveyorModel(env.core.config)
        want = Observation.from_state(model, state, previous, joint)
        assert obs["human_no_effect"] == want.human_no_effect
        assert info["human_tiredness"] == state.human.tiredness
        previous = state
    assert env.observation == want
    assert any(info["human_tiredness"] > 0 for info in infos)  # there was tiredness to hide


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_info_holds_the_drawn_type_and_the_steps_run_on_its_model(seed):
    """The env with seed s is `prior.draw` on default_rng(s), then the arrivals, then the
    type's model step by step on the same generator."""
    kwargs = {"n": 5, "horizon": 12, "p_arrival": 0.6}
    env = ConveyorHiddenEnv(prior=PRIOR, **kwargs)
    actions = _actions(5, 12, seed=seed + 10)
    _, infos, states, rewards = _run(env, actions, seed=seed)

    config = ConveyorConfig(**kwargs)
    prior = TraitPrior.from_table(PRIOR, config)
    rng = np.random.default_rng(seed)
    k, type_config = prior.draw(config, rng)
    bits = make_arrivals("bernoulli", config.p_arrival).draw(config.horizon, rng)
    model = ConveyorModel(type_config)
    state, want_states, want_rewards = model.initial_state(), [model.initial_state()], []
    for t, (ra, ha) in enumerate(actions):
        state, reward, _ = model.step(state, int(ra), int(ha), rng, arrival=int(bits[t]))
        want_states.append(state)
        want_rewards.append(reward)
    assert states == want_states and rewards == want_rewards
    for info in infos:
        assert info["type_index"] == k
        assert info["traits"] == prior.types()[k]
        assert {name: getattr(type_config, name) for name in info["traits"]} == info["traits"]
        assert "belief" not in info


def test_the_same_seed_gives_the_same_type_and_trajectory_in_both_envs():
    actions = _actions(5, 30, seed=3)
    gym_env = gym.make(HIDDEN_ENV_ID, prior=PRIOR)
    first = _run(gym_env, actions, seed=8)
    second = _run(gym_env, actions, seed=8)
    assert first[2] == second[2] and first[3] == second[3]
    assert [i["type_index"] for i in first[1]] == [i["type_index"] for i in second[1]]
    types = {_run(gym_env, actions[:1], seed=s)[1][0]["type_index"] for s in range(20)}
    assert len(types) > 1  # the seed decides the type

    par = ConveyorHiddenParallelEnv(prior=PRIOR)
    observations, infos = par.reset(seed=8)
    assert infos["robot"]["type_index"] == first[1][0]["type_index"]
    for t, (ra, ha) in enumerate(actions):
        observations, rewards, _, truncations, infos = par.step({"robot": ra, "human": ha})
        want = first[0][t + 1]
        for agent in ("robot", "human"):
            seen = observations[agent]["observation"]
            assert set(seen) == set(want) and all(np.array_equal(seen[k], want[k]) for k in want)
            assert infos[agent]["human_tiredness"] == first[1][t + 1]["human_tiredness"]
        assert rewards["robot"] == first[3][t]
    assert par.conveyor_state == first[2][-1] and par.agents == []
    assert par.state()[5 + 2] == first[2][-1].human.tiredness  # state() keeps the truth


def test_type_frequencies_over_resets_follow_the_prior_weights():
    prior = {"lr_bias": {"values": [0, 2, 4], "weights": [1, 2, 5]}, "fatigue_rate": [0.1, 0.3]}
    env = ConveyorHiddenEnv(prior=prior, horizon=2)
    env.reset(seed=0)
    draws = 4000
    counts = np.bincount([env.reset()[1]["type_index"] for _ in range(draws)], minlength=6)
    expected = env.prior.weights() * draws
    assert np.allclose(env.prior.weights(), np.repeat([1, 2, 5], 2) / 16)
    assert stats.chisquare(counts, expected).pvalue > 1e-3


def test_info_belief_equals_a_filter_fed_the_same_observations():
    config = ConveyorConfig(n=5)
    prior = TraitPrior.from_table(PRIOR, config)
    env = ConveyorHiddenEnv(prior=prior, belief=True)
    actions = _actions(5, 30, seed=6)
    _, infos, states, _ = _run(env, actions, seed=2)
    model = ConveyorModel(config)  # the visible rules are every type's
    belief = BeliefFilter(prior, config)
    want = [belief.reset(Observation.from_state(model, states[0])).copy()]
    for t, (ra, ha) in enumerate(actions):
        seen = Observation.from_state(model, states[t + 1], states[t], (int(ra), int(ha)))
        want.append(belief.update(seen).copy())
    for info, probabilities in zip(infos, want, strict=True):
        assert info["belief"].tolist() == probabilities.tolist()
    assert infos[-1]["belief"][infos[-1]["type_index"]] > prior.weights()[0]


def test_the_three_compartment_human_reports_its_fractions():
    env = ConveyorHiddenEnv(prior={"lr_bias": [1, 3]}, n=4, human={"model": "three_compartment"})
    _, infos, states, _ = _run(env, _actions(4, 5, seed=0), seed=0)
    assert [(i["human_active"], i["human_fatigued"]) for i in infos] == [
        (s.human.active, s.human.fatigued) for s in states
    ]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, r"^prior: got None; allowed: a TraitPrior or its table"),
        ({"prior": [0.1, 0.2]}, r"^prior: got \[0.1, 0.2\]; allowed: a TraitPrior"),
        ({"prior": {}}, r"^prior: got \{\}; allowed: a table of trait"),
        ({"prior": {"speed": [1]}}, r"^prior\.speed: not a trait of the human"),
        ({"prior": {"lr_bias": "all"}}, r"^prior\.lr_bias: got 'all'; allowed: .*\"cells\""),
        (
            {"prior": {"fatigue_rate": {"values": [0.1], "weights": [-1]}}},
            r"^prior\.fatigue_rate\.weights: got \[-1\]",
        ),
        ({"prior": TraitPrior.grid(lr_bias=[0, 7])}, r"^prior\.lr_bias: the type"),
        ({"prior": PRIOR, "belief": "yes"}, r"^belief: got 'yes'; allowed: True"),
        ({"prior": PRIOR, "speed": 3}, r"unknown scenario field.*speed"),
    ],
)
def test_bad_arguments_are_one_line_errors_naming_them(kwargs, message):
    for make in (ConveyorHiddenEnv, ConveyorHiddenParallelEnv):
        with pytest.raises(ValueError, match=message) as err:
            make(**kwargs)
        assert "\n" not in str(err.value)


def test_a_start_state_is_refused_in_one_line():
    start = ConveyorModel().initial_state()
    for env in (ConveyorHiddenEnv(prior=PRIOR), ConveyorHiddenParallelEnv(prior=PRIOR)):
        with pytest.raises(ValueError, match=r"^options\['state'\]: the hidden env starts") as e:
            env.reset(seed=0, options={"state": start})
        assert "\n" not in str(e.value)
        env.reset(seed=0, options={})
