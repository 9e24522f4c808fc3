"""Exact answers for one configuration: the optimum, the clairvoyant bound, and the exact
values of the paper's allocators, without sampling noise.

`solve(config, sequence)` runs the forward pass (the states reachable at each stage
under any joint action and either arrival) and one backward pass that computes all
values at once. The score is docs/scenario.md's undiscounted total over the horizon, rewritten
per delivery: a box delivered at step k earns delivery_reward * (1/k + ... + 1/H), and
-step_cost * H is added once. The rewrite is exact for that total only (not for a
discounted sum, nor for a horizon other than the configuration's).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numba
import numpy as np

from ..allocators.rules import RULE_PRESETS, SPEC_GREEDY, SPEC_HEURISTIC, RuleSettings
from ..conveyor import ConveyorConfig, ConveyorState, make_arrivals
from ..conveyor.arrivals import (
    PAPER_SEQUENCE,
    BernoulliArrivals,
    FixedArrivals,
    ScheduleArrivals,
)
from ..conveyor.state import encode
from . import _dp
from .space import StateSpace, build_space, state_index, table_size, tabled_position
from .team import MAX_TEAM_BYTES, needs_team_solver, team_values

#: The paper's allocators whose exact values the backward pass computes.
ALLOCATORS = ("random", "greedy", "heuristic")

#: Largest memory (bytes) `solve` accepts to allocate by default, as `estimated_bytes`
#: counts it before it starts: n = 7 at horizon 30 needs 1.7 GB, n = 8 4.1 GB.
MAX_SOLVE_BYTES = 2 * 1024**3

_COLUMNS = {
    "bernoulli": {
        "optimal": _dp.B_OPTIMAL,
        "random": _dp.B_RANDOM,
        "greedy": _dp.B_GREEDY,
        "heuristic": _dp.B_HEURISTIC,
    },
    "fixed": {
        "clairvoyant": _dp.F_CLAIRVOYANT,
        "optimal": _dp.F_BERNOULLI_OPTIMAL,
        "random": _dp.F_RANDOM,
        "greedy": _dp.F_GREEDY,
        "heuristic": _dp.F_HEURISTIC,
    },
}


@dataclass(frozen=True, eq=False)
class Solution:
    """Everything `solve` found for one configuration (and fixed sequence, if any).

    `values[arrivals][policy]` is (expected total reward, expected packed) of a trial
    from the initial state: arrivals "bernoulli" (the planner's model of `config`:
    Bernoulli(p_arrival), or its `planner_arrivals`, a probability or a schedule read
    step by step; policies optimal, random, greedy, heuristic) and, with a sequence,
    "fixed" (clairvoyant, optimal = the model-optimal policy played on the sequence,
    random, greedy, heuristic).
    """

    config: ConveyorConfig
    sequence: tuple[int, ...] | None
    space: StateSpace
    stages: tuple[np.ndarray, ...] = field(repr=False)
    """[horizon + 1] sorted index arrays: the reachable states of each stage."""
    policy: tuple[np.ndarray, ...] = field(repr=False)
    """[horizon] int16 arrays beside stages[t]: the Bernoulli-optimal joint action."""
    clairvoyant_policy: tuple[np.ndarray, ...] | None = field(repr=False)
    """Like `policy`, the clairvoyant optimum's for the sequence (None without one)."""
    values: dict
    greedy: RuleSettings
    """The greedy rule whose values were computed."""
    heuristic: RuleSettings
    """Likewise for the heuristic."""
    seconds: float
    v_star: tuple[np.ndarray, ...] | None = field(default=None, repr=False)
    """[horizon + 1] float64 arrays beside stages[t] (`solve(keep_values=True)`): V* of each
    reachable state, scored by delivery from its stage on, step costs left out."""

    @property
    def reachable_states(self) -> int:
        """Reachable (state, stage) pairs, stages 0 .. horizon."""
        return sum(len(block) for block in self.stages)

    def joint_action(self, state: ConveyorState, *, clairvoyant: bool = False) -> tuple[int, int]:
        """The optimal (robot, human) action indices in `state` at its time step."""
        table = self.clairvoyant_policy if clairvoyant else self.policy
        if table is None:
            raise ValueError("clairvoyant: this solution was computed without a fixed sequence")
        t = state.time_step
        pos = tabled_position(self.stages, t, self.space.index(state), self.config.horizon)
        joint = int(table[t][pos])
        width = self.config.n + 4
        return joint // width, joint % width

    def _position(self, state: ConveyorState) -> int:
        t = state.time_step
        if not 0 <= t <= self.config.horizon:
            raise ValueError(
                f"state.time_step: got {t}; allowed: 0 .. {self.config.horizon} (the horizon)"
            )
        idx = self.space.index(state)
        block = self.stages[t]
        pos = int(np.searchsorted(block, idx))
        if idx < 0 or pos >= len(block) or block[pos] != idx:
            raise ValueError("state: not reachable from the initial state at its time step")
        return pos

    def state_value(self, state: ConveyorState) -> float:
        """V*(state): the optimal expected reward from `state` to the horizon (its step
        costs included, the already packed boxes' later credit left out), under
        Bernoulli arrivals. Needs `solve(keep_values=True)`."""
        if self.v_star is None:
            raise ValueError("state_value: solve with keep_values=True to keep V*")
        remaining = self.config.horizon - state.time_step
        return float(self.v_star[state.time_step][self._position(state)]) - (
            self.config.step_cost * remaining
        )

    def action_value(self, model, state: ConveyorState, robot, human) -> float:
        """Q*(state, action) on the same scale as `state_value`: the expected reward of
        the step (scored by delivery) plus V* of where it leads. V*(s) - Q*(s, a) is the
        regret of playing a there; summed along a policy's trials it is, in expectation,
        that policy's gap below V*."""
        weights = _reward_weights(self.config)
        t = state.time_step
        total = 0.0
        for prob, successor, _ in model.transitions(state, robot, human):
            delivered = successor.packed - state.packed
            total += prob * (
                delivered * weights[t] - self.config.step_cost + self.state_value(successor)
            )
        return total


