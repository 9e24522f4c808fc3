"""The Gymnasium env: the ecosystem's checker, and agreement with the scenario model."""

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from taskstream.conveyor import ConveyorConfig, ConveyorModel, make_arrivals  # noqa: E402
from taskstream.conveyor.actions import location_index  # noqa: E402
from taskstream.conveyor.masks import action_masks  # noqa: E402
from taskstream.envs import ENV_ID, ConveyorEnv  # noqa: E402
from taskstream.envs import frame as frames  # noqa: E402
from tests.envs.start_states import (  # noqa: E402
    bad_states,
    model_trajectory_from,
    reachable_state,
)

CONFIGS = [
    {},
    {"n": 1, "horizon": 5, "arrivals": "paper"},
    {"n": 9, "lr_bias": 4, "horizon": 12, "p_arrival": 0.5},
    {"preset": "boxpusher", "n": 5, "arrivals": "boxpusher"},  # the authors' rules
]


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_check_env_passes_without_warnings(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert [str(w.message) for w in caught] == []


def test_make_passes_config_fields_and_rejects_unknown_ones():
    env = gym.make(ENV_ID, n=7, lr_bias=3, horizon=10)
    assert env.unwrapped.config == ConveyorConfig(n=7, lr_bias=3, horizon=10)
    assert env.action_space == gym.spaces.MultiDiscrete([11, 11])
    with pytest.raises(ValueError, match="unknown scenario field.*speed"):
        gym.make(ENV_ID, speed=3)
    with pytest.raises(ValueError, match="lr_bias"):
        gym.make(ENV_ID, n=3, lr_bias=5)
    with pytest.raises(ValueError, match="render_mode"):
        ConveyorEnv(render_mode="human")
    with pytest.raises(ValueError, match="fixed sequence has 3 steps"):
        ConveyorEnv(arrivals="101")


def _actions(n, steps, seed):
    return np.random.default_rng(seed).integers(n + 4, size=(steps, 2))


def _model_trajectory(kwargs, actions, seed):
    """The model driven by default_rng(seed): arrivals drawn first, then each step."""
    kwargs = dict(kwargs)
    source = kwargs.pop("arrivals", "bernoulli")
    preset = kwargs.pop("preset", "spec")
    model = ConveyorModel(ConveyorConfig.preset(preset, **kwargs))
    rng = np.random.default_rng(seed)
    bits = make_arrivals(source, model.config.p_arrival).draw(model.config.horizon, rng)
    state, states, rewards = model.initial_state(), [], []
    for t, (ra, ha) in enumerate(actions):
        state, reward, _ = model.step(state, int(ra), int(ha), rng, arrival=int(bits[t]))
        states.append(state)
        rewards.append(reward)
    return states, rewards


def _env_trajectory(env, actions, seed):
    env.reset(seed=seed)
    states, rewards, observations = [], [], []
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        states.append(env.unwrapped.conveyor_state)
        rewards.append(reward)
        observations.append(obs)
    return states, rewards, observations


@pytest.mark.parametrize("kwargs", CONFIGS)
def test_trajectory_equals_the_models_for_the_same_seed_and_actions(kwargs):
    env = gym.make(ENV_ID, **kwargs)
    horizon = env.unwrapped.config.horizon
    actions = _actions(env.unwrapped.config.n, horizon, seed=11)
    states, rewards, _ = _env_trajectory(env, actions, seed=5)
    want_states, want_rewards = _model_trajectory(kwargs, actions, seed=5)
    assert states == want_states
    assert rewards == want_rewards


def test_reset_with_a_seed_twice_gives_the_same_trajectory():
    env = gym.make(ENV_ID)
    actions = _actions(5, 30, seed=2)
    first = _env_trajectory(env, actions, seed=8)
    second = _env_trajectory(env, actions, seed=8)
    other = _env_trajectory(env, actions, seed=9)
    assert first[0] == second[0] and first[1] == second[1]
    assert all(
        all(np.array_equal(a[k], b[k]) for k in a) for a, b in zip(first[2], second[2], strict=True)
    )
    assert first[0] != other[0]


def test_observation_holds_the_whole_state():
    env = gym.make(ENV_ID, n=6, lr_bias=2)
    observations = [env.reset(seed=1)[0]]
    observations += [env.step(action)[0] for action in _actions(6, 30, seed=4)]
    states = [ConveyorModel(ConveyorConfig(n=6)).initial_state()] + _model_trajectory(
        {"n": 6, "lr_bias": 2}, _actions(6, 30, seed=4), seed=1
    )[0]
    for obs, state in zip(observations, states, strict=True):
        assert obs in env.observation_space
        assert obs["belt"].tolist() == list(state.belt)
        assert obs["human_pos"] == location_index(state.human.pos, 6)
        assert obs["robot_pos"] == location_index(state.robot.pos, 6)
        assert obs["human_has_box"] == state.human.has_box
        assert obs["robot_has_box"] == state.robot.has_box
        assert obs["human_tiredness"][0] == state.human.tiredness
        assert obs["human_time_since_rest"] == state.human.time_since_rest
        assert obs["human_lr_bias"] == 2
        assert (obs["packed"], obs["missed"], obs["time_step"]) == (
            state.packed,
            state.missed,
            state.time_step,
        )


def test_truncation_at_the_horizon_and_never_termination():
    env = ConveyorEnv(horizon=4)
    env.reset(seed=0)
    ends = [env.step((0, 1))[2:4] for _ in range(4)]
    assert ends == [(False, False)] * 3 + [(False, True)]
    with pytest.raises(RuntimeError, match="reset"):
        env.step((0, 1))


def test_rewards_sum_to_specs_closed_form():
    """Sum of r_t = -H + 10 * sum_k d_k (1/k + ... + 1/H), d_k the deliveries of step k."""
    env = ConveyorEnv(arrivals="paper")
    env.reset(seed=3)
    horizon, total, delivered = 30, 0.0, []
    for action in _actions(5, horizon, seed=7):
        _, reward, _, _, info = env.step(action)
        total += reward
        delivered.append(int(info["human_delivered"]) + int(info["robot_delivered"]))
    closed = -horizon + 10 * sum(
        d * sum(1 / j for j in range(k, horizon + 1)) for k, d in enumerate(delivered, 1)
    )
    assert total == pytest.approx(closed, abs=1e-9)


def test_names_are_accepted_and_bad_actions_rejected():
    env = ConveyorEnv()
    env.reset(seed=0)
    env.step(("goto_2", "rest"))
    assert env.conveyor_state.human.time_since_rest == 0
    with pytest.raises(ValueError, match="pair"):
        env.step(3)
    with pytest.raises(ValueError, match="unknown action 9"):
        env.step((9, 0))


def test_info_action_mask_is_the_conveyor_mask_and_samples_within_it():
    env = ConveyorEnv()
    _, info = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(30):
        want = action_masks(env.core.row, env.core.params)
        assert [m.tolist() for m in info["action_mask"]] == want.tolist()
        action = env.action_space.sample(mask=info["action_mask"])
        assert want[0][action[0]] == 1 and want[1][action[1]] == 1
        *_, info = env.step(action)


def test_render_ansi_is_the_ascii_picture():
    env = gym.make(ENV_ID, render_mode="ansi")
    env.reset(seed=0)
    env.step((3, 1))
    state = env.unwrapped.conveyor_state
    assert env.render() == ConveyorModel().render(state)


def test_render_rgb_array_draws_boxes_and_agents():
    env = ConveyorEnv(render_mode="rgb_array", n=4, horizon=4, arrivals="1111")
    env.reset(seed=0)
    env.step(("goto_1", "goto_0"))  # a box now at cell 3; robot near cell 1, human at 0
    frame = env.render()
    c = frames.CELL
    assert frame.shape == (4 * c, 4 * c, 3) and frame.dtype == np.uint8
    state = env.conveyor_state
    assert tuple(frame[c // 2, 3 * c + c // 2]) == frames.BOX  # belt cell 3 holds a box
    assert tuple(frame[c // 2, c // 2]) == frames.BELT  # belt cell 0 is empty
    human_col = state.human.pos
    assert tuple(frame[c + c // 2, human_col * c + c // 4]) == frames.HUMAN
    robot_col = state.robot.pos if isinstance(state.robot.pos, int) else 3
    robot_row = 1 if isinstance(state.robot.pos, int) else 3
    assert tuple(frame[robot_row * c + c // 2, robot_col * c + 3 * c // 4]) == frames.ROBOT


@pytest.mark.parametrize(("kwargs", "steps"), [({}, 7), ({"n": 9, "lr_bias": 4}, 12)])
def test_reset_from_a_state_follows_the_model_from_that_state(kwargs, steps):
    config = ConveyorConfig(**kwargs)
    start = reachable_state(config, steps, seed=3)
    env = ConveyorEnv(arrivals="paper", **kwargs)
    obs, info = env.reset(seed=5, options={"state": start})
    assert env.conveyor_state.to_dict() == start
    assert obs in env.observation_space and obs["time_step"] == steps
    actions = _actions(config.n, config.horizon - steps, seed=8)
    states, rewards, truncations = [], [], []
    for action in actions:
        obs, reward, _, truncated, _ = env.step(action)
        assert obs in env.observation_space
        states.append(env.conveyor_state)
        rewards.append(reward)
        truncations.append(truncated)
    want_states, want_rewards = model_trajectory_from(config, "paper", start, actions, seed=5)
    assert states == want_states
    assert rewards == want_rewards
    assert truncations == [False] * (len(actions) - 1) + [True]


def test_reset_from_a_state_object_and_back_to_the_start():
    env = ConveyorEnv(arrivals="bernoulli")
    model = ConveyorModel()
    start = model.state_from_dict(reachable_state(model.config, 4))
    env.reset(seed=1, options={"state": start})
    assert env.conveyor_state == start
    for options in (None, {}, {"state": None}):
        env.reset(seed=1, options=options)
        assert env.conveyor_state == model.initial_state()


def test_reset_rejects_bad_states_naming_the_field():
    env = ConveyorEnv()
    good = reachable_state(env.config, 6, seed=2)
    env.reset(seed=0, options={"state": good})
    for bad, field in bad_states(good, env.config.horizon):
        with pytest.raises(ValueError, match=r"^options\['state'\]: " + field) as err:
            env.reset(seed=0, options={"state": bad})
        assert "\n" not in str(err.value)


def test_reset_rejects_unknown_option_keys_naming_them():
    env = ConveyorEnv()
    with pytest.raises(ValueError, match=r"unknown key\(s\) 'start'; allowed: 'state'"):
        env.reset(options={"start": {}})
    with pytest.raises(ValueError, match="allowed: None or a dict"):
        env.reset(options=["state"])
