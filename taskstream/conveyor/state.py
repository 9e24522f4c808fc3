"""The friendly, immutable state, its JSON shape, and its flat encoding.

`ConveyorState` is what users see and hand in; the kernel sees an int64 row
(`layout`). `encode` and `decode` convert at the API boundary only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .actions import LOCATION_WORDS, location_index, location_name
from .config import ConveyorConfig
from .kernel import tiredness_after
from .layout import (
    BELT,
    HUMAN_ACTIVE,
    HUMAN_FATIGUED,
    HUMAN_HAS_BOX,
    HUMAN_POS,
    HUMAN_TIME_SINCE_REST,
    HUMAN_TIREDNESS,
    MISSED,
    PACKED,
    REGIME,
    ROBOT_HAS_BOX,
    ROBOT_POS,
    STATE_SIZE,
    TIME_STEP,
)

Position = int | str


@dataclass(frozen=True)
class HumanState:
    pos: Position = "human_home"
    """A belt cell 0..n-1, "drop", "human_home", or "rest" (the authors' shared rest
    location)."""
    has_box: bool = False
    tiredness: float = 0.0
    """In [0, max_tiredness]; the human fails an action with probability tiredness / 10."""
    time_since_rest: int = 0
    active: float | None = None
    """The active muscle fraction MA, under the three-compartment model (else None)."""
    fatigued: float | None = None
    """The fatigued muscle fraction MF, under the three-compartment model (else None);
    the resting fraction is 1 - active - fatigued, and the tiredness max_tiredness * MF."""

    @property
    def resting(self) -> float | None:
        """The resting muscle fraction MR = 1 - MA - MF (None without fractions)."""
        if self.active is None or self.fatigued is None:
            return None
        return 1.0 - self.active - self.fatigued


@dataclass(frozen=True)
class RobotState:
    pos: Position = "robot_home"
    """A belt cell 0..n-1, "drop", "robot_home", or "rest" (the authors' shared rest
    location)."""
    has_box: bool = False


@dataclass(frozen=True)
class ConveyorState:
    """One state of the scenario (docs/scenario.md, "State"); hashable, comparable, immutable."""

    belt: tuple[int, ...]
    """belt[j] is 1 if a box is at cell j; cell 0 is where boxes leave."""
    human: HumanState = HumanState()
    robot: RobotState = RobotState()
    packed: int = 0
    missed: int = 0
    time_step: int = 0
    """Steps taken so far."""
    regime: int | None = None
    """The bursty planner model's regime of the next step, 0 calm or 1 busy (None under
    any other planner model)."""

    @property
    def n(self) -> int:
        return len(self.belt)

    @classmethod
    def initial(
        cls, n: int, start: str = "homes", *, fractions: bool = False, regime: int | None = None
    ) -> ConveyorState:
        """The state a trial starts in under the `start` rule (a `ConveyorConfig` field);
        with `fractions` (a human model that keeps them) all muscle at rest; `regime` the
        bursty planner model's first regime (None without that model)."""
        rested = {"active": 0.0, "fatigued": 0.0} if fractions else {}
        if start == "homes":
            return cls(belt=(0,) * n, human=HumanState(**rested), regime=regime)
        if start == "belt_and_rest":
            return cls(
                belt=(0,) * n,
                human=HumanState(pos=0, **rested),
                robot=RobotState(pos="rest"),
                regime=regime,
            )
        raise ValueError(f"start: got {start!r}; allowed: 'homes', 'belt_and_rest'")

    def to_dict(self) -> dict:
        """The JSON object; `human.active` and `human.fatigued` only where the human
        model keeps them, `regime` only under the bursty planner model."""
        human = {
            "pos": self.human.pos,
            "has_box": self.human.has_box,
            "tiredness": self.human.tiredness,
            "time_since_rest": self.human.time_since_rest,
        }
        if self.human.active is not None:
            human["active"] = self.human.active
            human["fatigued"] = self.human.fatigued
        data = {
            "time_step": self.time_step,
            "belt": list(self.belt),
            "packed": self.packed,
            "missed": self.missed,
            "human": human,
            "robot": {"pos": self.robot.pos, "has_box": self.robot.has_box},
        }
        if self.regime is not None:
            data["regime"] = self.regime
        return data

    @classmethod
    def from_dict(cls, data: dict, config: ConveyorConfig | None = None) -> ConveyorState:
        """Parse the JSON shape; reject anything impossible with the offending field named.

        Without `config`, the belt's length sets n and the other limits are docs/scenario.md's.
        """
        keys = {"time_step", "belt", "packed", "missed", "human", "robot"}
        if config is not None and config.has_regime:
            keys.add("regime")
        expect_keys("state", data, keys)
        belt = data["belt"]
        if config is None:
            config = ConveyorConfig(n=len(read_belt(belt, None)))
        read_belt(belt, config.n)
        human, robot = data["human"], data["robot"]
        human_keys = {"pos", "has_box", "tiredness", "time_since_rest"}
        if config.human.FRACTIONS:
            human_keys |= {"active", "fatigued"}
        expect_keys("human", human, human_keys)
        expect_keys("robot", robot, {"pos", "has_box"})
        state = cls(
            belt=tuple(int(b) for b in belt),
            human=HumanState(
                pos=human["pos"],
                has_box=human["has_box"],
                tiredness=snapped(human, config),
                time_since_rest=human["time_since_rest"],
                active=human.get("active"),
                fatigued=human.get("fatigued"),
            ),
            robot=RobotState(pos=robot["pos"], has_box=robot["has_box"]),
            packed=data["packed"],
            missed=data["missed"],
            time_step=data["time_step"],
            regime=data.get("regime"),
        )
        validate_state(state, config)
        check_history(state, config)
        return state