def estimated_table_states(config: ConveyorConfig) -> int:
    """The value table's length for `config`: every index of one stage, reachable or not."""
    space = build_space(config)
    return table_size(config.n, space.n_codes, space.human_locations, space.robot_locations)


def estimated_bytes(
    config: ConveyorConfig, sequence: bool = True, *, v_star_only: bool = False
) -> int:
    """An upper bound on what `solve` allocates for `config`: the two value tables (one
    row of 18, 8 or 2 float64 a state: with a fixed `sequence`, without, or V* only),
    the forward pass's two work arrays, and the stages with their policies (12 bytes a
    reachable state, counted as if every index were reachable at every stage)."""
    size = estimated_table_states(config)
    if v_star_only:
        n_cols = _dp.N_OPTIMAL_COLUMNS
    else:
        n_cols = _dp.N_COLUMNS if sequence else _dp.N_BERNOULLI_COLUMNS
    return size * (2 * 8 * n_cols + 4 + 8 + 12 * (config.horizon + 1))


def check_size(
    config: ConveyorConfig,
    max_bytes: int = MAX_SOLVE_BYTES,
    *,
    sequence: bool = True,
    v_star_only: bool = False,
) -> None:
    """Refuse, in one line naming n and the memory needed, a solve over `max_bytes`."""
    need = estimated_bytes(config, sequence, v_star_only=v_star_only)
    if need > max_bytes:
        raise ValueError(
            f"n: got {config.n} (horizon {config.horizon}), an exact solve needing up to "
            f"{need / 1e9:.2f} GB; allowed: at most {max_bytes / 1e9:.2f} GB (n <= 7 at "
            "horizon 30 by default); raise it with max_bytes (--max-memory-mb) to go further"
        )


def _reward_weights(config: ConveyorConfig) -> np.ndarray:
    """[horizon] reward of one delivery at step t + 1: delivery_reward * sum_{j>t} 1/j."""
    horizon = config.horizon
    tail = np.cumsum(1.0 / np.arange(horizon, 0, -1))[::-1]
    return config.delivery_reward * tail


