"""The paper's allocator: Monte-Carlo Tree Search with UCB1 over joint actions.

Stochastic outcomes are handled by sampling successors through the model; each
distinct successor of an edge becomes its own node. Leaves are valued by a
discounted rollout of random or heuristic (Algorithm 1) actions. The budget is
a number of iterations (reproducible: the same seed gives the same decisions)
or a wall-clock time limit per decision.

A team (docs/teams.md) is searched the same way over its (n + 4)^(K + M) joint actions
(`team_search.py`).

`preset="boxpusher"` is the search as the paper's code runs it (docs/scenario.md): a
one-level UCB1 bandit over the root's legal joint actions, each pull scored by one
undiscounted 20-step rollout after the sampled successor, unpulled arms competing
through a 0.1 floor, the decision by mean, 5,000 pulls. Each of those is an option
of its own, so any one can be switched off.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ...conveyor import ConveyorModel
from ..base import SearchingAllocator
from ..checks import check_budget, is_int, is_real
from ..rules.choice import BOXPUSHER_HEURISTIC, SPEC_HEURISTIC, RuleSettings, changed_options
from ..rules.heuristic import RULE_OPTION_HELP
from . import search as search
from .search import best_root_action, init_tree, run_iterations
from .team_search import best_team_root_action, run_team_iterations
from .tree import N_ORDER_OFFSET, ROOT, SearchTree

ROLLOUTS = {"random": search.ROLLOUT_RANDOM, "heuristic": search.ROLLOUT_HEURISTIC}
#: Which untried joint action a node expands first: the rollout policy's own action
#: ("rollout"), or the next one of a random permutation ("random").
EXPANSIONS = ("rollout", "random")
DECISIONS = {"visits": search.DECIDE_VISITS, "mean": search.DECIDE_MEAN}
#: A timed search reads the clock at least this often (seconds of iterations a chunk).
CHUNK_SECONDS = 0.001
#: The most joint actions a team's search indexes (its arm order's arithmetic stays in
#: int64 below it); 3 humans and 3 robots at n = 13 have 17^6, about 24 million.
MOST_TEAM_ARMS = 2**31


@dataclass(frozen=True)
class MctsConfig:
    """Settings of the search; docs/scenario.md's defaults."""

    rollout: str = "random"
    iterations: int | None = None
    time_limit: float | None = None
    exploration: float = 10.0
    max_depth: int = 20
    discount: float = 0.85
    rollout_depth: int = 20
    rest_threshold: float = 3.0
    expand_first: str = "rollout"
    widening: float = 0.0
    legal_only: bool = False
    root_reward: bool = True
    unpulled_floor: float = 0.0
    decision: str = "visits"
    entry_box: bool = False
    robot_seeks_box: bool = True
    robot_fallback: str = "random_cell"

    def __post_init__(self) -> None:
        if self.rollout not in ROLLOUTS:
            raise ValueError(
                f"rollout: got {self.rollout!r}; allowed: {', '.join(repr(r) for r in ROLLOUTS)}"
            )
        check_budget(self.iterations, self.time_limit)
        if not (is_real(self.exploration) and self.exploration >= 0):
            raise ValueError(f"exploration: got {self.exploration!r}; allowed: a number >= 0")
        if not (is_int(self.max_depth) and self.max_depth >= 1):
            raise ValueError(f"max_depth: got {self.max_depth!r}; allowed: an integer >= 1")
        if not (is_real(self.discount) and 0 <= self.discount <= 1):
            raise ValueError(f"discount: got {self.discount!r}; allowed: a number from 0 to 1")
        if not (is_int(self.rollout_depth) and self.rollout_depth >= 0):
            raise ValueError(f"rollout_depth: got {self.rollout_depth!r}; allowed: an integer >= 0")
        if self.expand_first not in EXPANSIONS:
            raise ValueError(
                f"expand_first: got {self.expand_first!r}; allowed: "
                f"{', '.join(repr(e) for e in EXPANSIONS)}"
            )
        if not (is_real(self.widening) and 0 <= self.widening <= 1):
            raise ValueError(
                f"widening: got {self.widening!r}; allowed: a number from 0 (plain UCB1) to 1"
            )
        for name in ("legal_only", "root_reward"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name}: got {getattr(self, name)!r}; allowed: true or false")
        if not (is_real(self.unpulled_floor) and 0 <= self.unpulled_floor < math.inf):
            raise ValueError(
                f"unpulled_floor: got {self.unpulled_floor!r}; allowed: 0 (every arm tried "
                "first) or a number > 0"
            )
        if self.decision not in DECISIONS:
            raise ValueError(
                f"decision: got {self.decision!r}; allowed: {', '.join(repr(d) for d in DECISIONS)}"
            )
        if not is_real(self.rest_threshold):
            raise ValueError(f"rest_threshold: got {self.rest_threshold!r}; allowed: a number")
        self.rollout_rule()  # checks the rollout policy's options

    def rollout_rule(self) -> RuleSettings:
        """The heuristic rollouts' rule: Algorithm 1 with this search's rule options."""
        return RuleSettings(
            target=SPEC_HEURISTIC.target,
            entry_box=self.entry_box,
            robot_seeks_box=self.robot_seeks_box,
            robot_fallback=self.robot_fallback,
            rest_threshold=self.rest_threshold,
        )

    def vector(self) -> np.ndarray:
        """The settings as the compiled search reads them (`search.O_*`)."""
        opts = np.zeros(search.N_OPTS, dtype=np.float64)
        opts[search.O_EXPLORATION] = self.exploration
        opts[search.O_MAX_DEPTH] = self.max_depth
        opts[search.O_DISCOUNT] = self.discount
        opts[search.O_ROLLOUT] = ROLLOUTS[self.rollout]
        opts[search.O_ROLLOUT_DEPTH] = self.rollout_depth
        # Under a floor, arms are tried in their listed order, none first.
        opts[search.O_ROLLOUT_FIRST] = self.expand_first == "rollout" and not self.floored
        opts[search.O_WIDENING] = self.widening
        opts[search.O_LEGAL_ONLY] = self.legal_only
        opts[search.O_ROOT_REWARD] = self.root_reward
        opts[search.O_UNPULLED_FLOOR] = self.unpulled_floor
        opts[search.O_DECISION] = DECISIONS[self.decision]
        return opts

    @property
    def floored(self) -> bool:
        return self.unpulled_floor > 0