def read_belt(belt, n: int | None) -> tuple[int, ...]:
    """A JSON belt as a tuple of 0/1, `n` cells long unless `n` is None."""
    if not isinstance(belt, (list, tuple)) or not all(b in (0, 1) for b in belt) or not belt:
        raise ValueError(f"belt: got {belt!r}; allowed: a non-empty list of 0/1")
    if n is not None and len(belt) != n:
        raise ValueError(f"belt: got {len(belt)} cells; allowed: exactly n = {n}")
    return tuple(int(b) for b in belt)


def snapped(human: dict, config: ConveyorConfig):
    """A typed-in tiredness within TIREDNESS_TOLERANCE of the one its count (or, under
    the three-compartment model, its fatigued fraction) implies is taken as that value
    exactly, so the state is one the kernel can reach."""
    tired, since = human["tiredness"], human["time_since_rest"]
    if not _is_int(since) or since < 0 or not isinstance(tired, (int, float)):
        return tired
    implied = _implied(since, human.get("fatigued"), config)
    if implied is not None and abs(tired - implied) <= TIREDNESS_TOLERANCE:
        return implied
    return tired


def expect_keys(where: str, data, keys: set[str]) -> None:
    if not isinstance(data, dict):
        raise ValueError(f"{where}: got {data!r}; allowed: an object with keys {sorted(keys)}")
    missing, extra = keys - set(data), set(data) - keys
    if missing or extra:
        raise ValueError(
            f"{where}: missing {sorted(missing)}, unknown {sorted(extra)}; "
            f"allowed keys: {sorted(keys)}"
        )


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _implied(since, fatigued, config: ConveyorConfig) -> float | None:
    """The tiredness the state's other fields imply, where the human model fixes it."""
    if config.human.FRACTIONS:
        ok = isinstance(fatigued, (int, float)) and not isinstance(fatigued, bool)
        return config.max_tiredness * float(fatigued) if ok else None
    if config.human.CODE != 0:  # a model whose tiredness depends on the whole history
        return None
    return implied_tiredness(since, config)


#: How far the muscle fractions may sum past 1 (floating-point rounding of a step).
FRACTION_TOLERANCE = 1e-9


def _validate_fractions(label: str, human: HumanState, config: ConveyorConfig) -> None:
    if not config.human.FRACTIONS:
        for name in ("active", "fatigued"):
            if getattr(human, name) is not None:
                raise ValueError(
                    f"{label}.{name}: got {getattr(human, name)!r}; allowed: none (the human "
                    f"model {config.human.describe()!r} keeps no muscle fractions)"
                )
        return
    for name in ("active", "fatigued"):
        value = getattr(human, name)
        if not _is_real(value) or not 0.0 <= value <= 1.0:
            raise ValueError(f"{label}.{name}: got {value!r}; allowed: a number from 0 to 1")
    if human.active + human.fatigued > 1.0 + FRACTION_TOLERANCE:
        raise ValueError(
            f"{label}.active and {label}.fatigued: got {human.active!r} and {human.fatigued!r}; "
            "allowed: a sum of at most 1 (the rest is the resting fraction)"
        )


def _is_real(value) -> bool:
    return (
        isinstance(value, (int, float, np.integer, np.floating))
        and not isinstance(value, bool)
        and math.isfinite(value)
    )


