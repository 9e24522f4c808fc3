"""`solve_team` against a plain reading of the team's MDP, on tiny teams.

Two slow readings, written from the public model alone (never the solver's code):

- `Reading`: expectimax over `TeamState`s through `ConveyorModel.team_transitions`, the
  per-step rewards the model returns summed (step cost included), memoised by state. It
  scores a policy (greedy, heuristic, the solver's own tables read back by
  `TeamSolution.actions`), visiting only the states that policy reaches.
- `Everything`: the optimum (max over every joint action) and the uniform random policy
  (the mean over every joint action), which visit every reachable state under every
  joint action: (n + 4)^agents joint actions a state, too many for `team_transitions`'s
  Python decoding (about 150 us a call; 2 + 2 on two cells has 27 million (state, joint
  action) pairs by horizon 4 under Bernoulli arrivals, 6.6 million on a sequence). It
  makes the call `team_transitions` makes (`kernel.enumerate_team_outcomes` on the
  row, equal successors merged) for every joint action of a state in one compiled loop,
  memoises by the kernel row, and scores rewards as docs/scenario.md writes them
  (r_t = -step_cost + delivery_reward * packed_t / t). `test_every_outcome_is_the_models`
  checks that loop against `team_transitions`, joint action by joint action.

Neither groups outcomes, packs a key or contracts agents, as the solver does.
"""

from __future__ import annotations

import itertools
from dataclasses import replace
from functools import cache

import numba
import numpy as np
import pytest

from taskstream.allocators.rules import SPEC_GREEDY, SPEC_HEURISTIC
from taskstream.allocators.rules.choice import PACKED_RANDOM_CELL, team_rule_action
from taskstream.conveyor import ConveyorConfig, ConveyorModel, TeamState, kernel
from taskstream.conveyor.layout import belt_column, state_size
from taskstream.exact import solve
from taskstream.exact.team import solve_team, unpack_joint


def close(value):
    return pytest.approx(value, rel=1e-9, abs=1e-9)


# --- the cases ----------------------------------------------------------------------------
CASES = {
    # id: (config, fixed sequence, whether the Bernoulli optimum and random are enumerated)
    "2h1r": (ConveyorConfig(n=2, horizon=4, humans=2, robots=1), (1, 0, 1, 1), True),
    "1h2r-h5": (
        ConveyorConfig(n=2, horizon=5, humans=1, robots=2, p_arrival=0.6),
        (1, 1, 0, 1, 0),
        True,
    ),
    "own-traits": (
        ConveyorConfig(
            n=2,
            horizon=4,
            humans=2,
            robots=1,
            human_traits=(
                {"fatigue_rate": 0.6, "lr_bias": 1, "human_follow_prob": 0.7},
                {"fatigue_rate": 0.05, "failure_divisor": 20.0, "rest_recovery": 1.0},
            ),
            robot_traits=({"robot_accuracy": 0.6},),
        ),
        (1, 1, 0, 1),
        True,
    ),
    "boxpusher": (
        ConveyorConfig.preset("boxpusher", n=2, horizon=4, humans=2, robots=1),
        (1, 0, 1, 1),
        True,
    ),
    "collide-to-rest-n3": (
        ConveyorConfig(
            n=3, horizon=4, humans=1, robots=2, collision_to="rest", start="belt_and_rest"
        ),
        (1, 1, 0, 1),
        True,
    ),
    "schedule": (
        ConveyorConfig(
            n=2,
            horizon=4,
            humans=1,
            robots=2,
            planner_arrivals={"process": "schedule", "p": [0.9, 0.3, 0.7, 0.5]},
        ),
        (1, 0, 1, 1),
        True,
    ),
    # A pair with traits of its own: the model steps it as a team (the pair's solve refuses it).
    "pair-own-traits": (
        ConveyorConfig(
            n=3,
            horizon=5,
            human_traits=({"lr_bias": 2, "fatigue_rate": 0.4},),
            robot_traits=({"robot_accuracy": 0.7},),
        ),
        (1, 1, 0, 1, 1),
        True,
    ),
    # 2 + 2: 1,296 joint actions a state. The optimum and random are enumerated on the
    # fixed sequence only (about 5,100 states; about 21,000 under Bernoulli arrivals).
    "2h2r": (ConveyorConfig(n=2, horizon=4, humans=2, robots=2), (1, 0, 0, 0), False),
}
IDS = list(CASES)


