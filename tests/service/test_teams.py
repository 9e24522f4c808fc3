"""The service for a team (docs/teams.md), in process: a session of 2 humans and 2 robots
decides as the library's own allocator does on the same states, runs a cell's loop to
run_episode's total, keeps its form across a restart and in a search process; a bad team
state, a pair-only allocator on a team and a hidden-human team are refused in one line
naming the field."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import taskstream as ts
from taskstream.allocators import registered_names
from taskstream.allocators.registry import allocator_observes, allocator_plays_teams
from taskstream.conveyor import make_arrivals
from taskstream.episode import trial_streams
from tests.service.test_service import STATE

#: Two humans and two robots, each with traits of its own but human_0's lr_bias.
TEAM = {
    "n": 5,
    "horizon": 12,
    "arrivals": "bernoulli",
    "humans": 2,
    "robots": 2,
    "human_traits": [{"lr_bias": 1}, {"lr_bias": 3, "max_tiredness": 2.0}],
    "robot_traits": [{}, {"robot_accuracy": 0.6}],
}
#: TEAM's configuration (its keys but the arrivals).
TEAM_CONFIG = {k: v for k, v in TEAM.items() if k != "arrivals"}


def model_of(session: dict) -> ts.ConveyorModel:
    """The session's own model, from the configuration it reports."""
    return ts.ConveyorModel(ts.ConveyorConfig.from_dict(session["configuration"]["config"]))


def trajectory(model: ts.ConveyorModel, steps: int, seed: int) -> list:
    """States of a trial under random choices: reachable team states, each different."""
    rng = np.random.default_rng(seed)
    chooser = ts.make_allocator("random", model, seed=seed)
    states = [model.initial_state()]
    for _ in range(steps - 1):
        after, _, _ = model.team_step(states[-1], chooser.act(states[-1]), rng)
        states.append(after)
    return states


def named(model: ts.ConveyorModel, joint) -> dict[str, str]:
    """An allocator's joint action as the service answers it: agent name -> action name."""
    chosen = model.agent_actions(model.joint_action(joint))
    return dict(zip(model.agent_names, map(model.action_name, chosen), strict=True))


def decide(client, session_id: str, state, deadline_ms: float = 20_000) -> dict:
    return client.decide(session_id, state.to_dict(), deadline_ms=deadline_ms)


def test_a_team_session_is_made_from_a_scenario_table(client):
    session = client.create_session(TEAM, "heuristic")
    assert session["status"] == "ready", session["error"]
    configuration = session["configuration"]
    assert (configuration["config"]["humans"], configuration["config"]["robots"]) == (2, 2)
    assert configuration["config"]["human_traits"] == TEAM["human_traits"]
    model = model_of(session)
    assert configuration["agents"] == list(model.agent_names)
    assert "agents" not in client.create_session({"n": 5}, "heuristic")["configuration"]


@pytest.mark.parametrize(
    ("allocator", "options"),
    [
        ("heuristic", {}),
        ("greedy", {}),
        ("fifo", {}),
        ("random", {}),
        ("mcts", {"iterations": 40}),
    ],
)
def test_a_team_decision_is_the_library_allocators(client, allocator, options):
    session = client.create_session(TEAM, allocator, options=options, seed=7)
    assert session["status"] == "ready", session["error"]
    model = model_of(session)
    local = ts.make_allocator(allocator, model, seed=7, **options)
    for state in trajectory(model, 6, seed=3):
        answer = decide(client, session["id"], state)
        assert answer["fallback"] is False and answer["reason"] is None
        assert "robot" not in answer and "human" not in answer
        assert answer["actions"] == named(model, local.act(state))
        if allocator == "mcts":
            explanation = answer["explanation"]
            assert explanation["iterations"] == options["iterations"]
            best = explanation["best"]
            assert best[0]["actions"] == answer["actions"]
            assert [list(b["actions"]) for b in best] == [list(model.agent_names)] * len(best)
            visits = [b["visits"] for b in best]
            assert visits == sorted(visits, reverse=True)
        else:
            assert answer["explanation"] is None
    assert client.session(session["id"])["counters"]["searched"] == 6


