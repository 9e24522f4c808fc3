"""A slow, plain reading of the team's rules (docs/scenario.md, "A team: several humans and
several robots"), to test a team kernel against.

Written from docs/scenario.md alone, in the team section's order: each agent's tentative
outcome from s alone, conflicts in priority order, fatigue per human, pickups and
putdowns, the belt, the counters. A human's own step and fatigue are the pair's
(tests/reference.py, its second reading, run with a configuration carrying that human's
traits), so the team reading differs from the pair's only where the team section does.
Probabilities are exact fractions of the float parameters; tiredness stays a float.

Locations are the team section's indices: cells 0 .. n-1, the drop-off n, human_0's home
n + 1, robot_0's home n + 2, the rest location n + 3, the homes of human_1 .. human_{K-1}
at n + 4 .., then those of robot_1 .. robot_{M-1}. A joint action lists the robots'
actions first, then the humans' (goto_i = i, pickup = n, goto_drop = n + 1,
putdown = n + 2, rest = n + 3).

`team_transitions` gives a step's exact distribution, `team_sample` one step from its
2K + M + 1 uniforms (the section's "Draws"), `from_pair` / `to_pair` convert a pair's
`ConveyorState` for K = M = 1.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction

from taskstream.conveyor import ConveyorConfig, ConveyorState, HumanState, RobotState
from taskstream.conveyor.humans import PaperHuman
from tests import reference
from tests.reference import _Outcome, action_kind

HUMAN_TRAITS = (
    "lr_bias",
    "fatigue_rate",
    "max_tiredness",
    "rest_recovery",
    "failure_divisor",
    "human_follow_prob",
)
ROBOT_TRAITS = ("robot_accuracy",)
MAX_AGENTS = 4


# --- locations ------------------------------------------------------------------------


def drop(n: int) -> int:
    return n


def rest(n: int) -> int:
    return n + 3


def human_home(n: int, i: int) -> int:
    """human_0's home keeps the pair's index; the others follow the rest location."""
    return n + 1 if i == 0 else n + 3 + i


def robot_home(n: int, humans: int, j: int) -> int:
    """robot_0's home keeps the pair's index; the others follow the humans' homes."""
    return n + 2 if j == 0 else n + humans + 2 + j


# --- configuration and state ----------------------------------------------------------


@dataclass(frozen=True)
class TeamConfig:
    """A team scenario: the pair's `scenario` (n, arrivals, rules, reward, and every trait's
    default) plus one trait table per human and per robot; a trait not given is the
    scenario's field of that name."""

    scenario: ConveyorConfig
    human_traits: tuple[Mapping, ...] = ({},)
    robot_traits: tuple[Mapping, ...] = ({},)
    humans: tuple[ConveyorConfig, ...] = field(init=False, repr=False, compare=False)
    """Per human, the scenario with that human's traits: the configuration its pair step reads."""

    def __post_init__(self) -> None:
        k, m, n = len(self.human_traits), len(self.robot_traits), self.scenario.n
        if not (1 <= k <= MAX_AGENTS and 1 <= m <= MAX_AGENTS):
            raise ValueError(f"humans {k}, robots {m}: each must be 1 .. {MAX_AGENTS}")
        if self.scenario.start == "belt_and_rest" and k > n:
            raise ValueError(f"start 'belt_and_rest' puts human_i at cell i: needs K <= n, got {k}")
        if not isinstance(self.scenario.human, PaperHuman):
            raise ValueError("only the paper's fatigue model is read here")
        for traits, allowed in (
            (self.human_traits, HUMAN_TRAITS),
            (self.robot_traits, ROBOT_TRAITS),
        ):
            for table in traits:
                unknown = set(table) - set(allowed)
                if unknown:
                    raise ValueError(f"unknown trait(s) {sorted(unknown)}; allowed: {allowed}")
        # replace() validates each human's traits as the pair's fields (lr_bias in 0 .. n-1, ...)
        per_human = tuple(replace(self.scenario, **dict(t)) for t in self.human_traits)
        object.__setattr__(self, "humans", per_human)
        for t in self.robot_traits:
            replace(self.scenario, **dict(t))

    @property
    def n(self) -> int:
        return self.scenario.n

    @property
    def n_humans(self) -> int:
        return len(self.human_traits)

    @property
    def n_robots(self) -> int:
        return len(self.robot_traits)

    def robot_accuracy(self, j: int) -> float:
        return self.robot_traits[j].get("robot_accuracy", self.scenario.robot_accuracy)