# --- reading 1: policies through team_transitions ------------------------------------------
class Reading:
    """Expectimax over `TeamState`s by `team_transitions`, arrivals from the planner's
    model (`sequence` None) or the fixed 0/1 `sequence` (bit t: the arrival of step t + 1)."""

    def __init__(self, config: ConveyorConfig, sequence=None):
        self.config = config
        self.model = ConveyorModel(config)
        self.sequence = sequence
        self._steps = {}

    def transitions(self, state: TeamState, actions: tuple[int, ...]):
        key = (state, actions)
        if key not in self._steps:
            arrival = None if self.sequence is None else self.sequence[state.time_step]
            self._steps[key] = self.model.team_transitions(state, actions, arrival=arrival)
        return self._steps[key]

    def q(self, state, actions, value_of):
        """(expected reward to the end, expected packed from now) of `actions` in `state`,
        `value_of(next_state)` scoring the states after it."""
        value = packed = 0.0
        for prob, nxt, reward in self.transitions(state, actions):
            v, k = (0.0, 0.0) if nxt.time_step == self.config.horizon else value_of(nxt)
            value += prob * (reward + v)
            packed += prob * (nxt.packed - state.packed + k)
        return value, packed

    def evaluate(self, policy):
        """(expected total reward, expected packed) of `policy` from the initial state
        (`policy(state)` lists (weight, actions in the joint action's order)); the states
        it reached are left in `visited`."""
        memo = {}

        def value_of(state):
            if state not in memo:
                value = packed = 0.0
                for weight, actions in policy(state):
                    v, k = self.q(state, actions, value_of)
                    value += weight * v
                    packed += weight * k
                memo[state] = (value, packed)
            return memo[state]

        result = value_of(self.model.initial_state())
        self.visited = list(memo)
        return result


def rule_policy(model: ConveyorModel, rule: np.ndarray):
    """The rule-based allocator's choice: `team_rule_action` packed in the kernel's order
    (humans, then robots), a robot's PACKED_RANDOM_CELL a uniform belt cell."""
    p = model.config.params()

    def choose(state):
        packed = team_rule_action(model.encode(state), p, rule)
        options = []
        for name in model.agent_names:  # the joint action's order: robots, then humans
            kind, number = name.split("_")
            at = int(number) if kind == "human" else model.humans + int(number)
            action = int(kernel.agent_value(packed, at))
            if action == PACKED_RANDOM_CELL:
                assert kind == "robot", name
                options.append(range(model.n))
            else:
                assert 0 <= action < model.n_actions, (name, action)
                options.append((action,))
        joint = list(itertools.product(*options))
        return [(1.0 / len(joint), actions) for actions in joint]

    return choose


def table_policy(solution, *, clairvoyant=False):
    def choose(state):
        return [(1.0, solution.actions(state, clairvoyant=clairvoyant))]

    return choose


# --- reading 2: every joint action -------------------------------------------------------
@numba.njit(cache=True)
def _row_hash(row):
    h = np.uint64(1469598103934665603)
    for x in row:
        h = (h ^ np.uint64(x)) * np.uint64(1099511628211)
        h ^= h >> np.uint64(29)
    return h


@numba.njit(cache=True)
def every_outcome(s, packed_of, p, arrival, size, rows, entry_joint, entry_row, entry_prob):
    """Every successor of row `s` under every joint action packed_of[j], each by
    `kernel.enumerate_team_outcomes` (what `team_transitions` calls): the distinct
    successor rows go to `rows`, and each (joint action, successor) to one entry (j,
    its row in `rows`, probability). Returns (distinct rows, entries), or (-1, 0) if
    `rows` is too small."""
    states = np.empty((size, s.shape[0]), dtype=np.int64)
    probs = np.empty(size, dtype=np.float64)
    events = np.empty(size, dtype=np.int64)
    room = 1
    while room < 2 * rows.shape[0]:
        room *= 2
    table = np.full(room, -1, dtype=np.int64)
    distinct = 0
    entries = 0
    for j in range(packed_of.shape[0]):
        count = kernel.enumerate_team_outcomes(
            s, packed_of[j], p, arrival, states, probs, events, True
        )
        for m in range(count):
            h = np.int64(_row_hash(states[m]) & np.uint64(room - 1))
            while True:
                at = table[h]
                if at < 0:
                    if distinct == rows.shape[0]:
                        return -1, 0
                    rows[distinct] = states[m]
                    table[h] = distinct
                    at = distinct
                    distinct += 1
                    break
                same = True
                for c in range(s.shape[0]):
                    if rows[at, c] != states[m, c]:
                        same = False
                        break
                if same:
                    break
                h = (h + 1) & (room - 1)
            entry_joint[entries] = j
            entry_row[entries] = at
            entry_prob[entries] = probs[m]
            entries += 1
    return distinct, entries


