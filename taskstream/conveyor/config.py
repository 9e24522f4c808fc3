"""Every number and rule of the conveyor-belt scenario, in one validated, frozen value.

The defaults are docs/scenario.md's. A rule that a study wants to vary is a field here,
never a constant in the kernel; the kernel reads them from `ConveyorConfig.params()`.
Where the paper's published code follows another rule than its text, the rule is a
field whose choices are named (`RULES`); `ConveyorConfig.preset("boxpusher")`
selects the authors' choices at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .arrivals import BurstyArrivals, make_planner_arrivals
from .humans import PaperHuman, make_human

# The parameter vector's slots (slots.py), re-exported: the kernel and others import them here.
from .slots import (  # noqa: F401
    ARRIVAL_BURSTY,
    BURSTY_SWITCH,
    BURSTY_TABLE,
    N_PARAMS,
    P_ARRIVAL,
    P_ARRIVAL_STEPS,
    P_ARRIVAL_TABLE,
    P_COLLISION_TO,
    P_DELIVERY_REWARD,
    P_FAILURE_DIVISOR,
    P_FATIGUE_RATE,
    P_HUMAN_FAILURES,
    P_HUMAN_FOLLOW,
    P_LR_BIAS,
    P_MAX_TIREDNESS,
    P_N,
    P_REST_LOCATION,
    P_REST_RECOVERY,
    P_RESTING,
    P_ROBOT_ACCURACY,
    P_ROBOT_INVALID,
    P_STEP_COST,
    P_TIREDNESS_COUNT,
    P_TIREDNESS_VALUES,
)
from .team import (
    HUMAN_TRAITS,
    ROBOT_TRAITS,
    HumanTraits,
    RobotTraits,
    check_team_size,
    frozen_tables,
    resolve_traits,
    team_block,
)

#: The belt is held as the bits of one int64, so it can be at most this long.
MAX_BELT_LENGTH = 62

#: The choices of each rule field, the default (docs/scenario.md's) first, then the authors' code's.
RULES: dict[str, tuple[str, ...]] = {
    "start": ("homes", "belt_and_rest"),
    "rest_location": ("in_place", "shared"),
    "resting": ("rest_action", "at_rest_location"),
    "tiredness_values": ("real", "integer"),
    "tiredness_count": ("after", "before"),
    "human_failures": ("every_action", "moves_and_putdown"),
    "robot_invalid": ("no_effect", "to_rest"),
    "collision_to": ("robot_home", "rest"),
}
_RULE_SLOTS = {
    "rest_location": P_REST_LOCATION,
    "resting": P_RESTING,
    "tiredness_values": P_TIREDNESS_VALUES,
    "tiredness_count": P_TIREDNESS_COUNT,
    "human_failures": P_HUMAN_FAILURES,
    "robot_invalid": P_ROBOT_INVALID,
    "collision_to": P_COLLISION_TO,
}

#: Presets: named sets of field values. "boxpusher" is the paper's published code.
PRESETS: dict[str, dict] = {
    "spec": {},
    "boxpusher": {name: choices[1] for name, choices in RULES.items()},
}
#: The authors' planners assume Bernoulli(0.5) arrivals on these belt lengths.
_BOXPUSHER_P_ARRIVAL = {9: 0.5, 13: 0.5}


def _setting(default, help_text: str):
    """A config field whose help text the CLI shows."""
    return field(default=default, metadata={"help": help_text})


@dataclass(frozen=True)
class ConveyorConfig:
    """The scenario's parameters; construction validates them."""

    n: int = _setting(5, "Number of belt cells and pickup locations (cell 0 is where boxes leave).")
    lr_bias: int = _setting(
        0, "The belt cell the human drifts towards when sent to a cell (a characteristic)."
    )
    p_arrival: float = _setting(0.8, "Probability that a new box appears at cell n-1 in a step.")
    horizon: int = _setting(30, "Steps in one trial.")
    max_tiredness: float = _setting(
        4.0, "Tiredness approaches this after a long time without rest."
    )
    fatigue_rate: float = _setting(
        0.2, "lambda in tiredness = max_tiredness * (1 - exp(-lambda * time_since_rest))."
    )
    rest_recovery: float = _setting(3.0, "Tiredness removed by one successful rest (floored at 0).")
    failure_divisor: float = _setting(
        10.0, "The human fails an action with probability tiredness / failure_divisor."
    )
    human_follow_prob: float = _setting(
        0.5, "Probability that the human reaches the cell it was sent to outright."
    )
    robot_accuracy: float = _setting(
        0.8,
        "P(robot reaches the cell it was sent to); the rest splits between the neighbours.",
    )
    step_cost: float = _setting(1.0, "Reward lost every step.")
    delivery_reward: float = _setting(
        10.0,
        "Scale of the packing term: r_t = -step_cost + delivery_reward * packed_t / t.",
    )
    # The rules on which the paper's text and its code differ (docs/scenario.md).
    start: str = _setting(
        "homes",
        "Where the trial starts: 'homes' (each agent at its home) or 'belt_and_rest' "
        "(the human at cell 0, the robot at the shared rest location).",
    )
    rest_location: str = _setting(
        "in_place",
        "What rest does: 'in_place' (the agent stays where it is) or 'shared' (it moves to "
        "the one rest location, which both agents may occupy together).",
    )
    resting: str = _setting(
        "rest_action",
        "When the human recovers: 'rest_action' (a rest that did not fail) or "
        "'at_rest_location' (whenever it ends a step at the rest location).",
    )
    tiredness_values: str = _setting(
        "real", "Tiredness as a 'real' number or rounded to the nearest 'integer'."
    )
    tiredness_count: str = _setting(
        "after",
        "Which time-since-rest count the fatigue formula uses: the count 'after' the step "
        "or the one 'before' it.",
    )
    human_failures: str = _setting(
        "every_action",
        "Which human actions tiredness can make fail: 'every_action', or "
        "'moves_and_putdown' (goto_i, goto_drop and a valid putdown).",
    )
    robot_invalid: str = _setting(
        "no_effect",
        "A robot pickup or putdown whose precondition fails: 'no_effect', or 'to_rest' "
        "(the robot is sent to the rest location).",
    )
    collision_to: str = _setting(
        "robot_home", "Where a collision sends the robot: 'robot_home' or 'rest'."
    )
    planner_arrivals: object = _setting(
        None,
        "The arrival model planners believe: None for Bernoulli(p_arrival), a probability, or "
        "a bernoulli, schedule or bursty process (docs/scenarios.md, What the planner "
        "believes); bursty adds the regime to the state.",
    )
    human: object = _setting(
        None,
        "The human's fatigue model: None or 'paper' for the paper's (the fields above), or a "
        "table {model = 'three_compartment', ...} (docs/scenarios.md, Human models).",
    )
    # The team (docs/scenario.md, "A team"): the fields above are every agent's defaults.
    humans: int = _setting(1, "Number of humans on the belt (1 to 4).")
    robots: int = _setting(1, "Number of robots on the belt (1 to 4).")
    human_traits: object = _setting(
        (),
        "Each human's own traits, one table a human in order, with keys among "
        + ", ".join(HUMAN_TRAITS)
        + " (a missing key or human takes the fields above).",
    )
    robot_traits: object = _setting(
        (),
        "Each robot's own traits, one table a robot in order, with the key robot_accuracy.",
    )

    def __post_init__(self) -> None:
        _check_int("n", self.n, 1, MAX_BELT_LENGTH)
        _check_int("lr_bias", self.lr_bias, 0, self.n - 1)
        _check_int("horizon", self.horizon, 1, None)
        _check_real("p_arrival", self.p_arrival, 0.0, 1.0)
        _check_real("max_tiredness", self.max_tiredness, 0.0, None)
        _check_real("fatigue_rate", self.fatigue_rate, 0.0, None)
        _check_real("rest_recovery", self.rest_recovery, 0.0, None)
        _check_real("failure_divisor", self.failure_divisor, self.max_tiredness, None)
        if self.failure_divisor <= 0:
            raise ValueError(
                f"failure_divisor: got {self.failure_divisor!r}; allowed: a number > 0 "
                "and >= max_tiredness"
            )
        _check_real("human_follow_prob", self.human_follow_prob, 0.0, 1.0)
        _check_real("robot_accuracy", self.robot_accuracy, 0.0, 1.0)
        _check_real("step_cost", self.step_cost, None, None)
        _check_real("delivery_reward", self.delivery_reward, None, None)
        planner = make_planner_arrivals(self.planner_arrivals, self.p_arrival, self.horizon)
        object.__setattr__(self, "planner_arrivals", planner)
        human = make_human(self.human)
        object.__setattr__(self, "human", human)
        if not isinstance(human, PaperHuman):
            for name in ("tiredness_values", "tiredness_count"):
                if getattr(self, name) != RULES[name][0]:
                    raise ValueError(
                        f"human: got model {human.to_spec()['model']!r} with {name} "
                        f"{getattr(self, name)!r}; allowed: {name} {RULES[name][0]!r} with a "
                        "model other than 'paper' (that rule is the paper model's)"
                    )
        for name, choices in RULES.items():
            value = getattr(self, name)
            if value not in choices:
                raise ValueError(
                    f"{name}: got {value!r}; allowed: {', '.join(repr(c) for c in choices)}"
                )
        self._check_team()
        if self.resting == "at_rest_location" and self.rest_location != "shared":
            raise ValueError(
                f"resting: got 'at_rest_location' with rest_location {self.rest_location!r}; "
                "allowed: 'at_rest_location' only with rest_location = 'shared' (else no "
                "step ends there and the human never recovers)"
            )

    def _check_team(self) -> None:
        """Check the team's size and each agent's traits; keep the tables as sorted
        (trait, value) pairs of what differs from the scenario, so that equal teams
        compare and hash equal."""
        check_team_size(self.humans, self.robots)
        if self.start == "belt_and_rest" and self.humans > self.n:
            raise ValueError(
                f"humans: got {self.humans} with start 'belt_and_rest' and n {self.n}; "
                "allowed: at most n humans (human i starts at belt cell i)"
            )
        for name, count, traits in (
            ("human_traits", self.humans, HUMAN_TRAITS),
            ("robot_traits", self.robots, ROBOT_TRAITS),
        ):
            defaults = {t: getattr(self, t) for t in traits}
            tables = getattr(self, name)
            if isinstance(tables, tuple) and all(isinstance(t, tuple) for t in tables):
                tables = tuple(dict(t) for t in tables)  # already kept as pairs
            resolved = resolve_traits(name, tables, count, traits, defaults, self._check_trait)
            kept = frozen_tables(resolved, defaults)
            object.__setattr__(self, name, tuple(tuple(sorted(t.items())) for t in kept))

    def _check_trait(self, label: str, trait: str, value, values: dict) -> None:
        """One agent's trait, checked as the scenario's field of that name is."""
        if trait == "lr_bias":
            _check_int(label, value, 0, self.n - 1)
        elif trait in ("human_follow_prob", "robot_accuracy"):
            _check_real(label, value, 0.0, 1.0)
        elif trait == "failure_divisor":
            _check_real(label, value, values["max_tiredness"], None)
            if value <= 0:
                raise ValueError(
                    f"{label}: got {value!r}; allowed: a number > 0 and >= max_tiredness"
                )
        else:
            _check_real(label, value, 0.0, None)

    @property
    def is_pair(self) -> bool:
        """One human and one robot: the paper's team."""
        return self.humans == 1 and self.robots == 1

    def human_of(self, i: int) -> HumanTraits:
        """Human i's traits, its own where its table gives them, else the scenario's."""
        values = {t: getattr(self, t) for t in HUMAN_TRAITS}
        if i < len(self.human_traits):
            values.update(dict(self.human_traits[i]))
        return HumanTraits(**values)

    def robot_of(self, j: int) -> RobotTraits:
        """Robot j's traits, likewise."""
        values = {t: getattr(self, t) for t in ROBOT_TRAITS}
        if j < len(self.robot_traits):
            values.update(dict(self.robot_traits[j]))
        return RobotTraits(**values)

    def team_block(self) -> np.ndarray:
        """The team as the kernel reads it (`team.team_block`): its size, then every agent's
        resolved traits."""
        humans = [self.human_of(i) for i in range(self.humans)]
        return team_block(humans, [self.robot_of(j) for j in range(self.robots)])

    @property
    def has_team_block(self) -> bool:
        """Whether the parameter vector holds a team block: any team but the paper's pair
        with the scenario's traits."""
        return not self.is_pair or bool(self.human_traits or self.robot_traits)

    @classmethod
    def preset(cls, name: str, **fields) -> ConveyorConfig:
        """A named set of rules, with any field overridden by keyword.

        "spec" is the defaults; "boxpusher" the paper's published code, which at n = 9
        and 13 also has its planners assume Bernoulli(0.5) arrivals (`p_arrival`).
        """
        if name not in PRESETS:
            raise ValueError(
                f"preset: got {name!r}; allowed: {', '.join(repr(k) for k in PRESETS)}"
            )
        values = dict(PRESETS[name])
        if name == "boxpusher" and fields.get("n") in _BOXPUSHER_P_ARRIVAL:
            values["p_arrival"] = _BOXPUSHER_P_ARRIVAL[fields["n"]]
        values.update(fields)
        return cls.from_dict(values)

    @property
    def human_uses_rest(self) -> bool:
        """Whether the human can be at the shared rest location."""
        return self.rest_location == "shared"

    @property
    def robot_uses_rest(self) -> bool:
        """Whether the robot can be at the shared rest location."""
        return (
            self.rest_location == "shared"
            or self.start == "belt_and_rest"
            or self.robot_invalid == "to_rest"
            or self.collision_to == "rest"
        )

    @property
    def has_regime(self) -> bool:
        """Whether states carry the bursty planner model's regime (0 calm, 1 busy)."""
        return isinstance(self.planner_arrivals, BurstyArrivals)

    @property
    def n_locations(self) -> int:
        """Location indices in use: cells, drop, two homes, and the rest location if any."""
        return self.n + 4 if self.robot_uses_rest else self.n + 3

    def rule_differences(self, other: ConveyorConfig | None = None) -> dict[str, tuple]:
        """{field: (own value, other's)} of the fields on which two configs differ
        (`other`: the defaults)."""
        other = ConveyorConfig(n=self.n) if other is None else other
        return {
            f.name: (getattr(self, f.name), getattr(other, f.name))
            for f in fields(self)
            if getattr(self, f.name) != getattr(other, f.name)
        }

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_dict(cls, data: dict) -> ConveyorConfig:
        """Build from a mapping (an experiment file's table), rejecting unknown keys."""
        unknown = sorted(set(data) - set(cls.field_names()))
        if unknown:
            raise ValueError(
                f"unknown scenario field(s) {', '.join(unknown)}; "
                f"allowed: {', '.join(cls.field_names())}"
            )
        return cls(**data)

    def to_dict(self) -> dict:
        """Every field, plain values only; `planner_arrivals` and `human` as their tables,
        each left out when it is the default (so a default configuration's JSON is as it
        always was)."""
        data = {f.name: getattr(self, f.name) for f in fields(self)}
        planner = data.pop("planner_arrivals")
        if planner is not None:
            data["planner_arrivals"] = planner.to_spec()
        human = data.pop("human")
        if not isinstance(human, PaperHuman):
            data["human"] = human.to_spec()
        for name in ("humans", "robots"):
            if data[name] == 1:
                del data[name]
        for name in ("human_traits", "robot_traits"):
            tables = data.pop(name)
            if tables:
                data[name] = [dict(t) for t in tables]
        return data

    def human_record(self) -> dict:
        """Who the human is: its model's table, the drift and accuracy every model has,
        and the paper model's own fields (what a trial stores as its human)."""
        record = {
            **self.human.to_spec(),
            "lr_bias": self.lr_bias,
            "human_follow_prob": self.human_follow_prob,
            "max_tiredness": self.max_tiredness,
            "failure_divisor": self.failure_divisor,
        }
        if isinstance(self.human, PaperHuman):
            record["fatigue_rate"] = self.fatigue_rate
            record["rest_recovery"] = self.rest_recovery
        return record

    def planner_probabilities(self) -> np.ndarray:
        """The arrival probability a planner believes for each step, step 1 first, the last
        entry holding after the end: [p_arrival] by default, one entry for any Bernoulli.
        The bursty model has none (a ValueError): its rate is the state's regime's."""
        if self.planner_arrivals is None:
            return np.array([self.p_arrival], dtype=np.float64)
        return self.planner_arrivals.planner_probabilities(self.horizon)

    def params(self) -> np.ndarray:
        """The float64 parameter vector that the kernel reads: shape [N_PARAMS + L + B], L
        the length of the planner's per-step arrival table (0 unless it is a schedule;
        BURSTY_TABLE for the bursty model, flagged by P_ARRIVAL_STEPS = ARRIVAL_BURSTY,
        with its stationary rate at P_ARRIVAL), B the human model's block (0 for the
        paper's; slots.py), then the team block if an agent has traits of its own."""
        if self.has_regime:
            table = self.planner_arrivals.planner_table()
            probs = np.array([self.planner_arrivals.long_run_rate()])
            steps = ARRIVAL_BURSTY
        else:
            probs = self.planner_probabilities()
            table = probs if len(probs) > 1 else probs[:0]
            steps = len(table)
        block = self.human.block()
        team = self.team_block() if self.has_team_block else ()
        if len(team) and not block:
            block = (float(self.human.CODE),)  # the paper's block, its code alone
        team_at = N_PARAMS + len(table) + len(block)
        p = np.empty(team_at + len(team), dtype=np.float64)
        p[N_PARAMS + len(table) : team_at] = block
        p[team_at:] = team
        p[P_N] = self.n
        p[P_LR_BIAS] = self.lr_bias
        p[P_ARRIVAL] = probs[0]
        p[P_ARRIVAL_STEPS] = steps
        p[P_ARRIVAL_TABLE : P_ARRIVAL_TABLE + len(table)] = table
        p[P_MAX_TIREDNESS] = self.max_tiredness
        p[P_FATIGUE_RATE] = self.fatigue_rate
        p[P_REST_RECOVERY] = self.rest_recovery
        p[P_FAILURE_DIVISOR] = self.failure_divisor
        p[P_HUMAN_FOLLOW] = self.human_follow_prob
        p[P_ROBOT_ACCURACY] = self.robot_accuracy
        p[P_STEP_COST] = self.step_cost
        p[P_DELIVERY_REWARD] = self.delivery_reward
        for name, slot in _RULE_SLOTS.items():
            p[slot] = RULES[name].index(getattr(self, name))
        return p


def _describe_range(low, high, kind: str) -> str:
    if low is not None and high is not None:
        return f"{kind} from {low} to {high}"
    if low is not None:
        return f"{kind} >= {low}"
    if high is not None:
        return f"{kind} <= {high}"
    return f"a finite {kind}"


def _check_int(name: str, value, low: int | None, high: int | None) -> None:
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    if ok and ((low is not None and value < low) or (high is not None and value > high)):
        ok = False
    if not ok:
        raise ValueError(
            f"{name}: got {value!r}; allowed: {_describe_range(low, high, 'an integer')}"
        )


def _check_real(name: str, value, low: float | None, high: float | None) -> None:
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    if ok:
        ok = math.isfinite(value)
    if ok and ((low is not None and value < low) or (high is not None and value > high)):
        ok = False
    if not ok:
        raise ValueError(f"{name}: got {value!r}; allowed: {_describe_range(low, high, 'number')}")
