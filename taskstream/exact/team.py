"""Exact answers for a team (docs/optimal.md, "A team"): the optimum under the planner's
model of arrivals, the clairvoyant optimum on a fixed sequence, and the exact values of
random, greedy, heuristic and the model's optimum played on the sequence.

The compiled passes are `_team_dp`'s (its docstring says how a team's state is keyed
and why each agent's outcomes are grouped); this module numbers each human's tiredness
codes, runs the passes stage by stage and reads the answers. One pass serves any team,
the pair included (tests/exact check its 1 + 1 against the pair's solver).
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from functools import lru_cache

import numba
import numpy as np

from ..allocators.rules import SPEC_GREEDY, SPEC_HEURISTIC, RuleSettings
from ..conveyor import ConveyorConfig, ConveyorModel
from ..conveyor.layout import state_size
from ..conveyor.team import counted
from ..conveyor.team_state import own_config
from . import _team_dp
from .space import build_space, check_finite_human, check_no_regime, tabled_position

#: Largest memory (bytes) a team's solve holds by default (its stages' keys, policies and
#: two stages' values), counted after every forward stage.
MAX_TEAM_BYTES = 4 * 1024**3

#: Agents the team's solve takes at most: its arrays grow as (n + 5)^agents a state.
MAX_TEAM_AGENTS = 4


@dataclass(frozen=True, eq=False)
class TeamSpace:
    """Each human's tiredness codes, padded to one table, and the key's radices."""

    n: int
    humans: int
    robots: int
    locations: int
    """Location indices an agent can take: 0 .. locations - 1 (every home, the rest)."""
    code_start: np.ndarray
    """[humans, T] int64: human i's codes with time_since_rest = k are
    code_start[i, k] .. code_start[i, k + 1] - 1."""
    code_tsr: np.ndarray
    """[humans, C] int64: each code's time_since_rest."""
    code_bits: np.ndarray
    """[humans, C] int64: each code's tiredness as float64 bits."""
    n_codes: np.ndarray
    """[humans] int64."""

    @property
    def tables(self) -> tuple:
        return (self.locations, self.code_start, self.code_tsr, self.code_bits, self.n_codes)

    def key(self, row: np.ndarray) -> int:
        return int(
            _team_dp.encode_key(
                row,
                self.n,
                self.humans,
                self.robots,
                self.locations,
                self.code_start,
                self.code_bits,
                self.n_codes,
            )  # fmt: skip
        )


def needs_team_solver(config: ConveyorConfig) -> bool:
    """Whether `config` is a team, or a pair whose agents have traits of their own: what
    the pair's solver (its index holds one human and one robot of the scenario's traits)
    cannot take: the configurations whose parameters hold a team block."""
    return config.has_team_block


def check_team(config: ConveyorConfig) -> None:
    """Refuse, in one line, a team the exact solve cannot take."""
    agents = config.humans + config.robots
    if agents > MAX_TEAM_AGENTS:
        raise ValueError(
            f"humans + robots: got {config.humans} + {config.robots}; allowed: at most "
            f"{MAX_TEAM_AGENTS} agents for the exact solve (its work grows as "
            "(n + 5)^agents a state)"
        )
    check_no_regime(config)
    for i in range(config.humans):
        check_finite_human(own_config(config, i))


def build_team_space(config: ConveyorConfig) -> TeamSpace:
    """Number each human's (time_since_rest, tiredness) pairs within the horizon: the
    pair's `build_space` run with that human's own traits (its fatigue is its own)."""
    check_team(config)
    n, humans, robots = config.n, config.humans, config.robots
    spaces = [build_space(own_config(config, i)) for i in range(humans)]
    width = max(len(s.code_start) for s in spaces)
    most = max(s.n_codes for s in spaces)
    code_start = np.zeros((humans, width), dtype=np.int64)
    code_tsr = np.zeros((humans, most), dtype=np.int64)
    code_bits = np.zeros((humans, most), dtype=np.int64)
    for i, s in enumerate(spaces):
        code_start[i, : len(s.code_start)] = s.code_start
        code_start[i, len(s.code_start) :] = s.code_start[-1]
        code_tsr[i, : s.n_codes] = s.code_tsr
        code_bits[i, : s.n_codes] = s.code_bits
    n_codes = np.array([s.n_codes for s in spaces], dtype=np.int64)
    locations = n + 3 + humans + robots  # the cells, drop-off, homes and rest location
    bits = (
        n + sum(math.log2(locations * 2 * c) for c in n_codes) + robots * math.log2(2 * locations)
    )
    if bits > 62:
        raise ValueError(
            f"n: got {n} with {humans} humans and {robots} robots, a state key of "
            f"{bits:.0f} bits; allowed: at most 62 (a smaller belt or team)"
        )
    return TeamSpace(n, humans, robots, locations, code_start, code_tsr, code_bits, n_codes)


