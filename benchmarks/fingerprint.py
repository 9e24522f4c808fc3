"""A fingerprint of every figure the compiled rules produce, to compare before and after a
change of the kernel that must leave them bit-for-bit the same.

    PYTHONPATH=. python benchmarks/fingerprint.py --out /tmp/before.json   # at the old commit
    PYTHONPATH=. python benchmarks/fingerprint.py --compare /tmp/before.json  # at the new one
    PYTHONPATH=. python benchmarks/fingerprint.py --quick   # n = 3 and 5 only

Why: a refactor of the kernel (one human and one robot generalised to teams, say) should
not move a single number of today's pair, and the tests check properties, not every
figure. This script hashes, for the default rules and the "boxpusher" preset at n = 3, 5
and 9: seeded trajectories of the `random` and `heuristic` allocators (every kernel state
row, reward and event, and the decoded states apart, so that a change of the row layout
alone can be told from a change of behaviour); the exact step distribution
(`ConveyorModel.transitions`) of every joint action and arrival in a dozen visited states;
two seeded trials of every registered allocator on a fixed iteration budget (actions,
rewards and metrics; an allocator that refuses the configuration is recorded with its
refusal); and at n = 3 and 5 the exact figures (V*, its policy, the exact values of
random, greedy and heuristic, the clairvoyant bound by both solvers). The hidden human at
n = 3: the POMDP optimum on a short horizon, the belief planners' trials and the exact
posterior of the true type along them. And, at n = 4 on the default rules otherwise, the
same for the state's other columns: the two other human models and a bursty planner.

Each line is `key  sha256[:16]  summary`, sorted; `--compare` exits 1 listing every key
whose hash differs, is missing or is new (a `--quick` run compares its own n only). The
summaries round; the hashes take every bit (a relative change of 1e-12 in the human's
failure chance moves every exact key while no summary changes). Nothing here reads the
clock into a figure: two runs print the same lines. The lookahead's learnt tables are
not read from or kept in the disk cache (TASKSTREAM_CACHE=off for this process), so each
run learns anew.
About 2 minutes on one core once compiled (`--quick` a little less); the first run
compiles for about 8 more. After editing compiled code, delete the numba caches under
taskstream/ first (`find taskstream -name '*.nb[ic]' -delete`): numba does not notice an
edit to a function that a cached one calls from another file (the script warns when a
cache is older than the newest compiled source).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SCENARIOS = ("spec", "boxpusher")
SIZES = (3, 5, 9)
QUICK_SIZES = (3, 5)
EXACT_SIZES = (3, 5)
TRIAL_SEEDS = (11, 12)
KERNEL_SEEDS = (1, 2, 3)
KERNEL_ALLOCATORS = ("random", "heuristic")
#: States whose every joint action's distribution is enumerated, from each one's trials.
TRANSITION_STATES = (3, 9)

#: Small fixed budgets: every search allocator decides by iterations, never by the clock.
BUDGETS = {
    "mcts": {"iterations": 200},
    "joint": {"iterations": 300},
    "oracle": {"iterations": 300},
    "lookahead": {"deepen": 4, "learn_rounds": 1, "learn_states": 200},
}
HIDDEN_BUDGET = {"iterations": 200}
#: The hidden human's prior: the bias over every cell and three fatigue rates.
HIDDEN_TABLE = {"lr_bias": "cells", "fatigue_rate": [0.1, 0.2, 0.4]}
HIDDEN_HORIZON = 5
#: The kernel's other columns, on the default rules otherwise: the other human models
#: (muscle fractions in the state) and a bursty planner model (the regime in the state).
VARIANTS = {
    "human-three-compartment": {"human": {"model": "three_compartment"}},
    "human-linear": {"human": {"model": "linear", "rate": 0.75, "recovery": 2.0}},
    "planner-bursty": {
        "planner_arrivals": {
            "process": "bursty",
            "calm": 0.4,
            "busy": 1.0,
            "to_busy": 0.2,
            "to_calm": 0.1,
        }
    },
}
VARIANT_SIZE = 4


class Digest:
    """sha256 over typed, length-prefixed pieces, so no two sequences of pieces collide."""

    def __init__(self) -> None:
        self._h = hashlib.sha256()

    def _piece(self, tag: bytes, data: bytes) -> None:
        self._h.update(tag + len(data).to_bytes(8, "little") + data)

    def ints(self, values) -> Digest:
        self._piece(b"i", np.ascontiguousarray(values, dtype="<i8").tobytes())
        return self

    def floats(self, values) -> Digest:
        """The float64 bits, so that a change in the last place shows."""
        self._piece(b"f", np.ascontiguousarray(values, dtype="<f8").view("<u8").tobytes())
        return self

    def text(self, value: str) -> Digest:
        self._piece(b"s", value.encode())
        return self

    def data(self, value) -> Digest:
        """A JSON-ready value (floats by repr, which round-trips exactly)."""
        return self.text(json.dumps(value, sort_keys=True))

    def hexdigest(self) -> str:
        return self._h.hexdigest()


class Fingerprint:
    """The keys found so far: key -> (full hash, short summary)."""

    def __init__(self) -> None:
        self.entries: dict[str, dict[str, str]] = {}

    def add(self, key: str, digest: Digest, summary: str) -> None:
        if key in self.entries:
            raise ValueError(f"fingerprint: key {key!r} twice")
        self.entries[key] = {"hash": digest.hexdigest(), "summary": summary}

    def lines(self) -> list[str]:
        width = max(len(k) for k in self.entries)
        return [
            f"{key:<{width}}  {e['hash'][:16]}  ({e['summary']})"
            for key, e in sorted(self.entries.items())
        ]


def _config(scenario: str, n: int, **fields):
    from taskstream import ConveyorConfig

    if scenario == "spec":
        return ConveyorConfig(n=n, **fields)
    return ConveyorConfig.preset(scenario, n=n, **fields)


def _refused(fp: Fingerprint, key: str, err: Exception) -> None:
    """Record that `key` refused: the whole message hashed, its start shown."""
    kind = type(err).__name__
    summary = f"refused: {kind}: {str(err).splitlines()[0][:120]}"
    fp.add(key, Digest().text(kind).text(str(err)), summary)


# --- the kernel ---------------------------------------------------------------------------
def kernel_keys(fp: Fingerprint, prefix: str, model, arrivals) -> None:
    """Seeded trajectories of the random and the heuristic allocators (the heuristic's
    carry, deliver and tire), then every joint action's exact step distribution in a
    handful of the states they visited."""
    import taskstream as ts

    visited = {}
    for name in KERNEL_ALLOCATORS:
        rows, states, totals, visited[name] = Digest(), Digest(), [], []
        for seed in KERNEL_SEEDS:
            allocator = ts.make_allocator(name, model, seed=seed)
            record = ts.run_episode(model, allocator, arrivals, seed=seed, trace=True)
            for step in record.trace:
                rows.ints(model.encode(step.state)).ints(model.encode(step.next_state))
                joint = [
                    model.action_index(step.robot_action),
                    model.action_index(step.human_action),
                ]
                rows.floats([step.reward]).ints(joint).data(vars(step.info))
                states.data(step.next_state.to_dict()).floats([step.reward])
            totals.append(record.total_reward)
            visited[name] += [step.state for step in record.trace]
        mean = f"mean reward {np.mean(totals):.6f} over {len(totals)} trials"
        fp.add(f"{prefix}/kernel/{name}-trajectory-rows", rows, mean)
        fp.add(f"{prefix}/kernel/{name}-trajectory-states", states, mean)

    chosen = []
    for name, count in zip(KERNEL_ALLOCATORS, TRANSITION_STATES, strict=True):
        states = visited[name]
        chosen += states[:: max(1, len(states) // count)][:count]
    rows, states = Digest(), Digest()
    outcomes = 0
    expected = 0.0
    for state in chosen:
        for ra in range(model.n_actions):
            for ha in range(model.n_actions):
                for arrival in (None, 0, 1):
                    dist = model.transitions(state, ra, ha, arrival)
                    outcomes += len(dist)
                    for prob, nxt, reward in dist:
                        rows.ints(model.encode(nxt)).floats([prob, reward])
                        states.data(nxt.to_dict()).floats([prob, reward])
                        expected += prob * reward
                    rows.text("|")
                    states.text("|")
    summary = (
        f"{len(chosen)} states x {model.n_actions}^2 joint actions x 3 arrivals: "
        f"{outcomes} outcomes, sum of E[reward] {expected:.6f}"
    )
    fp.add(f"{prefix}/kernel/transition-rows", rows, summary)
    fp.add(f"{prefix}/kernel/transition-states", states, summary)


# --- the allocators -----------------------------------------------------------------------
def _play(
    model, allocator, digest: Digest, prior=None, arrivals="bernoulli"
) -> tuple[float, float]:
    """Two seeded trials of `allocator`, hashed into `digest`: (mean reward, mean packed)."""
    import taskstream as ts

    rewards, packed = [], []
    for seed in TRIAL_SEEDS:
        record = ts.run_episode(model, allocator, arrivals, seed=seed, trace=True, prior=prior)
        for step in record.trace:
            digest.text(f"{step.robot_action},{step.human_action}").floats([step.reward])
        metrics = record.metrics()
        del metrics["decision_seconds"]
        digest.data(metrics).floats(record.true_type_belief)
        if record.prior_of_true_type is not None:
            digest.floats([record.prior_of_true_type])
        rewards.append(record.total_reward)
        packed.append(record.packed_before_last)
    return float(np.mean(rewards)), float(np.mean(packed))


def allocator_keys(fp: Fingerprint, prefix: str, model, scenario: str, arrivals) -> None:
    """Every registered allocator on its fixed budget, with the scenario's preset where
    it has one; an allocator that refuses (the hidden human's, or the optimum over its
    memory budget) is recorded with its refusal."""
    import taskstream as ts
    from taskstream.allocators import allocator_observes, allocator_presets

    for name in ts.registered_names():
        key = f"{prefix}/alloc/{name}"
        if allocator_observes(name):
            fp.add(key, Digest().text("observes"), "needs a hidden-human prior: see hidden/")
            continue
        preset = scenario if scenario in allocator_presets(name) else None
        try:
            allocator = ts.make_allocator(
                name, model, seed=0, preset=preset, **BUDGETS.get(name, {})
            )
        except (ValueError, MemoryError) as err:
            _refused(fp, key, err)
            continue
        try:
            digest = Digest()
            reward, packed = _play(model, allocator, digest, arrivals=arrivals)
            fp.add(key, digest, f"mean reward {reward:.6f}, packed {packed:.2f}")
            if name == "lookahead":
                values = Digest()
                for table in allocator.values:
                    values.text(str(table.dtype)).ints(table.shape)
                    if table.dtype.kind == "f":
                        values.floats(table)
                    else:
                        values.ints(table)
                fp.add(
                    f"{key}-values", values, f"learnt tables {[t.shape for t in allocator.values]}"
                )
        finally:
            if callable(getattr(allocator, "close", None)):
                allocator.close()


# --- the exact figures --------------------------------------------------------------------
def exact_keys(fp: Fingerprint, prefix: str, config, scenario: str) -> None:
    """V*, its policy and the stationary rules' exact values (Bernoulli and the paper's
    sequence), and the clairvoyant bound by its own solver."""
    from taskstream.allocators.rules import RULE_PRESETS
    from taskstream.exact import clairvoyant_bound, default_sequence, solve

    rules = RULE_PRESETS["boxpusher" if scenario == "boxpusher" else "spec"]
    sequence = default_sequence(config)
    solution = solve(
        config, sequence, greedy=rules["greedy"], heuristic=rules["heuristic"], keep_values=True
    )
    for mode, values in sorted(solution.values.items()):
        for policy, (reward, packed) in sorted(values.items()):
            fp.add(
                f"{prefix}/exact/{mode}/{policy}",
                Digest().floats([reward, packed]),
                f"total reward {reward:.9f}, packed {packed:.6f}",
            )
    tables = Digest()
    for t in range(config.horizon + 1):
        tables.ints(solution.stages[t]).floats(solution.v_star[t])
        if t < config.horizon:
            tables.ints(solution.policy[t]).ints(solution.clairvoyant_policy[t])
    fp.add(
        f"{prefix}/exact/tables",
        tables,
        f"{solution.reachable_states} reachable (state, stage) pairs; stages, V*, policies",
    )
    bound = clairvoyant_bound(config, sequence)
    fp.add(
        f"{prefix}/exact/clairvoyant-bound",
        Digest().floats([bound.total_reward, bound.packed]).ints([bound.reachable_states]),
        f"total reward {bound.total_reward:.9f}, {bound.reachable_states} states",
    )


# --- the hidden human ---------------------------------------------------------------------
def hidden_keys(fp: Fingerprint, scenario: str) -> None:
    """At n = 3: the POMDP optimum on a short horizon and its allocator's trials, and the
    belief planners' seeded trials (with the exact posterior of the true type)."""
    import taskstream as ts
    from taskstream.exact.hidden import oracle_value, solve_hidden
    from taskstream.hidden import TraitPrior

    prefix = f"{scenario}/n3/hidden"
    short = _config(scenario, 3, horizon=HIDDEN_HORIZON)
    try:
        prior = TraitPrior.from_table(HIDDEN_TABLE, short)
        solution = solve_hidden(short, prior)
    except ValueError as err:
        _refused(fp, f"{prefix}/pomdp-h{HIDDEN_HORIZON}", err)
    else:
        digest = Digest().floats([solution.value]).ints(solution.stage_sizes)
        for keys, policy in zip(solution.keys, solution.policy, strict=True):
            digest.ints(keys.ravel()).ints(np.asarray(policy).ravel())
        oracle, _ = oracle_value(short, prior)
        digest.floats([oracle])
        fp.add(
            f"{prefix}/pomdp-h{HIDDEN_HORIZON}",
            digest,
            f"POMDP value {solution.value:.9f}, oracle {oracle:.9f}, {solution.states} nodes",
        )
        _, truth = prior.draw(short, np.random.default_rng(5))
        allocator = ts.make_allocator("pomdp-optimal", ts.ConveyorModel(short), prior=prior)
        digest = Digest()
        reward, _ = _play(ts.ConveyorModel(truth), allocator, digest, prior=prior)
        fp.add(
            f"{prefix}/alloc/pomdp-optimal-h{HIDDEN_HORIZON}", digest, f"mean reward {reward:.6f}"
        )

    config = _config(scenario, 3)
    try:
        prior = TraitPrior.from_table(HIDDEN_TABLE, config)
    except ValueError as err:
        _refused(fp, f"{prefix}/prior", err)
        return
    _, truth = prior.draw(config, np.random.default_rng(5))
    base, model = ts.ConveyorModel(config), ts.ConveyorModel(truth)
    for name in ("belief-search", "most-probable", "prior-mean"):
        key = f"{prefix}/alloc/{name}"
        try:
            allocator = ts.make_allocator(name, base, seed=0, prior=prior, **HIDDEN_BUDGET)
        except ValueError as err:
            _refused(fp, key, err)
            continue
        try:
            digest = Digest()
            reward, packed = _play(model, allocator, digest, prior=prior)
            fp.add(key, digest, f"mean reward {reward:.6f}, packed {packed:.2f}")
        finally:
            allocator.close()


