"""A team's viewer as a person uses it: the same headless Chromium as test_browser.py (its
flags, its fresh profile a run and its NetLog check) opens a team's page at several steps,
and every agent, drawn in its own colour with its own label, is checked against the
trace; the tiredness chart has one line a human and a trial; a screenshot is saved.

Needs Chromium, as test_browser.py (which skips or fails the same way without it).
"""

from __future__ import annotations

import pytest

from taskstream.cli import main
from taskstream.conveyor.render import grid_position
from taskstream.viewer import read_trace
from tests.viewer.test_browser import chromium, drawn


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("team-viewer")
    one, trace = tmp / "team.html", tmp / "team.jsonl"
    argv = ["episode", "--humans", "3", "--robots", "2", "--n", "9", "--allocator", "mcts"]
    argv += ["--iterations", "200", "--seed", "3", "--html", str(one), "--trace", str(trace)]
    assert main(argv) == 0
    # the authors' rules: one shared rest location, where every robot starts
    two, trace2 = tmp / "crowd.html", tmp / "crowd.jsonl"
    argv = ["episode", "--preset", "boxpusher", "--humans", "2", "--robots", "4", "--n", "7"]
    argv += ["--compare", "heuristic", "fifo", "--seed", "1", "--html", str(two)]
    assert main(argv + ["--trace", str(trace2)]) == 0
    return one, read_trace(trace), two, read_trace(trace2)


def square(state: dict, name: str, n: int) -> tuple[int, int]:
    """Where docs/scenario.md draws agent `name` of a team's state."""
    kind, i = name.split("_")[0], int(name.split("_")[1])
    pos = state[kind + "s"][i]["pos"]
    if pos == "home":
        return (0, 3 + i) if kind == "human" else (n - 1, 3 + i)
    return grid_position(pos, n)


def agent_names(trial) -> list[str]:
    config = trial.header["config"]
    robots = [f"robot_{j}" for j in range(config["robots"])]
    return robots + [f"human_{i}" for i in range(config["humans"])]


def check_team_board(dom, trial, k: int, index: int = 0) -> None:
    n = trial.header["config"]["n"]
    state = trial.steps[0]["state"] if k == 0 else trial.steps[k - 1]["next_state"]
    names = agent_names(trial)
    (status,) = dom.find(class_="status", data_trial=str(index))
    assert status["data-step"] == str(k)
    assert status["data-belt"] == "".join(map(str, state["belt"]))
    assert status["data-packed"] == str(state["packed"])
    assert status["data-missed"] == str(state["missed"])
    assert status["data-agents"].split() == names
    tiredness = [float(v) for v in status["data-tiredness"].split()]
    assert tiredness == pytest.approx([h["tiredness"] for h in state["humans"]], abs=1e-4)
    assert "data-robot-action" not in status and "data-human-action" not in status
    step = trial.steps[k - 1] if k else None
    if step:
        actions = dict(pair.split("=") for pair in status["data-actions"].split())
        assert actions == step["actions"]
        assert float(status["data-reward"]) == pytest.approx(step["reward"], abs=1e-4)
        assert float(status["data-total"]) == pytest.approx(step["total"], abs=1e-4)
        assert status["data-events"].split() == step["events"]
    # every agent drawn once a board, on its grid square, with its load, label and action
    labels = set()
    for name in names:
        kind, i = name.split("_")[0], int(name.split("_")[1])
        mine = state[kind + "s"][i]
        agent = dom.find(data_agent=name)[index]
        assert (int(agent["data-col"]), int(agent["data-row"])) == square(state, name, n), name
        assert agent["data-pos"] == str(mine["pos"])
        assert agent["data-has-box"] == str(mine["has_box"]).lower()
        assert agent["data-kind"] == kind
        assert agent["data-action"] == (step["actions"][name] if step else "")
        if kind == "human":
            assert float(agent["data-tiredness"]) == pytest.approx(mine["tiredness"], abs=1e-4)
        labels.add(agent["data-label"])
        assert agent["style"].startswith("--agent:"), "each agent in its own colour"
    assert len(labels) == len(names)
    colours = {dom.find(data_agent=name)[index]["style"] for name in names}
    assert len(colours) == len(names)
    if step:  # a dashed ring where each goto sent its agent
        rings = {
            (r["data-target-agent"], r["data-target"]) for r in dom.find(class_="target human")
        }
        rings |= {
            (r["data-target-agent"], r["data-target"]) for r in dom.find(class_="target robot")
        }
        for name, action in step["actions"].items():
            if action.startswith("goto_"):
                target = "drop" if action == "goto_drop" else action[5:]
                assert (name, target) in rings, (name, action)


def shape_centres(dom, names: list[str]) -> dict[str, tuple[float, float]]:
    """The centre of each agent's disc or square as drawn (the board's first)."""
    centres, open_agent = {}, None
    for tag, attrs in dom.elements:
        if tag == "g" and "data-agent" in attrs:
            open_agent = attrs["data-agent"]
        elif open_agent in names and open_agent not in centres:
            if tag == "circle":
                centres[open_agent] = (float(attrs["cx"]), float(attrs["cy"]))
            elif tag == "rect" and attrs.get("class") == "body":
                half = float(attrs["width"]) / 2
                centres[open_agent] = (float(attrs["x"]) + half, float(attrs["y"]) + half)
    return centres


