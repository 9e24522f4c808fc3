"""The clairvoyant bound alone, over the states reachable under one fixed arrival sequence.

`solve` tables every state reachable under either arrival each step, densely over the
index space (positions x tiredness codes x 2^n belt bits), so that one pass serves
Bernoulli arrivals and every fixed sequence; that limits it to n <= 7. The optimum of a
policy that knows the whole arrival sequence in advance (the clairvoyant bound: no
online allocator can beat it on that sequence) needs only the states reachable under
that sequence, where the belt holds a subset of the boxes that arrived in the last n
steps; and it needs one value (and its packed) a state. So here each stage is a sorted
array of the reachable states' indices (`space.state_index`, an int64), found with a
hash set in the forward pass and looked up by binary search in the backward pass: the
memory is about 8 bytes per reachable (state, stage) pair plus 16 per state of two
stages, whatever the index space's size.

Successors come from `_successors.expand`, as in `_dp`, with the fixed arrival passed
to the kernel itself. The value equals `solve`'s clairvoyant
column (tests/exact/test_clairvoyant.py); docs/optimal.md has the figures at n = 9, 13.
"""

from __future__ import annotations

import resource
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numba
import numpy as np
from numba import njit, prange

from ..conveyor import ConveyorConfig, ConveyorState, make_arrivals
from ..conveyor.arrivals import FixedArrivals
from ..conveyor.state import encode
from ..conveyor.team import require_pair
from . import _dp, _successors
from ._hashing import EMPTY, grow, slot
from .checkpoint import Checkpoint
from .space import build_space, state_index
from .team import MAX_TEAM_BYTES, needs_team_solver, team_values

#: Largest memory (bytes) `clairvoyant_bound` accepts to hold by default (its stages'
#: keys, two stages' values and the forward pass's hash set, counted as it goes).
MAX_BOUND_BYTES = 8 * 1024**3

#: Relaxations `clairvoyant_bound(relax=...)` knows: each one's optimum is at least the
#: clairvoyant optimum, so it is still an upper bound on every online allocator.
RELAXATIONS = {
    "tireless": "the human never tires (max_tiredness 0: it never fails), and the time "
    "since rest, which then changes nothing, is dropped from the state. A tireless human "
    "can copy any policy of the tired one exactly: where the tired human would fail with "
    "probability q, play with probability q an action that does nothing (putdown away "
    "from the drop or empty-handed, else pickup), which is all a failure does; so its "
    "optimum is at least the tired human's.",
}


@dataclass(frozen=True)
class ClairvoyantBound:
    """The clairvoyant optimum of one configuration on one fixed sequence."""

    total_reward: float
    packed: float
    """Expected packed of the clairvoyant policy (ties: the lowest joint action)."""
    sequence: tuple[int, ...]
    relax: str | None
    """None: the exact clairvoyant optimum; else the relaxation's (`RELAXATIONS`)."""
    reachable_states: int
    """Reachable (state, stage) pairs, stages 0 .. horizon."""
    largest_stage: int
    cpu_seconds: float
    seconds: float
    peak_bytes: int
    """The process's resident peak after the solve (Linux `ru_maxrss`)."""


@njit(cache=True, nogil=True)
def forward_fixed(block, t, p, r_locs, code_start, code_tsr, code_bits, arrival, lump, log2_room):
    """Indices reachable from the states `block` of stage t under any joint action and the
    fixed `arrival` (0/1) at step t + 1; returned sorted. `log2_room`: the hash set's
    initial size, as a power of two (it doubles when half full)."""
    n = np.int64(p[0])
    x = _successors.workspace(n, p)
    n_codes = code_bits.shape[0]
    shift = 64 - log2_room
    table = np.full(np.int64(1) << log2_room, EMPTY, dtype=np.int64)
    key = x.key
    found = 0
    for b in range(block.shape[0]):
        _, n_h, n_r = _successors.expand(
            block[b], t, p, r_locs, code_start, code_tsr, code_bits, arrival, x
        )
        for g in range(n_h * n_r):
            k = _lump(key[g], n, r_locs, n_codes, lump)
            mask = table.shape[0] - 1
            h = slot(k, shift)
            while table[h] != EMPTY and table[h] != k:
                h = (h + 1) & mask
            if table[h] == EMPTY:
                table[h] = k
                found += 1
                if 2 * found > table.shape[0]:
                    table = grow(table, shift)
                    shift -= 1
    result = np.empty(found, dtype=np.int64)
    j = 0
    for key in table:
        if key != EMPTY:
            result[j] = key
            j += 1
    result.sort()
    return result