# --- the run ------------------------------------------------------------------------------
def _arrivals(config):
    """What the trials draw from: the bursty process itself where the planners model it
    (so the regime column moves), else Bernoulli(p_arrival)."""
    return config.planner_arrivals if config.has_regime else "bernoulli"


def _cell(fp: Fingerprint, prefix: str, config, scenario: str, exact: bool, progress) -> None:
    import taskstream as ts

    model = ts.ConveyorModel(config)
    progress(f"{prefix}: kernel")
    kernel_keys(fp, prefix, model, _arrivals(config))
    progress(f"{prefix}: allocators")
    allocator_keys(fp, prefix, model, scenario, _arrivals(config))
    if exact:
        progress(f"{prefix}: exact")
        try:
            exact_keys(fp, prefix, config, scenario)
        except ValueError as err:
            _refused(fp, f"{prefix}/exact", err)


def fingerprint(sizes, progress) -> Fingerprint:
    fp = Fingerprint()
    for scenario in SCENARIOS:
        for n in sizes:
            _cell(
                fp, f"{scenario}/n{n}", _config(scenario, n), scenario, n in EXACT_SIZES, progress
            )
        progress(f"{scenario}: hidden")
        hidden_keys(fp, scenario)
    for name, fields in VARIANTS.items():
        config = _config("spec", VARIANT_SIZE, **fields)
        _cell(fp, f"{name}/n{VARIANT_SIZE}", config, "spec", True, progress)
    return fp


