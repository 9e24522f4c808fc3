"""The team's plain reading (tests/reference_team.py): for one human and one robot it is the
pair's compiled transitions exactly; for a team it keeps the properties the team section's
rules imply; and it gives the hand-worked distributions below."""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.conveyor import ConveyorConfig, ConveyorModel
from tests.reference_team import (
    TeamConfig,
    TeamHuman,
    TeamRobot,
    TeamState,
    from_pair,
    human_home,
    rest,
    robot_home,
    team_events,
    team_sample,
    team_start,
    team_transitions,
    to_pair,
)

TOL = 1e-12
REST_ACTION = 4 + 3  # the rest action at n = 4
TIRED1 = 4.0 * (1.0 - math.exp(-0.2))  # the paper's tiredness one step after a rest


def play(cfg: TeamConfig, rng: np.random.Generator, steps: int, every: int) -> list[TeamState]:
    """Every `every`-th state of a trial of uniformly random joint actions, each successor
    drawn from the reference's own distribution."""
    state, seen = team_start(cfg), []
    size = cfg.n + 4
    for t in range(1, steps + 1):
        joint = tuple(int(a) for a in rng.integers(size, size=cfg.n_humans + cfg.n_robots))
        dist = team_transitions(cfg, state, joint)
        nexts = list(dist)
        probs = np.array([float(dist[s][0]) for s in nexts])
        state = nexts[rng.choice(len(nexts), p=probs / probs.sum())]
        if t % every == 0:
            seen.append(state)
    return seen


def _key(s: TeamState):
    """Everything but the tiredness, which is compared within TOL."""
    humans = tuple((h.pos, h.has_box, h.time_since_rest) for h in s.humans)
    return (humans, s.robots, s.belt, s.packed, s.missed, s.time_step)


def assert_same(got: dict, expected: dict) -> None:
    """Two {state: (probability, reward)}: the same states (tiredness within TOL), the same
    probabilities and rewards within TOL."""
    assert len(got) == len(expected), f"{len(got)} next states, expected {len(expected)}"
    for s, (p, r) in expected.items():
        match = [
            g
            for g in got
            if _key(g) == _key(s)
            and all(
                abs(a.tiredness - b.tiredness) <= TOL
                for a, b in zip(g.humans, s.humans, strict=True)
            )
        ]
        assert len(match) == 1, f"next state {s}: {len(match)} matches in {list(got)}"
        q, r2 = got[match[0]]
        assert abs(float(q) - float(p)) <= TOL, f"{s}: p = {float(q)}, expected {float(p)}"
        assert abs(r2 - r) <= TOL, f"{s}: reward {r2}, expected {r}"


# --- (1) one human and one robot: the pair's transitions, exactly ----------------------

TRAITS = {
    "lr_bias": 1,
    "fatigue_rate": 0.3,
    "max_tiredness": 3.0,
    "rest_recovery": 2.0,
    "failure_divisor": 6.0,
    "human_follow_prob": 0.25,
}
PAIRS = [
    (rules, n, variant)
    for rules in ("spec", "boxpusher")
    for n in (3, 5)
    for variant in ("plain", "lr_bias", "traits")
]


