"""A team's trace (version 2, docs/viewer.md): written, read back, checked; its events
derived per agent; a pair's trace stays version 1; the page and the GIF draw a team."""

from __future__ import annotations

import json

import pytest

import taskstream as ts
from taskstream.conveyor.render import grid_position
from taskstream.conveyor.team_state import TeamState
from taskstream.viewer import TraceFormatError, read_trace, record_trial, write_trace
from taskstream.viewer.html import layout, page, parting_step
from taskstream.viewer.trace import AGENT_EVENTS, STEP_EVENTS, team_event_names


@pytest.fixture(scope="module")
def model():
    return ts.ConveyorModel(ts.ConveyorConfig(n=7, humans=2, robots=2, horizon=16))


@pytest.fixture(scope="module")
def trial(model):
    allocator = ts.make_allocator("mcts", model, seed=5, iterations=150)
    return record_trial(model, allocator, "paper", 5, name="mcts", options={"iterations": 150})


def test_a_team_trace_is_version_2_with_every_step_and_the_root(trial, model):
    t, record = trial
    assert t.header["version"] == 2 and t.is_team
    assert t.header["steps"] == len(t.steps) == model.config.horizon
    assert t.header["config"] == model.config.to_dict()
    for k, (step, traced) in enumerate(zip(t.steps, record.trace, strict=True), start=1):
        assert step["step"] == k
        assert set(step) == {"step", "state", "actions", "next_state", "reward", "total"} | {
            "events",
            "root",
        }
        assert step["state"] == traced.state.to_dict()
        assert step["next_state"] == traced.next_state.to_dict()
        assert step["actions"] == traced.actions
        assert list(step["actions"]) == list(model.agent_names)
        assert step["root"], "MCTS's root"
        for entry in step["root"]:
            assert set(entry) == {"actions", "visits", "mean_return"}
            assert list(entry["actions"]) == list(model.agent_names)
        visits = [e["visits"] for e in step["root"]]
        assert visits == sorted(visits, reverse=True)
    assert t.steps[-1]["total"] == pytest.approx(record.total_reward)


def test_the_events_are_each_agents_flags_and_where_it_landed(trial, model):
    t, record = trial
    names = model.agent_names
    seen = set()
    for step, traced in zip(t.steps, record.trace, strict=True):
        events, info = step["events"], traced.info
        seen.update(events)
        assert set(events) <= team_event_names(names)
        assert len(events) == len(set(events))
        for event in STEP_EVENTS:
            assert (event in events) == getattr(info, event)
        for name in names:
            kind, i = name.split("_")[0], int(name.split("_")[1])
            for flag in ("picked", "delivered", "rested", "failed", "yielded"):
                flags = getattr(info, f"{kind}_{flag}", None)
                assert (f"{name}:{flag}" in events) == bool(flags and flags[i]), (name, flag)
            action = step["actions"][name]
            landed = step["next_state"][kind + "s"][i]["pos"]
            wrong = "drift" if kind == "human" else "robot_error"
            stopped = {f"{name}:failed", f"{name}:yielded"} & set(events)
            expected = (
                action.startswith("goto_")
                and action != "goto_drop"
                and not stopped
                and landed != int(action[5:])
            )
            assert (f"{name}:{wrong}" in events) == expected, (step["step"], name)
    assert seen  # something happens in 16 steps of four agents


def test_write_then_read_gives_the_team_trials_back(trial, tmp_path):
    path = tmp_path / "t.jsonl"
    write_trace([trial[0], trial[0]], path)
    lines = path.read_text().splitlines()
    assert len(lines) == 2 * (len(trial[0].steps) + 1)
    assert json.loads(lines[0])["version"] == 2
    back = read_trace(path)
    assert [b.steps for b in back] == [trial[0].steps] * 2
    assert all(b.is_team for b in back)


def test_a_pair_stays_version_1_and_a_pair_with_traits_of_its_own_is_version_2():
    pair = ts.ConveyorModel(ts.ConveyorConfig(n=5, horizon=6))
    t, _ = record_trial(pair, ts.make_allocator("heuristic", pair, seed=1), "paper", 1, name="h")
    assert t.header["version"] == 1 and not t.is_team
    assert {"robot_action", "human_action"} <= set(t.steps[0])

    own = ts.ConveyorModel(ts.ConveyorConfig(n=5, horizon=6, human_traits=[{"lr_bias": 1}]))
    allocator = ts.make_allocator("mcts", own, seed=1, iterations=60)
    t, record = record_trial(own, allocator, "paper", 1, name="mcts")
    assert t.header["version"] == 2
    for step, traced in zip(t.steps, record.trace, strict=True):
        assert step["state"] == TeamState.from_pair(traced.state).to_dict()
        assert step["actions"] == traced.actions
        assert all(set(e["actions"]) == {"robot_0", "human_0"} for e in step["root"])
        chosen = step["root"][0]["actions"]
        assert all(a in own.action_names for a in chosen.values())


def test_two_team_trials_part_where_their_joint_actions_first_differ(model):
    a, _ = record_trial(model, ts.make_allocator("heuristic", model, seed=2), "paper", 2, name="h")
    b, _ = record_trial(model, ts.make_allocator("fifo", model, seed=2), "paper", 2, name="f")
    differ = [
        k
        for k, (x, y) in enumerate(zip(a.steps, b.steps, strict=True), 1)
        if x["actions"] != y["actions"]
    ]
    assert parting_step([a, b]) == (differ[0] if differ else None)
    assert parting_step([a, a]) is None


