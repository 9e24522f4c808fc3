"""Named kinds of one part of the scenario, built from TOML-friendly tables.

An arrival process today (human models and populations can follow the same way): a
table such as `{process = "bursty", calm = 0.3, ...}` names its kind under one key and
gives the kind's parameters under the others. Each kind is a frozen dataclass that
validates itself; the registry only dispatches and rejects unknown kinds and keys, so
adding a kind is one class and one `register` line.
"""

from __future__ import annotations

from collections.abc import Callable


class PartRegistry:
    """The kinds of one scenario part, by name.

    `part` names the part in errors ("arrivals"); `kind_key` is the table key that names
    the kind ("process"). A registered class has `TABLE_KEYS` (the keys it accepts
    besides `kind_key`) and a classmethod `from_table(table, **context)`.
    """

    def __init__(self, part: str, kind_key: str) -> None:
        self.part = part
        self.kind_key = kind_key
        self.kinds: dict[str, type] = {}

    def register(self, name: str) -> Callable[[type], type]:
        def add(cls: type) -> type:
            self.kinds[name] = cls
            return cls

        return add

    def names(self) -> tuple[str, ...]:
        return tuple(self.kinds)

    def build(self, table: dict, **context):
        """The part a table describes; `context` is passed to the kind's `from_table`."""
        kind = table.get(self.kind_key)
        if kind not in self.kinds:
            raise ValueError(
                f"{self.part}.{self.kind_key}: got {kind!r}; allowed: "
                + ", ".join(repr(k) for k in self.kinds)
            )
        cls = self.kinds[kind]
        params = {k: v for k, v in table.items() if k != self.kind_key}
        for key in params:
            if key not in cls.TABLE_KEYS:
                raise ValueError(
                    f"{self.part}.{key}: unknown key for {self.kind_key} {kind!r}; allowed: "
                    + ", ".join((self.kind_key, *cls.TABLE_KEYS))
                )
        return cls.from_table(params, **context)