@pytest.mark.parametrize(("rules", "n", "variant"), PAIRS)
def test_one_and_one_is_the_pair(rules, n, variant):
    """Every joint action of six sampled reachable states: the very same next states (the
    tiredness bit for bit), probabilities within TOL and the same rewards as
    `ConveyorModel.transitions` (the traits given per agent in the team, as the scenario's
    fields in the pair)."""
    scenario = ConveyorConfig.preset(rules, n=n)
    human, robot = {}, {}
    if variant == "lr_bias":
        human = {"lr_bias": n - 1}
    elif variant == "traits":
        human, robot = TRAITS, {"robot_accuracy": 0.7}
    cfg = TeamConfig(scenario, human_traits=(human,), robot_traits=(robot,))
    model = ConveyorModel(replace(scenario, **human, **robot))
    seed = [PAIRS.index((rules, n, variant)), 20261221]
    states = play(cfg, np.random.default_rng(seed), steps=18, every=3)
    # random play delivers almost never; every other state gets earlier deliveries, so that
    # the rewards are compared away from -1 too
    states = [replace(s, packed=s.time_step // 4) if i % 2 else s for i, s in enumerate(states)]
    assert from_pair(to_pair(states[-1], n), n) == states[-1]
    for state in states:
        pair = to_pair(state, n)
        for ra in range(n + 4):
            for ha in range(n + 4):
                kernel = {from_pair(s, n): (p, r) for p, s, r in model.transitions(pair, ra, ha)}
                team = team_transitions(cfg, state, (ra, ha))
                assert set(kernel) == set(team), (state, ra, ha)  # tiredness to the bit
                for s, (p, r) in team.items():
                    assert abs(kernel[s][0] - float(p)) <= TOL and kernel[s][1] == r, (s, ra, ha)


@pytest.mark.parametrize("rules", ["spec", "boxpusher"])
def test_one_and_one_draws_as_the_pair(rules):
    """The same four uniforms a step give the pair's sampled step (`ConveyorModel.step`)."""
    n = 4
    scenario = ConveyorConfig.preset(rules, n=n, lr_bias=2)
    cfg, model = TeamConfig(scenario), ConveyorModel(scenario)
    pair_rng, team_rng = np.random.default_rng(11), np.random.default_rng(11)  # the same draws
    pick = np.random.default_rng(12)
    state = team_start(cfg)
    for t in range(400):
        ra, ha = (int(a) for a in pick.integers(n + 4, size=2))
        paired, _, _ = model.step(to_pair(state, n), ra, ha, pair_rng)
        state, _ = team_sample(cfg, state, (ra, ha), team_rng.random(4))
        assert from_pair(paired, n) == state, (t, ra, ha)
        if t % 40 == 39:
            state = team_start(cfg)


# --- (2) a team: properties the rules imply -------------------------------------------

TEAMS = [
    (rules, k, m) for rules in ("spec", "boxpusher") for k, m in ((2, 1), (1, 2), (2, 2), (3, 1))
]


def _team(rules: str, k: int, m: int, n: int = 4) -> TeamConfig:
    """A team whose agents differ: drift, fatigue and accuracy of their own."""
    humans = tuple({"lr_bias": i % n, "fatigue_rate": 0.2 + 0.1 * i} for i in range(k))
    robots = tuple({"robot_accuracy": 0.8 - 0.1 * j} for j in range(m))
    return TeamConfig(ConveyorConfig.preset(rules, n=n), humans, robots)


@pytest.mark.parametrize(("rules", "k", "m"), TEAMS)
def test_team_properties(rules, k, m):
    cfg = _team(rules, k, m)
    n, rest_loc = cfg.n, rest(cfg.n)
    homes = [human_home(n, i) for i in range(k)] + [robot_home(n, k, j) for j in range(m)]
    assert len(set(homes)) == k + m and max(homes) == n + k + m + 1
    rng = np.random.default_rng([TEAMS.index((rules, k, m)), 7])
    for state in play(cfg, rng, steps=16, every=4):
        for _ in range(12):
            joint = tuple(int(a) for a in rng.integers(n + 4, size=k + m))
            dist = team_transitions(cfg, state, joint)
            assert sum(p for p, _ in dist.values()) == 1
            for p, nxt, tentative, yielded in team_events(cfg, state, joint):
                assert p > 0
                where = nxt.positions()
                agents = [*state.humans, *state.robots]
                after = [*nxt.humans, *nxt.robots]
                away = [x for x in where if x != rest_loc]
                assert len(set(away)) == len(away), f"two agents share a location: {where}"
                for a, loc in enumerate(where):
                    assert loc not in homes or loc == homes[a], "at another agent's home"
                    earlier = where[:a]
                    clash = tentative[a] != rest_loc and tentative[a] in earlier
                    assert yielded[a] == clash
                    if yielded[a]:  # home or rest, keeping its box
                        to = rest_loc if cfg.scenario.collision_to == "rest" else homes[a]
                        assert loc == to and after[a].has_box == agents[a].has_box
                assert nxt.boxes() - nxt.belt[n - 1] == state.boxes()
                assert nxt.time_step == state.time_step + 1
                assert dist[nxt][1] == -1.0 + 10.0 * nxt.packed / nxt.time_step


@pytest.mark.parametrize("rules", ["spec", "boxpusher"])
def test_the_draws_follow_the_distribution(rules):
    """2K + M + 1 uniforms a step: the sampled next states are the distribution's, at its
    frequencies (a chi-square test of 3,000 draws, the rarest states pooled)."""
    cfg = _team(rules, 2, 2)
    rng = np.random.default_rng(3)
    state = play(cfg, rng, steps=8, every=8)[0]
    joint = (1, 2, 2, 1)  # robots to cells 1 and 2, humans to cells 2 and 1
    dist = {s: float(p) for s, (p, _) in team_transitions(cfg, state, joint).items()}
    draws = 3000
    counts: dict = {}
    for _ in range(draws):
        nxt, _ = team_sample(cfg, state, joint, rng.random(2 * 2 + 2 + 1))
        assert nxt in dist
        counts[nxt] = counts.get(nxt, 0) + 1
    common = [s for s, p in dist.items() if p * draws >= 5]
    seen = [counts.get(s, 0) for s in common]
    expected = [dist[s] * draws for s in common]
    seen.append(draws - sum(seen))
    expected.append(draws - sum(expected))
    assert chisquare(seen, expected).pvalue > 1e-3


def test_the_start():
    team = TeamConfig(ConveyorConfig(n=5), ({}, {}, {}), ({}, {}))
    s = team_start(team)
    assert [h.pos for h in s.humans] == [6, 9, 10] and [r.pos for r in s.robots] == [7, 11]
    s = team_start(replace(team, scenario=ConveyorConfig.preset("boxpusher", n=5)))
    assert [h.pos for h in s.humans] == [0, 1, 2] and [r.pos for r in s.robots] == [8, 8]
    assert all(h.tiredness == 0 and h.time_since_rest == 0 and not h.has_box for h in s.humans)
    with pytest.raises(ValueError, match="K <= n"):
        TeamConfig(ConveyorConfig.preset("boxpusher", n=2), ({}, {}, {}))
    with pytest.raises(ValueError, match="lr_bias"):
        TeamConfig(ConveyorConfig(n=3), ({}, {"lr_bias": 3}))


def test_a_joint_action_may_name_its_agents():
    cfg = _team("spec", 2, 2)
    state = team_start(cfg)
    named = {"robot_0": 1, "robot_1": 2, "human_0": 5, "human_1": 0}
    assert team_transitions(cfg, state, named) == team_transitions(cfg, state, (1, 2, 5, 0))


# --- hand-worked steps ------------------------------------------------------------------


def test_two_humans_and_a_robot_by_hand():
    """n = 3, the default rules. human_0 at cell 1, tiredness 1 (fails 1/10), drift to cell 0;
    human_1 at cell 2 over a box, rested, drift to cell 2; robot_0 at the drop-off with a box.
    Joint action (robot goto_2, human_0 goto_2, human_1 pickup).

    human_0: fails 0.1 (stays at 1); else lands 2 w.p. 0.9 * (1/2 + 1/6) = 0.6, cells 1 and 0
    w.p. 0.9 * 1/6 = 0.15 each: at 2 0.6, at 1 0.25 (failure and drift merge), at 0 0.15.
    human_1: picks up at cell 2 unless human_0 lands there (then it yields to its home,
    n + 4 = 7, empty-handed, and the box stays on the belt to move to cell 1).
    robot_0: cell 2 w.p. 0.9 (the neighbour 3 is off the belt), cell 1 w.p. 0.1; it yields to
    its home (5), keeping its box, at cell 2 always (a human holds it) and at cell 1 when
    human_0 stands there.
        h0 2, h1 home, robot home: 0.6 * 0.9 = 0.54     h0 2, h1 home, robot 1: 0.06
        h0 1, h1 2 holding, robot home: 0.25
        h0 0, h1 2 holding, robot home: 0.135           h0 0, h1 2 holding, robot 1: 0.015
    each times 0.8 with a box arriving at cell 2, 0.2 without. Both humans' counts become 1
    (tiredness 4(1 - e^-0.2)); packed stays 2, t = 5: reward -1 + 10 * 2/5 = 3."""
    n = 3
    cfg = TeamConfig(ConveyorConfig(n=n), ({}, {"lr_bias": 2}), ({},))
    state = TeamState(
        humans=(TeamHuman(1, False, 1.0, 0), TeamHuman(2, False, 0.0, 0)),
        robots=(TeamRobot(3, True),),
        belt=(0, 0, 1),
        packed=2,
        time_step=4,
    )
    table = [  # (h0, h1, h1 holds, robot, box left at cell 2 before the shift, probability)
        (2, 7, False, 5, 1, 0.54),
        (2, 7, False, 1, 1, 0.06),
        (1, 2, True, 5, 0, 0.25),
        (0, 2, True, 5, 0, 0.135),
        (0, 2, True, 1, 0, 0.015),
    ]
    expected = {}
    for h0, h1, holds, r, left, p in table:
        for arrival, pa in ((1, 0.8), (0, 0.2)):
            s = TeamState(
                humans=(TeamHuman(h0, False, TIRED1, 1), TeamHuman(h1, holds, TIRED1, 1)),
                robots=(TeamRobot(r, True),),
                belt=(0, left, arrival),
                packed=2,
                time_step=5,
            )
            expected[s] = (p * pa, 3.0)
    assert_same(team_transitions(cfg, state, (2, 2, n)), expected)
    collisions = sum(float(p) * sum(y) for p, _, _, y in team_events(cfg, state, (2, 2, n)))
    assert collisions == pytest.approx(2 * 0.54 + 0.06 + 0.25 + 0.135, abs=TOL)


def test_a_human_and_two_robots_by_hand():
    """n = 3, the authors' rules (p_arrival 0.8). human_0 at the drop-off with a box, integer
    tiredness 2, count 4; robot_0 at cell 2, robot_1 (accuracy 0.6) at cell 1; a box at cell 0.
    Joint action (robot_0 goto_0, robot_1 goto_1, human_0 putdown).

    human_0: a putdown that would succeed can fail, w.p. 2/10: delivers 0.8, keeps its box
    0.2; not at the rest location, so no recovery: count 5, tiredness of count 4 (counted
    before the step) round(4(1 - e^-0.8)) = round(2.20) = 2.
    robot_0: cell 0 w.p. 0.9, cell 1 w.p. 0.1. robot_1: cell 1 0.6, cells 0 and 2 0.2 each;
    it yields to the rest location (collision_to = rest) where robot_0 ends:
        (0, rest) 0.9 * 0.2 = 0.18   (0, 1) 0.54   (0, 2) 0.18
        (1, 0) 0.1 * 0.2 = 0.02      (1, rest) 0.06   (1, 2) 0.02
    The box at cell 0 is lost (missed 1); then the arrival, 0.8. Rewards with t = 6: packed 4
    gives -1 + 40/6, packed 3 gives 4."""
    n = 3
    cfg = TeamConfig(ConveyorConfig.preset("boxpusher", n=n), ({},), ({}, {"robot_accuracy": 0.6}))
    state = TeamState(
        humans=(TeamHuman(3, True, 2.0, 4),),
        robots=(TeamRobot(2), TeamRobot(1)),
        belt=(1, 0, 0),
        packed=3,
        time_step=5,
    )
    robots = [((0, 6), 0.18), ((0, 1), 0.54), ((0, 2), 0.18)]
    robots += [((1, 0), 0.02), ((1, 6), 0.06), ((1, 2), 0.02)]
    expected = {}
    for (r0, r1), pr in robots:
        for holds, packed, ph in ((False, 4, 0.8), (True, 3, 0.2)):
            for arrival, pa in ((1, 0.8), (0, 0.2)):
                s = TeamState(
                    humans=(TeamHuman(3, holds, 2.0, 5),),
                    robots=(TeamRobot(r0), TeamRobot(r1)),
                    belt=(0, 0, arrival),
                    packed=packed,
                    missed=1,
                    time_step=6,
                )
                expected[s] = (pr * ph * pa, -1.0 + 10.0 * packed / 6)
    assert_same(team_transitions(cfg, state, (0, 1, n + 2)), expected)


AT_REST = {"rest_location": "shared", "resting": "at_rest_location", "collision_to": "rest"}


@pytest.mark.parametrize(
    ("rules", "where", "since"),
    [
        ({}, human_home(4, 1), 4),  # its own home; no rest, the count grows
        ({"collision_to": "rest"}, rest(4), 4),  # rest location, but rest_action: no recovery
        (AT_REST, rest(4), 0),  # ends the step at the rest location: recovers
    ],
)
def test_a_human_yields_to_a_lower_numbered_one_keeping_its_box(rules, where, since):
    """human_0 (drift to cell 2, so certain) moves onto human_1's cell 2; human_1, holding a
    box and told to stay there, goes where collision_to sends it, box in hand."""
    cfg = TeamConfig(ConveyorConfig(n=4, **rules), ({"lr_bias": 2}, {"lr_bias": 2}), ({},))
    state = TeamState(
        humans=(TeamHuman(1), TeamHuman(2, True, 0.0, 3)),
        robots=(TeamRobot(robot_home(4, 2, 0)),),
        belt=(0, 0, 0, 0),
    )
    (nxt,) = {s.humans for s in team_transitions(cfg, state, (REST_ACTION, 2, 2))}
    assert nxt[0] == TeamHuman(2, False, TIRED1, 1)
    assert (nxt[1].pos, nxt[1].has_box, nxt[1].time_since_rest) == (where, True, since)


def test_a_rest_that_yields_still_recovers():
    """Under rest_action a rest that did not fail recovers, even when the human then yields."""
    cfg = TeamConfig(ConveyorConfig(n=4), ({"lr_bias": 2}, {}), ({},))
    state = TeamState(
        humans=(TeamHuman(1), TeamHuman(2, False, 2.5, 3)),
        robots=(TeamRobot(robot_home(4, 2, 0)),),
        belt=(0, 0, 0, 0),
    )
    dist = team_transitions(cfg, state, (REST_ACTION, 2, REST_ACTION))
    rested = TeamHuman(human_home(4, 1), False, 0.0, 0)
    failed = TeamHuman(human_home(4, 1), False, 4.0 * (1 - math.exp(-0.8)), 4)  # 2.5/10
    got = {s.humans[1]: float(p) for s, (p, _) in dist.items() if s.belt[-1] == 1}
    assert got == pytest.approx({rested: 0.75 * 0.8, failed: 0.25 * 0.8}, abs=TOL)


def test_swapping_places_is_no_conflict():
    """Two sure-footed robots trade cells 0 and 1: only final locations count."""
    accurate = {"robot_accuracy": 1.0}
    cfg = TeamConfig(ConveyorConfig(n=3), ({},), (accurate, accurate))
    state = TeamState(humans=(TeamHuman(4),), robots=(TeamRobot(0), TeamRobot(1)), belt=(0,) * 3)
    dist = team_transitions(cfg, state, (1, 0, 3 + 3))
    assert {s.robots for s in dist} == {(TeamRobot(1), TeamRobot(0))}
    assert sum(p for p, _ in dist.values()) == Fraction(1)