class Everything:
    """The optimum and the uniform random policy by expectimax over every joint action,
    memoised by the kernel row (its bytes): `value(row)` is (V*, V_random, packed of
    random) from `row` to the end of the horizon."""

    def __init__(self, config: ConveyorConfig, sequence=None):
        self.config = config
        self.model = model = ConveyorModel(config)
        self.sequence = sequence
        self.joints = list(itertools.product(range(model.n_actions), repeat=len(model.agent_names)))
        self.packed_of = np.array([model.joint_action(a) for a in self.joints], dtype=np.int64)
        self.p = config.params()
        self.size = kernel.max_team_outcomes(config.n, config.humans, config.robots)
        self.width = state_size(config.humans, config.robots)
        self.g = belt_column(config.humans, config.robots)  # then packed, missed, time step
        self.room = 256
        self.memo = {}

    def outcomes(self, row):
        """(distinct successor rows, entries' joint, row, probability) of every joint
        action in `row`."""
        t = int(row[self.g + 3])
        arrival = kernel.ARRIVAL_RANDOM if self.sequence is None else int(self.sequence[t])
        n_entries = len(self.joints) * self.size
        joint = np.empty(n_entries, dtype=np.int64)
        at = np.empty(n_entries, dtype=np.int64)
        prob = np.empty(n_entries)
        while True:
            rows = np.empty((self.room, self.width), dtype=np.int64)
            distinct, entries = every_outcome(
                row, self.packed_of, self.p, arrival, self.size, rows, joint, at, prob
            )
            if distinct >= 0:
                return rows[:distinct], joint[:entries], at[:entries], prob[:entries]
            self.room *= 2

    def value(self, row):
        key = row.tobytes()
        if key in self.memo:
            return self.memo[key]
        c = self.config
        t = int(row[self.g + 3])
        rows, joint, at, prob = self.outcomes(row)
        packed = rows[:, self.g + 1]
        reward = -c.step_cost + c.delivery_reward * packed / (t + 1)
        delivered = packed - row[self.g + 1]
        if t + 1 == c.horizon:
            later = np.zeros((len(rows), 3))
        else:
            later = np.array([self.value(r) for r in rows])
        n_joint = len(self.joints)
        q = np.bincount(joint, prob * (reward + later[:, 0])[at], minlength=n_joint)
        q_random = np.bincount(joint, prob * (reward + later[:, 1])[at], minlength=n_joint)
        k_random = np.bincount(joint, prob * (delivered + later[:, 2])[at], minlength=n_joint)
        self.memo[key] = (float(q.max()), float(q_random.mean()), float(k_random.mean()))
        return self.memo[key]

    def start(self):
        return self.value(self.model.encode(self.model.initial_state()))

    def state_value(self, state: TeamState) -> float:
        """V* of a state `value` met (0 at the horizon)."""
        if state.time_step == self.config.horizon:
            return 0.0
        return self.memo[self.model.encode(state).tobytes()][0]

    def scored(self, state: TeamState) -> tuple[float, float]:
        """`state_value` as `Reading.q` takes a value of the next state (packed unused)."""
        return self.state_value(state), 0.0


# --- the cases, computed once ---------------------------------------------------------------
@cache
def solution(name):
    config, sequence, _ = CASES[name]
    return solve_team(config, sequence)


@cache
def everything(name, mode):
    config, sequence, _ = CASES[name]
    brute = Everything(config, sequence if mode == "fixed" else None)
    brute.start()
    return brute


@cache
def reading(name, mode):
    config, sequence, _ = CASES[name]
    return Reading(config, sequence if mode == "fixed" else None)


def modes(name, *, enumerated=False):
    """The modes of a case; `enumerated`: those whose every joint action is enumerated."""
    full = CASES[name][2]
    return ("bernoulli", "fixed") if full or not enumerated else ("fixed",)