@pytest.mark.parametrize(
    ("allocator", "options"),
    [("heuristic", {}), ("random", {}), ("mcts", {"iterations": 30})],
)
def test_a_team_cell_loop_gives_run_episodes_total(client, allocator, options):
    """A cell steps its team with the trial's streams as run_episode does, carrying out
    the actions the service answers."""
    session = client.create_session(TEAM, allocator, options=options)
    model = model_of(session)
    arrivals_text = session["configuration"]["arrivals"]
    seed = 11
    arrivals_rng, outcomes_rng, allocator_seed = trial_streams(seed)
    arrivals = make_arrivals(arrivals_text, model.config.p_arrival).draw(
        model.config.horizon, arrivals_rng
    )
    client.reset(session["id"], allocator_seed)
    state, total = model.initial_state(), 0.0
    for t in range(model.config.horizon):
        answer = decide(client, session["id"], state)
        assert answer["fallback"] is False
        state, reward, _ = model.team_step(state, answer["actions"], outcomes_rng, int(arrivals[t]))
        total += reward
    local = ts.make_allocator(allocator, model, **options)
    record = ts.run_episode(model, local, arrivals_text, seed=seed)
    assert total == pytest.approx(record.total_reward, abs=1e-9)


def test_a_reset_reseeds_a_teams_allocator(client):
    session = client.create_session(TEAM, "random", seed=1)
    state = model_of(session).initial_state()
    first = [decide(client, session["id"], state)["actions"] for _ in range(5)]
    client.reset(session["id"], 1)
    assert [decide(client, session["id"], state)["actions"] for _ in range(5)] == first


def test_a_team_past_its_deadline_gets_the_teams_fallback(client):
    session = client.create_session(
        TEAM, "tests.service.helpers:SlowAllocator", options={"seconds": 0.3}, seed=2
    )
    model = model_of(session)
    state = trajectory(model, 4, seed=5)[-1]
    answer = decide(client, session["id"], state, deadline_ms=30)
    assert answer["fallback"] is True and answer["reason"] == "deadline"
    fallback = ts.make_allocator("heuristic", model, seed=2)  # Algorithm 1, the session's seed
    assert answer["actions"] == named(model, fallback.act(state))
    later = decide(client, session["id"], state, deadline_ms=5000)
    assert later["fallback"] is False
    assert later["actions"] == dict.fromkeys(model.agent_names, "goto_drop")


def test_a_team_allocator_that_answers_wrong_fails_its_build_in_one_line(client):
    """An allocator that gives a team a pair's answer: its session fails, saying so, and
    the fallback answers."""
    session = client.create_session(TEAM, "tests.service.helpers:PairAnswerAllocator")
    assert session["status"] == "failed"
    assert "actions: got 2 actions; allowed: 4" in session["error"]
    assert "\n" not in session["error"]
    model = model_of(session)
    state = model.initial_state()
    answer = decide(client, session["id"], state, deadline_ms=500)
    assert answer["fallback"] is True and answer["reason"] == "failed"
    fallback = ts.make_allocator("heuristic", model, seed=session["configuration"]["seed"])
    assert answer["actions"] == named(model, fallback.act(state))


def test_a_restarted_service_answers_for_the_same_team(make_client):
    first = make_client()
    session = first.create_session(TEAM, "random", seed=3)
    state = trajectory(model_of(session), 3, seed=1)[-1]
    before = decide(first, session["id"], state)
    make_client.stop(first)

    second = make_client()
    kept = second.wait_ready(session["id"])
    assert kept["status"] == "ready"
    assert kept["configuration"] == session["configuration"]
    assert kept["counters"]["restarts"] == 1 and kept["counters"]["decisions"] == 1
    after = decide(second, session["id"], state)  # reseeded with the session's seed
    assert after["actions"] == before["actions"]
    assert after["decision"] == 2


