"""A cell run against the service step by step gives run_episode's total (the example's
loop); an observing session keeps its belief from what it is fed."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import taskstream as ts
from taskstream.conveyor import kernel, make_arrivals
from taskstream.hidden import Observation
from taskstream.service import ServiceError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "cell_loop.py"


def load_example():
    spec = importlib.util.spec_from_file_location("cell_loop", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize(
    ("allocator", "options", "scenario"),
    [
        ("heuristic", {}, {"n": 5, "arrivals": "paper"}),
        ("random", {}, {"n": 4, "arrivals": "bernoulli", "horizon": 12}),
        ("mcts", {"iterations": 30}, {"n": 3, "arrivals": "bernoulli", "horizon": 10}),
        ("fifo", {}, {"n": 5, "arrivals": "bernoulli", "horizon": 12, "humans": 2, "robots": 2}),
        ("mcts", {"iterations": 40}, {"n": 4, "horizon": 10, "humans": 2, "robots": 1}),
        ("heuristic", {}, {"n": 4, "horizon": 10, "human_traits": [{"lr_bias": 3}]}),
    ],
)
def test_the_cell_loop_gives_run_episodes_total(client, allocator, options, scenario):
    example = load_example()
    session = client.create_session(scenario, allocator, options=options)
    total, fallbacks = example.run_cell(client, session, seed=11, deadline_ms=20_000)
    assert fallbacks == 0
    configuration = session["configuration"]
    model = ts.ConveyorModel(ts.ConveyorConfig.from_dict(configuration["config"]))
    local = ts.make_allocator(allocator, model, **options)
    record = ts.run_episode(model, local, configuration["arrivals"], seed=11)
    assert total == pytest.approx(record.total_reward, abs=1e-9)


def test_an_observing_session_keeps_its_belief(client):
    scenario = {"n": 3, "horizon": 6, "arrivals": "bernoulli", "hidden": {"lr_bias": "cells"}}
    session = client.create_session(scenario, "belief-search", options={"iterations": 40})
    assert session["status"] == "ready", session["error"]
    sid = session["id"]
    truth = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=6, lr_bias=2))
    rng = np.random.default_rng(5)
    arrivals = make_arrivals("bernoulli", truth.config.p_arrival).draw(6, rng)

    with pytest.raises(ServiceError) as err:  # nothing observed yet
        client.decide(sid)
    assert err.value.status == 409

    state = truth.initial_state()
    seen = Observation.from_state(truth, state)
    row = truth.encode(state)
    nxt = np.empty_like(row)
    for t in range(6):
        answer = client.observe(sid, seen)
        assert answer["step"] == t
        if t == 0:
            with pytest.raises(ServiceError) as err:  # one observation a decision
                client.observe(sid, seen)
            assert err.value.status == 409
            bad = {**seen.to_dict(), "belt": [0, 0]}
            with pytest.raises(ServiceError) as err:
                client.observe(sid, bad)
            assert err.value.status == 422 and err.value.error["path"] == "observation.belt"
        decision = client.decide(sid, deadline_ms=20_000)
        assert decision["fallback"] is False
        robot = truth.action_index(decision["robot"])
        human = truth.action_index(decision["human"])
        kernel.sample_step(row, nxt, robot, human, truth.params, rng, int(arrivals[t]))
        previous, state = state, truth.decode(nxt)
        seen = Observation.from_state(truth, state, previous, (robot, human))
        row, nxt = nxt, row
    belief = client.session(sid)["belief"]
    assert belief["step"] == 5 and belief["types"] == 3
    assert sum(b["probability"] for b in belief["most_probable"]) == pytest.approx(1.0)
    with pytest.raises(ServiceError) as err:  # it decides for what it observed
        client.decide(sid, truth.initial_state())
    assert err.value.status == 422 and err.value.error["path"] == "state"