@dataclass(frozen=True)
class TeamHuman:
    pos: int
    has_box: bool = False
    tiredness: float = 0.0
    time_since_rest: int = 0


@dataclass(frozen=True)
class TeamRobot:
    pos: int
    has_box: bool = False


@dataclass(frozen=True)
class TeamState:
    humans: tuple[TeamHuman, ...]
    robots: tuple[TeamRobot, ...]
    belt: tuple[int, ...]
    packed: int = 0
    missed: int = 0
    time_step: int = 0

    def positions(self) -> list[int]:
        """Every agent's location in priority order: the humans, then the robots."""
        return [h.pos for h in self.humans] + [r.pos for r in self.robots]

    def boxes(self) -> int:
        """Boxes held, on the belt, packed and missed: only an arrival changes this."""
        held = sum(a.has_box for a in (*self.humans, *self.robots))
        return held + sum(self.belt) + self.packed + self.missed


def team_start(cfg: TeamConfig) -> TeamState:
    """Under 'homes' everyone at its own home; under 'belt_and_rest' human_i at cell i and
    every robot at the rest location. Everyone rested and empty-handed."""
    n, k, m = cfg.n, cfg.n_humans, cfg.n_robots
    if cfg.scenario.start == "homes":
        humans = tuple(TeamHuman(human_home(n, i)) for i in range(k))
        robots = tuple(TeamRobot(robot_home(n, k, j)) for j in range(m))
    else:
        humans = tuple(TeamHuman(i) for i in range(k))
        robots = tuple(TeamRobot(rest(n)) for _ in range(m))
    return TeamState(humans=humans, robots=robots, belt=(0,) * n)


# --- step 1: each agent's tentative outcome, from s alone --------------------------------


def _pair_word(loc: int, n: int):
    """A human's location as the pair's reading names it (a home is its own, so one word)."""
    if loc < n:
        return loc
    return {drop(n): reference.DROP, rest(n): reference.REST}.get(loc, reference.HUMAN_HOME)


def _team_loc(word, n: int, home: int) -> int:
    if isinstance(word, int):
        return word
    return {reference.DROP: drop(n), reference.REST: rest(n), reference.HUMAN_HOME: home}[word]


def human_tentative(cfg: TeamConfig, state: TeamState, i: int, action: int):
    """[(probability, _Outcome)] of human_i: the pair's human step (failure, drift, chores,
    rest, under the rule fields) with that human's own traits."""
    own, h, n = cfg.humans[i], state.humans[i], cfg.n
    pair = ConveyorState(
        belt=state.belt,
        human=HumanState(_pair_word(h.pos, n), h.has_box, h.tiredness, h.time_since_rest),
    )
    home = human_home(n, i)
    return [
        (p, replace(o, pos=_team_loc(o.pos, n, home)))
        for p, o in reference.human_outcomes_ruled(own, pair, action)
    ]


def robot_tentative(cfg: TeamConfig, state: TeamState, j: int, action: int):
    """[(probability, _Outcome)] of robot_j (docs/scenario.md step 2, with robot_invalid and
    rest_location), its pickup or putdown pending."""
    r, n, rules = state.robots[j], cfg.n, cfg.scenario
    kind, target = action_kind(action, n)
    stay = [(Fraction(1), _Outcome(r.pos, r.has_box))]
    to_rest = [(Fraction(1), _Outcome(rest(n), r.has_box))]
    invalid = to_rest if rules.robot_invalid == "to_rest" else stay
    if kind == "goto":
        acc = Fraction(cfg.robot_accuracy(j))
        probs = {target: acc}
        for c in (target - 1, target + 1):
            where = c if 0 <= c < n else target
            probs[where] = probs.get(where, Fraction(0)) + (1 - acc) / 2
        return [(p, _Outcome(c, r.has_box)) for c, p in probs.items() if p != 0]
    if kind == "goto_drop":
        return [(Fraction(1), _Outcome(drop(n), r.has_box))]
    if kind == "rest":
        return to_rest if rules.rest_location == "shared" else stay
    if kind == "pickup":
        if r.pos < n and state.belt[r.pos] == 1 and not r.has_box:
            return [(Fraction(1), _Outcome(r.pos, True, picked=r.pos))]
        return invalid
    if r.pos == drop(n) and r.has_box:  # putdown
        return [(Fraction(1), _Outcome(r.pos, False, delivered=True))]
    return invalid