@dataclass(frozen=True, eq=False)
class TeamSolution:
    """What `solve_team` found. `values[mode][policy]` is (expected total reward,
    expected packed) from the initial state: mode "bernoulli" (the planner's model;
    optimal, random, greedy, heuristic) and, with a sequence, "fixed" (clairvoyant,
    optimal = the model's optimum played on the sequence, random, greedy, heuristic)."""

    config: ConveyorConfig
    sequence: tuple[int, ...] | None
    space: TeamSpace
    stages: tuple[np.ndarray, ...] = field(repr=False)
    """[horizon + 1] sorted key arrays: the states reachable under the planner's model."""
    policy: tuple[np.ndarray, ...] = field(repr=False)
    """[horizon] beside stages[t]: the model-optimal joint action (a_0 most significant,
    kernel order: humans, then robots; base n + 4)."""
    fixed_stages: tuple[np.ndarray, ...] | None = field(repr=False)
    clairvoyant_policy: tuple[np.ndarray, ...] | None = field(repr=False)
    values: dict
    seconds: float
    cpu_seconds: float
    peak_bytes: int
    """The process's resident peak after the solve (Linux `ru_maxrss`)."""

    @property
    def reachable_states(self) -> int:
        """Reachable (state, stage) pairs, stages 0 .. horizon: under the planner's model
        (under the sequence with `bound_only`)."""
        return sum(len(block) for block in self.stages)

    def actions(self, state, *, clairvoyant: bool = False) -> tuple[int, ...]:
        """The optimal action of every agent in `state` at its time step, in the joint
        action's order (robots, then humans: `ConveyorModel.agent_actions`)."""
        stages = self.fixed_stages if clairvoyant else self.stages
        table = self.clairvoyant_policy if clairvoyant else self.policy
        if table is None:
            raise ValueError("clairvoyant: this solution was computed without a fixed sequence")
        if not table:
            raise ValueError(
                "clairvoyant: got False on a bound_only solution; allowed: True (it tables "
                "the clairvoyant optimum alone)"
            )
        t = state.time_step
        key = self.space.key(_model(self.config).encode(state))
        pos = tabled_position(stages, t, key, self.config.horizon)
        return unpack_joint(int(table[t][pos]), self.config)


@lru_cache(maxsize=4)
def _model(config: ConveyorConfig) -> ConveyorModel:
    """The model a solution encodes states with, built once (an allocator asks each step)."""
    return ConveyorModel(config)


@lru_cache(maxsize=2)
def cached_solve_team(
    config: ConveyorConfig, sequence: tuple[int, ...] | None, max_bytes: int = MAX_TEAM_BYTES
) -> TeamSolution:
    """`solve_team`, kept for the last two questions asked in this process."""
    return solve_team(config, sequence, max_bytes=max_bytes)


