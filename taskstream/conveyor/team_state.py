"""A team's friendly state (docs/scenario.md, "A team"), its JSON shape and its kernel row.

`TeamState` is `ConveyorState` with one block a human and one a robot. A position is a
belt cell, "drop", "home" (the agent's own home) or "rest". The checks are the pair's
(`state.validate_agent`, `validate_human`, `check_human_history`), each human's under
the configuration of its own traits (`own_config`), so each rule has one implementation.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .config import ConveyorConfig
from .kernel import human_home, robot_home
from .layout import (
    AT_ACTIVE,
    AT_FATIGUED,
    AT_HAS_BOX,
    AT_POS,
    AT_TIME_SINCE_REST,
    AT_TIREDNESS,
    belt_column,
    fractions_column,
    human_column,
    regime_column,
    robot_column,
    state_size,
)
from .state import (
    ConveyorState,
    HumanState,
    RobotState,
    _is_int,
    check_human_history,
    expect_keys,
    read_belt,
    snapped,
    validate_agent,
    validate_counters,
    validate_human,
    validate_regime,
)

#: The pair's words for its two homes, which a team's state calls "home".
PAIR_HOMES = ("human_home", "robot_home")


@dataclass(frozen=True)
class TeamState:
    """One state of a team of K humans and M robots; hashable, comparable, immutable."""

    belt: tuple[int, ...]
    """belt[j] is 1 if a box is at cell j; cell 0 is where boxes leave."""
    humans: tuple[HumanState, ...]
    """human_0 .. human_{K-1}, in order; a position "home" is the human's own."""
    robots: tuple[RobotState, ...]
    """robot_0 .. robot_{M-1}, in order."""
    packed: int = 0
    missed: int = 0
    time_step: int = 0
    regime: int | None = None
    """The bursty planner model's regime of the next step (None under any other)."""

    @property
    def n(self) -> int:
        return len(self.belt)

    @classmethod
    def initial(cls, config: ConveyorConfig) -> TeamState:
        """The start of a trial under `config.start`: 'homes' puts everyone at its own
        home, 'belt_and_rest' human i at cell i and every robot at the rest location."""
        rested = {"active": 0.0, "fatigued": 0.0} if config.human.FRACTIONS else {}
        regime = config.planner_arrivals.start_regime() if config.has_regime else None
        at_homes = config.start == "homes"
        humans = tuple(
            HumanState(pos="home" if at_homes else i, **rested) for i in range(config.humans)
        )
        robots = tuple(RobotState(pos="home" if at_homes else "rest") for _ in range(config.robots))
        return cls(belt=(0,) * config.n, humans=humans, robots=robots, regime=regime)

    def to_dict(self) -> dict:
        """The JSON object: the pair's, with lists `humans` and `robots` in order."""
        humans = []
        for h in self.humans:
            entry = {
                "pos": h.pos,
                "has_box": h.has_box,
                "tiredness": h.tiredness,
                "time_since_rest": h.time_since_rest,
            }
            if h.active is not None:
                entry["active"] = h.active
                entry["fatigued"] = h.fatigued
            humans.append(entry)
        data = {
            "time_step": self.time_step,
            "belt": list(self.belt),
            "packed": self.packed,
            "missed": self.missed,
            "humans": humans,
            "robots": [{"pos": r.pos, "has_box": r.has_box} for r in self.robots],
        }
        if self.regime is not None:
            data["regime"] = self.regime
        return data

    @classmethod
    def from_dict(cls, data: dict, config: ConveyorConfig) -> TeamState:
        """Parse the JSON shape; reject anything impossible, in one line naming the field."""
        keys = {"time_step", "belt", "packed", "missed", "humans", "robots"}
        if config.has_regime:
            keys.add("regime")
        expect_keys("state", data, keys)
        belt = read_belt(data["belt"], config.n)
        owns = own_configs(config)
        human_keys = {"pos", "has_box", "tiredness", "time_since_rest"}
        if config.human.FRACTIONS:
            human_keys |= {"active", "fatigued"}
        humans = []
        for i, h in enumerate(_entries("humans", data["humans"], config.humans)):
            expect_keys(f"humans[{i}]", h, human_keys)
            humans.append(
                HumanState(
                    pos=h["pos"],
                    has_box=h["has_box"],
                    tiredness=snapped(h, owns[i]),
                    time_since_rest=h["time_since_rest"],
                    active=h.get("active"),
                    fatigued=h.get("fatigued"),
                )
            )
        robots = []
        for j, r in enumerate(_entries("robots", data["robots"], config.robots)):
            expect_keys(f"robots[{j}]", r, {"pos", "has_box"})
            robots.append(RobotState(pos=r["pos"], has_box=r["has_box"]))
        state = cls(
            belt=belt,
            humans=tuple(humans),
            robots=tuple(robots),
            packed=data["packed"],
            missed=data["missed"],
            time_step=data["time_step"],
            regime=data.get("regime"),
        )
        validate_team_state(state, config, owns)
        check_team_history(state, config, owns)
        return state

    @classmethod
    def from_pair(cls, state: ConveyorState) -> TeamState:
        """A pair's state as the team state of one human and one robot."""
        human = dataclasses.replace(state.human, pos=_from_pair_word(state.human.pos))
        robot = dataclasses.replace(state.robot, pos=_from_pair_word(state.robot.pos))
        return cls(
            belt=state.belt,
            humans=(human,),
            robots=(robot,),
            packed=state.packed,
            missed=state.missed,
            time_step=state.time_step,
            regime=state.regime,
        )

    def to_pair(self) -> ConveyorState:
        """The pair's state of a team of one human and one robot."""
        if len(self.humans) != 1 or len(self.robots) != 1:
            raise ValueError(
                f"state: got {len(self.humans)} humans and {len(self.robots)} robots; "
                "allowed: 1 and 1 (only a pair has a pair's state)"
            )
        (human,), (robot,) = self.humans, self.robots
        return ConveyorState(
            belt=self.belt,
            human=dataclasses.replace(human, pos=_to_pair_word(human.pos, "human_home")),
            robot=dataclasses.replace(robot, pos=_to_pair_word(robot.pos, "robot_home")),
            packed=self.packed,
            missed=self.missed,
            time_step=self.time_step,
            regime=self.regime,
        )