def test_a_team_session_in_a_search_process(make_client):
    client = make_client(search_processes=1)
    session = client.create_session(TEAM, "mcts", options={"iterations": 30}, seed=5)
    model = model_of(session)
    local = ts.make_allocator("mcts", model, seed=5, iterations=30)
    for state in trajectory(model, 3, seed=2):
        answer = decide(client, session["id"], state)
        assert answer["fallback"] is False
        assert answer["actions"] == named(model, local.act(state))


def test_team_and_pair_sessions_decide_side_by_side(client):
    """A bounded load: 4 cells (2 teams, 2 pairs), a session each, 10 decisions each, at
    once; each cell's answers are its own allocator's, in its order."""
    team_model = ts.ConveyorModel(ts.ConveyorConfig(**TEAM_CONFIG))
    pair_model = ts.ConveyorModel(ts.ConveyorConfig(n=5))
    pair_states = trajectory(pair_model, 10, seed=8)
    cells = [
        (TEAM, team_model, trajectory(team_model, 10, seed=4), 1),
        (TEAM, team_model, trajectory(team_model, 10, seed=5), 2),
        ({"n": 5}, pair_model, pair_states, 3),
        ({"n": 5}, pair_model, pair_states, 4),
    ]
    sessions = [client.create_session(c[0], "heuristic", seed=c[3])["id"] for c in cells]
    answers: dict[int, list] = {k: [] for k in range(len(cells))}

    def cell(k: int) -> None:
        for state in cells[k][2]:
            answers[k].append(decide(client, sessions[k], state))

    threads = [threading.Thread(target=cell, args=(k,)) for k in range(len(cells))]
    tic = time.monotonic()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(timeout=60)
    assert time.monotonic() - tic < 60
    for k, (_, model, states, seed) in enumerate(cells):
        local = ts.make_allocator("heuristic", model, seed=seed)
        for state, answer in zip(states, answers[k], strict=True):
            assert answer["fallback"] is False
            joint = local.act(state)
            if model.is_pair:
                assert (answer["robot"], answer["human"]) == tuple(map(model.action_name, joint))
            else:
                assert answer["actions"] == named(model, joint)
        assert client.session(sessions[k])["counters"]["decisions"] == len(states)


def bad_team_states():
    """(state, path, got, names what is allowed): each a valid state with one thing wrong."""
    model = ts.ConveyorModel(ts.ConveyorConfig(**TEAM_CONFIG))
    good = trajectory(model, 5, seed=6)[-1].to_dict()
    humans, robots = good["humans"], good["robots"]
    pair = {k: v for k, v in good.items() if k not in ("humans", "robots")}
    pair |= {"human": humans[0], "robot": robots[0]}
    free = next(c for c in range(model.n) if all(h["pos"] != c for h in humans))
    return [
        (
            {**good, "humans": [{**humans[0], "pos": "roof"}, humans[1]]},
            "state.humans[0].pos",
            "roof",
            True,
        ),
        ({**good, "humans": humans[:1]}, "state.humans", humans[:1], True),
        ({**good, "humans": {"human_0": humans[0]}}, "state.humans", {"human_0": humans[0]}, True),
        (
            {**good, "humans": [humans[0], {**humans[1], "tiredness": 3.0}]},
            "state.humans[1].tiredness",
            3.0,
            True,
        ),  # under human_1's own max_tiredness
        (
            {**good, "robots": [robots[0], {"pos": robots[1]["pos"]}]},
            "state.robots[1]",
            {"pos": robots[1]["pos"]},
            True,
        ),
        (
            {**good, "robots": [{"pos": free, "has_box": False}] * 2},
            "state.robots[0].pos",
            free,
            False,
        ),  # two agents on one cell
        (
            {**good, "robots": [robots[0], {**robots[1], "pos": "roof"}]},
            "state.robots[1].pos",
            "roof",
            True,
        ),
        ({**good, "belt": [0, 1, 0]}, "state.belt", [0, 1, 0], True),
        (pair, "state", pair, True),  # a pair's form for a team
    ]