@dataclass(frozen=True)
class RootStats:
    """Why the search chose what it chose: the root's most visited joint actions."""

    iterations: int
    seconds: float
    nodes: int
    best: tuple[tuple[str, str, int, float], ...]
    """(robot action, human action, visits, mean discounted return), most visited first;
    for a team, (every agent's action in the joint action's order, visits, mean)."""


class MctsAllocator(SearchingAllocator):
    """UCB1 tree search over the (n + 4)^2 joint actions (docs/scenario.md, "The paper's
    allocators"), or a team's (n + 4)^(K + M); `preset="boxpusher"` is the authors'
    one-level bandit."""

    name = "mcts"
    teams = True
    OPTION_HELP = {
        "rollout": "leaf values from 'random' or 'heuristic' (Algorithm 1) rollouts",
        "iterations": "budget per decision in iterations (reproducible); 1000 when neither "
        "budget is given",
        "time_limit": "budget per decision in seconds (instead of iterations)",
        "exploration": "UCB1's exploration constant c",
        "max_depth": "deepest tree node, in steps below the root",
        "discount": "discount of rewards along the tree and the rollouts",
        "rollout_depth": "steps of one rollout",
        "rest_threshold": "heuristic rollouts rest the human at this tiredness",
        "expand_first": "a node's first new action: 'rollout' (the rollout policy's) or 'random'",
        "widening": "progressive widening exponent: a node visited N times has "
        "ceil((N+1)^w) actions; 0 = plain UCB1, every action tried",
        "legal_only": "search and sample only legal actions: pickup and putdown only where "
        "they would succeed (the authors' code)",
        "root_reward": "count the root step's own reward in the values (false in the "
        "authors' code)",
        "unpulled_floor": "0: every arm is tried before UCB1 compares them; > 0 (the "
        "authors' 0.1): all arms compete at once, an unpulled one counting this many "
        "visits, in their listed order",
        "decision": "play the root's most visited arm ('visits') or the highest mean "
        "('mean', the authors')",
        **{
            k: f"heuristic rollouts: {v}"
            for k, v in RULE_OPTION_HELP.items()
            if k in ("entry_box", "robot_seeks_box", "robot_fallback")
        },
    }
    #: The search as the paper's code runs it; max_depth 1 is its flat root bandit.
    PRESETS = {
        "boxpusher": dict(
            iterations=5000,
            legal_only=True,
            max_depth=1,
            discount=1.0,
            root_reward=False,
            unpulled_floor=0.1,
            decision="mean",
            **changed_options(BOXPUSHER_HEURISTIC, SPEC_HEURISTIC),
        )
    }

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        rollout: str = "random",
        iterations: int | None = None,
        time_limit: float | None = None,
        exploration: float = 10.0,
        max_depth: int = 20,
        discount: float = 0.85,
        rollout_depth: int = 20,
        rest_threshold: float = 3.0,
        expand_first: str = "rollout",
        widening: float = 0.0,
        legal_only: bool = False,
        root_reward: bool = True,
        unpulled_floor: float = 0.0,
        decision: str = "visits",
        entry_box: bool = False,
        robot_seeks_box: bool = True,
        robot_fallback: str = "random_cell",
    ) -> None:
        self.settings = self._config(
            rollout=rollout,
            iterations=iterations,
            time_limit=time_limit,
            exploration=exploration,
            max_depth=max_depth,
            discount=discount,
            rollout_depth=rollout_depth,
            rest_threshold=rest_threshold,
            expand_first=expand_first,
            widening=widening,
            legal_only=legal_only,
            root_reward=root_reward,
            unpulled_floor=unpulled_floor,
            decision=decision,
            entry_box=entry_box,
            robot_seeks_box=robot_seeks_box,
            robot_fallback=robot_fallback,
        )
        self.opts = self.settings.vector()
        self._finishing = 0.0002
        """Seconds that choosing and reporting take after a timed search (smoothed)."""
        self.rule = self.settings.rollout_rule().vector()
        self.team = model.config.has_team_block
        """Whether the search runs over a team's joint actions (`team_search.py`)."""
        width = len(model.encode(model.initial_state()))
        self.tree = SearchTree(iterations + 1 if iterations else 4096, width)
        if self.team:
            self.n_joint = team_arms(model)
            self.stride = 1 if self.settings.floored else coprime_stride(self.n_joint)
        else:
            self.listed = listed_order(model.n)
        self.last: RootStats | None = None
        super().__init__(model, seed)
        self._warm_up()

    @classmethod
    def check(cls, model: ConveyorModel, **options) -> None:
        """Raise what building would, without compiling the search: an experiment file's
        check, so that a run's workers compile it beside other work, not its parent
        alone."""
        cls._config(**options)
        if model.config.has_team_block:
            team_arms(model)

    @staticmethod
    def _config(**options) -> MctsConfig:
        """The settings of these options; 1000 iterations when no budget is given."""
        if options.get("iterations") is None and options.get("time_limit") is None:
            options["iterations"] = 1000
        return MctsConfig(**options)

    def _warm_up(self) -> None:
        """Compile (or load from Numba's cache) the search now, so that no decision's time
        budget is spent compiling; draws nothing from `self.rng`."""
        k = self.model.n_actions
        tree = self.tree
        init_tree(
            tree.nodes, tree.states, tree.counts, self.model.encode(self.model.initial_state())
        )
        rng, self.rng = self.rng, np.random.default_rng(0)
        try:
            if self.team:
                self._run(None, 1)
                best_team_root_action(
                    tree.nodes, tree.states, tree.edges, tree.edge_value, self.model.params,
                    self.opts, self.stride,
                )  # fmt: skip
                return
            order = np.arange(k * k, dtype=np.int64)
            self._run(order, 1)
            best_root_action(
                tree.nodes, tree.states, tree.edges, tree.edge_value, order, self.model.params,
                self.opts,
            )  # fmt: skip
        finally:
            self.rng = rng

    def __repr__(self) -> str:
        s = self.settings
        budget = f"iterations={s.iterations}" if s.iterations else f"time_limit={s.time_limit}"
        return f"MctsAllocator(n={self.model.n}, rollout={s.rollout!r}, {budget})"

    def search(self, root: np.ndarray, start: float | None = None) -> tuple[int, ...]:
        """Search from a kernel state row; return the joint action as (robot, human) indices,
        or a team's, one an agent in the joint action's order.

        A time budget runs from `start` (default: now) and holds for the whole call: the
        search stops early by the time choosing and reporting took on recent decisions.
        """
        s = self.settings
        tree = self.tree
        k = self.model.n_actions
        start = time.perf_counter() if start is None else start
        if self.team:  # each search's own order: the root's first arm drawn
            order = None
            init_tree(tree.nodes, tree.states, tree.counts, root)
            if not s.floored:
                tree.nodes[ROOT, N_ORDER_OFFSET] = self.rng.integers(self.n_joint)
        else:
            order = self.listed if s.floored else self.rng.permutation(k * k).astype(np.int64)
            init_tree(tree.nodes, tree.states, tree.counts, root)
        done = 0
        if s.iterations is not None:
            tree.ensure(s.iterations + 1)
            self._run(order, s.iterations)
            done = s.iterations
        else:
            deadline = start + s.time_limit - self._finishing
            chunk = 16
            while True:
                tree.ensure(tree.n_nodes + chunk + 1)
                tic = time.perf_counter()
                self._run(order, chunk)
                done += chunk
                now = time.perf_counter()
                left = deadline - now
                if left <= 0:
                    break
                rate = chunk / max(now - tic, 1e-9)
                chunk = int(max(4, min(rate * left, rate * CHUNK_SECONDS)))
        searched = time.perf_counter()
        joint = int(self._best(order))
        self.last = self._stats(done, time.perf_counter() - start)
        if s.time_limit is not None:  # what choosing and reporting cost, smoothed
            spent = time.perf_counter() - searched
            self._finishing = min(0.8 * self._finishing + 0.2 * spent, s.time_limit / 4)
        self.decisions += 1
        self.iterations_done += done
        if self.team:
            return self.model.agent_actions(joint)
        return joint // k, joint % k

    def _best(self, order: np.ndarray | None) -> int:
        tree, p = self.tree, self.model.params
        if self.team:
            return best_team_root_action(
                tree.nodes, tree.states, tree.edges, tree.edge_value, p, self.opts, self.stride
            )
        return best_root_action(
            tree.nodes, tree.states, tree.edges, tree.edge_value, order, p, self.opts
        )

    def _run(self, order: np.ndarray | None, iterations: int) -> None:
        tree = self.tree
        if self.team:
            run_team_iterations(
                tree.nodes, tree.states, tree.edges, tree.edge_value, tree.counts,
                self.model.params, iterations, self.opts, self.rule, self.stride, self.rng,
            )  # fmt: skip
            return
        run_iterations(
            tree.nodes, tree.states, tree.edges, tree.edge_value, tree.counts, order,
            self.model.params, iterations, self.opts, self.rule, self.rng,
        )  # fmt: skip

    def _stats(self, iterations: int, seconds: float, top: int = 5) -> RootStats:
        model = self.model
        k = model.n_actions
        names = model.action_names
        edges = sorted(self.tree.root_edges(), key=lambda e: (-e[1], -e[2]))[:top]
        if self.team:
            chosen = [(model.agent_actions(a), v, m) for a, v, m in edges]
            if model.is_pair:  # a pair with traits of its own: the pair's form
                best = tuple((names[r], names[h], v, m) for (r, h), v, m in chosen)
            else:
                best = tuple((tuple(names[x] for x in a), v, m) for a, v, m in chosen)
        else:
            best = tuple((names[a // k], names[a % k], v, m) for a, v, m in edges)
        return RootStats(iterations=iterations, seconds=seconds, nodes=self.tree.n_nodes, best=best)


def team_arms(model: ConveyorModel) -> int:
    """A team's number of joint actions, (n + 4)^(K + M); refused above MOST_TEAM_ARMS."""
    config = model.config
    arms = model.n_actions ** (config.humans + config.robots)
    if arms > MOST_TEAM_ARMS:
        raise ValueError(
            f"allocator 'mcts': got {config.humans} humans and {config.robots} robots at "
            f"n = {model.n}, {arms:,} joint actions; allowed: at most {MOST_TEAM_ARMS:,} "
            "(a smaller team or a shorter belt)"
        )
    return arms


def coprime_stride(arms: int) -> int:
    """A stride that visits every one of `arms` indices once (coprime to `arms`), near the
    golden section of their number so that successive arms lie far apart."""
    stride = max(1, round(arms * 0.6180339887))
    while math.gcd(stride, arms) != 1:
        stride += 1
    return stride


def listed_order(n: int) -> np.ndarray:
    """The joint actions as the authors' code lists them: human-major, each agent's
    actions in the order goto_0 .. goto_{n-1}, goto_drop, rest, pickup, putdown."""
    k = n + 4
    agent = list(range(n)) + [n + 1, n + 3, n, n + 2]
    return np.array([robot * k + human for human in agent for robot in agent], dtype=np.int64)