def _from_pair_word(pos):
    return "home" if pos in PAIR_HOMES else pos


def _to_pair_word(pos, home: str):
    return home if pos == "home" else pos


def _entries(name: str, value, count: int) -> list:
    if not isinstance(value, (list, tuple)):
        raise ValueError(
            f"{name}: got {value!r}; allowed: a list of {count} objects, one an agent in order"
        )
    if len(value) != count:
        raise ValueError(
            f"{name}: got {len(value)} entries; allowed: exactly {count} (one an agent, in "
            "order, as the configuration's team)"
        )
    return list(value)


def own_config(config: ConveyorConfig, i: int) -> ConveyorConfig:
    """The pair configuration of human i: the scenario with that human's own traits, which
    the pair's checks of a human read (its max_tiredness, fatigue_rate, ...)."""
    if config.is_pair and not config.human_traits:
        return config
    return dataclasses.replace(
        config,
        humans=1,
        robots=1,
        human_traits=(),
        robot_traits=(),
        **dataclasses.asdict(config.human_of(i)),
    )


def own_configs(config: ConveyorConfig) -> tuple[ConveyorConfig, ...]:
    """`own_config` of every human, in order."""
    return tuple(own_config(config, i) for i in range(config.humans))


def human_may_rest(config: ConveyorConfig, i: int) -> bool:
    """Whether human i can stand at the rest location: where rest moves it there, or
    where a conflict sends it there (human_0 never yields: it is first in the order)."""
    return config.human_uses_rest or (i > 0 and config.collision_to == "rest")


def validate_team_state(
    state: TeamState, config: ConveyorConfig, owns: tuple[ConveyorConfig, ...] | None = None
) -> None:
    """Raise ValueError, naming the field, if `state` cannot occur under `config` (the
    pair's `validate_state`, agent by agent). `owns`: `own_configs(config)`, if at hand."""
    owns = own_configs(config) if owns is None else owns
    for name, parts, count, kind in (
        ("humans", state.humans, config.humans, HumanState),
        ("robots", state.robots, config.robots, RobotState),
    ):
        if not isinstance(parts, tuple) or not all(isinstance(p, kind) for p in parts):
            raise ValueError(
                f"{name}: got {parts!r}; allowed: a tuple of {count} {kind.__name__}, in order"
            )
        _entries(name, parts, count)
    validate_counters(state, config)
    where: dict = {}
    agents = [
        (f"humans[{i}]", h, human_may_rest(config, i)) for i, h in enumerate(state.humans)
    ] + [(f"robots[{j}]", r, config.robot_uses_rest) for j, r in enumerate(state.robots)]
    for label, part, may_rest in agents:
        words = ("drop", "home", "rest") if may_rest else ("drop", "home")
        validate_agent(label, part, words, config.n)
        if part.pos in ("home", "rest"):
            continue  # a home holds its owner alone, the rest location anyone
        if part.pos in where:
            raise ValueError(
                f"{where[part.pos]}.pos and {label}.pos: both {part.pos!r}; two agents never "
                "share a belt cell or the drop-off"
            )
        where[part.pos] = label
    for i, human in enumerate(state.humans):
        validate_human(f"humans[{i}]", human, owns[i])
    validate_regime(state.regime, config)