@njit(cache=True, inline="always")
def _lump(k, n, r_locs, n_codes, lump):
    """With `lump`, index k with its tiredness code replaced by 0 (see `RELAXATIONS`)."""
    if not lump:
        return k
    low = np.int64(2 * r_locs) << n
    return (k // low // n_codes * n_codes) * low + k % low


@njit(cache=True)
def _find(keys, k):
    """The position of `k` in the sorted `keys` (it must be there)."""
    lo = 0
    hi = keys.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if keys[mid] < k:
            lo = mid + 1
        else:
            hi = mid
    if lo == keys.shape[0] or keys[lo] != k:
        raise ValueError("a successor is not in the next stage")
    return lo


@njit(cache=True)
def backward_fixed(
    block, lo, hi, next_keys, t, p, r_locs, code_start, code_tsr, code_bits, weight, arrival,
    lump, v_next, v_cur,
):  # fmt: skip
    """v_cur[b] = (clairvoyant value, its packed) of block[b], lo <= b < hi, from v_next
    (beside next_keys, stage t + 1). The value is the maximum over joint actions of the
    expected delivery reward (`weight` a box delivered at step t + 1) plus next value."""
    n = np.int64(p[0])
    width = n + 4
    x = _successors.workspace(n, p)
    n_codes = code_bits.shape[0]
    max_h = width * (n + 1)
    max_r = width * n
    w = np.zeros(max_h * max_r * 2, dtype=np.float64)
    q = np.zeros(width * width, dtype=np.float64)
    r_val = np.zeros((2, max_h), dtype=np.float64)
    hv = np.zeros(max_h, dtype=np.float64)
    rv = np.zeros(max_r, dtype=np.float64)
    out = np.zeros(2, dtype=np.float64)
    key, packed = x.key, x.packed
    for b in range(lo, hi):
        slot, n_h, n_r = _successors.expand(
            block[b], t, p, r_locs, code_start, code_tsr, code_bits, arrival, x
        )
        for g in range(n_h * n_r):
            j = _find(next_keys, _lump(key[g], n, r_locs, n_codes, lump))
            d = np.float64(packed[g])
            w[2 * g] = d * weight + v_next[j, 0]
            w[2 * g + 1] = d + v_next[j, 1]
        _successors.joint_values(x, slot, n_h, n_r, w, 2, 0, -1, r_val, q, q)
        best = _dp._argmax(q)
        _successors.human_dist(x, slot, best % width, n_h, hv)
        _successors.robot_dist(x, best // width, n_r, rv)
        _dp._expect(w, n_r, 2, hv, rv, n_h, 0, 2, out)
        v_cur[b, 0] = q[best]
        v_cur[b, 1] = out[1]


@njit(cache=True, parallel=True)
def backward_fixed_parallel(
    block, chunks, next_keys, t, p, r_locs, code_start, code_tsr, code_bits, weight, arrival,
    lump, v_next, v_cur,
):  # fmt: skip
    """`backward_fixed` over block, split in `chunks` pieces run on numba's threads."""
    size = block.shape[0]
    for c in prange(chunks):
        backward_fixed(
            block, c * size // chunks, (c + 1) * size // chunks, next_keys, t, p, r_locs,
            code_start, code_tsr, code_bits, weight, arrival, lump, v_next, v_cur,
        )  # fmt: skip


def _check_memory(config: ConveyorConfig, stages: list[np.ndarray], max_bytes: int) -> None:
    """Refuse, in one line, stages that hold more than `max_bytes` with the room the rest
    of the solve takes (two stages' values and the forward pass's hash sets and merge)."""
    need = sum(stage.nbytes for stage in stages[1:]) + 48 * max(len(b) for b in stages)
    if need > max_bytes:
        raise ValueError(
            f"n: got {config.n} (horizon {config.horizon}), a clairvoyant bound holding "
            f"over {need / 1e9:.2f} GB by stage {len(stages) - 1} ({len(stages[-1]):,} "
            f"states); allowed: at most {max_bytes / 1e9:.2f} GB; raise it with max_bytes "
            "(--max-memory-mb)"
        )


def _forward(block, t, p, tables, arrival, lump, parallel) -> np.ndarray:
    """The next stage's sorted keys; with `parallel`, the block is split among as many
    threads as numba has (`forward_fixed` runs without the GIL), each collecting its own
    successors, merged by one sort."""
    threads = numba.get_num_threads() if parallel else 1
    parts = np.array_split(block, min(threads, len(block)))

    def successors(part):
        room = max(10, int(np.ceil(np.log2(max(2 * len(part), 1)))) + 1)
        return forward_fixed(part, t, p, *tables, arrival, lump, room)

    if len(parts) == 1:
        return successors(parts[0])
    with ThreadPoolExecutor(len(parts), thread_name_prefix="bound") as pool:
        found = list(pool.map(successors, parts))
    return np.unique(np.concatenate(found))


def fixed_bits(config: ConveyorConfig, sequence) -> tuple[int, ...]:
    """The first `horizon` bits of a fixed arrival sequence ("paper", "boxpusher", a 0/1
    string or sequence); a one-line error for anything else."""
    if sequence is None:
        raise ValueError("sequence: got None; allowed: a fixed 0/1 sequence or its name")
    source = make_arrivals(list(sequence) if not isinstance(sequence, str) else sequence)
    if not isinstance(source, FixedArrivals):
        raise ValueError(f"sequence: got {sequence!r}; allowed: a fixed 0/1 sequence or its name")
    return tuple(int(b) for b in source.draw(config.horizon))


def clairvoyant_bound(
    config: ConveyorConfig,
    sequence="paper",
    *,
    max_bytes: int = MAX_BOUND_BYTES,
    parallel: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    relax: str | None = None,
    checkpoint: str | Path | None = None,
) -> ClairvoyantBound:
    """The clairvoyant optimum of `config` on the fixed `sequence`: the best expected total
    reward of any policy that knows every arrival in advance, an upper bound on every
    online allocator's on that sequence (V*'s policy included).

    `max_bytes` refuses, in one line, a solve whose stages and tables grow past it (it is
    checked after every forward stage). `parallel` runs both passes on as many threads
    as numba has. `progress(phase, done, total)` is called after every stage. `relax` names
    one of `RELAXATIONS` to solve instead: a looser upper bound over fewer states.
    `checkpoint` is a folder where every stage is written as it is done (`Checkpoint`),
    so that a solve stopped anywhere resumes there: a large one may take hours.
    """
    require_pair(config, "the clairvoyant bound")  # its state index is a pair's yet
    bits = fixed_bits(config, sequence)
    if relax not in (None, *RELAXATIONS):
        raise ValueError(
            f"relax: got {relax!r}; allowed: None, {', '.join(map(repr, RELAXATIONS))}"
        )
    lump = relax == "tireless"
    if lump:
        config = replace(config, max_tiredness=0.0)
    tic, cpu = time.perf_counter(), time.process_time()
    space = build_space(config)
    p = config.params()
    horizon = config.horizon
    s0 = encode(ConveyorState.initial(config.n, config.start), config.n)
    tables = (space.robot_locations, space.code_start, space.code_tsr, space.code_bits)
    saved = None if checkpoint is None else Checkpoint(checkpoint, config, bits, relax)
    stages = [np.array([state_index(s0, config.n, tables[0], space.code_start, space.code_bits)])]
    if saved is not None:
        stages += saved.forward_stages(horizon)
        _check_memory(config, stages, max_bytes)
    for t in range(len(stages) - 1, horizon):
        stages.append(_forward(stages[t], t, p, tables, bits[t], lump, parallel))
        _check_memory(config, stages, max_bytes)
        if saved is not None:
            saved.keep("forward", t + 1, stages[-1])
        if progress is not None:
            progress("forward", t + 1, horizon)
    weights = config.delivery_reward * np.cumsum(1.0 / np.arange(horizon, 0, -1))[::-1]
    start, v_next = horizon, np.zeros((len(stages[horizon]), 2))
    if saved is not None:
        start, v_next = saved.backward_start([len(stage) for stage in stages], v_next)
    for t in reversed(range(start)):
        block = stages[t]
        v_cur = np.empty((len(block), 2))
        args = (stages[t + 1], t, p, *tables, weights[t], bits[t], lump, v_next, v_cur)
        if parallel:
            backward_fixed_parallel(block, 16 * numba.get_num_threads(), *args)
        else:
            backward_fixed(block, 0, len(block), *args)
        v_next = v_cur
        if saved is not None:
            saved.keep("backward", t, v_cur)
        if progress is not None:
            progress("backward", horizon - t, horizon)
    return ClairvoyantBound(
        total_reward=-config.step_cost * horizon + float(v_next[0, 0]),
        packed=float(v_next[0, 1]),
        sequence=bits,
        relax=relax,
        reachable_states=sum(len(b) for b in stages),
        largest_stage=max(len(b) for b in stages),
        cpu_seconds=time.process_time() - cpu,
        seconds=time.perf_counter() - tic,
        peak_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
    )


def bound_values(
    config: ConveyorConfig,
    arrivals="paper",
    *,
    relax: str | None = None,
    max_bytes: int | None = None,
    parallel: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    checkpoint: str | Path | None = None,
) -> dict:
    """`clairvoyant_bound` as a JSON-ready dict shaped like `exact_values`'s: v_star,
    clairvoyant and allocators are None (not computed), "bound" holds the figures, and
    "optimum" the bound (optimum_kind "clairvoyant", or "relaxed" with `relax`)."""
    if not isinstance(make_arrivals(arrivals, config.p_arrival), FixedArrivals):
        raise ValueError(
            f'arrivals: got {arrivals!r}; allowed: a fixed sequence ("paper", '
            '"boxpusher", 0/1) for the clairvoyant bound, which bounds nothing under '
            "Bernoulli arrivals"
        )
    if needs_team_solver(config):
        if relax is not None or checkpoint is not None:
            raise ValueError(
                "relax, checkpoint: allowed for a pair only; a team's bound is solved in "
                "one run, exactly"
            )
        source = make_arrivals(arrivals, config.p_arrival)
        return team_values(
            replace(config, planner_arrivals=None), source, bound=True, parallel=parallel,
            max_bytes=MAX_TEAM_BYTES if max_bytes is None else max_bytes, progress=progress,
        )  # fmt: skip
    max_bytes = MAX_BOUND_BYTES if max_bytes is None else max_bytes
    b = clairvoyant_bound(
        config, arrivals, relax=relax, max_bytes=max_bytes, parallel=parallel,
        progress=progress, checkpoint=checkpoint,
    )  # fmt: skip
    pair = {"total_reward": b.total_reward, "packed": b.packed}
    return {
        "config": config.to_dict(),
        "arrivals": make_arrivals(arrivals).describe(),
        "rules": None,
        "sequence": "".join(map(str, b.sequence)),
        "v_star": None,
        "clairvoyant": None if relax else pair,
        "optimum": pair,
        "optimum_kind": "relaxed" if relax else "clairvoyant",
        "allocators": None,
        "bound": {
            **pair,
            "relax": relax,
            "what": RELAXATIONS[relax]
            if relax
            else "the clairvoyant optimum: the best "
            "expected total reward knowing the whole arrival sequence in advance",
            "largest_stage": b.largest_stage,
            "cpu_seconds": b.cpu_seconds,
            "peak_bytes": b.peak_bytes,
        },
        "reachable_states": b.reachable_states,
        "seconds": b.seconds,
    }