@pytest.mark.parametrize("name", IDS)
def test_optimum_equals_the_max_over_every_joint_action(name):
    values = solution(name).values
    for mode in modes(name, enumerated=True):
        best = "optimal" if mode == "bernoulli" else "clairvoyant"
        v_star, _, _ = everything(name, mode).start()
        assert values[mode][best][0] == close(v_star), mode


@pytest.mark.parametrize("name", IDS)
def test_random_equals_the_mean_over_every_joint_action(name):
    values = solution(name).values
    for mode in modes(name, enumerated=True):
        _, value, packed = everything(name, mode).start()
        assert values[mode]["random"] == (close(value), close(packed)), mode


@pytest.mark.parametrize("rule", ["greedy", "heuristic"])
@pytest.mark.parametrize("name", IDS)
def test_rule_values_equal_the_rule_played(name, rule):
    values = solution(name).values
    vector = (SPEC_GREEDY if rule == "greedy" else SPEC_HEURISTIC).vector()
    for mode in modes(name):
        plain = reading(name, mode)
        value, packed = plain.evaluate(rule_policy(plain.model, vector))
        assert values[mode][rule] == (close(value), close(packed)), mode


@pytest.mark.parametrize("name", IDS)
def test_optimal_tables_score_their_values(name):
    """The model's optimum read back by `actions` scores values["bernoulli"]["optimal"]
    under the model and values["fixed"]["optimal"] on the sequence; the clairvoyant
    table scores the clairvoyant value on the sequence (rewards and packed)."""
    sol = solution(name)
    for mode in ("bernoulli", "fixed"):
        value, packed = reading(name, mode).evaluate(table_policy(sol))
        assert sol.values[mode]["optimal"] == (close(value), close(packed)), mode
    value, packed = reading(name, "fixed").evaluate(table_policy(sol, clairvoyant=True))
    assert sol.values["fixed"]["clairvoyant"] == (close(value), close(packed))


@pytest.mark.parametrize("name", IDS)
def test_actions_are_optimal_in_every_state_they_reach(name):
    """In every state the optimal table reaches, its actions (robots first, then humans)
    score V* through the plain Q; likewise the clairvoyant table on the sequence."""
    sol = solution(name)
    model = ConveyorModel(sol.config)
    agents = len(model.agent_names)
    for mode in modes(name, enumerated=True):
        clairvoyant = mode == "fixed"
        plain = reading(name, mode)
        brute = everything(name, mode)
        plain.evaluate(table_policy(sol, clairvoyant=clairvoyant))
        assert len(plain.visited) > plain.config.horizon
        for state in plain.visited:
            actions = sol.actions(state, clairvoyant=clairvoyant)
            assert isinstance(actions, tuple) and len(actions) == agents
            assert all(0 <= a < model.n_actions for a in actions), actions
            q, _ = plain.q(state, actions, brute.scored)
            assert q == close(brute.state_value(state)), (mode, state)


@pytest.mark.parametrize("name", IDS)
def test_bound_only_gives_the_clairvoyant_value(name):
    config, sequence, _ = CASES[name]
    bound = solve_team(config, sequence, bound_only=True)
    assert set(bound.values) == {"fixed"}
    assert set(bound.values["fixed"]) == {"clairvoyant"}
    v_star, _, _ = everything(name, "fixed").start()
    value, packed = bound.values["fixed"]["clairvoyant"]
    assert value == close(v_star)
    played = reading(name, "fixed").evaluate(table_policy(bound, clairvoyant=True))
    assert played == (close(value), close(packed))


@pytest.mark.parametrize("name", IDS)
def test_every_outcome_is_the_models(name):
    """`Everything`'s loop gives, joint action by joint action, `team_transitions`'s
    distribution (successor rows, probabilities) and the rewards it scores, in the
    initial state and in states a few steps on."""
    config, sequence, _ = CASES[name]
    rng = np.random.default_rng(7)
    for mode in ("bernoulli", "fixed"):
        brute = Everything(config, sequence if mode == "fixed" else None)
        plain = Reading(config, sequence if mode == "fixed" else None)
        model = brute.model
        state = model.initial_state()
        for _ in range(min(3, config.horizon)):
            row = model.encode(state)
            rows, joint, at, prob = brute.outcomes(row)
            t = state.time_step + 1
            for j in rng.choice(len(brute.joints), size=40, replace=False):
                actions = brute.joints[j]
                ours = {}
                for a, p in zip(at[joint == j], prob[joint == j], strict=True):
                    ours[rows[a].tobytes()] = ours.get(rows[a].tobytes(), 0.0) + p
                theirs = plain.model.team_transitions(
                    state, actions, arrival=None if mode == "bernoulli" else sequence[t - 1]
                )
                assert len(ours) == len(theirs)
                for p, nxt, reward in theirs:
                    assert ours[model.encode(nxt).tobytes()] == close(p)
                    packed = nxt.packed
                    assert reward == close(-config.step_cost + config.delivery_reward * packed / t)
            step = model.team_transitions(state, brute.joints[rng.integers(len(brute.joints))])
            state = step[rng.integers(len(step))][1]


