"""What knowing the human is worth: the hidden human's four planners on paired trials.

    python benchmarks/hidden_planners.py --trials 40 --time-limit 0.1
    python benchmarks/hidden_planners.py --trials 40 --iterations 3000   # a loaded machine

Each trial's seed draws the human's type from the prior (`TraitPrior.draw` on a
generator seeded by the trial), and every planner meets that human and the same
arrivals and luck (`run_episode`'s streams): the oracle (`joint`, which sees the state
and has the true model), `belief-search`, `most-probable` and `prior-mean` (which see
observations and are given the prior). Prints each planner's mean return with a 95%
interval, the paired differences, the share of the prior planner's gap to the oracle
that belief search closes (with a paired bootstrap interval), and the mean posterior
of the true type at a few steps.

One process: run it on an otherwise idle machine when the budget is in seconds, since a
time budget buys what the core gives; an iteration budget does not depend on the load.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import taskstream as ts
from taskstream.hidden import TraitPrior

PLANNERS = ("oracle", "belief-search", "most-probable", "prior-mean")
STEPS = (5, 10, 20, 30)


def _interval(x: np.ndarray) -> tuple[float, float]:
    """Mean and half-width of its normal 95% interval."""
    return float(x.mean()), float(1.96 * x.std(ddof=1) / np.sqrt(len(x)))


def _closed(oracle, belief, prior_mean, rng, draws=4000) -> tuple[float, float, float]:
    """(belief - prior) / (oracle - prior) of the means, and its paired bootstrap 95%
    interval (trials resampled together)."""

    def share(idx):
        gap = oracle[idx].mean() - prior_mean[idx].mean()
        return (belief[idx].mean() - prior_mean[idx].mean()) / gap if gap != 0 else np.nan

    n = len(oracle)
    boot = np.array([share(rng.integers(0, n, n)) for _ in range(draws)])
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return float(share(np.arange(n))), float(lo), float(hi)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=5)
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--arrivals", default="paper")
    parser.add_argument("--fatigue", type=float, nargs="+", default=[0.1, 0.2, 0.4])
    parser.add_argument("--follow", type=float, nargs="*", default=None,
                        help="also hide human_follow_prob, with these values")  # fmt: skip
    budget = parser.add_mutually_exclusive_group()
    budget.add_argument("--time-limit", type=float, default=None)
    budget.add_argument("--iterations", type=int, default=None)
    args = parser.parse_args(argv)
    options = (
        {"iterations": args.iterations}
        if args.iterations
        else {"time_limit": args.time_limit or 0.1}
    )

    config = ts.ConveyorConfig(n=args.n)
    table = {"lr_bias": "cells", "fatigue_rate": args.fatigue}
    if args.follow:
        table["human_follow_prob"] = args.follow
    prior = TraitPrior.from_table(table, config)
    base = ts.ConveyorModel(config)
    observing = {
        name: ts.make_allocator(name, base, prior=prior, **options) for name in PLANNERS[1:]
    }
    print(
        f"n = {args.n}, arrivals {args.arrivals!r}, horizon {config.horizon}, prior "
        f"{prior.describe()} ({len(prior)} types), {options}, {args.trials} trials"
    )

    returns = {name: [] for name in PLANNERS}
    belief = {name: [] for name in PLANNERS}
    iterations = {name: [] for name in PLANNERS}
    tic = time.perf_counter()
    for seed in range(args.first_seed, args.first_seed + args.trials):
        _, true_config = prior.draw(config, np.random.default_rng(seed))
        model = ts.ConveyorModel(true_config)
        for name in PLANNERS:
            allocator = (
                ts.make_allocator("oracle", model, **options)
                if name == "oracle"
                else observing[name]
            )
            record = ts.run_episode(model, allocator, args.arrivals, seed=seed, prior=prior)
            returns[name].append(record.total_reward)
            belief[name].append([record.true_type_belief[s - 1] for s in STEPS])
            iterations[name].append(allocator.iterations_done / allocator.decisions)
    seconds = time.perf_counter() - tic

    r = {name: np.asarray(v) for name, v in returns.items()}
    print(f"\n{'planner':<15}{'mean return':>13}{'95% +-':>9}{'iterations/decision':>22}")
    for name in PLANNERS:
        mean, half = _interval(r[name])
        print(f"{name:<15}{mean:>13.3f}{half:>9.3f}{np.mean(iterations[name]):>22.0f}")
    print("\npaired differences (mean, 95% +-)")
    for a, b in (
        ("oracle", "belief-search"),
        ("oracle", "prior-mean"),
        ("belief-search", "prior-mean"),
        ("belief-search", "most-probable"),
        ("most-probable", "prior-mean"),
    ):
        mean, half = _interval(r[a] - r[b])
        print(f"  {a} - {b:<16}{mean:>8.3f} +- {half:.3f}")
    share, lo, hi = _closed(
        r["oracle"], r["belief-search"], r["prior-mean"], np.random.default_rng(12)
    )
    print(
        f"\nshare of the prior planner's gap to the oracle that belief search closes: "
        f"{share:.2f} (bootstrap 95% {lo:.2f} .. {hi:.2f})"
    )
    print("\nmean posterior of the true type after step " + ", ".join(map(str, STEPS)))
    print(f"  (prior: {1 / len(prior):.3f} each type)")
    for name in PLANNERS:
        cells = "  ".join(f"{v:.3f}" for v in np.mean(belief[name], axis=0))
        print(f"  under {name:<15}{cells}")
    print(f"\n{seconds:.0f} s")
    for a in observing.values():
        a.close()


if __name__ == "__main__":
    main()
