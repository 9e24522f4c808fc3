"""Where the paper's text and its numbers part: every difference, one at a time.

Two systems stand at the ends: the rules and allocators of docs/scenario.md (the
paper's text, taskstream's defaults), and the paper's published code (the
"boxpusher" presets). Each difference between them is a rule field, the trial's
arrival list, or an allocator quirk. Starting from each end, one difference at a
time is switched over, and every allocator's expected total reward is measured:
exactly by dynamic programming for random, greedy, heuristic and the optimum, and
for MCTS by paired trials (the same seeds, so the same arrivals and draws).

Every measurement is a *job* with a key; finished jobs are appended to a JSON-lines
cache as they come, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..allocators import make_allocator
from ..allocators.mcts import MctsAllocator
from ..allocators.rules import RULE_PRESETS, RuleSettings
from ..conveyor import ConveyorConfig, ConveyorModel, make_arrivals
from ..conveyor.config import RULES
from ..episode import run_episode
from .stats import mean_interval, paired_difference

#: The budget both searches get in the ablation (the authors' pulls a decision).
ITERATIONS = 5000
#: experiments/paper.toml's budget, for the one row that ties the ablation to its figures.
SPEC_ITERATIONS = 25000


@dataclass(frozen=True)
class System:
    """Everything that decides the figures: the rules, the trial's arrivals, the allocators."""

    config: dict
    arrivals: str
    greedy: dict
    heuristic: dict
    mcts: dict = field(default_factory=dict)
    """MCTS options shared by both rollouts."""

    def scenario(self) -> ConveyorConfig:
        return ConveyorConfig.from_dict(self.config)

    def exact_key(self) -> str:
        return json.dumps(["exact", self.config, self.arrivals, self.greedy, self.heuristic])

    def mcts_key(self, rollout: str, trials: int) -> str:
        return json.dumps(["mcts", self.config, self.arrivals, self.mcts, rollout, trials])


def spec_system(n: int, horizon: int = 30, iterations: int = ITERATIONS) -> System:
    rules = RULE_PRESETS["spec"]
    return System(
        config=ConveyorConfig(n=n, horizon=horizon).to_dict(),
        arrivals="paper",
        greedy=asdict(rules["greedy"]),
        heuristic=asdict(rules["heuristic"]),
        mcts={"iterations": iterations},
    )


def authors_system(n: int, horizon: int = 30, iterations: int = ITERATIONS) -> System:
    rules = RULE_PRESETS["boxpusher"]
    return System(
        config=ConveyorConfig.preset("boxpusher", n=n, horizon=horizon).to_dict(),
        arrivals="boxpusher",
        greedy=asdict(rules["greedy"]),
        heuristic=asdict(rules["heuristic"]),
        mcts={**MctsAllocator.PRESETS["boxpusher"], "iterations": iterations},
    )


@dataclass(frozen=True)
class Difference:
    """One way the two systems differ; `move(system, to_authors)` switches it over."""

    name: str
    kind: str
    """"rule", "arrivals", "rule policy" or "mcts"."""
    move: Callable[[System, bool], System]


def _rule(name: str) -> Difference:
    """A rule field (resting at the rest location needs the shared rest location, so the
    two move together where they must)."""

    def move(system: System, to_authors: bool) -> System:
        config = dict(system.config)
        config[name] = RULES[name][1 if to_authors else 0]
        if to_authors and name == "resting":
            config["rest_location"] = "shared"
        if not to_authors and name == "rest_location":
            config["resting"] = "rest_action"
        return replace(system, config=config)

    return Difference(name, "rule", move)


def _arrivals() -> Difference:
    def move(system: System, to_authors: bool) -> System:
        return replace(system, arrivals="boxpusher" if to_authors else "paper")

    return Difference("arrivals (the trial's list)", "arrivals", move)


def _planner_arrivals(n: int) -> Difference:
    authors = ConveyorConfig.preset("boxpusher", n=n).p_arrival

    def move(system: System, to_authors: bool) -> System:
        value = authors if to_authors else ConveyorConfig().p_arrival
        return replace(system, config={**system.config, "p_arrival": value})

    return Difference("p_arrival (the planners' model)", "rule", move)


def _rule_policy(option: str, greedy_only: bool = False) -> Difference:
    spec = {k: asdict(v) for k, v in RULE_PRESETS["spec"].items()}
    authors = {k: asdict(v) for k, v in RULE_PRESETS["boxpusher"].items()}

    def move(system: System, to_authors: bool) -> System:
        source = authors if to_authors else spec
        greedy = {**system.greedy, option: source["greedy"][option]}
        heuristic = system.heuristic
        if not greedy_only:
            heuristic = {**system.heuristic, option: source["heuristic"][option]}
        return replace(system, greedy=greedy, heuristic=heuristic)

    return Difference(
        f"{option} (greedy{'' if greedy_only else ', heuristic'})", "rule policy", move
    )


