"""Sweeps: one [[scenario]] table that stands for several scenarios.

    [[scenario]]
    name = "paper-n5"
    lr_bias = [0, 2, 4]                         # a list where one value belongs: a sweep
    sweep = { arrivals = ["paper", "bernoulli"] }  # keys whose own value may be a list

expands into the product of its lists, one scenario per combination, named after it:
`paper-n5-lr_bias=0-arrivals=paper`, ... (keys in the file's order, bare lists first,
then `sweep`'s). The rule that keeps a sweep from being mistaken for a value:

- a key whose value is never a list (every ConveyorConfig field but planner_arrivals,
  human_traits and robot_traits, `preset`, `exact`) sweeps when it is given a list;
- `arrivals` and `planner_arrivals` take lists as values (a 0/1 sequence), and so do
  `human_traits` and `robot_traits` (a table an agent), so they sweep only inside the
  `sweep` table, where any sweepable key may also be put;
- `name` and `allocators` never sweep.

A value that is not a number, a boolean or a plain word is named by its position in
the list instead (`arrivals@2`, counted from 1), so names stay short and safe as file
names.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass

#: Keys whose own value may be a list: they sweep only inside `sweep = { ... }`.
LIST_VALUED = ("arrivals", "planner_arrivals", "human_traits", "robot_traits")
#: Keys that never sweep.
NEVER_SWEPT = ("name", "allocators", "sweep", "trials")
_PLAIN = re.compile(r"^[A-Za-z0-9_.+-]+$")


class SweepError(ValueError):
    """A mistake in a sweep: `keys` (below the scenario table) and what is wrong."""

    def __init__(self, keys: tuple, message: str) -> None:
        super().__init__(message)
        self.keys = keys
        self.message = message


@dataclass(frozen=True)
class Variant:
    """One scenario of a swept table: its own table, and the swept keys' values."""

    table: dict
    coordinates: tuple[tuple[str, object], ...]
    """(key, value) of every swept key, in sweep order; empty when nothing is swept."""
    labels: tuple[str, ...]
    """How each coordinate appears in the name ("lr_bias=2", "arrivals@2")."""
    in_sweep_table: frozenset[str]
    """Keys swept from the `sweep` table (so errors point at `sweep.<key>`)."""

    def name(self, base: str) -> str:
        return "-".join((base, *self.labels))

    def key_path(self, key: str) -> tuple:
        """Where `key` is written, below the scenario table."""
        return ("sweep", key) if key in self.in_sweep_table else (key,)


def expand(table: dict, sweepable: tuple[str, ...]) -> list[Variant]:
    """Every scenario `table` stands for: one Variant, or the product of its sweeps."""
    axes: list[tuple[str, list]] = [
        (key, value)
        for key, value in table.items()
        if isinstance(value, list) and key in sweepable and key not in LIST_VALUED
    ]
    from_table = _sweep_table(table, sweepable)
    axes += list(from_table.items())
    for key, values in axes:
        where = ("sweep", key) if key in from_table else (key,)
        if not values:
            raise SweepError(where, "got []; allowed: a non-empty list of values to sweep")
        labels = [_label(key, v, i) for i, v in enumerate(values, start=1)]
        twice = next((x for x in labels if labels.count(x) > 1), None)
        if twice is not None:
            raise SweepError(where, f"{twice} is listed twice; allowed: distinct values")
    fixed = {k: v for k, v in table.items() if k != "sweep" and k not in dict(axes)}
    variants = []
    for combination in itertools.product(*(range(len(values)) for _, values in axes)):
        coordinates = tuple(
            (key, values[i]) for (key, values), i in zip(axes, combination, strict=True)
        )
        labels = tuple(
            _label(key, values[i], i + 1)
            for (key, values), i in zip(axes, combination, strict=True)
        )
        variants.append(
            Variant({**fixed, **dict(coordinates)}, coordinates, labels, frozenset(from_table))
        )
    return variants


def _sweep_table(table: dict, sweepable: tuple[str, ...]) -> dict[str, list]:
    sweep = table.get("sweep")
    if sweep is None:
        return {}
    if not isinstance(sweep, dict) or not sweep:
        raise SweepError(
            ("sweep",), f"got {sweep!r}; allowed: a table of key = [values], e.g. {{ n = [5, 9] }}"
        )
    for key, values in sweep.items():
        if key not in sweepable:
            raise SweepError(("sweep", key), f"cannot be swept; allowed: {', '.join(sweepable)}")
        if key in table:
            raise SweepError(
                ("sweep", key),
                f"{key} is given both in the scenario and in its sweep; allowed: one of them",
            )
        if not isinstance(values, list):
            raise SweepError(("sweep", key), f"got {values!r}; allowed: a list of values")
    return dict(sweep)


def _label(key: str, value, position: int) -> str:
    if isinstance(value, bool):
        return f"{key}={str(value).lower()}"
    if isinstance(value, int | float | str) and _PLAIN.match(str(value)):
        return f"{key}={value}"
    return f"{key}@{position}"