def validate_state(state: ConveyorState, config: ConveyorConfig) -> None:
    """Raise ValueError, naming the field, if `state` cannot occur under `config`."""
    validate_counters(state, config)
    for agent, own_home, uses_rest in (
        ("human", "human_home", config.human_uses_rest),
        ("robot", "robot_home", config.robot_uses_rest),
    ):
        words = ("drop", own_home, "rest") if uses_rest else ("drop", own_home)
        validate_agent(agent, getattr(state, agent), words, config.n)
    if state.human.pos == state.robot.pos and state.human.pos != "rest":
        raise ValueError(
            f"human.pos and robot.pos: both {state.human.pos!r}; the agents never share a "
            "location but the rest location"
        )
    validate_human("human", state.human, config)
    validate_regime(state.regime, config)


def validate_counters(state, config: ConveyorConfig) -> None:
    """The belt and the three counters of any state, a pair's or a team's."""
    n = config.n
    if len(state.belt) != n or not all(b in (0, 1) for b in state.belt):
        raise ValueError(f"belt: got {state.belt!r}; allowed: {n} entries of 0/1")
    for name in ("packed", "missed", "time_step"):
        value = getattr(state, name)
        if not _is_int(value) or value < 0:
            raise ValueError(f"{name}: got {value!r}; allowed: an integer >= 0")


def validate_agent(label: str, part, words: tuple[str, ...], n: int) -> None:
    """An agent's position (a belt cell or one of `words`) and what it holds; `label`
    names it in the message (`human`, `robots[1]`)."""
    pos = part.pos
    if not ((_is_int(pos) and 0 <= pos < n) or (isinstance(pos, str) and pos in words)):
        raise ValueError(
            f"{label}.pos: got {pos!r}; allowed: a belt cell 0 .. {n - 1} or "
            + ", ".join(repr(w) for w in words)
        )
    if not isinstance(part.has_box, (bool, np.bool_)):
        raise ValueError(f"{label}.has_box: got {part.has_box!r}; allowed: true or false")


def validate_human(label: str, human: HumanState, config: ConveyorConfig) -> None:
    """A human's tiredness, count and muscle fractions under `config`, the configuration
    of that human's own traits (`team_state.own_config` for a team's)."""
    tired = human.tiredness
    if (
        not isinstance(tired, (int, float, np.integer, np.floating))
        or isinstance(tired, bool)
        or not math.isfinite(tired)
        or not 0.0 <= tired <= config.max_tiredness
    ):
        raise ValueError(
            f"{label}.tiredness: got {tired!r}; allowed: a number from 0 to {config.max_tiredness}"
        )
    since = human.time_since_rest
    if not _is_int(since) or since < 0:
        raise ValueError(f"{label}.time_since_rest: got {since!r}; allowed: an integer >= 0")
    _validate_fractions(label, human, config)


def validate_regime(regime, config: ConveyorConfig) -> None:
    if not config.has_regime:
        if regime is not None:
            raise ValueError(
                f"regime: got {regime!r}; allowed: none (only the bursty planner model keeps "
                "a regime)"
            )
        return
    if not _is_int(regime) or regime not in (0, 1):
        raise ValueError(f"regime: got {regime!r}; allowed: 0 (calm) or 1 (busy)")


#: How far a given tiredness may be from the one its count implies: a value typed to
#: three decimals is read as the exact one.
TIREDNESS_TOLERANCE = 5e-4


def implied_tiredness(since_rest: int, config: ConveyorConfig) -> float | None:
    """The tiredness a count of steps without rest implies (None for 0: after a rest it
    depends on the tiredness before it)."""
    if since_rest == 0:
        return None
    return float(tiredness_after(since_rest - 1, config.params()))


def check_history(state: ConveyorState, config: ConveyorConfig) -> None:
    """Refuse what no trial can reach: a tiredness its time since rest does not give, a
    count longer than the trial so far, a human at the rest location who did not rest.

    `ConveyorState.from_dict` applies it to every state handed in as JSON (the CLI's
    decide, the envs' start states); states built in Python for what-if questions need
    only `validate_state`."""
    check_human_history("human", state.human, state.time_step, config)


def check_human_history(
    label: str, human: HumanState, time_step: int, config: ConveyorConfig
) -> None:
    """`check_history` for one human, `label` naming it, under `config`, the configuration
    of that human's own traits."""
    since = human.time_since_rest
    if since > time_step:
        raise ValueError(
            f"{label}.time_since_rest: got {since} with time_step {time_step}; allowed: "
            "at most time_step (the count starts at 0 with the trial)"
        )
    _check_tiredness_history(label, human, config)
    if config.resting == "at_rest_location" and human.pos == "rest" and since != 0:
        raise ValueError(
            f"{label}.time_since_rest: got {since} with {label}.pos 'rest'; allowed: 0 (a "
            "step that ends at the rest location is a rest under resting = 'at_rest_location')"
        )