def solve(
    config: ConveyorConfig,
    sequence=None,
    *,
    greedy: RuleSettings = SPEC_GREEDY,
    heuristic: RuleSettings = SPEC_HEURISTIC,
    max_bytes: int = MAX_SOLVE_BYTES,
    progress: Callable[[str, int, int], None] | None = None,
    v_star_only: bool = False,
    parallel: bool = False,
    keep_values: bool = False,
) -> Solution:
    """Dynamic programming over the reachable states of `config`'s horizon.

    The arrivals of the "bernoulli" values are `config`'s planner model: Bernoulli
    (p_arrival or `planner_arrivals`'s p), or a `planner_arrivals` schedule, whose p of
    step t + 1 the backward pass uses at stage t (the stage is the time step, so the
    state stays finite).

    `sequence`: a fixed arrival sequence (0/1 bits, step 1 first, at least horizon long)
    for the clairvoyant bound and the fixed-sequence values, or None. `greedy` and
    `heuristic` are the variants of the two rules evaluated (docs/scenario.md's by default).
    `progress(phase, done, total)` is called after every stage. `max_bytes` refuses a
    configuration whose `estimated_bytes` is larger. `v_star_only` computes V* (and its
    policy) alone: `values` then holds "bernoulli" "optimal" only. `parallel` runs the
    backward pass on numba's threads (`numba.set_num_threads`); the values are the same.
    `keep_values` keeps V* of every reachable state (`Solution.state_value`).
    """
    check_size(config, max_bytes, sequence=sequence is not None, v_star_only=v_star_only)
    bits = None
    if sequence is not None:
        bits = make_arrivals(list(sequence) if not isinstance(sequence, str) else sequence)
        if not isinstance(bits, FixedArrivals):
            raise ValueError(f"sequence: got {sequence!r}; allowed: a 0/1 sequence or None")
        bits = tuple(int(b) for b in bits.draw(config.horizon))
    tic = time.perf_counter()
    space = build_space(config)
    p = config.params()
    horizon = config.horizon
    s0 = encode(ConveyorState.initial(config.n, config.start), config.n)
    idx0 = state_index(s0, config.n, space.robot_locations, space.code_start, space.code_bits)
    tables = (space.robot_locations, space.code_start, space.code_tsr, space.code_bits)
    rules = (greedy.vector(), heuristic.vector())

    stamp = np.full(space.size, -1, dtype=np.int32)
    buffer = np.empty(space.size, dtype=np.int64)
    stages = [np.array([idx0], dtype=np.int64)]
    for t in range(horizon):
        stages.append(_dp.forward_stage(stages[t], t, p, *tables, stamp, buffer))
        if progress is not None:
            progress("forward", t + 1, horizon)
    del stamp, buffer

    weights = _reward_weights(config)
    if v_star_only:
        n_cols = _dp.N_OPTIMAL_COLUMNS
    else:
        n_cols = _dp.N_BERNOULLI_COLUMNS if bits is None else _dp.N_COLUMNS
    v_next = np.zeros((space.size, n_cols), dtype=np.float64)
    v_cur = np.zeros_like(v_next)
    policy = [None] * horizon
    clairvoyant = [None] * horizon
    v_star = [None] * horizon + [np.zeros(len(stages[horizon]))] if keep_values else None
    for done, t in enumerate(reversed(range(horizon)), start=1):
        block = stages[t]
        policy[t] = np.empty(len(block), dtype=np.int16)
        clairvoyant[t] = np.empty(len(block), dtype=np.int16)
        bit = -1 if bits is None else bits[t]
        if parallel:
            _dp.backward_stage_parallel(
                block, 16 * numba.get_num_threads(), t, p, *tables, weights[t], bit, *rules,
                v_next, v_cur, policy[t], clairvoyant[t],
            )  # fmt: skip
        else:
            _dp.backward_chunk(
                block, 0, len(block), t, p, *tables, weights[t], bit, *rules,
                v_next, v_cur, policy[t], clairvoyant[t],
            )  # fmt: skip
        if v_star is not None:
            v_star[t] = v_cur[block, _dp.B_OPTIMAL].copy()
        v_next, v_cur = v_cur, v_next
        if progress is not None:
            progress("backward", done, horizon)
    row = v_next[idx0]
    base = -config.step_cost * horizon
    modes = ("bernoulli",) if bits is None or v_star_only else ("bernoulli", "fixed")
    values = {
        mode: {
            name: (base + float(row[col]), float(row[col + 1]))
            for name, col in _COLUMNS[mode].items()
            if col < n_cols
        }
        for mode in modes
    }
    with_fixed = n_cols == _dp.N_COLUMNS
    return Solution(
        config=config,
        sequence=bits,
        space=space,
        stages=tuple(stages),
        policy=tuple(policy),
        clairvoyant_policy=tuple(clairvoyant) if with_fixed else None,
        values=values,
        greedy=greedy,
        heuristic=heuristic,
        seconds=time.perf_counter() - tic,
        v_star=tuple(v_star) if v_star is not None else None,
    )


@lru_cache(maxsize=2)
def cached_solve(
    config: ConveyorConfig,
    sequence: tuple[int, ...] | None,
    greedy: RuleSettings = SPEC_GREEDY,
    heuristic: RuleSettings = SPEC_HEURISTIC,
) -> Solution:
    """`solve`, kept for the last two questions asked in this process (a solution of
    n = 5 holds about 50 MB)."""
    return solve(config, sequence, greedy=greedy, heuristic=heuristic, max_bytes=2**62)


def default_sequence(config: ConveyorConfig) -> tuple[int, ...] | None:
    """The fixed sequence solved beside Bernoulli arrivals: the paper's, cut to the horizon
    (None if the horizon is longer)."""
    if config.horizon > len(PAPER_SEQUENCE):
        return None
    return tuple(int(c) for c in PAPER_SEQUENCE[: config.horizon])