# --- the pair, the order of actions, refusals ---------------------------------------------
@pytest.mark.parametrize(
    "config",
    [ConveyorConfig(n=3, horizon=8), ConveyorConfig.preset("boxpusher", n=3, horizon=8)],
    ids=["spec", "boxpusher"],
)
def test_one_and_one_is_the_pairs_solve(config):
    sequence = (1, 1, 0, 1, 1, 0, 0, 1)
    team = solve_team(config, sequence).values
    pair = solve(config, sequence).values
    assert set(team) == set(pair) == {"bernoulli", "fixed"}
    for mode in pair:
        assert set(team[mode]) == set(pair[mode]), mode
        for name, (value, packed) in pair[mode].items():
            assert team[mode][name] == (close(value), close(packed)), (mode, name)


def test_unpack_joint_lists_robots_then_humans():
    """A joint index's digits (a_0 most significant, base n + 4) are the kernel's order,
    humans then robots; `unpack_joint` gives the joint action's order, as
    `ConveyorModel.agent_actions` unpacks a packed action."""
    config = ConveyorConfig(n=2, horizon=4, humans=2, robots=2)
    model = ConveyorModel(config)
    width, agents = model.n_actions, 4
    for joint in range(width**agents):
        digits = [(joint // width ** (agents - 1 - a)) % width for a in range(agents)]
        packed = sum(d << (kernel.AGENT_BITS * a) for a, d in enumerate(digits))
        assert unpack_joint(joint, config) == model.agent_actions(packed)


def test_actions_refuse_unreachable_states_and_steps_out_of_range():
    config, sequence, _ = CASES["2h1r"]
    sol = solution("2h1r")
    model = ConveyorModel(config)
    start = model.initial_state()
    assert len(sol.actions(start)) == 3
    boxed = replace(start, belt=(1, 0))  # no box is on the belt before step 1
    with pytest.raises(ValueError, match="not reachable"):
        sol.actions(boxed)
    with pytest.raises(ValueError, match="not reachable"):
        sol.actions(boxed, clairvoyant=True)
    with pytest.raises(ValueError, match="not reachable"):  # two boxes need two arrivals
        sol.actions(replace(start, belt=(1, 1), time_step=1))
    # No box arrived in step 1: reachable under the model, not on the sequence (1, ...).
    assert sequence[0] == 1
    _, empty, _ = model.team_transitions(start, (0, 0, 1), arrival=0)[0]
    assert empty.belt == (0, 0) and empty.time_step == 1
    assert len(sol.actions(empty)) == 3
    with pytest.raises(ValueError, match="not reachable"):
        sol.actions(empty, clairvoyant=True)
    for t in (config.horizon, config.horizon + 2):
        later = replace(start, time_step=t)
        with pytest.raises(ValueError, match="time_step"):
            sol.actions(later)
        with pytest.raises(ValueError, match="time_step"):
            sol.actions(later, clairvoyant=True)
    without = solve_team(config)
    with pytest.raises(ValueError, match="clairvoyant"):
        without.actions(start, clairvoyant=True)


def test_actions_of_a_bound_only_solution_refuse_the_model_table():
    config, sequence, _ = CASES["2h1r"]
    bound = solve_team(config, sequence, bound_only=True)
    with pytest.raises(ValueError, match="bound_only"):
        bound.actions(ConveyorModel(config).initial_state())


@pytest.mark.parametrize("humans, robots", [(3, 2), (2, 3), (4, 1), (1, 4), (4, 4)])
def test_more_than_four_agents_are_refused(humans, robots):
    config = ConveyorConfig(n=2, horizon=2, humans=humans, robots=robots)
    with pytest.raises(ValueError, match=rf"humans \+ robots: got {humans} \+ {robots}"):
        solve_team(config)
