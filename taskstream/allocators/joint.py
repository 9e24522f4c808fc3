"""The joint search: the allocator to pick for a real cell (docs/joint.md).

A tree search made for allocating one joint action each step: the human's action and
then the robot's as two levels of the tree, each delivery scored when it happens so that
values are the trial's own undiscounted return, PUCT with Algorithm 1 as the prior,
values normalised per choice, and a transposition table that outlives the decision, so
the next decision starts from what this one learnt. The compiled loop is
`joint_search`; this module holds the settings, the budget and the table's memory.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..conveyor import ConveyorModel, ConveyorState
from . import joint_search as js
from .base import Allocator
from .joint_table import JointTable
from .rules import SPEC_HEURISTIC, RuleSettings

ROLLOUTS = {"random": js.ROLLOUT_RANDOM, "heuristic": js.ROLLOUT_RULE}
SELECTIONS = {"puct": js.SELECT_PUCT, "ucb": js.SELECT_UCB}
BACKUPS = {"mean": js.BACKUP_MEAN, "max": js.BACKUP_MAX}
ARMS = {"useful": js.ARMS_USEFUL, "legal": js.ARMS_LEGAL, "all": js.ARMS_ALL}
#: A timed search reads the clock at least this often (seconds of iterations a chunk).
CHUNK_SECONDS = 0.001


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def _is_real(value) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


@dataclass(frozen=True)
class JointConfig:
    """Settings of the joint search; validated here, read by the compiled loop as a vector."""

    iterations: int | None = None
    time_limit: float | None = None
    exploration: float = 1.0
    prior_weight: float = 0.5
    fpu: float = 0.5
    min_range: float = 1.0
    rollout: str = "heuristic"
    rollout_depth: int = 1000
    arms: str = "useful"
    rest_threshold: float = 3.0
    reuse: bool = True
    max_memory_mb: float = 512.0
    outcomes: float = 0.0
    outcome_power: float = 0.5
    backup: str = "mean"
    max_visits: int = 4
    selection: str = "puct"
    discount: float = 1.0

    def __post_init__(self) -> None:
        if self.iterations is None and self.time_limit is None:
            raise ValueError("iterations / time_limit: give one of them (a budget per decision)")
        if self.iterations is not None and self.time_limit is not None:
            raise ValueError("iterations / time_limit: give only one of them")
        if self.iterations is not None and not (_is_int(self.iterations) and self.iterations >= 1):
            raise ValueError(f"iterations: got {self.iterations!r}; allowed: an integer >= 1")
        if self.time_limit is not None and not (
            _is_real(self.time_limit) and 0 < self.time_limit < math.inf
        ):
            raise ValueError(f"time_limit: got {self.time_limit!r}; allowed: seconds > 0")
        for name in ("exploration", "min_range"):
            value = getattr(self, name)
            if not (_is_real(value) and 0 <= value < math.inf):
                raise ValueError(f"{name}: got {value!r}; allowed: a number >= 0")
        for name in ("prior_weight", "fpu"):
            value = getattr(self, name)
            if not (_is_real(value) and 0 <= value <= 1):
                raise ValueError(f"{name}: got {value!r}; allowed: a number from 0 to 1")
        if self.rollout not in ROLLOUTS:
            raise ValueError(
                f"rollout: got {self.rollout!r}; allowed: {', '.join(map(repr, ROLLOUTS))}"
            )
        if self.arms not in ARMS:
            raise ValueError(f"arms: got {self.arms!r}; allowed: {', '.join(map(repr, ARMS))}")
        if not (_is_int(self.rollout_depth) and self.rollout_depth >= 0):
            raise ValueError(f"rollout_depth: got {self.rollout_depth!r}; allowed: an integer >= 0")
        if not _is_real(self.rest_threshold):
            raise ValueError(f"rest_threshold: got {self.rest_threshold!r}; allowed: a number")
        if not isinstance(self.reuse, (bool, np.bool_)):
            raise ValueError(f"reuse: got {self.reuse!r}; allowed: true or false")
        if not (_is_real(self.max_memory_mb) and 1 <= self.max_memory_mb < math.inf):
            raise ValueError(
                f"max_memory_mb: got {self.max_memory_mb!r}; allowed: a number of MiB >= 1"
            )

    def rule(self) -> RuleSettings:
        """The prior's and the rollouts' policy: Algorithm 1 with this rest threshold."""
        return RuleSettings(
            target=SPEC_HEURISTIC.target,
            entry_box=SPEC_HEURISTIC.entry_box,
            robot_seeks_box=SPEC_HEURISTIC.robot_seeks_box,
            robot_fallback=SPEC_HEURISTIC.robot_fallback,
            rest_threshold=self.rest_threshold,
        )

    def vector(self, horizon: int) -> np.ndarray:
        opts = np.zeros(js.N_OPTS, dtype=np.float64)
        opts[js.J_EXPLORATION] = self.exploration
        opts[js.J_PRIOR_WEIGHT] = self.prior_weight
        opts[js.J_FPU] = self.fpu
        opts[js.J_MIN_RANGE] = self.min_range
        opts[js.J_ROLLOUT] = ROLLOUTS[self.rollout]
        opts[js.J_ROLLOUT_DEPTH] = self.rollout_depth
        opts[js.J_HORIZON] = horizon
        opts[js.J_ARMS] = ARMS[self.arms]
        opts[js.J_OUTCOMES] = self.outcomes
        opts[js.J_OUTCOME_POWER] = self.outcome_power
        opts[js.J_BACKUP] = BACKUPS[self.backup]
        opts[js.J_MAX_VISITS] = self.max_visits
        opts[js.J_SELECTION] = SELECTIONS[self.selection]
        opts[js.J_DISCOUNT] = self.discount
        return opts


@dataclass(frozen=True)
class JointStats:
    """Why the search chose what it chose."""

    iterations: int
    seconds: float
    nodes: int
    reused_visits: int
    """Visits the root already had when the decision started (kept from earlier ones)."""
    best: tuple[tuple[str, str, int, float], ...]
    """(robot, human, visits, mean return to go by delivery) of the root's most visited
    joint actions, most visited first."""


class JointAllocator(Allocator):
    """Two-level PUCT search over the human's and then the robot's action, with a
    transposition table kept across decisions (docs/joint.md)."""

    name = "joint"
    OPTION_HELP = {
        "iterations": "budget per decision in iterations (reproducible); 2000 when neither "
        "budget is given",
        "time_limit": "budget per decision in seconds (instead of iterations)",
        "exploration": "PUCT's constant c, on values normalised to [0, 1] per choice",
        "prior_weight": "share of the prior on Algorithm 1's action (the rest spread evenly)",
        "fpu": "normalised value an untried action counts (0: trust the prior, 1: try all)",
        "min_range": "smallest range of values (reward units) a choice normalises by",
        "rollout": "leaf values from 'heuristic' (Algorithm 1) or 'random' rollouts",
        "rollout_depth": "most steps a rollout takes (it stops at the horizon anyway)",
        "arms": "actions searched: 'useful' (the action masks), 'legal' or 'all'",
        "rest_threshold": "the prior's and rollouts' human rests at this tiredness",
        "reuse": "keep the table across decisions (the next root is usually in it)",
        "max_memory_mb": "the table's memory limit; full, it stops growing, never fails",
    }

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        iterations: int | None = None,
        time_limit: float | None = None,
        exploration: float = 1.0,
        prior_weight: float = 0.5,
        fpu: float = 0.5,
        min_range: float = 1.0,
        rollout: str = "heuristic",
        rollout_depth: int = 1000,
        arms: str = "useful",
        rest_threshold: float = 3.0,
        reuse: bool = True,
        max_memory_mb: float = 512.0,
        outcomes: float = 0.0,
        outcome_power: float = 0.5,
        backup: str = "mean",
        max_visits: int = 4,
        selection: str = "puct",
        discount: float = 1.0,
    ) -> None:
        if iterations is None and time_limit is None:
            iterations = 2000
        self.settings = JointConfig(
            iterations=iterations,
            time_limit=time_limit,
            exploration=exploration,
            prior_weight=prior_weight,
            fpu=fpu,
            min_range=min_range,
            rollout=rollout,
            rollout_depth=rollout_depth,
            arms=arms,
            rest_threshold=rest_threshold,
            reuse=reuse,
            max_memory_mb=max_memory_mb,
            outcomes=outcomes,
            outcome_power=outcome_power,
            backup=backup,
            max_visits=max_visits,
            selection=selection,
            discount=discount,
        )
        self.horizon = model.config.horizon
        self.opts = self.settings.vector(self.horizon)
        self.rule = self.settings.rule().vector()
        self.tail = js.harmonic_tail(self.horizon)
        self.table = JointTable(model.n_actions, 4 * (iterations or 4096))
        self._node_bytes = self.table.nbytes / self.table.capacity
        self._finishing = 0.0002
        """Seconds that choosing and reporting take after a timed search (smoothed)."""
        self.last: JointStats | None = None
        super().__init__(model, seed)
        self._warm_up()

    @property
    def max_nodes(self) -> int:
        return max(64, int(self.settings.max_memory_mb * 2**20 / self._node_bytes))

    def _warm_up(self) -> None:
        """Compile (or load from Numba's cache) now, so no decision's budget is spent
        compiling; draws nothing from `self.rng`."""
        rng, self.rng = self.rng, np.random.default_rng(0)
        try:
            root = self._root(self.model.encode(self.model.initial_state()))
            self._run(root, 2)
            self._choose(root)
        finally:
            self.rng = rng
            self.table.clear()

    def __repr__(self) -> str:
        s = self.settings
        budget = f"iterations={s.iterations}" if s.iterations else f"time_limit={s.time_limit}"
        return f"JointAllocator(n={self.model.n}, {budget})"

    def reset(self, seed: int | None = None) -> None:
        super().reset(seed)
        self.salt = int(self.rng.integers(0, 2**62))
        """Seeds the hashed outcomes of widened edges (`outcomes` > 0)."""
        if hasattr(self, "table"):
            self.table.clear()
        self.decisions = 0
        """Decisions since the last reset."""
        self.iterations_done = 0
        """Search iterations summed over those decisions."""

    def act(self, state: ConveyorState) -> tuple[int, int]:
        start = time.perf_counter()  # a time budget counts from the call
        return self.search(self.model.encode(state), start)

    def search(self, row: np.ndarray, start: float | None = None) -> tuple[int, int]:
        """Search from a kernel state row; return (robot, human) action indices."""
        s = self.settings
        start = time.perf_counter() if start is None else start
        table = self.table
        if not s.reuse or table.free() < table.capacity // 4:
            table.clear()
        root = self._root(row)
        reused = int(table.node_visits[root])
        done = 0
        if int(row[js.TIME_STEP]) < self.horizon:
            if s.iterations is not None:
                self._make_room(s.iterations)
                self._run(root, s.iterations)
                done = s.iterations
            else:
                deadline = start + s.time_limit - self._finishing
                chunk = 16
                while True:
                    self._make_room(chunk)
                    tic = time.perf_counter()
                    self._run(root, chunk)
                    done += chunk
                    now = time.perf_counter()
                    left = deadline - now
                    if left <= 0:
                        break
                    rate = chunk / max(now - tic, 1e-9)
                    chunk = int(max(4, min(rate * left, rate * CHUNK_SECONDS)))
        searched = time.perf_counter()
        robot, human = self._choose(root)
        self.last = self._stats(root, done, reused, time.perf_counter() - start)
        if s.time_limit is not None:
            spent = time.perf_counter() - searched
            self._finishing = min(0.8 * self._finishing + 0.2 * spent, s.time_limit / 4)
        self.decisions += 1
        self.iterations_done += done
        return robot, human

    def _make_room(self, iterations: int) -> None:
        """Grow the table so that `iterations` more fit, up to the memory limit."""
        table = self.table
        need = max(table.n_nodes, table.n_blocks) + 2 * iterations + 64
        if need > table.capacity and table.capacity < self.max_nodes:
            table.grow(min(self.max_nodes, max(need, 2 * table.capacity)))

    def _root(self, row: np.ndarray) -> int:
        t = self.table
        self._make_room(1)
        return int(
            js.root_node(
                t.keys, t.index, t.counts, t.node_visits, t.prior, t.arm_visits, t.arm_value,
                t.arm_block, row, self.model.params, self.rule, self.rng,
            )
        )  # fmt: skip

    def _run(self, root: int, iterations: int) -> None:
        t = self.table
        js.run_iterations(
            t.keys, t.index, t.counts, t.node_visits, t.prior, t.arm_visits, t.arm_value,
            t.arm_block, t.block_visits, t.block_value, root, self.model.params, iterations,
            self.opts, self.rule, self.tail, self.salt, self.rng,
        )  # fmt: skip

    def _choose(self, root: int) -> tuple[int, int]:
        t = self.table
        robot, human = js.best_joint(
            root, t.prior, t.arm_visits, t.arm_value, t.arm_block, t.block_visits, t.block_value
        )
        return int(robot), int(human)

    def _stats(self, root: int, iterations: int, reused: int, seconds: float, top: int = 5):
        t = self.table
        names = self.model.action_names
        rows = []
        for human in range(self.model.n_actions):
            block = int(t.arm_block[root, human])
            if block < 0:
                continue
            for robot in range(self.model.n_actions):
                visits = int(t.block_visits[block, robot])
                if visits:
                    mean = float(t.block_value[block, robot] / visits)
                    rows.append((names[robot], names[human], visits, mean))
        rows.sort(key=lambda r: (-r[2], -r[3]))
        return JointStats(
            iterations=iterations,
            seconds=seconds,
            nodes=t.n_nodes,
            reused_visits=reused,
            best=tuple(rows[:top]),
        )