def _check_tiredness_history(label: str, human: HumanState, config: ConveyorConfig) -> None:
    """The tiredness against what the human model derives it from: the fatigued fraction
    (three-compartment), the time since rest (the paper's); a model whose tiredness
    depends on the whole history has nothing to check."""
    since, tired = human.time_since_rest, human.tiredness
    if config.human.FRACTIONS:
        implied = config.max_tiredness * human.fatigued
        if abs(tired - implied) > TIREDNESS_TOLERANCE:
            raise ValueError(
                f"{label}.tiredness: got {tired!r} with {label}.fatigued {human.fatigued!r}; "
                f"allowed: {implied!r} (max_tiredness * fatigued, under the "
                "three_compartment model)"
            )
        return
    if config.human.CODE != 0:
        return
    implied = implied_tiredness(since, config)
    if implied is not None and abs(tired - implied) > TIREDNESS_TOLERANCE:
        raise ValueError(
            f"{label}.tiredness: got {tired!r} with {label}.time_since_rest {since}; allowed: "
            f"{implied!r} (after a step without rest the tiredness follows from that count)"
        )
    if implied is None:
        high = max(0.0, config.max_tiredness - config.rest_recovery)
        integral = config.tiredness_values == "real" or float(tired).is_integer()
        if tired > high or not integral:
            kind = "a number" if config.tiredness_values == "real" else "an integer"
            raise ValueError(
                f"{label}.tiredness: got {tired!r} with {label}.time_since_rest 0; allowed: "
                f"{kind} from 0 to {high} (a count of 0 follows a rest, which leaves at most "
                "max_tiredness - rest_recovery)"
            )


def encode(state: ConveyorState, n: int) -> np.ndarray:
    """The kernel's int64 row, shape [STATE_SIZE], for a validated state."""
    s = np.zeros(STATE_SIZE, dtype=np.int64)
    s[HUMAN_POS] = location_index(state.human.pos, n)
    s[HUMAN_HAS_BOX] = int(state.human.has_box)
    s.view(np.float64)[HUMAN_TIREDNESS] = float(state.human.tiredness)
    s[HUMAN_TIME_SINCE_REST] = state.human.time_since_rest
    s[ROBOT_POS] = location_index(state.robot.pos, n)
    s[ROBOT_HAS_BOX] = int(state.robot.has_box)
    s[BELT] = sum(1 << j for j, b in enumerate(state.belt) if b)
    s[PACKED] = state.packed
    s[MISSED] = state.missed
    s[TIME_STEP] = state.time_step
    if state.human.active is not None:
        s.view(np.float64)[HUMAN_ACTIVE] = float(state.human.active)
        s.view(np.float64)[HUMAN_FATIGUED] = float(state.human.fatigued)
    if state.regime is not None:
        s[REGIME] = state.regime
    return s


def decode(
    s: np.ndarray, n: int, *, fractions: bool = False, regime: bool = False
) -> ConveyorState:
    """The friendly state for a kernel row; `fractions`: the human model keeps them;
    `regime`: the planner model is bursty."""
    belt = int(s[BELT])
    reals = s.view(np.float64)
    return ConveyorState(
        belt=tuple((belt >> j) & 1 for j in range(n)),
        human=HumanState(
            pos=location_name(int(s[HUMAN_POS]), n),
            has_box=bool(s[HUMAN_HAS_BOX]),
            tiredness=float(s.view(np.float64)[HUMAN_TIREDNESS]),
            time_since_rest=int(s[HUMAN_TIME_SINCE_REST]),
            active=float(reals[HUMAN_ACTIVE]) if fractions else None,
            fatigued=float(reals[HUMAN_FATIGUED]) if fractions else None,
        ),
        robot=RobotState(pos=location_name(int(s[ROBOT_POS]), n), has_box=bool(s[ROBOT_HAS_BOX])),
        packed=int(s[PACKED]),
        missed=int(s[MISSED]),
        time_step=int(s[TIME_STEP]),
        regime=int(s[REGIME]) if regime else None,
    )


__all__ = [
    "ConveyorState",
    "HumanState",
    "RobotState",
    "LOCATION_WORDS",
    "encode",
    "decode",
    "validate_state",
    "check_history",
    "check_human_history",
    "validate_human",
]
