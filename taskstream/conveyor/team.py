"""Who is on the belt: how many humans and robots, and each one's own traits.

A scenario's human and robot fields (`lr_bias`, `fatigue_rate`, ..., `robot_accuracy`)
are the whole team's defaults; `human_traits` and `robot_traits` give an agent its own
values, one table an agent, in order (docs/scenario.md, "A team"). This module resolves
and checks those tables; `ConveyorConfig` calls it, and the kernel reads the result from
the parameter vector's team block (`team_block`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: The most humans and the most robots a scenario may hold.
MAX_HUMANS = 4
MAX_ROBOTS = 4

#: A human's traits, as the scenario's fields of the same names; in the team block's order.
HUMAN_TRAITS = (
    "lr_bias",
    "fatigue_rate",
    "max_tiredness",
    "rest_recovery",
    "failure_divisor",
    "human_follow_prob",
)
#: A robot's traits, likewise.
ROBOT_TRAITS = ("robot_accuracy",)


@dataclass(frozen=True)
class HumanTraits:
    """One human's characteristics, every one resolved (its own or the scenario's)."""

    lr_bias: int
    fatigue_rate: float
    max_tiredness: float
    rest_recovery: float
    failure_divisor: float
    human_follow_prob: float


@dataclass(frozen=True)
class RobotTraits:
    """One robot's characteristics, resolved likewise."""

    robot_accuracy: float


def agent_names(humans: int, robots: int) -> tuple[str, ...]:
    """The team's agents in the joint action's order: robots first, then humans."""
    return tuple(f"robot_{j}" for j in range(robots)) + tuple(f"human_{i}" for i in range(humans))


def check_team_size(humans, robots) -> None:
    """Refuse a team that does not fit, in one line naming the limit."""
    for name, value, most in (("humans", humans, MAX_HUMANS), ("robots", robots, MAX_ROBOTS)):
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        if not ok or not 1 <= value <= most:
            raise ValueError(f"{name}: got {value!r}; allowed: an integer from 1 to {most}")


def resolve_traits(
    field_name: str, tables, count: int, allowed: tuple[str, ...], defaults: Mapping, check
) -> tuple[dict, ...]:
    """Each agent's traits: its table's values over `defaults`, checked by `check(name,
    value)` with the field named as `human_traits[i].lr_bias`. `tables` holds at most
    `count` tables (missing ones take the defaults)."""
    if tables is None:
        tables = ()
    if isinstance(tables, Mapping) or not isinstance(tables, Sequence) or isinstance(tables, str):
        raise ValueError(
            f"{field_name}: got {tables!r}; allowed: a list of tables, one an agent in order, "
            f"each with keys among {', '.join(allowed)}"
        )
    if len(tables) > count:
        raise ValueError(
            f"{field_name}: got {len(tables)} tables for {count} agent(s); allowed: at most "
            f"{count} (one an agent, in order; the rest take the scenario's values)"
        )
    resolved = []
    for i, table in enumerate(tables):
        if not isinstance(table, Mapping):
            raise ValueError(
                f"{field_name}[{i}]: got {table!r}; allowed: a table with keys among "
                f"{', '.join(allowed)}"
            )
        unknown = sorted(set(table) - set(allowed))
        if unknown:
            raise ValueError(
                f"{field_name}[{i}]: unknown trait(s) {', '.join(unknown)}; allowed: "
                f"{', '.join(allowed)}"
            )
        values = {**defaults, **table}
        for name in allowed:
            check(f"{field_name}[{i}].{name}", name, values[name], values)
        resolved.append(values)
    while len(resolved) < count:
        resolved.append(dict(defaults))
    return tuple(resolved)


def frozen_tables(tables: tuple[dict, ...], defaults: Mapping) -> tuple[dict, ...]:
    """The tables as given, trimmed of trailing agents that differ from nothing (so a team
    whose traits are all the scenario's has none, and compares equal to one given none)."""
    kept = [{k: v for k, v in t.items() if v != defaults[k]} for t in tables]
    while kept and not kept[-1]:
        kept.pop()
    return tuple(kept)


def team_block(humans: Sequence[HumanTraits], robots: Sequence[RobotTraits]) -> np.ndarray:
    """The parameter vector's team block: the numbers of humans and robots, every human's
    traits in HUMAN_TRAITS order, then every robot's in ROBOT_TRAITS order."""
    values = [float(len(humans)), float(len(robots))]
    values += [float(getattr(h, name)) for h in humans for name in HUMAN_TRAITS]
    values += [float(getattr(r, name)) for r in robots for name in ROBOT_TRAITS]
    return np.array(values, dtype=np.float64)


def require_pair(config, what: str) -> None:
    """Refuse, in one line, what only a pair's code can run yet (`what`: the allocator or
    tool): a team, or a pair whose agents have traits of their own, which that code would
    silently ignore (it reads the scenario's fields)."""
    if not config.is_pair:
        raise ValueError(
            f"{what}: got {counted(config.humans, 'human')} and "
            f"{counted(config.robots, 'robot')}; allowed: one of each for now "
            "(ConveyorModel.team_transitions and team_step step a team)"
        )
    if config.human_traits or config.robot_traits:
        raise ValueError(
            f"{what}: got a pair with human_traits or robot_traits; allowed: none for a pair "
            "(give its human and robot their traits by the scenario's fields, which it reads)"
        )


def counted(number: int, noun: str) -> str:
    """ "3 humans", "1 robot": a number of a noun, for one-line messages."""
    return f"{number} {noun}" + ("" if number == 1 else "s")
