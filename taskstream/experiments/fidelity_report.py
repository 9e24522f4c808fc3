"""docs/fidelity.md from the ablation's results (`fidelity.table`): the tables and the
three answers they give, every figure computed here, none typed in."""

from __future__ import annotations

import math

from .fidelity import ITERATIONS, SPEC_ITERATIONS, plan_rows, table

#: The paper's published means (total reward, 50 trials), for the answers' sentences.
PUBLISHED_MCTS_HEURISTIC_N5 = 52.75
PUBLISHED_HUMAN_RESTS = {"random": 3.38, "mcts_heuristic": 6.68}
PAPER_TABLE_III = {"random": 6.5, "mcts_heuristic": 3.3}

COMMAND = "taskstream fidelity --n {n} --trials {trials} --jobs 2"


def _num(value, digits: int = 2, signed: bool = False) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return f"{value:+.{digits}f}" if signed else f"{value:.{digits}f}"


def _delta(value, base, signed: bool = True) -> str:
    if value is None or base is None:
        return "—"
    return _num(value - base, signed=signed)


def _mcts_cell(item: dict, rollout: str) -> str:
    interval = item[f"mcts_{rollout}"]
    if interval is None:
        return "—"
    text = f"{interval.mean:.2f}"
    delta = item[f"mcts_{rollout}_delta"]
    if delta is not None:
        d = delta.difference
        text += f" ({d.mean:+.2f} ± {d.half_width:.2f})"
    return text


def _interaction(base, rules, search, both) -> str:
    """What the two changes do together beyond the sum of what each does alone."""
    if None in (base, rules, search, both):
        return ""
    extra = (both - base) - (rules - base) - (search - base)
    return (
        f"The parts do not add up: {extra:+.2f} of the total comes only from the two "
        "together (the authors' search suits the authors' rules); the rows above say "
        "which single differences move it most."
    )


def _rows_table(items: list[dict], base: dict) -> list[str]:
    lines = [
        "| switched | random | greedy | heuristic | V* policy | clairvoyant | "
        "MCTS, random rollouts | MCTS, heuristic rollouts |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for item in items:
        exact = [
            _num(item[c])
            + (f" ({_delta(item[c], base[c])})" if item is not base and item[c] is not None else "")
            for c in ("random", "greedy", "heuristic", "v_star_policy", "clairvoyant")
        ]
        mcts = [_mcts_cell(item, r) for r in ("random", "heuristic")]
        lines.append(f"| {item['label']} | " + " | ".join(exact + mcts) + " |")
    return lines


def markdown(
    n: int,
    trials: int,
    results: dict[str, dict],
    machine: str = "",
    *,
    horizon: int = 30,
    iterations: int = ITERATIONS,
) -> str:
    items = table(n, trials, results, horizon=horizon, iterations=iterations)
    by_label = {item["label"]: item for item in items}
    rows = plan_rows(n, horizon, iterations)
    spec, authors = by_label[rows[0].label], by_label[rows[1].label]
    rules_only = by_label["the authors' rules and arrivals, the spec's allocators"]
    search_only = by_label["the spec's rules and arrivals, the authors' allocators"]
    more = SPEC_ITERATIONS * iterations // ITERATIONS
    spec_budget = by_label[f"docs/scenario.md's system, MCTS at {more:,} iterations"]
    command = COMMAND.format(n=n, trials=trials)

    def mean(item, rollout="heuristic"):
        interval = item[f"mcts_{rollout}"]
        return None if interval is None else interval.mean

    lines = [
        "# Fidelity: the paper's text against its code, one difference at a time",
        "",
        "taskstream's defaults follow the paper's text (docs/scenario.md); the preset "
        '`"boxpusher"` follows the paper\'s published code. This page measures what each '
        "difference between the two is worth. Starting from each end, one difference is "
        "switched over at a time, and every allocator's expected total reward is measured "
        f"at n = {n}, on each system's own trial arrivals (its fixed list):",
        "",
        "- random, greedy, heuristic, the V* policy (optimal for the planners' Bernoulli "
        "model, played on the list) and the clairvoyant optimum (knowing the list): exact, "
        "by dynamic programming;",
        f"- MCTS with random and with heuristic rollouts, {iterations:,} iterations a "
        f"decision: the mean of {trials} trials with seeds 0 .. {trials - 1}, the same for "
        "every row, and in brackets the paired difference from the row's end with its 95% "
        "interval.",
        "",
        "Exact columns show in brackets the change from the row's end. Regenerate this page "
        f"with `{command}` (about an hour on 2 cores; results are cached in "
        "results/fidelity.jsonl, so an interrupted run resumes).",
    ]
    if machine:
        lines += ["", f"Machine: {machine}."]
    lines += ["", "## The two ends", ""]
    lines += _rows_table([spec, authors, rules_only, search_only, spec_budget], spec)
    for direction, base, title in (
        (
            "spec",
            spec,
            "From docs/scenario.md's system, one of the authors' differences switched on",
        ),
        ("authors", authors, "From the authors' system, one difference switched back off"),
    ):
        lines += ["", f"## {title}", ""]
        lines += _rows_table([i for i in items if i["direction"] == direction], base)

    lines += ["", "## What the tables answer", ""]
    s25, s5, a = mean(spec_budget), mean(spec), mean(authors)
    r_only, s_only = mean(rules_only), mean(search_only)
    lines += [
        "**How much of docs/scenario.md's MCTS figure against the paper's is the rules, and "
        "how much the search.** MCTS with heuristic rollouts: "
        f"{_num(s25)} under docs/scenario.md's system at {more:,} iterations "
        f"(experiments/paper.toml's budget), {_num(s5)} at {iterations:,}; "
        f"{_num(a)} under the authors' system (published: {PUBLISHED_MCTS_HEURISTIC_N5}). "
        f"Changing the rules and arrivals alone (the spec's search) gives {_num(r_only)} "
        f"({_delta(r_only, s5)}); changing the search alone (the spec's rules) gives "
        f"{_num(s_only)} ({_delta(s_only, s5)}); the two together {_delta(a, s5)}. "
        + _interaction(s5, r_only, s_only, a),
        "",
    ]
    v_star, clair = authors["v_star_policy"], authors["clairvoyant"]
    lines += [
        "**How far the authors' MCTS was from the optimum of its own problem.** Under the "
        f"authors' rules and arrivals the V* policy gets {_num(v_star)} and the clairvoyant "
        f"optimum {_num(clair)}; their MCTS with heuristic rollouts gets {_num(a)}, "
        f"{_delta(v_star, a, signed=False)} below the V* policy, and with random rollouts "
        f"{_num(mean(authors, 'random'))}.",
        "",
    ]
    rests = authors["mcts_heuristic_rests"]
    lines += [
        "**What Table III measured.** The table's rest counts are computed nowhere in the "
        "authors' code. The human's rest actions per trial are, in the published trials, "
        f"{PUBLISHED_HUMAN_RESTS['random']} for random and "
        f"{PUBLISHED_HUMAN_RESTS['mcts_heuristic']} for MCTS with heuristic rollouts; here "
        f"random gives {horizon} / {n + 4} = {horizon / (n + 4):.2f} in expectation (one action in "
        f"{n + 4} is rest) and the authors' MCTS {_num(rests)}. The table's "
        f"{PAPER_TABLE_III['random']} (random) and {PAPER_TABLE_III['mcts_heuristic']} "
        "(MCTS) are these two figures with the rows' labels swapped.",
    ]
    return "\n".join(lines) + "\n"
