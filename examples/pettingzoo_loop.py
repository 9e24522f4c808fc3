"""A short multi-agent loop over the PettingZoo env: each agent decides from its own view.

    python examples/pettingzoo_loop.py --n 5 --seed 0

Each agent runs a tiny independent policy over its observation and action mask:
do a pickup or putdown when the mask allows it, the human rests when tired, and
otherwise a random action among the useful ones. Needs
`pip install "taskstream[pettingzoo]"`.
"""

from __future__ import annotations

import argparse

import numpy as np

from taskstream.envs import ConveyorParallelEnv


def decide(agent: str, observation: dict, rng: np.random.Generator) -> int:
    """One agent's action from its observation {"observation": state, "action_mask": mask}."""
    mask = observation["action_mask"]
    n = len(mask) - 4
    pickup, putdown, rest = n, n + 2, n + 3
    if agent == "human" and observation["observation"]["human_tiredness"][0] >= 3.0:
        return rest
    for action in (pickup, putdown):
        if mask[action]:
            return action
    return int(rng.choice(np.flatnonzero(mask)))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=5)
    parser.add_argument("--horizon", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--render", action="store_true", help="print every step's picture")
    args = parser.parse_args(argv)

    env = ConveyorParallelEnv(
        n=args.n, horizon=args.horizon, render_mode="ansi" if args.render else None
    )
    policy_rng = np.random.default_rng(args.seed)
    observations, infos = env.reset(seed=args.seed)
    total = 0.0
    while env.agents:
        actions = {agent: decide(agent, observations[agent], policy_rng) for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)
        total += rewards["robot"]  # one team reward, the same for both agents
        if args.render:
            print(env.render(), end="\n\n")
    final = observations["robot"]["observation"]
    print(
        f"team reward {total:.2f}, packed {final['packed']}, missed {final['missed']} "
        f"in {final['time_step']} steps"
    )
    env.close()


if __name__ == "__main__":
    main()