def _mcts(name: str, options: tuple[str, ...]) -> Difference:
    spec = MctsAllocator.__init__.__kwdefaults__
    authors = MctsAllocator.PRESETS["boxpusher"]

    def move(system: System, to_authors: bool) -> System:
        mcts = dict(system.mcts)
        for key in options:
            if to_authors:
                mcts[key] = authors[key]
            else:
                mcts.pop(key, None)
                if spec[key] is not None:
                    mcts[key] = spec[key]
        return replace(system, mcts=mcts)

    return Difference(name, "mcts", move)


def differences(n: int) -> tuple[Difference, ...]:
    rows = [
        _rule("start"),
        _rule("rest_location"),
        _rule("resting"),
        _rule("tiredness_values"),
        _rule("tiredness_count"),
        _rule("human_failures"),
        _rule("robot_invalid"),
        _rule("collision_to"),
        _arrivals(),
    ]
    if ConveyorConfig.preset("boxpusher", n=n).p_arrival != ConveyorConfig().p_arrival:
        rows.append(_planner_arrivals(n))
    rows += [
        _rule_policy("target", greedy_only=True),
        _rule_policy("entry_box"),
        _rule_policy("robot_seeks_box"),
        _rule_policy("robot_fallback"),
        _mcts("legal actions only", ("legal_only",)),
        _mcts("flat root bandit (max_depth 1)", ("max_depth",)),
        _mcts("undiscounted (discount 1)", ("discount",)),
        _mcts("root step's reward left out", ("root_reward",)),
        _mcts("0.1 floor for unpulled arms", ("unpulled_floor",)),
        _mcts("decision by mean", ("decision",)),
        _mcts(
            "rollouts: the authors' heuristic", ("entry_box", "robot_seeks_box", "robot_fallback")
        ),
    ]
    return tuple(rows)


@dataclass(frozen=True)
class Row:
    label: str
    direction: str
    """"spec" (the spec system with one difference switched on), "authors" (the authors'
    system with one switched off), or "end"."""
    system: System
    kind: str = ""
    exact: bool = True
    """Whether the row's exact values are computed (the crossed rows are for MCTS)."""


def plan_rows(n: int, horizon: int = 30, iterations: int = ITERATIONS) -> list[Row]:
    """Every row of the ablation; `horizon` and `iterations` shrink it for tests."""
    spec, authors = spec_system(n, horizon, iterations), authors_system(n, horizon, iterations)
    rows = [
        Row("docs/scenario.md's system", "end", spec),
        Row("the authors' system", "end", authors),
    ]
    for d in differences(n):
        rows.append(Row(f"+ {d.name}", "spec", d.move(spec, True), d.kind))
    for d in differences(n):
        rows.append(Row(f"- {d.name}", "authors", d.move(authors, False), d.kind))
    rules_only = replace(authors, greedy=spec.greedy, heuristic=spec.heuristic, mcts=spec.mcts)
    search_only = replace(
        spec, greedy=authors.greedy, heuristic=authors.heuristic, mcts=authors.mcts
    )
    rows.append(
        Row(
            "the authors' rules and arrivals, the spec's allocators", "end", rules_only, exact=False
        )
    )
    rows.append(
        Row(
            "the spec's rules and arrivals, the authors' allocators",
            "end",
            search_only,
            exact=False,
        )
    )
    more = SPEC_ITERATIONS * iterations // ITERATIONS  # paper.toml's, for the defaults
    budget = replace(spec, mcts={"iterations": more})
    rows.append(Row(f"docs/scenario.md's system, MCTS at {more:,} iterations", "end", budget))
    return rows


# --- jobs -----------------------------------------------------------------------------


def exact_job(system: System) -> dict:
    """Exact expectations on the system's trial arrivals (the fixed list)."""
    from ..exact import solve

    config = system.scenario()
    bits = tuple(int(b) for b in make_arrivals(system.arrivals).draw(config.horizon))
    solution = solve(
        config,
        bits,
        greedy=RuleSettings(**system.greedy),
        heuristic=RuleSettings(**system.heuristic),
    )
    fixed = solution.values["fixed"]
    return {
        name: fixed[key][0]
        for name, key in (
            ("random", "random"),
            ("greedy", "greedy"),
            ("heuristic", "heuristic"),
            ("v_star_policy", "optimal"),
            ("clairvoyant", "clairvoyant"),
        )
    } | {"seconds": solution.seconds}