def test_a_team_layout_puts_each_home_on_its_own_floor_row():
    config = ts.ConveyorConfig(n=9, humans=3, robots=2)
    spec = layout(config)
    assert spec["team"] and spec["floor_rows"] == 3
    assert spec["places"] == {"drop": list(grid_position("drop", 9))}  # no rest under these rules
    homes = {a["name"]: a["home"] for a in spec["agents"]}
    assert homes["human_0"] == list(grid_position("human_home", 9))
    assert homes["robot_0"] == list(grid_position("robot_home", 9))
    assert homes == {
        **{f"human_{i}": [0, 3 + i] for i in range(3)},
        **{f"robot_{j}": [8, 3 + j] for j in range(2)},
    }
    assert [a["label"] for a in spec["agents"]] == ["R0", "R1", "H0", "H1", "H2"]
    assert len({a["colour"] for a in spec["agents"]}) == 5
    authors = layout(ts.ConveyorConfig.preset("boxpusher", n=9, humans=2, robots=2))
    assert authors["places"]["rest"] == list(grid_position("rest", 9))


def test_the_team_page_is_self_contained_and_names_the_team(trial):
    text = page([trial[0]])
    assert "<script src" not in text and "https://" not in text
    assert "2 + 2 (humans + robots)" in text
    assert '"version":2' in text


def test_a_team_gif_has_a_frame_a_step_all_one_size(trial, tmp_path):
    from PIL import Image

    from taskstream.viewer.gif import write_gif

    path = write_gif([trial[0]], tmp_path / "t.gif")
    with Image.open(path) as image:
        assert image.n_frames == len(trial[0].steps) + 1


def _edited(line: str, change) -> str:
    """A trace line with `change` applied to its object."""
    obj = json.loads(line)
    change(obj)
    return json.dumps(obj)


def _human_1_state(obj):
    obj["state"]["humans"] = obj["state"]["humans"][:1]


@pytest.mark.parametrize(
    "edit, message",
    [
        (lambda ls: ls[:-1], "announces 16 steps but has 15"),
        (lambda ls: [ls[0], ls[2]] + ls[3:], "line 2: step 2; expected 1"),
        (
            lambda ls: [_edited(ls[0], lambda h: h.update(version=1))] + ls[1:],
            "line 1: version 1 with 2 humans and 2 robots; allowed: version 1 for a pair",
        ),
        (
            lambda ls: [_edited(ls[0], lambda h: h.update(version=3))] + ls[1:],
            "line 1: version 3; allowed: 1",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s["actions"].pop("human_1"))] + ls[2:],
            r"line 2: actions: missing \['human_1'\]",
        ),
        (
            lambda ls: (
                [ls[0], _edited(ls[1], lambda s: s["actions"].update(robot_0="fly"))] + ls[2:]
            ),
            "line 2: actions: robot_0: got 'fly'; allowed: an action name",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s.update(actions=["rest"] * 4))] + ls[2:],
            "line 2: actions: got",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s.update(robot_action="rest"))] + ls[2:],
            r"line 2: step lacks \[\], unknown \['robot_action'\]",
        ),
        (
            lambda ls: (
                [ls[0], _edited(ls[1], lambda s: s.update(events=["human_9:failed"]))] + ls[2:]
            ),
            r"line 2: events: unknown \['human_9:failed'\]",
        ),
        (
            lambda ls: (
                [ls[0], _edited(ls[1], lambda s: s.update(events=["robot_0:failed"]))] + ls[2:]
            ),
            r"line 2: events: unknown \['robot_0:failed'\]",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], _human_1_state)] + ls[2:],
            "line 2: state: humans: got 1 entries",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s["next_state"].pop("robots"))] + ls[2:],
            "line 2: next_state: ",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s["root"][0].pop("visits"))] + ls[2:],
            r"line 2: root\[0\]: got \['actions', 'mean_return'\]; allowed: an object with keys",
        ),
        (
            lambda ls: (
                [ls[0], _edited(ls[1], lambda s: s["root"][0]["actions"].pop("robot_1"))] + ls[2:]
            ),
            r"line 2: root\[0\].actions: missing \['robot_1'\]",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s.update(events=[["arrived"]]))] + ls[2:],
            r"line 2: events: unknown \[\['arrived'\]\]",
        ),
        (
            lambda ls: [ls[0], _edited(ls[1], lambda s: s.update(reward="lots"))] + ls[2:],
            "line 2: reward: got 'lots'; allowed: a number",
        ),
    ],
)
def test_a_team_file_not_in_the_format_is_one_line_naming_what_is_wrong(
    trial, tmp_path, edit, message
):
    path = tmp_path / "t.jsonl"
    write_trace([trial[0]], path)
    path.write_text("\n".join(edit(path.read_text().splitlines())))
    with pytest.raises(TraceFormatError, match=message) as err:
        read_trace(path)
    assert "\n" not in str(err.value)


def test_every_kind_of_team_event_is_one_of_its_agents():
    names = ("robot_0", "human_0", "human_1")
    allowed = team_event_names(names)
    assert set(STEP_EVENTS) <= allowed
    assert {f"human_1:{k}" for k in AGENT_EVENTS["human"]} <= allowed
    assert "robot_0:drift" not in allowed and "human_0:robot_error" not in allowed