def exact_values(
    config: ConveyorConfig,
    arrivals="paper",
    *,
    rules: str = "spec",
    progress: Callable[[str, int, int], None] | None = None,
    max_bytes: int | None = None,
    bound: bool = False,
) -> dict:
    """The exact figures for `config` under `arrivals`, as one JSON-ready dict.

    `bound`: for a configuration over `max_bytes` and a fixed sequence, return the
    clairvoyant bound alone (`clairvoyant.bound_values`: v_star and allocators None, a
    "bound" entry) instead of refusing it.

    `rules` names the variant of greedy and heuristic evaluated: "spec" or "boxpusher"
    (the allocators' presets).

    `arrivals`: "paper", "bernoulli", a 0/1 sequence, a schedule, or an arrival source.
    Keys: v_star (the optimal policy under the modelled arrivals: Bernoulli, or the
    schedule step by step), clairvoyant (the optimum knowing the fixed sequence in
    advance: the paper's when arrivals are Bernoulli or a schedule; None if the horizon
    is longer), allocators (name -> total_reward and
    packed under `arrivals`, "optimal" being the Bernoulli-optimal policy), and
    optimum: the figure an allocator's optimality gap is measured from under
    `arrivals` (v_star for Bernoulli or schedule arrivals, the clairvoyant bound for a
    fixed sequence; `optimality_gap` subtracts).
    """
    source = make_arrivals(arrivals, config.p_arrival)
    config = world_config(config, source)
    fixed = isinstance(source, FixedArrivals)
    if fixed:
        sequence = tuple(int(b) for b in source.draw(config.horizon))
    else:
        sequence = default_sequence(config)
    if rules not in RULE_PRESETS:
        raise ValueError(
            f"rules: got {rules!r}; allowed: {', '.join(repr(k) for k in RULE_PRESETS)}"
        )
    variants = RULE_PRESETS[rules]
    if needs_team_solver(config):
        limit = MAX_TEAM_BYTES if max_bytes is None else max_bytes
        return team_values(config, source, rules=rules, max_bytes=limit, progress=progress)
    max_bytes = MAX_SOLVE_BYTES if max_bytes is None else max_bytes
    if bound and fixed and estimated_bytes(config) > max_bytes:
        from .clairvoyant import bound_values

        return {**bound_values(config, arrivals, progress=progress), "rules": rules}
    check_size(config, max_bytes, sequence=sequence is not None)
    if progress is None:
        solution = cached_solve(config, sequence, variants["greedy"], variants["heuristic"])
    else:
        solution = solve(
            config,
            sequence,
            greedy=variants["greedy"],
            heuristic=variants["heuristic"],
            progress=progress,
            max_bytes=max_bytes,
        )
    values = solution.values
    mode = "fixed" if fixed else "bernoulli"

    def pair(v):
        return {"total_reward": v[0], "packed": v[1]}

    clair = values["fixed"]["clairvoyant"] if sequence is not None else None
    allocators = {
        name: pair(values[mode][name]) for name in ("optimal", "random", "greedy", "heuristic")
    }
    optimum = pair(clair) if fixed else pair(values["bernoulli"]["optimal"])
    return {
        "config": config.to_dict(),
        "arrivals": source.describe(),
        "rules": rules,
        "sequence": None if sequence is None else "".join(map(str, sequence)),
        "v_star": pair(values["bernoulli"]["optimal"]),
        "clairvoyant": None if clair is None else pair(clair),
        "optimum": optimum,
        "optimum_kind": "clairvoyant" if fixed else "v_star",
        "allocators": allocators,
        "reachable_states": solution.reachable_states,
        "seconds": solution.seconds,
    }


def world_config(config: ConveyorConfig, source) -> ConveyorConfig:
    """The configuration the exact solve models: the trial's own arrivals (the optimum
    knows the world; what a planner believes does not enter it). A Bernoulli process's p
    with no `planner_arrivals`; a schedule as the `planner_arrivals` the backward pass
    reads step by step; a fixed sequence with no `planner_arrivals`. Bursty and recorded
    streams are refused (their state is not finite to the solve, or not a model)."""
    if isinstance(source, BernoulliArrivals):
        return replace(config, p_arrival=source.p, planner_arrivals=None)
    if isinstance(source, ScheduleArrivals):
        source.check_horizon(config.horizon)
        return replace(config, planner_arrivals=source)
    if isinstance(source, FixedArrivals):
        return replace(config, planner_arrivals=None)
    raise ValueError(
        f"arrivals: got {source.describe()}; allowed: for the exact solve, bernoulli, a "
        "schedule or a fixed sequence (the other arrival processes are not solved exactly)"
    )


def optimality_gap(values: dict, total_reward: float) -> float:
    """How far `total_reward` (a mean over trials, or an exact value) is below the optimum
    of an `exact_values` dict."""
    return values["optimum"]["total_reward"] - total_reward