def _split(cfg: TeamConfig, joint_action) -> tuple[list[int], list[int]]:
    """(robots' actions, humans' actions) from the tuple (robot_0 .., human_0 ..) or a
    mapping from agent names to actions."""
    k, m = cfg.n_humans, cfg.n_robots
    if isinstance(joint_action, Mapping):
        robots = [joint_action[f"robot_{j}"] for j in range(m)]
        humans = [joint_action[f"human_{i}"] for i in range(k)]
        if len(joint_action) != k + m:
            raise ValueError(f"joint action {joint_action}: needs exactly the {k + m} agents")
        return robots, humans
    if len(joint_action) != k + m:
        raise ValueError(f"joint action {joint_action}: needs {m} robot and {k} human actions")
    return list(joint_action[:m]), list(joint_action[m:])


# --- steps 2 to 5 ---------------------------------------------------------------------


def _resolve(cfg: TeamConfig, state: TeamState, tentative: list[_Outcome]):
    """Step 2: the outcomes in priority order after conflicts, and which agents yielded.

    An agent yields when its tentative location is an earlier agent's final one, unless it
    is the rest location; it goes where collision_to says, keeps what it held at the start
    of the step, and its pickup or putdown is undone (its rest and failure stand)."""
    n, k = cfg.n, cfg.n_humans
    held = [h.has_box for h in state.humans] + [r.has_box for r in state.robots]
    homes = [human_home(n, i) for i in range(k)] + [
        robot_home(n, k, j) for j in range(cfg.n_robots)
    ]
    finals, yielded, taken = [], [], set()
    for a, out in enumerate(tentative):
        clash = out.pos != rest(n) and out.pos in taken
        if clash:
            to = rest(n) if cfg.scenario.collision_to == "rest" else homes[a]
            out = _Outcome(to, held[a], rested=out.rested, failed=out.failed)
        finals.append(out)
        yielded.append(clash)
        taken.add(out.pos)
    return finals, tuple(yielded)


def _next(cfg: TeamConfig, state: TeamState, finals: list[_Outcome], arrival: int) -> TeamState:
    """Steps 3 to 5 from the agents' final outcomes and the arrival."""
    n, k, rules = cfg.n, cfg.n_humans, cfg.scenario
    humans = []
    for i, (h, out) in enumerate(zip(state.humans, finals[:k], strict=True)):
        # under rest_action, a rest that did not fail, even if the human then yielded
        at_rest = rules.resting == "at_rest_location"
        rested = out.pos == rest(n) if at_rest else out.rested
        tiredness, since = reference.fatigue_ruled(cfg.humans[i], h, rested)
        humans.append(TeamHuman(out.pos, out.has_box, tiredness, since))
    robots = tuple(TeamRobot(out.pos, out.has_box) for out in finals[k:])
    belt = list(state.belt)
    for out in finals:
        if out.picked is not None:
            assert belt[out.picked] == 1, "two agents picked one box"
            belt[out.picked] = 0
    lost = belt[0]
    belt = belt[1:] + [arrival]
    return TeamState(
        humans=tuple(humans),
        robots=robots,
        belt=tuple(belt),
        packed=state.packed + sum(out.delivered for out in finals),
        missed=state.missed + lost,
        time_step=state.time_step + 1,
    )


def team_reward(cfg: TeamConfig, next_state: TeamState) -> float:
    """r_t = -step_cost + delivery_reward * packed_t / t, t = next_state.time_step."""
    c = cfg.scenario
    return -c.step_cost + c.delivery_reward * next_state.packed / next_state.time_step


def team_events(cfg: TeamConfig, state: TeamState, joint_action, arrival: int | None = None):
    """[(probability, next_state, tentative locations, yielded)] for every combination of
    the agents' outcomes and the arrival, before merging (locations and flags in priority
    order). `arrival` None draws it Bernoulli(p_arrival); 0 or 1 fixes it."""
    robot_actions, human_actions = _split(cfg, joint_action)
    per_agent = [human_tentative(cfg, state, i, a) for i, a in enumerate(human_actions)]
    per_agent += [robot_tentative(cfg, state, j, a) for j, a in enumerate(robot_actions)]
    arrivals = reference.arrival_outcomes(cfg.scenario, arrival)
    rows = []
    combos = [(Fraction(1), [])]
    for options in per_agent:
        combos = [(p * q, outs + [o]) for p, outs in combos for q, o in options]
    for p, outs in combos:
        finals, yielded = _resolve(cfg, state, outs)
        for pa, a in arrivals:
            nxt = _next(cfg, state, finals, a)
            rows.append((p * pa, nxt, tuple(o.pos for o in outs), yielded))
    return rows