def unpack_joint(joint: int, config: ConveyorConfig) -> tuple[int, ...]:
    """A joint action index of the solve, as actions in the joint action's order
    (robots, then humans)."""
    width = config.n + 4
    agents = config.humans + config.robots
    kernel_order = [(joint // width ** (agents - 1 - a)) % width for a in range(agents)]
    return tuple(kernel_order[config.humans :] + kernel_order[: config.humans])


def _forward(block, t, p, space, arrival, parallel) -> np.ndarray:
    row_size = state_size(space.humans, space.robots)
    threads = numba.get_num_threads() if parallel else 1
    parts = np.array_split(block, min(threads, len(block)))

    def successors(part):
        return _team_dp.forward(part, t, p, *space.tables, arrival, row_size)

    if len(parts) == 1:
        return successors(parts[0])
    with ThreadPoolExecutor(len(parts), thread_name_prefix="team") as pool:
        found = list(pool.map(successors, parts))
    return np.unique(np.concatenate(found))


def _check_memory(config, stages, n_cols, max_bytes) -> None:
    need = sum(2 * stage.nbytes for stage in stages) + 8 * n_cols * 2 * max(map(len, stages))
    if need > max_bytes:
        raise ValueError(
            f"n: got {config.n} with {counted(config.humans, 'human')} and "
            f"{counted(config.robots, 'robot')} "
            f"(horizon {config.horizon}), an exact solve holding over {need / 1e9:.2f} GB "
            f"by stage {len(stages) - 1} ({len(stages[-1]):,} states); allowed: at most "
            f"{max_bytes / 1e9:.2f} GB (max_bytes)"
        )


def _passes(config, space, p, arrivals, n_cols, rules, given_of, parallel, max_bytes, progress,
            phase):  # fmt: skip
    """Forward then backward under `arrivals` (one 0/1 a step, or BOTH_ARRIVALS each
    step); returns (stages, policy, value row of the initial state)."""
    horizon = config.horizon
    model = ConveyorModel(config)
    stages = [np.array([space.key(model.encode(model.initial_state()))], dtype=np.int64)]
    for t in range(horizon):
        stages.append(_forward(stages[t], t, p, space, arrivals[t], parallel))
        _check_memory(config, stages, n_cols, max_bytes)
        if progress is not None:
            progress(f"{phase} forward", t + 1, horizon)
    weights = config.delivery_reward * np.cumsum(1.0 / np.arange(horizon, 0, -1))[::-1]
    row_size = state_size(config.humans, config.robots)
    v_next = np.zeros((len(stages[horizon]), n_cols))
    policy = [None] * horizon
    for t in reversed(range(horizon)):
        block = stages[t]
        v_cur = np.empty((len(block), n_cols))
        chosen = np.empty(len(block), dtype=np.int64)
        given = given_of(t, block)
        args = (
            stages[t + 1], *_team_dp.index_of(stages[t + 1]), t, p, *space.tables,
            weights[t], arrivals[t], *rules, given, row_size, v_next, v_cur, chosen,
        )  # fmt: skip
        if parallel and len(block) > 64:
            _team_dp.backward_parallel(block, 16 * numba.get_num_threads(), *args)
        else:
            _team_dp.backward(block, 0, len(block), *args)
        policy[t] = chosen
        v_next = v_cur
        if progress is not None:
            progress(f"{phase} backward", horizon - t, horizon)
    return stages, policy, v_next[0]


def solve_team(
    config: ConveyorConfig,
    sequence: tuple[int, ...] | None = None,
    *,
    greedy: RuleSettings = SPEC_GREEDY,
    heuristic: RuleSettings = SPEC_HEURISTIC,
    bound_only: bool = False,
    parallel: bool = False,
    max_bytes: int = MAX_TEAM_BYTES,
    progress: Callable[[str, int, int], None] | None = None,
) -> TeamSolution:
    """Solve `config`'s team exactly: under the planner's model (Bernoulli(p_arrival) or
    its schedule) and, given a fixed 0/1 `sequence`, on that sequence too. `bound_only`
    (with a sequence): the clairvoyant optimum alone, over the sequence's states only
    (the model's pass and the allocators' columns are skipped)."""
    tic, cpu = time.perf_counter(), time.process_time()
    space = build_team_space(config)
    p = config.params()
    horizon = config.horizon
    rules = (greedy.vector(), heuristic.vector())
    base = -config.step_cost * horizon
    values: dict = {}
    stages: list = []
    policy: list = []
    if bound_only and sequence is None:
        raise ValueError("bound_only: needs a fixed sequence (the bound is on one sequence)")
    bits = None if sequence is None else _sequence_bits(sequence, horizon)
    if not bound_only:
        both = [_team_dp.BOTH_ARRIVALS] * horizon
        stages, policy, row = _passes(
            config, space, p, both, _team_dp.N_MODEL_COLUMNS, rules,
            lambda t, block: np.full(len(block), -1, dtype=np.int64), parallel, max_bytes,
            progress, "model",
        )  # fmt: skip
        values["bernoulli"] = _read(row, base, _MODEL_NAMES)
    fixed_stages = clairvoyant = None
    if bits is not None:

        def given_of(t, block):
            if bound_only:
                return np.full(len(block), -1, dtype=np.int64)
            at = np.searchsorted(stages[t], block)  # the sequence's states are the model's
            return policy[t][at].astype(np.int64)

        n_cols = _team_dp.N_OPTIMAL_COLUMNS if bound_only else _team_dp.N_COLUMNS
        fixed, clair, row = _passes(
            config, space, p, bits, n_cols, rules, given_of, parallel, max_bytes, progress,
            "sequence",
        )  # fmt: skip
        fixed_stages, clairvoyant = tuple(fixed), tuple(clair)
        values["fixed"] = _read(row, base, _FIXED_NAMES if not bound_only else _BOUND_NAMES)
        if bound_only:
            stages = fixed
    return TeamSolution(
        config=config,
        sequence=None if sequence is None else tuple(int(b) for b in sequence[:horizon]),
        space=space,
        stages=tuple(stages),
        policy=tuple(policy),
        fixed_stages=fixed_stages,
        clairvoyant_policy=clairvoyant,
        values=values,
        seconds=time.perf_counter() - tic,
        cpu_seconds=time.process_time() - cpu,
        peak_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    )


_MODEL_NAMES = {
    "optimal": _team_dp.OPTIMAL,
    "random": _team_dp.RANDOM,
    "greedy": _team_dp.GREEDY,
    "heuristic": _team_dp.HEURISTIC,
}
_FIXED_NAMES = {
    "clairvoyant": _team_dp.OPTIMAL,
    "optimal": _team_dp.GIVEN,
    "random": _team_dp.RANDOM,
    "greedy": _team_dp.GREEDY,
    "heuristic": _team_dp.HEURISTIC,
}
_BOUND_NAMES = {"clairvoyant": _team_dp.OPTIMAL}


def _read(row, base, names) -> dict:
    return {name: (base + float(row[c]), float(row[c + 1])) for name, c in names.items()}


def team_values(
    config: ConveyorConfig,
    source,
    *,
    rules: str = "spec",
    bound: bool = False,
    parallel: bool = False,
    max_bytes: int = MAX_TEAM_BYTES,
    progress: Callable[[str, int, int], None] | None = None,
) -> dict:
    """`exact_values`'s dict for a team: `config` is the world's (`world_config`), `source`
    its arrivals; `bound` with a fixed sequence: the clairvoyant optimum alone."""
    from ..allocators.rules import RULE_PRESETS
    from ..conveyor.arrivals import FixedArrivals
    from .solve import default_sequence

    fixed = isinstance(source, FixedArrivals)
    if fixed:
        sequence = tuple(int(b) for b in source.draw(config.horizon))
    else:
        sequence = default_sequence(config)
    variants = RULE_PRESETS[rules]
    solution = solve_team(
        config, sequence, greedy=variants["greedy"], heuristic=variants["heuristic"],
        bound_only=bound and fixed, parallel=parallel, max_bytes=max_bytes, progress=progress,
    )  # fmt: skip
    values = solution.values

    def pair(v):
        return {"total_reward": v[0], "packed": v[1]}

    clair = values["fixed"]["clairvoyant"] if sequence is not None else None
    result = {
        "config": config.to_dict(),
        "arrivals": source.describe(),
        "rules": rules,
        "sequence": None if sequence is None else "".join(map(str, sequence)),
        "v_star": None,
        "clairvoyant": None if clair is None else pair(clair),
        "optimum": pair(clair) if fixed else pair(values["bernoulli"]["optimal"]),
        "optimum_kind": "clairvoyant" if fixed else "v_star",
        "allocators": None,
        "reachable_states": solution.reachable_states,
        "seconds": solution.seconds,
    }
    if "bernoulli" in values:
        mode = values["fixed"] if fixed else values["bernoulli"]
        result["v_star"] = pair(values["bernoulli"]["optimal"])
        result["allocators"] = {
            name: pair(mode[name]) for name in ("optimal", "random", "greedy", "heuristic")
        }
    else:
        result["bound"] = {
            **pair(clair),
            "relax": None,
            "what": "the clairvoyant optimum: the best expected total reward knowing the "
            "whole arrival sequence in advance",
            "largest_stage": max(map(len, solution.stages)),
            "cpu_seconds": solution.cpu_seconds,
            "peak_bytes": solution.peak_bytes,
        }
    return result


def _sequence_bits(sequence, horizon: int) -> list[int]:
    """The first `horizon` bits of a fixed arrival `sequence`, refused in one line unless
    there are that many, each 0 or 1."""
    bits = list(sequence[:horizon])
    if len(bits) < horizon or any(b not in (0, 1) for b in bits):
        raise ValueError(
            f"sequence: got {tuple(sequence)!r}; allowed: at least {horizon} bits, each 0 or 1"
        )
    return [int(b) for b in bits]


def pack_joint(actions, config: ConveyorConfig) -> int:
    """`unpack_joint` undone: actions in the joint action's order (robots, then humans)
    as the solve's joint action index; anything else is refused in one line."""
    width = config.n + 4
    agents = config.humans + config.robots
    if (
        not isinstance(actions, (tuple, list))
        or len(actions) != agents
        or not all(isinstance(a, (int, np.integer)) and 0 <= a < width for a in actions)
    ):
        raise ValueError(
            f"policy: returned {actions!r}; allowed: {agents} action indices from 0 to "
            f"{width - 1}, robots first, then humans"
        )
    kernel_order = list(actions[config.robots :]) + list(actions[: config.robots])
    joint = 0
    for a in kernel_order:
        joint = joint * width + int(a)
    return joint


def evaluate_policy(
    config: ConveyorConfig,
    policy: Callable,
    sequence: tuple[int, ...] | None = None,
    *,
    max_bytes: int = MAX_TEAM_BYTES,
    progress: Callable[[str, int, int], None] | None = None,
    on_rows: bool = False,
) -> tuple[float, float]:
    """The exact (expected total reward, expected packed) of a stationary deterministic
    policy: `policy(state)` gives every agent's action (robots, then humans, as an
    allocator's `act`) in each reachable state, under the planner's model of arrivals or
    the fixed `sequence`. It asks the policy once a reachable state, in Python: minutes
    for 2 + 1 at n = 3, where a trial asks it 30 times. `on_rows`: `policy(row)` is given
    the state's kernel row instead (its packed and missed 0), as a searching allocator's
    `search` takes it, which saves decoding a state a call."""
    space = build_team_space(config)
    model = ConveyorModel(config)
    horizon = config.horizon
    arrivals = (
        [_team_dp.BOTH_ARRIVALS] * horizon
        if sequence is None
        else _sequence_bits(sequence, horizon)
    )
    row = np.zeros(state_size(config.humans, config.robots), dtype=np.int64)
    tables = (space.locations, space.code_tsr, space.code_bits, space.n_codes)

    def given_of(t, block):
        chosen = np.empty(len(block), dtype=np.int64)
        for b, key in enumerate(block):
            _team_dp.decode_key(int(key), config.n, config.humans, config.robots,
                                space.locations, *tables[1:], t, row)  # fmt: skip
            chosen[b] = pack_joint(policy(row if on_rows else model.decode(row)), config)
        return chosen

    rules = (SPEC_GREEDY.vector(), SPEC_HEURISTIC.vector())
    _, _, value = _passes(
        config, space, config.params(), arrivals, _team_dp.N_COLUMNS, rules, given_of, False,
        max_bytes, progress, "policy",
    )  # fmt: skip
    return -config.step_cost * horizon + float(value[_team_dp.GIVEN]), float(
        value[_team_dp.GIVEN + 1]
    )