def check_team_history(
    state: TeamState, config: ConveyorConfig, owns: tuple[ConveyorConfig, ...] | None = None
) -> None:
    """The pair's `check_history` for every human, each with its own traits."""
    owns = own_configs(config) if owns is None else owns
    for i, human in enumerate(state.humans):
        check_human_history(f"humans[{i}]", human, state.time_step, owns[i])


def _location(pos, n: int, home: int) -> int:
    """A team position's location index; `home` the agent's own home's."""
    if _is_int(pos):
        return int(pos)
    return {"drop": n, "rest": n + 3, "home": home}[pos]


def _position(index: int, n: int, home: int):
    """The team position of a location index; `home` the agent's own home's."""
    index = int(index)
    if index < n:
        return index
    names = {n: "drop", n + 3: "rest", home: "home"}
    if index not in names:
        raise ValueError(
            f"location: got {index}; allowed: a cell, the drop-off, the rest "
            "location or the agent's own home"
        )
    return names[index]


def encode_team(state: TeamState, config: ConveyorConfig) -> np.ndarray:
    """The kernel's int64 row of a validated team state (`layout`'s team columns); for one
    human and one robot the pair's `encode` of the same state."""
    n, humans, robots = config.n, config.humans, config.robots
    row = np.zeros(state_size(humans, robots), dtype=np.int64)
    reals = row.view(np.float64)
    for i, h in enumerate(state.humans):
        c = human_column(humans, i)
        row[c + AT_POS] = _location(h.pos, n, human_home(n, i))
        row[c + AT_HAS_BOX] = int(h.has_box)
        reals[c + AT_TIREDNESS] = float(h.tiredness)
        row[c + AT_TIME_SINCE_REST] = h.time_since_rest
        if h.active is not None:
            f = fractions_column(humans, robots, i)
            reals[f + AT_ACTIVE] = float(h.active)
            reals[f + AT_FATIGUED] = float(h.fatigued)
    for j, r in enumerate(state.robots):
        c = robot_column(humans, j)
        row[c + AT_POS] = _location(r.pos, n, robot_home(n, humans, j))
        row[c + AT_HAS_BOX] = int(r.has_box)
    g = belt_column(humans, robots)
    row[g] = sum(1 << j for j, b in enumerate(state.belt) if b)
    row[g + 1], row[g + 2], row[g + 3] = state.packed, state.missed, state.time_step
    if state.regime is not None:
        row[regime_column(humans, robots)] = state.regime
    return row


def decode_team(row: np.ndarray, config: ConveyorConfig) -> TeamState:
    """The team state of a kernel row."""
    n, humans, robots = config.n, config.humans, config.robots
    fractions = config.human.FRACTIONS
    reals = row.view(np.float64)
    hs = []
    for i in range(humans):
        c = human_column(humans, i)
        f = fractions_column(humans, robots, i)
        hs.append(
            HumanState(
                pos=_position(row[c + AT_POS], n, human_home(n, i)),
                has_box=bool(row[c + AT_HAS_BOX]),
                tiredness=float(reals[c + AT_TIREDNESS]),
                time_since_rest=int(row[c + AT_TIME_SINCE_REST]),
                active=float(reals[f + AT_ACTIVE]) if fractions else None,
                fatigued=float(reals[f + AT_FATIGUED]) if fractions else None,
            )
        )
    rs = []
    for j in range(robots):
        c = robot_column(humans, j)
        rs.append(
            RobotState(
                pos=_position(row[c + AT_POS], n, robot_home(n, humans, j)),
                has_box=bool(row[c + AT_HAS_BOX]),
            )
        )
    g = belt_column(humans, robots)
    belt = int(row[g])
    return TeamState(
        belt=tuple((belt >> j) & 1 for j in range(n)),
        humans=tuple(hs),
        robots=tuple(rs),
        packed=int(row[g + 1]),
        missed=int(row[g + 2]),
        time_step=int(row[g + 3]),
        regime=int(row[regime_column(humans, robots)]) if config.has_regime else None,
    )


__all__ = [
    "TeamState",
    "check_team_history",
    "decode_team",
    "encode_team",
    "own_config",
    "validate_team_state",
]