@pytest.mark.parametrize(("state", "path", "got", "allowed"), bad_team_states())
def test_a_bad_team_state_names_the_field_and_changes_nothing(client, state, path, got, allowed):
    session = client.create_session(TEAM, "heuristic")
    response = client.http.post(
        f"/sessions/{session['id']}/decide", json={"state": state, "deadline_ms": 100}
    )
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["path"] == path
    assert error["got"] == got
    message = error["message"]
    assert "\n" not in message
    assert message.startswith("state" if path == "state" else path.removeprefix("state."))
    if allowed:
        assert error["allowed"] and "allowed" in message
    assert client.session(session["id"])["counters"]["decisions"] == 0


def test_a_team_state_for_a_pair_is_refused(client):
    session = client.create_session({"n": 5}, "heuristic")
    team = ts.ConveyorModel(ts.ConveyorConfig(n=5, humans=2, robots=2)).initial_state()
    response = client.http.post(
        f"/sessions/{session['id']}/decide", json={"state": team.to_dict(), "deadline_ms": 100}
    )
    assert response.status_code == 422
    error = response.json()["error"]
    assert error["path"] == "state" and "'human'" in error["message"]


#: Allocators of a pair only that see the state (those that observe need a hidden prior).
PAIR_ONLY = [
    name
    for name in registered_names()
    if not allocator_plays_teams(name) and not allocator_observes(name)
]


@pytest.mark.parametrize("name", PAIR_ONLY)
def test_a_pair_only_allocator_on_a_team_is_refused_in_one_line(client, name):
    response = client.http.post("/sessions", json={"scenario": TEAM, "allocator": {"name": name}})
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert (error["path"], error["got"]) == ("allocator.name", name)
    message = error["message"]
    assert "\n" not in message and "2 humans and 2 robots" in message
    playing = [n for n in registered_names() if allocator_plays_teams(n)]
    assert message.endswith(", ".join(playing))
    assert client.sessions() == []


@pytest.mark.parametrize(
    ("scenario", "allocator", "path"),
    [
        ({**TEAM, "hidden": {"lr_bias": "cells"}}, "heuristic", "scenario.hidden"),
        (
            {"n": 5, "human_traits": [{"lr_bias": 1}], "hidden": {"fatigue_rate": [0.1, 0.3]}},
            "heuristic",
            "scenario.hidden",
        ),  # a pair with traits of its own is seen too
        # the scenario is refused before the allocator that would plan for it
        ({**TEAM, "hidden": {"lr_bias": "cells"}}, "belief-search", "scenario.hidden"),
    ],
)
def test_a_hidden_human_team_is_refused(client, scenario, allocator, path):
    response = client.http.post(
        "/sessions", json={"scenario": scenario, "allocator": {"name": allocator}}
    )
    assert response.status_code == 422, response.text
    error = response.json()["error"]
    assert error["path"] == path
    assert "\n" not in error["message"] and "allowed" in error["message"]
    assert client.sessions() == []


def test_an_observation_for_a_team_is_a_409(client):
    session = client.create_session(TEAM, "heuristic")
    response = client.http.post(f"/sessions/{session['id']}/observe", json={"observation": {}})
    assert response.status_code == 409
    assert response.json()["error"]["path"] == "observation"


def test_a_pair_with_traits_of_its_own_keeps_the_pairs_forms(client):
    scenario = {"n": 5, "human_traits": [{"lr_bias": 2}], "robot_traits": [{"robot_accuracy": 0.5}]}
    session = client.create_session(scenario, "mcts", options={"iterations": 30}, seed=1)
    assert session["status"] == "ready", session["error"]
    assert "agents" not in session["configuration"]
    model = model_of(session)
    state = model.state_from_dict(STATE)
    answer = client.decide(session["id"], STATE, deadline_ms=20_000)
    joint = ts.make_allocator("mcts", model, seed=1, iterations=30).act(state)
    assert (answer["robot"], answer["human"]) == tuple(map(model.action_name, joint))
    assert "actions" not in answer
    assert answer["explanation"]["best"][0][:2] == [answer["robot"], answer["human"]]