def test_every_agent_is_drawn_where_the_trace_says(pages, tmp_path):
    page, (trial,), _, _ = pages
    last = len(trial.steps)
    carrying = next(
        (s["step"] for s in trial.steps if any(h["has_box"] for h in s["next_state"]["humans"])),
        last // 2,
    )
    events = next((s["step"] for s in trial.steps if len(s["events"]) > 2), 1)
    for k in sorted({0, 1, events, carrying, last}):
        dom = drawn(tmp_path, page, k)
        check_team_board(dom, trial, k)
        assert not dom.find(id="error") or "hidden" in dom.find(id="error")[0]
        if k:
            assert dom.find(class_="root"), "MCTS's root table"
            shown = {e["data-event"] for e in dom.find(class_="event bad")}
            shown |= {e["data-event"] for e in dom.find(class_="event good")}
            shown |= {e["data-event"] for e in dom.find(class_="event")}
            assert shown == set(trial.steps[k - 1]["events"])
    # each agent's home is a place of its own on the floor
    config = trial.header["config"]
    everyone_home = {
        "humans": [{"pos": "home"}] * config["humans"],
        "robots": [{"pos": "home"}] * config["robots"],
    }
    for name in agent_names(trial):
        (home,) = dom.find(data_place=f"{name}:home")
        place = (int(home["data-col"]), int(home["data-row"]))
        assert place == square(everyone_home, name, config["n"])


def test_the_chart_has_one_line_a_human_that_follows_its_tiredness(pages, tmp_path):
    page, (trial,), two, (a, b) = pages
    dom = drawn(tmp_path, page, 4)
    lines = [attrs for tag, attrs in dom.elements if tag == "polyline"]
    humans = [f"human_{i}" for i in range(trial.header["config"]["humans"])]
    assert sorted(line["data-human"] for line in lines) == humans
    for line in lines:
        i = int(line["data-human"].split("_")[1])
        ys = [float(p.split(",")[1]) for p in line["points"].split()]
        tired = [trial.steps[0]["state"]["humans"][i]["tiredness"]]
        tired += [s["next_state"]["humans"][i]["tiredness"] for s in trial.steps]
        assert len(ys) == len(tired)
        # the drawn height is one falling straight line of the tiredness
        lo, hi = tired.index(min(tired)), tired.index(max(tired))
        assert tired[hi] > tired[lo]
        slope = (ys[hi] - ys[lo]) / (tired[hi] - tired[lo])
        assert slope < 0
        for y, t in zip(ys, tired, strict=True):
            assert y == pytest.approx(ys[lo] + slope * (t - tired[lo]), abs=0.05)
    assert len({line["stroke"] for line in lines}) == len(humans), "a colour a human"
    keys = dom.find(class_="key solid")
    assert sorted(k["data-human"] for k in keys) == humans

    dom = drawn(tmp_path, two, 0)  # a comparison: one line a human and a trial
    lines = [attrs for tag, attrs in dom.elements if tag == "polyline"]
    expected = {(str(t), f"human_{i}") for t in (0, 1) for i in range(a.header["config"]["humans"])}
    assert {(line["data-trial"], line["data-human"]) for line in lines} == expected
    assert len(lines) == len(expected)


def test_agents_sharing_a_place_are_all_visible(pages, tmp_path):
    _, _, two, (a, b) = pages
    n = a.header["config"]["n"]
    dom = drawn(tmp_path, two, 0)
    check_team_board(dom, a, 0, 0)
    check_team_board(dom, b, 0, 1)
    names = agent_names(a)
    state = a.steps[0]["state"]
    at_rest = [name for name in names if square(state, name, n) == grid_position("rest", n)]
    assert len(at_rest) >= 3, "the authors' start puts every robot at the rest location"
    centres = shape_centres(dom, names)
    spots = [centres[name] for name in at_rest]
    assert len(set(spots)) == len(spots), "no two agents drawn on top of each other"


def test_the_comparison_of_two_teams_marks_where_the_paths_part(pages, tmp_path):
    _, _, two, (a, b) = pages
    part = next(
        k
        for k, (x, y) in enumerate(zip(a.steps, b.steps, strict=True), start=1)
        if x["actions"] != y["actions"]
    )
    dom = drawn(tmp_path, two, part)
    (mark,) = dom.find(id="parting-mark")
    assert mark["data-step"] == str(part)
    check_team_board(dom, a, part, 0)
    check_team_board(dom, b, part, 1)


def test_a_screenshot_of_a_team(pages, tmp_path):
    page, _, two, _ = pages
    for name, target in (("team", page), ("crowd", two)):
        shot = tmp_path / f"{name}.png"
        chromium(
            tmp_path,
            f"{target.as_uri()}#step=9",
            "--hide-scrollbars",
            "--window-size=1280,1300",
            f"--screenshot={shot}",
        )
        assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000