def compare(fp: Fingerprint, saved: dict, sizes) -> list[str]:
    """One line per key that differs, is missing here or is new here; the saved keys of
    belt lengths this run left out (a `--quick` run against a full one) are skipped."""
    skipped = {f"n{n}" for n in saved.get("sizes", [])} - {f"n{n}" for n in sizes}
    old = {k: v for k, v in saved["entries"].items() if k.split("/")[1] not in skipped}
    problems = []
    for key in sorted(set(old) | set(fp.entries)):
        if key not in fp.entries:
            problems.append(f"missing  {key}  (was {old[key]['summary']})")
        elif key not in old:
            problems.append(f"new      {key}  ({fp.entries[key]['summary']})")
        elif old[key]["hash"] != fp.entries[key]["hash"]:
            problems.append(
                f"differs  {key}  (was {old[key]['summary']}; now {fp.entries[key]['summary']})"
            )
    return problems


def stale_caches() -> list[Path]:
    """Numba's cache indexes under the package older than its newest compiled source: numba
    checks a cached function against its own file only, so after an edit to a compiled
    function that another file's cached function calls, the caller's cache is stale and a
    comparison would run yesterday's code."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return []
    import taskstream

    root = Path(taskstream.__file__).resolve().parent
    compiled = [f for f in root.rglob("*.py") if "njit" in f.read_text(errors="ignore")]
    if not compiled:
        return []
    newest = max(f.stat().st_mtime for f in compiled)
    return sorted(f for f in root.rglob("*.nbi") if f.stat().st_mtime < newest)


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
            cwd=Path(__file__).resolve().parent,
        )  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return out.stdout.strip()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="n = 3 and 5 only")
    parser.add_argument("--out", type=Path, help="write the fingerprint to this JSON file")
    parser.add_argument("--compare", type=Path, help="compare with a saved fingerprint")
    parser.add_argument("--verbose", action="store_true", help="report progress on stderr")
    args = parser.parse_args(argv)
    saved = None
    if args.compare is not None:
        saved = json.loads(args.compare.read_text())
    # Learn the lookahead's tables in this run, not read them from another run's cache.
    os.environ["TASKSTREAM_CACHE"] = "off"
    sizes = QUICK_SIZES if args.quick else SIZES
    tic = time.perf_counter()

    def progress(what: str) -> None:
        if args.verbose:
            print(f"[{time.perf_counter() - tic:7.1f} s] {what}", file=sys.stderr, flush=True)

    stale = stale_caches()
    if stale:
        print(
            f"note: {len(stale)} numba cache index(es) under taskstream/ are older than the "
            "newest compiled source; if compiled code changed, delete the caches first "
            "(find taskstream -name '*.nb[ic]' -delete), else the old code may run",
            file=sys.stderr,
        )
    fp = fingerprint(sizes, progress)
    seconds = time.perf_counter() - tic
    print("\n".join(fp.lines()))
    print(f"{len(fp.entries)} keys in {seconds:.0f} s", file=sys.stderr)
    if args.out is not None:
        record = {
            "commit": _commit(),
            "sizes": list(sizes),
            "seconds": round(seconds, 1),
            "entries": dict(sorted(fp.entries.items())),
        }
        args.out.write_text(json.dumps(record, indent=1) + "\n")
    if saved is not None:
        if saved.get("sizes") != list(sizes):
            print(
                f"note: the saved fingerprint has n = {saved.get('sizes')}, this run "
                f"{list(sizes)}: only the n of both are compared",
                file=sys.stderr,
            )
        problems = compare(fp, saved, sizes)
        print(
            f"\ncompared with {args.compare} (commit {saved.get('commit', '?')[:12]}): "
            + (f"{len(problems)} key(s) differ" if problems else "every key the same")
        )
        for line in problems:
            print("  " + line)
        return 1 if problems else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
