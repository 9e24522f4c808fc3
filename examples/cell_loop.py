"""A simulated cell that runs one trial against the allocation service, step by step.

Start the service (`taskstream serve`) in one terminal, then run this in another:

    python examples/cell_loop.py --allocator heuristic --seed 7
    python examples/cell_loop.py --allocator mcts --options '{"iterations": 300}'
    python examples/cell_loop.py --allocator fifo --scenario '{"n": 7, "humans": 2, "robots": 2}'

Each step the cell sends its state and a deadline, carries out the joint action it gets
back (a team's: every agent's action), and draws what happens from the trial's seed
exactly as `run_episode` does (the same streams for arrivals, outcomes and the
allocator). So, unless a fallback answered,
it prints the same total as `run_episode` with the same seed and allocator, run here
for comparison.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from taskstream import ConveyorConfig, ConveyorModel, TeamState, make_allocator, run_episode
from taskstream.conveyor import kernel, make_arrivals
from taskstream.episode import trial_streams
from taskstream.service import Client


def run_cell(client: Client, session: dict, seed: int, deadline_ms: float) -> tuple[float, int]:
    """One trial of the session's scenario; returns (total reward, fallbacks used)."""
    configuration = session["configuration"]
    model = ConveyorModel(ConveyorConfig.from_dict(configuration["config"]))
    if model.config.has_regime:  # run_episode also hands such a planner the regime
        raise SystemExit("this example does not follow a bursty planner model's regime")
    source = make_arrivals(configuration["arrivals"], model.config.p_arrival)
    arrivals_rng, outcomes_rng, allocator_seed = trial_streams(seed)
    arrivals = source.draw(model.config.horizon, arrivals_rng)
    client.reset(session["id"], allocator_seed)  # the allocator's stream of this trial

    if model.config.has_team_block:  # a team (or a pair with traits of its own)
        return _run_team(client, session, model, arrivals, outcomes_rng, deadline_ms)
    state = model.initial_state()
    row = model.encode(state)
    nxt = np.empty_like(row)
    total, fallbacks = 0.0, 0
    for t in range(model.config.horizon):
        answer = client.decide(session["id"], state, deadline_ms=deadline_ms)
        fallbacks += answer["fallback"]
        robot, human = model.action_index(answer["robot"]), model.action_index(answer["human"])
        kernel.sample_step(row, nxt, robot, human, model.params, outcomes_rng, int(arrivals[t]))
        total += kernel.step_reward(nxt, model.params)
        row, nxt = nxt, row
        state = model.decode(row)
    return total, fallbacks


def _run_team(client, session, model, arrivals, outcomes_rng, deadline_ms):
    """`run_cell` for a team: the state's `humans` and `robots` in, every agent's action
    out, the team's step (`model.team_step`) drawing from the same streams."""
    # A pair with traits of its own keeps the pair's forms, and steps as a team does.
    state = model.initial_state() if model.is_pair else TeamState.initial(model.config)
    total, fallbacks = 0.0, 0
    for t in range(model.config.horizon):
        answer = client.decide(session["id"], state, deadline_ms=deadline_ms)
        fallbacks += answer["fallback"]
        actions = answer.get("actions") or {"robot_0": answer["robot"], "human_0": answer["human"]}
        state, reward, _ = model.team_step(state, actions, outcomes_rng, int(arrivals[t]))
        total += reward
    return total, fallbacks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8000")
    parser.add_argument("--token", default=None, help="the service's API token, if it has one")
    parser.add_argument("--allocator", default="heuristic")
    parser.add_argument("--options", default="{}", help="the allocator's options as JSON")
    parser.add_argument(
        "--scenario", default='{"n": 5, "arrivals": "paper"}', help="a scenario table as JSON"
    )
    parser.add_argument("--seed", type=int, default=7, help="the trial's seed")
    parser.add_argument("--deadline-ms", type=float, default=2000.0)
    args = parser.parse_args()
    options = json.loads(args.options)

    with Client(args.url, token=args.token) as client:
        session = client.create_session(json.loads(args.scenario), args.allocator, options=options)
        if session["status"] != "ready":
            raise SystemExit(f"the session is {session['status']}: {session['error']}")
        total, fallbacks = run_cell(client, session, args.seed, args.deadline_ms)
        client.delete_session(session["id"])

    configuration = session["configuration"]
    model = ConveyorModel(ConveyorConfig.from_dict(configuration["config"]))
    local = make_allocator(args.allocator, model, **options)
    record = run_episode(model, local, configuration["arrivals"], seed=args.seed)
    print(f"service total:     {total:.6f} ({fallbacks} fallbacks)")
    print(f"run_episode total: {record.total_reward:.6f}")
    print("same:", np.isclose(total, record.total_reward, rtol=0, atol=1e-9))


if __name__ == "__main__":
    main()
