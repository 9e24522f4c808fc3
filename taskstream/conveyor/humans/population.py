"""Populations: the human drawn per trial from a distribution over its parameters.

    [scenario.population]
    lr_bias = { draw = "cells" }
    human_follow_prob = { draw = "choice", values = [0.3, 0.5, 0.8], weights = [1, 2, 1] }
    fatigue_rate = { draw = "uniform", low = 0.1, high = 0.3 }

Each key is a parameter of the human (HUMAN_FIELDS, `human` itself for a choice of
models, or `human.<key>` for a parameter of the model), each value a distribution
(`DRAWS`). A population is checked against the scenario when it is built: a choice's
every value and a range's two ends must give a valid scenario. `draw` takes one uniform
a key from the caller's generator, keys in the table's order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..parts import PartRegistry
from . import make_human
from .base import is_number

#: ConveyorConfig fields that describe the human, which a population may draw.
HUMAN_FIELDS = (
    "lr_bias",
    "human_follow_prob",
    "max_tiredness",
    "fatigue_rate",
    "rest_recovery",
    "failure_divisor",
)
#: Distributions by the name a table gives under `draw`.
DRAWS = PartRegistry("population", "draw")


def checked_weights(weights, count: int) -> tuple[float, ...]:
    """The weights of `count` values as floats: finite numbers >= 0, not all 0; else a
    ValueError "weights: got ...; allowed: ..." (the caller puts its key in front)."""
    ok = isinstance(weights, list) and len(weights) == count
    ok = ok and all(is_number(w) and math.isfinite(w) and w >= 0 for w in weights)
    if not ok or sum(weights) <= 0:
        raise ValueError(
            f"weights: got {weights!r}; allowed: a list of {count} number(s) >= 0, one a "
            "value, not all 0"
        )
    return tuple(float(w) for w in weights)


@DRAWS.register("choice")
@dataclass(frozen=True)
class Choice:
    """One of `values`, with probabilities proportional to `weights` (default: equal)."""

    values: tuple
    weights: tuple[float, ...]

    TABLE_KEYS = ("values", "weights")

    @classmethod
    def from_table(cls, table: dict, **_) -> Choice:
        values = table.get("values")
        if not isinstance(values, list) or not values:
            raise ValueError(f"values: got {values!r}; allowed: a non-empty list")
        weights = checked_weights(table.get("weights", [1.0] * len(values)), len(values))
        return cls(tuple(_frozen(v) for v in values), weights)

    def pick(self, u: float, config):
        cumulative = np.cumsum(self.weights) / sum(self.weights)
        k = int(np.searchsorted(cumulative, u, side="right"))
        return _thawed(self.values[min(k, len(self.values) - 1)])

    def extremes(self, config) -> list[tuple[str, object]]:
        return [(f"values[{k}]", _thawed(v)) for k, v in enumerate(self.values)]


@DRAWS.register("cells")
@dataclass(frozen=True)
class Cells:
    """A belt cell, uniformly: 0 .. n - 1 (for lr_bias)."""

    TABLE_KEYS = ()

    @classmethod
    def from_table(cls, table: dict, **_) -> Cells:
        return cls()

    def pick(self, u: float, config) -> int:
        return min(int(u * config.n), config.n - 1)

    def extremes(self, config) -> list[tuple[str, object]]:
        return [("draw", 0), ("draw", config.n - 1)]


@DRAWS.register("uniform")
@dataclass(frozen=True)
class Uniform:
    """Uniform on [low, high]; for an integer field, each integer low .. high alike."""

    low: float
    high: float

    TABLE_KEYS = ("low", "high")

    @classmethod
    def from_table(cls, table: dict, **_) -> Uniform:
        for key in ("low", "high"):
            value = table.get(key)
            if not is_number(value) or not math.isfinite(value):
                raise ValueError(f"{key}: got {value!r}; allowed: a number")
        if table["low"] > table["high"]:
            raise ValueError(f"high: got {table['high']!r}; allowed: a number >= low")
        return cls(table["low"], table["high"])

    def pick(self, u: float, config):
        if isinstance(self.low, int) and isinstance(self.high, int):
            return min(self.low + int(u * (self.high - self.low + 1)), self.high)
        return self.low + u * (self.high - self.low)

    def extremes(self, config) -> list[tuple[str, object]]:
        return [("low", self.low), ("high", self.high)]


def _frozen(value):
    """A TOML value as a hashable one (a table becomes sorted pairs)."""
    if isinstance(value, dict):
        return tuple(sorted((k, _frozen(v)) for k, v in value.items()))
    if isinstance(value, list):
        return tuple(_frozen(v) for v in value)
    return value


def _thawed(value):
    if isinstance(value, tuple) and all(isinstance(p, tuple) and len(p) == 2 for p in value):
        return {k: _thawed(v) for k, v in value}
    return value


@dataclass(frozen=True)
class Population:
    """The human's drawn parameters: (key, distribution) pairs in the table's order."""

    draws: tuple[tuple[str, Choice | Cells | Uniform], ...]
    kept: tuple[frozenset, ...] = ()
    """Per human, the traits its own table gives as written (the config keeps only those
    that differ from the scenario's): a draw never replaces them."""

    @classmethod
    def from_table(cls, table, config, given_traits=None) -> Population:
        """Read and check a population against the scenario `config` it draws humans for;
        a mistake is one line naming `population.<key>`. `given_traits`: the scenario's
        `human_traits` as written, whose every trait stays the human's own."""
        if not isinstance(table, dict) or not table:
            raise ValueError(
                f"population: got {table!r}; allowed: a table of parameter = {{ draw = ... }}"
            )
        draws = []
        for key, spec in table.items():
            _check_key(key, table, config)
            if key not in HUMAN_FIELDS and _draws_traits(config):
                raise ValueError(
                    f"population.{key}: a team's humans share the scenario's human model; "
                    f"allowed for a team: keys among {', '.join(HUMAN_FIELDS)}"
                )
            if not isinstance(spec, dict):
                raise ValueError(
                    f"population.{key}: got {spec!r}; allowed: a table with draw = "
                    + " | ".join(repr(k) for k in DRAWS.names())
                )
            try:
                draw = DRAWS.build(spec)
            except ValueError as err:
                message = str(err).removeprefix("population.")
                raise ValueError(f"population.{key}.{message}") from None
            if isinstance(draw, Cells) and key != "lr_bias":
                raise ValueError(
                    f"population.{key}.draw: got 'cells'; allowed: 'cells' for lr_bias only"
                )
            draws.append((key, draw))
        kept = tuple(frozenset(t) for t in given_traits or () if isinstance(t, dict))
        population = cls(tuple(draws), kept)
        population._check_against(config)
        return population

    def _check_against(self, config) -> None:
        """Every choice and both ends of every range must give a valid scenario (a model's
        parameter with each model the population may draw)."""
        models = dict(self.draws).get("human")
        humans = [v for _, v in models.extremes(config)] if models else [config.human]
        for key, draw in self.draws:
            for where, value in draw.extremes(config):
                try:
                    for human in humans if key.startswith("human.") else [config.human]:
                        self.apply(config, {"human": human, key: value})
                except ValueError as err:
                    if str(err).startswith("human_traits"):  # a team's human's own traits
                        raise ValueError(
                            f"population.{key}.{where}: {value!r} does not fit a human's own "
                            f"traits ({err})"
                        ) from None
                    reason = str(err).partition(": ")[2] or str(err)
                    raise ValueError(f"population.{key}.{where}: {reason}") from None

    def draw(self, config, rng: np.random.Generator):
        """The scenario `config` with a human drawn from `rng`: one uniform a key. A team's
        humans are drawn each in turn, human 0 first (so its draws are a lone human's),
        and each drawn value becomes that human's trait, under a trait its own table
        gives (docs/teams.md)."""
        drawn = [self._pick(config, rng) for _ in range(config.humans)]
        for i, own in enumerate(self.kept[: config.humans]):
            drawn[i] = {k: v for k, v in drawn[i].items() if k not in own}
        if not _draws_traits(config):
            return self.apply(config, drawn[0])
        return _with_traits(config, drawn)

    def _pick(self, config, rng: np.random.Generator) -> dict:
        u = rng.random(len(self.draws))
        return {key: d.pick(float(u[k]), config) for k, (key, d) in enumerate(self.draws)}

    @staticmethod
    def apply(config, values: dict):
        """`config` with the human's `values` (`human` before `human.<key>`s)."""
        fields = {k: v for k, v in values.items() if k in HUMAN_FIELDS}
        human = make_human(values.get("human", config.human))
        inner = {k.removeprefix("human."): v for k, v in values.items() if k.startswith("human.")}
        if inner:
            human = make_human({**human.to_spec(), **inner})
        return replace(config, human=human, **fields)

    def to_spec(self) -> dict:
        return {key: {"draw": _draw_name(d), **_draw_table(d)} for key, d in self.draws}


def _draws_traits(config) -> bool:
    """Whether drawn values become each human's traits (a team, or a pair with traits of
    its own) rather than the scenario's human fields (a lone human)."""
    return config.humans > 1 or bool(config.human_traits)


def _with_traits(config, drawn: list[dict]):
    """`config` with human i's drawn values as its traits, under those its table gives."""
    given = config.human_traits
    tables = [
        {**values, **(dict(given[i]) if i < len(given) else {})} for i, values in enumerate(drawn)
    ]
    return replace(config, human_traits=tuple(tables))


def _check_key(key: str, table: dict, config) -> None:
    """`key` must be a human field, `human`, or `human.<key>` of every model it may be."""
    models = [config.human]
    if isinstance(table.get("human"), dict) and isinstance(table["human"].get("values"), list):
        models = [make_human(v) for v in table["human"]["values"]] or models
    inner = key.removeprefix("human.")
    if key in (*HUMAN_FIELDS, "human") or (
        key.startswith("human.") and all(inner in m.TABLE_KEYS for m in models)
    ):
        return
    lacking = [m.describe() for m in models if inner not in m.TABLE_KEYS]
    if key.startswith("human.") and len(lacking) < len(models):
        raise ValueError(
            f"population.{key}: not a parameter of every model the population may draw "
            f"(not of {', '.join(lacking)}); allowed: a key every drawn model has"
        )
    keys = sorted({k for m in models for k in m.TABLE_KEYS})
    allowed = (*HUMAN_FIELDS, "human", *(f"human.{k}" for k in keys))
    raise ValueError(
        f"population.{key}: not a parameter of the human; allowed: {', '.join(allowed)}"
    )


def _draw_name(draw) -> str:
    return next(name for name, cls in DRAWS.kinds.items() if isinstance(draw, cls))


def _draw_table(draw) -> dict:
    if isinstance(draw, Choice):
        return {"values": [_thawed(v) for v in draw.values], "weights": list(draw.weights)}
    if isinstance(draw, Uniform):
        return {"low": draw.low, "high": draw.high}
    return {}