def team_transitions(
    cfg: TeamConfig, state: TeamState, joint_action, arrival: int | None = None
) -> dict[TeamState, tuple[Fraction, float]]:
    """{next_state: (exact probability, reward)}, equal next states merged, zero-probability
    ones left out; the probabilities sum to 1."""
    dist: dict[TeamState, Fraction] = {}
    for p, nxt, *_ in team_events(cfg, state, joint_action, arrival):
        dist[nxt] = dist.get(nxt, Fraction(0)) + p
    return {s: (p, team_reward(cfg, s)) for s, p in dist.items() if p != 0}


# --- the pair as a team of one and one ------------------------------------------------


def from_pair(state: ConveyorState, n: int) -> TeamState:
    """A pair's `ConveyorState` as a team state of K = M = 1."""
    words = {reference.DROP: drop(n), reference.HUMAN_HOME: n + 1, reference.ROBOT_HOME: n + 2}
    words[reference.REST] = rest(n)

    def loc(pos):
        return pos if isinstance(pos, int) else words[pos]

    h, r = state.human, state.robot
    return TeamState(
        humans=(TeamHuman(loc(h.pos), h.has_box, h.tiredness, h.time_since_rest),),
        robots=(TeamRobot(loc(r.pos), r.has_box),),
        belt=tuple(state.belt),
        packed=state.packed,
        missed=state.missed,
        time_step=state.time_step,
    )


def to_pair(state: TeamState, n: int) -> ConveyorState:
    """A team state of K = M = 1 as the pair's `ConveyorState`."""
    words = {drop(n): reference.DROP, n + 1: reference.HUMAN_HOME}
    words |= {n + 2: reference.ROBOT_HOME, rest(n): reference.REST}
    (h,), (r,) = state.humans, state.robots
    return ConveyorState(
        belt=state.belt,
        human=HumanState(words.get(h.pos, h.pos), h.has_box, h.tiredness, h.time_since_rest),
        robot=RobotState(words.get(r.pos, r.pos), r.has_box),
        packed=state.packed,
        missed=state.missed,
        time_step=state.time_step,
    )


# --- one sampled step, draw for draw --------------------------------------------------


def _first_cell(outcomes, u: float) -> _Outcome:
    """The first outcome, in order of location, at which the running sum of the
    probabilities exceeds the uniform `u`."""
    total = 0.0
    ordered = sorted(outcomes, key=lambda po: po[1].pos)
    for p, out in ordered:
        total += float(p)
        if u < total:
            return out
    return ordered[-1][1]  # a sum rounded just below 1


def team_sample(
    cfg: TeamConfig, state: TeamState, joint_action, uniforms, arrival: int | None = None
) -> tuple[TeamState, tuple[bool, ...]]:
    """(next state, yielded) of one step from its 2K + M + 1 uniforms: each human's failure
    and landing uniforms in order, then each robot's landing uniform, then the arrival's."""
    n, rules = cfg.n, cfg.scenario
    robot_actions, human_actions = _split(cfg, joint_action)
    u = list(uniforms)
    if len(u) != 2 * cfg.n_humans + cfg.n_robots + 1:
        raise ValueError(
            f"{len(u)} uniforms; a step of this team takes {2 * cfg.n_humans + cfg.n_robots + 1}"
        )
    outs = []
    for i, action in enumerate(human_actions):
        own, h = cfg.humans[i], state.humans[i]
        pair = ConveyorState(
            belt=state.belt,
            human=HumanState(_pair_word(h.pos, n), h.has_box, h.tiredness, h.time_since_rest),
        )
        can_fail = reference._human_can_fail(own, pair, action)
        if can_fail and u[2 * i] < h.tiredness / own.failure_divisor:
            outs.append(_Outcome(h.pos, h.has_box, failed=True))
            continue
        where = reference.REST if own.rest_location == "shared" else pair.human.pos
        acting = reference._human_step(own, pair, action, can_fail=False, rest_to=where)
        home = human_home(n, i)
        acting = [(p, replace(o, pos=_team_loc(o.pos, n, home))) for p, o in acting]
        outs.append(_first_cell(acting, u[2 * i + 1]))
    for j, action in enumerate(robot_actions):
        outs.append(_first_cell(robot_tentative(cfg, state, j, action), u[2 * cfg.n_humans + j]))
    finals, yielded = _resolve(cfg, state, outs)
    box = int(u[-1] < rules.p_arrival) if arrival is None else arrival
    return _next(cfg, state, finals, box), yielded
