"""Start states for the env tests: reachable mid-episode states, and broken ones."""

import copy
import json

import numpy as np

from taskstream.conveyor import ConveyorConfig, ConveyorModel, make_arrivals


def reachable_state(config: ConveyorConfig, steps: int, seed: int = 0) -> dict:
    """The JSON object of the state after `steps` random steps (passed through JSON text)."""
    model = ConveyorModel(config)
    rng = np.random.default_rng(seed)
    state = model.initial_state()
    for _ in range(steps):
        robot, human = rng.integers(model.n_actions, size=2)
        state, _, _ = model.step(state, int(robot), int(human), rng)
    return json.loads(json.dumps(state.to_dict()))


def model_trajectory_from(config, arrivals, start: dict, actions, seed):
    """`ConveyorModel.step` from `start` driven by default_rng(seed), arrivals drawn first;
    step t + 1 uses arrival bit t."""
    model = ConveyorModel(config)
    rng = np.random.default_rng(seed)
    bits = make_arrivals(arrivals, config.p_arrival).draw(config.horizon, rng)
    state = model.state_from_dict(start)
    states, rewards = [], []
    for ra, ha in actions:
        state, reward, _ = model.step(
            state, int(ra), int(ha), rng, arrival=int(bits[state.time_step])
        )
        states.append(state)
        rewards.append(reward)
    return states, rewards


def _set(data: dict, path: str, value) -> dict:
    data = copy.deepcopy(data)
    *parents, last = path.split(".")
    target = data
    for key in parents:
        target = target[key]
    target[last] = value
    return data


def bad_states(good: dict, horizon: int) -> list[tuple[dict, str]]:
    """(broken state, the field its error must name), each from one change to `good`."""
    n = len(good["belt"])
    t = good["time_step"]
    missing = copy.deepcopy(good)
    del missing["robot"]
    return [
        (_set(good, "human.pos", "robot_home"), r"human\.pos"),
        (_set(good, "robot.pos", n), r"robot\.pos"),
        (_set(good, "belt", [0] * (n + 1)), r"belt"),
        (_set(good, "human.tiredness", 4.5), r"human\.tiredness"),
        (_set(good, "human.has_box", 1), r"human\.has_box"),
        (_set(good, "packed", -1), r"packed"),
        (_set(good, "time_step", horizon), r"time_step"),
        (_set(good, "human.time_since_rest", t + 1), r"human\.time_since_rest"),
        (_set(good, "missed", t + 1), r"packed \+ missed"),
        (missing, r"state: missing \['robot'\]"),
        ("not a state", r"state: got 'not a state'"),
    ]