def mcts_job(system: System, rollout: str, trials: int) -> dict:
    """Per-trial totals and human rests of MCTS over seeds 0 .. trials - 1."""
    model = ConveyorModel(system.scenario())
    allocator = make_allocator("mcts", model, seed=0, rollout=rollout, **system.mcts)
    totals, rests = [], []
    for seed in range(trials):
        record = run_episode(model, allocator, system.arrivals, seed=seed)
        totals.append(record.total_reward)
        rests.append(record.human_rests)
    return {"totals": totals, "human_rests": rests}


def _run_job(job: tuple) -> tuple[str, dict]:
    key, kind, system, args = job
    result = exact_job(system) if kind == "exact" else mcts_job(system, *args)
    return key, result


def run(
    n: int = 5,
    trials: int = 50,
    cache: str | Path = "results/fidelity.jsonl",
    jobs: int = 2,
    progress: Callable[[int, int], None] | None = None,
    *,
    horizon: int = 30,
    iterations: int = ITERATIONS,
) -> dict[str, dict]:
    """Run every job not yet in `cache`; return {key: result} for all of them."""
    cache = Path(cache)
    done = load_cache(cache)
    wanted: dict[str, tuple] = {}
    for row in plan_rows(n, horizon, iterations):
        if row.exact:
            wanted.setdefault(row.system.exact_key(), ("exact", row.system, ()))
        for rollout in ("random", "heuristic"):
            wanted.setdefault(
                row.system.mcts_key(rollout, trials), ("mcts", row.system, (rollout, trials))
            )
    todo = [(k, *v) for k, v in wanted.items() if k not in done]
    todo.sort(key=lambda job: job[1] != "exact")  # the long solves first
    cache.parent.mkdir(parents=True, exist_ok=True)
    total = len(wanted)
    if progress is not None:
        progress(total - len(todo), total)
    if todo and jobs <= 1:
        for job in todo:
            _store(cache, done, *_run_job(job))
            if progress is not None:
                progress(total - sum(1 for k in wanted if k not in done), total)
    elif todo:
        context = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=max(1, jobs), mp_context=context) as pool:
            futures = [pool.submit(_run_job, job) for job in todo]
            for future in cf.as_completed(futures):
                _store(cache, done, *future.result())
                if progress is not None:
                    progress(total - sum(1 for k in wanted if k not in done), total)
    return done


def _store(cache: Path, done: dict, key: str, result: dict) -> None:
    """Keep one finished job, in memory and on disk at once."""
    done[key] = result
    with cache.open("a", encoding="utf-8") as out:
        out.write(json.dumps({"key": key, "result": result}) + "\n")
        out.flush()
        os.fsync(out.fileno())


def load_cache(path: Path) -> dict[str, dict]:
    done: dict[str, dict] = {}
    if path.exists():
        for line in path.read_text(encoding="utf-8").splitlines():
            try:
                item = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut short by a crash
            done[item["key"]] = item["result"]
    return done


# --- the table --------------------------------------------------------------------------

EXACT_COLUMNS = ("random", "greedy", "heuristic", "v_star_policy", "clairvoyant")


def table(
    n: int,
    trials: int,
    results: dict[str, dict],
    *,
    horizon: int = 30,
    iterations: int = ITERATIONS,
) -> list[dict]:
    """One dict per row: exact values, MCTS means with paired differences from its end."""
    rows = plan_rows(n, horizon, iterations)
    ends = {"spec": rows[0].system, "authors": rows[1].system}
    out = []
    for row in rows:
        item = {"label": row.label, "direction": row.direction, "kind": row.kind}
        exact = results.get(row.system.exact_key()) if row.exact else None
        for column in EXACT_COLUMNS:
            item[column] = None if exact is None else exact[column]
        for rollout in ("random", "heuristic"):
            got = results.get(row.system.mcts_key(rollout, trials))
            item[f"mcts_{rollout}"] = None
            item[f"mcts_{rollout}_delta"] = None
            item[f"mcts_{rollout}_rests"] = None
            if got is None:
                continue
            item[f"mcts_{rollout}"] = mean_interval(got["totals"])
            item[f"mcts_{rollout}_rests"] = float(np.mean(got["human_rests"]))
            base = results.get(ends.get(row.direction, row.system).mcts_key(rollout, trials))
            if row.direction in ends and base is not None:
                item[f"mcts_{rollout}_delta"] = paired_difference(got["totals"], base["totals"])
        out.append(item)
    return out
