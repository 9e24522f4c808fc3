"""The report of an experiment: the paper's tables with our figures beside them, the
authors' published trials beside ours with two-sample tests, every cell's metrics,
paired differences, and the paper's Fig. 3 and Fig. 4.

Input is the store's rows (plain dicts), output a folder with report.md,
report.html and PNG figures. The document is a list of blocks rendered twice, so
the Markdown and the HTML always say the same thing.
"""

from __future__ import annotations

import json
import math
import textwrap
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .document import Block, render_html, render_markdown
from .document import table as _table
from .hidden_report import hidden_blocks
from .ranking import SWAP, PairChange, RankingComparison, compare_rankings
from .reference import (
    PAPER_ALLOCATORS,
    PAPER_RESULTS,
    PAPER_SETTINGS,
    PAPER_TABLES,
    PUBLISHED_ALLOCATORS,
    PublishedTrials,
    published_settings,
    published_trials,
)
from .stats import Interval, mean_interval, paired_difference, two_sample_test

#: A test against the published trials rejects below this p-value.
REJECT_LEVEL = 0.01

#: Metric -> (heading, decimals).
METRIC_FORMAT = {
    "total_reward": ("total reward", 1),
    "packed": ("packed", 2),
    "packed_before_last": ("packed after 29 steps", 2),
    "missed": ("missed", 2),
    "arrived": ("arrived", 1),
    "collisions": ("collisions", 2),
    "human_failures": ("human failures", 2),
    "rests": ("rests", 2),
    "human_rests": ("human rests", 2),
    "robot_rests": ("robot rests", 2),
    "decision_seconds": ("planning s/decision", 4),
    "wall_seconds": ("wall s/trial", 2),
}
SUMMARY_METRICS = (
    "total_reward",
    "packed",
    "missed",
    "collisions",
    "human_failures",
    "human_rests",
    "robot_rests",
    "decision_seconds",
    "wall_seconds",
)
PAIRED_METRICS = ("total_reward", "packed")


@dataclass(frozen=True)
class Cell:
    """The trials of one allocator in one scenario, ordered by trial index."""

    scenario: str
    allocator: str
    paper: str | None
    n: int
    config: dict
    arrivals: str
    rows: tuple[dict, ...]
    published: str | None = None
    """The authors' published trials it stands beside (at n), if any."""

    @property
    def published_trials(self) -> PublishedTrials | None:
        return published_trials().get((self.published, self.n)) if self.published else None

    def values(self, metric: str) -> np.ndarray:
        return np.array([r[metric] for r in self.rows], dtype=np.float64)

    def interval(self, metric: str) -> Interval:
        return mean_interval(self.values(metric))

    def by_trial(self, metric: str) -> dict[int, float]:
        return {r["trial"]: r[metric] for r in self.rows}


def cells_of(rows: list[dict]) -> list[Cell]:
    """Group rows into cells: scenarios by (n, name), allocators in the paper's order."""
    groups: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for row in rows:
        groups[row["scenario"], row["allocator"]].append(row)
    cells = []
    for (scenario, allocator), members in groups.items():
        members.sort(key=lambda r: r["trial"])
        first = members[0]
        cells.append(
            Cell(
                scenario,
                allocator,
                first["paper"],
                first["n"],
                json.loads(first["scenario_config"]),
                first["arrivals"],
                tuple(members),
                first.get("published"),
            )
        )
    order = list(PAPER_ALLOCATORS)
    published = list(PUBLISHED_ALLOCATORS)

    def key(cell: Cell):
        if cell.paper in order:
            rank = order.index(cell.paper)
        elif cell.published in published:
            rank = published.index(cell.published)
        else:
            rank = len(order)
        return cell.n, cell.scenario, rank, cell.allocator

    return sorted(cells, key=key)


# --- the document ---------------------------------------------------------------------


def _fmt(interval: Interval, metric: str) -> str:
    return "—" if interval.n == 0 else interval.format(METRIC_FORMAT[metric][1])


def _fmt_p(p: float) -> str:
    if math.isnan(p):
        return "—"
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def _paper_fmt(key: tuple[str, int], metric: str) -> str:
    figure = PAPER_RESULTS.get(key, {}).get(metric)
    if figure is None:
        return "—"
    digits = METRIC_FORMAT[metric][1]
    if figure.half_width is None:
        return f"{figure.mean:.{digits}f}"
    return f"{figure.mean:.{digits}f} ± {figure.half_width:.{digits}f}"


def _differences_from_paper(cell: Cell, *, trials: bool = True) -> list[str]:
    """How a cell's settings differ from the paper's (horizon, lr_bias, arrivals, trials)."""
    notes = []
    for name in ("horizon", "lr_bias"):
        if cell.config.get(name) != PAPER_SETTINGS[name]:
            notes.append(f"{name} {cell.config.get(name)}")
    if cell.arrivals != PAPER_SETTINGS["arrivals"]:
        notes.append(f"arrivals {cell.arrivals}")
    if trials and len(cell.rows) != PAPER_SETTINGS["trials"]:
        notes.append(f"{len(cell.rows)} trials")
    return notes


def paper_table_blocks(cells: list[Cell]) -> list[Block]:
    blocks = [Block("h2", "The paper's tables, ours beside them")]
    blocks.append(
        Block(
            "p",
            "Ours: mean ± half-width of the 95% Student-t interval over trials. Paper: as "
            "published. 'rests' counts rest actions of both agents.",
        )
    )
    for table in PAPER_TABLES:
        published = {m for key in table.rows for m in PAPER_RESULTS.get(key, {})}
        header = ["allocator", "n", "scenario", "trials"]
        for metric in table.metrics:
            name = METRIC_FORMAT[metric][0]
            header += [f"{name} (ours)"] + ([f"{name} (paper)"] if metric in published else [])
        rows, notes = [], []
        for key in table.rows:
            matches = [c for c in cells if c.paper == key[0] and c.n == key[1]]
            if not matches:
                row = [PAPER_ALLOCATORS[key[0]], str(key[1]), "not run", "0"]
                for metric in table.metrics:
                    row += ["—"] + ([_paper_fmt(key, metric)] if metric in published else [])
                rows.append(row)
            for cell in matches:
                row = [cell.allocator, str(cell.n), cell.scenario, str(len(cell.rows))]
                for metric in table.metrics:
                    row.append(_fmt(cell.interval(metric), metric))
                    if metric in published:
                        row.append(_paper_fmt(key, metric))
                rows.append(row)
                differs = _differences_from_paper(cell)
                if differs:
                    notes.append(f"{cell.allocator} in {cell.scenario}: {', '.join(differs)}")
        blocks.append(Block("h3", table.title))
        blocks.append(_table(header, rows))
        if notes:
            blocks.append(Block("p", "Differs from the paper's settings: " + "; ".join(notes)))
    return blocks


def _differences_from_published(cell: Cell) -> list[str]:
    """How a cell differs from the authors' experiment it stands beside: the scenario's
    rules (the "boxpusher" preset at its n), the arrivals, the allocator and its options."""
    from ..conveyor import ConveyorConfig

    notes = []
    authors = ConveyorConfig.preset("boxpusher", n=cell.n).to_dict()
    for name, value in authors.items():
        if cell.config.get(name) != value:
            notes.append(f"{name} {cell.config.get(name)} (theirs {value})")
    if cell.arrivals != "boxpusher":
        notes.append(f"arrivals {cell.arrivals} (theirs boxpusher)")
    name, options = published_settings(cell.published)
    first = cell.rows[0]
    if first["allocator_name"] != name:
        notes.append(f"allocator {first['allocator_name']} (theirs {name})")
    else:
        ours = json.loads(first["allocator_options"] or "{}")
        for key in sorted(set(ours) | set(options)):
            if ours.get(key) != options.get(key):
                notes.append(f"{key} {ours.get(key)} (theirs {options.get(key)})")
    return notes


def _fmt2(interval: Interval) -> str:
    return "—" if interval.n == 0 else interval.format(2)


def published_blocks(cells: list[Cell]) -> list[Block]:
    """Ours beside the authors' published trials: means, intervals and two-sample tests."""
    members = [c for c in cells if c.published_trials is not None]
    if not members:
        return []
    blocks = [
        Block("h2", "The authors' published trials, ours beside them"),
        Block(
            "p",
            "Published: the per-trial results printed by the authors' code (50 trials an "
            "experiment; the script named), mean ± half-width of the 95% Student-t interval, "
            "computed here from those trials. Ours and theirs share no random numbers, so "
            "each row tests our trials against theirs as independent samples: Welch's t-test "
            "and the Mann-Whitney U test, both two-sided; a row is flagged when either "
            f"p-value is below {REJECT_LEVEL:g}.",
        ),
    ]
    header = [
        "allocator",
        "n",
        "scenario",
        "published (script)",
        "trials (ours / theirs)",
        "total reward (ours)",
        "total reward (published)",
        "ours - published",
        "Welch p",
        "Mann-Whitney p",
        f"at {REJECT_LEVEL:g}",
    ]
    rows, rejected, notes = [], [], []
    for cell in members:
        theirs = cell.published_trials
        ours = cell.values("total_reward")
        test = two_sample_test(ours, theirs.values("total_reward"))
        flag = "rejects" if test.rejects(REJECT_LEVEL) else "does not reject"
        if test.rejects(REJECT_LEVEL):
            rejected.append(f"{cell.allocator} in {cell.scenario}")
        rows.append(
            [
                cell.allocator,
                str(cell.n),
                cell.scenario,
                f"{cell.published} ({theirs.script})",
                f"{len(ours)} / {theirs.trials}",
                _fmt2(mean_interval(ours)),
                _fmt2(mean_interval(theirs.values("total_reward"))),
                f"{ours.mean() - theirs.values('total_reward').mean():+.2f}",
                _fmt_p(test.welch_p),
                _fmt_p(test.mann_whitney_p),
                flag,
            ]
        )
        differs = _differences_from_published(cell)
        if differs:
            notes.append(f"{cell.allocator} in {cell.scenario}: {', '.join(differs)}")
    blocks.append(Block("h3", "Total reward"))
    blocks.append(_table(header, rows))
    if rejected:
        blocks.append(
            Block("p", f"Rejected at {REJECT_LEVEL:g} (either test): " + "; ".join(rejected) + ".")
        )
    else:
        blocks.append(Block("p", f"No row is rejected at {REJECT_LEVEL:g} by either test."))
    if notes:
        blocks.append(Block("p", "Differs from the authors' settings: " + "; ".join(notes)))
    blocks += _published_counts(members)
    return blocks


#: (metric, heading) of the published comparison's second table.
_PUBLISHED_COUNTS = (
    ("packed_before_last", "packed after 29 steps"),
    ("packed", "packed after 30 steps"),
    ("human_rests", "human rests"),
    ("robot_rests", "robot rests"),
)


def _published_counts(members: list[Cell]) -> list[Block]:
    header = ["allocator", "n", "scenario"]
    for _, name in _PUBLISHED_COUNTS:
        header += [f"{name} (ours)", f"{name} (published)", "Welch p"]
    rows = []
    for cell in members:
        theirs = cell.published_trials
        row = [cell.allocator, str(cell.n), cell.scenario]
        for metric, _ in _PUBLISHED_COUNTS:
            ours, published = cell.values(metric), theirs.values(metric)
            row += [
                _fmt2(mean_interval(ours)),
                _fmt2(mean_interval(published)),
                _fmt_p(two_sample_test(ours, published).welch_p),
            ]
        rows.append(row)
    return [
        Block("h3", "Packed and rests"),
        Block(
            "p",
            "The paper's tables give packed after 29 steps (the last state its code "
            "printed); after 30 steps is the trial's end. Rests are the human's (and "
            "the robot's) rest actions. Welch p: the same test as above, for information.",
        ),
        _table(header, rows),
    ]


def summary_blocks(cells: list[Cell]) -> list[Block]:
    blocks = [Block("h2", "Every allocator in every scenario")]
    header = ["scenario", "allocator", "trials"] + [METRIC_FORMAT[m][0] for m in SUMMARY_METRICS]
    rows = [
        [c.scenario, c.allocator, str(len(c.rows))]
        + [_fmt(c.interval(m), m) for m in SUMMARY_METRICS]
        for c in cells
    ]
    blocks.append(_table(header, rows))
    return blocks


def paired_blocks(cells: list[Cell]) -> list[Block]:
    blocks = [
        Block("h2", "Paired differences"),
        Block(
            "p",
            "Trial i of every allocator in a scenario meets the same arrivals and the same "
            "draws of human and robot outcomes, so allocators are compared trial by trial: "
            "mean of (A - B) ± 95% interval, and the two-sided paired t-test's p-value.",
        ),
    ]
    by_scenario: dict[str, list[Cell]] = defaultdict(list)
    for cell in cells:
        by_scenario[cell.scenario].append(cell)
    for scenario, members in by_scenario.items():
        if len(members) < 2:
            continue
        header = ["A", "B", "pairs"]
        for metric in PAIRED_METRICS:
            header += [f"{METRIC_FORMAT[metric][0]}: A - B", "p"]
        rows = []
        for i, a in enumerate(members):
            for b in members[i + 1 :]:
                row = [b.allocator, a.allocator]
                pairs = 0
                for metric in PAIRED_METRICS:
                    va, vb = a.by_trial(metric), b.by_trial(metric)
                    trials = sorted(set(va) & set(vb))
                    pairs = len(trials)
                    d = paired_difference([vb[t] for t in trials], [va[t] for t in trials])
                    row += [_fmt(d.difference, metric), _fmt_p(d.p_value)]
                rows.append(row[:2] + [str(pairs)] + row[2:])
        blocks.append(Block("h3", f"Scenario {scenario} (n = {members[0].n})"))
        blocks.append(_table(header, rows))
    return blocks


def ranking_of(
    cells: list[Cell], baseline: str | None = None, metric: str = "total_reward"
) -> RankingComparison | None:
    """The ranking comparison (ranking.py) of the cells' scenarios, in the report's order."""
    values: dict[str, dict[str, dict[int, float]]] = defaultdict(dict)
    for cell in cells:
        values[cell.scenario][cell.allocator] = cell.by_trial(metric)
    return compare_rankings(values, baseline=baseline, metric=metric)


def _verdict(pair: PairChange) -> str:
    """What the changes table says of a pair."""
    if pair.kind == SWAP:
        return "swap, both intervals exclude 0" if pair.clear else "swap within noise"
    if pair.here.difference.mean == 0:
        return "tied here"
    return "tied in the baseline"


def ranking_blocks(comparison: RankingComparison | None) -> list[Block]:
    """Ranks allocator x scenario, each scenario's agreement with the baseline, and the
    pairs whose order changes, with paired differences and 95% intervals."""
    if comparison is None:
        return []
    c = comparison
    name = METRIC_FORMAT[c.metric][0]
    digits = METRIC_FORMAT[c.metric][1]
    others = [a for a in c.allocators if a not in c.common]
    text = (
        f"Each scenario's allocators ranked by mean {name} (1: the best; equal means share a "
        "rank; the mean after the colon; —: absent from the scenario), against the baseline "
        f"scenario {c.baseline} (the scenario named 'baseline', else the first; 'experiment "
        "report --baseline' chooses another). "
    )
    if not c.among_common:
        text += "Each scenario ranks its own allocators (fewer than two run in every scenario)"
    else:
        text += "Ranks are taken among the allocators every scenario runs"
        if others:
            text += (
                "; an allocator run in only some scenarios ("
                + ", ".join(others)
                + ") is shown in parentheses at the place it would take among them"
            )
    blocks = [
        Block("h2", "How the ranking changes across scenarios"),
        Block("p", text + "."),
    ]
    rows = []
    for allocator in c.allocators:
        row = [allocator]
        for scenario in c.scenarios:
            rank = c.rank(allocator, scenario)
            if rank is None:
                row.append("—")
                continue
            place = str(rank) if allocator in c.common or not c.among_common else f"({rank})"
            row.append(f"{place}: {c.means[allocator, scenario].mean:.{digits}f}")
        rows.append(row)
    header = ["allocator"] + [f"{s} (baseline)" if s == c.baseline else s for s in c.scenarios]
    blocks.append(_table(header, rows))
    blocks.append(Block("h3", "Agreement with the baseline"))
    blocks.append(
        Block(
            "p",
            "Every pair of allocators run both in the baseline and in the scenario: in the "
            "baseline's order, swapped, or tied in one of the two (equal means); a swap is "
            "clear when the paired 95% intervals of the difference exclude 0 in both "
            "scenarios. Kendall's tau-b compares the two scenarios' means over the "
            "allocators run in both (1: the same order, -1: reversed).",
        )
    )
    agreement_rows = []
    for scenario in c.scenarios[1:]:
        a = c.agreement(scenario)
        clear = sum(1 for p in c.pairs if p.scenario == scenario and p.clear)
        tau = "—" if math.isnan(a.kendall_tau) else f"{a.kendall_tau:+.2f}"
        agreement_rows.append(
            [scenario, str(a.pairs), str(a.same), str(a.swapped), str(clear), str(a.tied), tau]
        )
    blocks.append(
        _table(
            ["scenario", "pairs", "same order", "swapped", "clear swaps", "tied", "Kendall tau"],
            agreement_rows,
        )
    )
    blocks.append(Block("h3", "Pairs whose order changes"))
    changes = c.changes()
    if not changes:
        blocks.append(Block("p", "Every pair keeps the baseline's order in every scenario."))
        return blocks
    blocks.append(
        Block(
            "p",
            f"A: the allocator ahead in the baseline. A - B: the mean over trials with the "
            f"same index of A's {name} minus B's ± the 95% Student-t half-width, with the "
            "paired t-test's p-value here. Change: (A - B here) - (A - B in the baseline); "
            "the two scenarios share no seeds, so its interval is Welch's.",
        )
    )
    rows = []
    for pair in changes:
        rows.append(
            [
                pair.scenario,
                pair.above,
                pair.below,
                f"{pair.baseline.difference.n} / {pair.here.difference.n}",
                _fmt_diff(pair.baseline.difference),
                _fmt_diff(pair.here.difference),
                _fmt_p(pair.here.p_value),
                _fmt_diff(pair.change),
                _verdict(pair),
            ]
        )
    header = [
        "scenario",
        "A",
        "B",
        "pairs (baseline / here)",
        "A - B (baseline)",
        "A - B (here)",
        "p (here)",
        "change",
        "verdict",
    ]
    blocks.append(_table(header, rows))
    return blocks


def _fmt_diff(interval: Interval) -> str:
    if interval.n == 0:
        return "—"
    if math.isnan(interval.half_width):
        return f"{interval.mean:+.2f}"
    return f"{interval.mean:+.2f} ± {interval.half_width:.2f}"


# --- figures --------------------------------------------------------------------------


def figure_distributions(cells: list[Cell], path: Path) -> None:
    """Fig. 3: total reward and packed per allocator, one box and its trials each."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.5), layout="constrained")
    jitter = np.random.default_rng(0)
    for ax, metric in zip(fig.subplots(1, 2), ("total_reward", "packed"), strict=True):
        data = [c.values(metric) for c in cells]
        ax.boxplot(data, showmeans=True)
        label, published = "paper's mean", "published mean"
        for k, (values, cell) in enumerate(zip(data, cells, strict=True), start=1):
            ax.scatter(
                k + jitter.uniform(-0.15, 0.15, values.size), values, s=8, alpha=0.4, color="C0"
            )
            figure = PAPER_RESULTS.get((cell.paper, cell.n), {}).get(metric)
            if figure is not None and not _differences_from_paper(cell, trials=False):
                ax.scatter([k], [figure.mean], marker="D", color="C3", zorder=3, label=label)
                label = None
            theirs = cell.published_trials
            if theirs is not None and not _differences_from_published(cell):
                mean = theirs.values(metric).mean()
                ax.scatter([k], [mean], marker="s", color="C4", zorder=3, label=published)
                published = None
        ax.set_xticks(range(1, len(cells) + 1), [_wrap(c.allocator) for c in cells], fontsize=8)
        ax.set_ylabel(METRIC_FORMAT[metric][0])
        ax.grid(axis="y", alpha=0.3)
        if ax.get_legend_handles_labels()[1]:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Distribution over trials, scenario {cells[0].scenario} (n = {cells[0].n})")
    fig.savefig(path, dpi=110)


def figure_belt_lengths(cells: list[Cell], path: Path) -> bool:
    """Fig. 4: mean total reward and packed against n, a band of one standard deviation.

    Draws every allocator run at two or more belt lengths; False if there is none.
    """
    from matplotlib.figure import Figure

    by_label: dict[str, dict[int, Cell]] = defaultdict(dict)
    for cell in cells:
        by_label[cell.allocator].setdefault(cell.n, cell)
    lines = {label: ns for label, ns in by_label.items() if len(ns) >= 2}
    if not lines:
        return False
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    for ax, metric in zip(fig.subplots(1, 2), ("total_reward", "packed"), strict=True):
        for k, (label, ns) in enumerate(lines.items()):
            xs = sorted(ns)
            stats = [ns[x].interval(metric) for x in xs]
            means = np.array([s.mean for s in stats])
            sds = np.nan_to_num(np.array([s.sd for s in stats]))
            ax.plot(xs, means, marker="o", color=f"C{k}", label=label)
            ax.fill_between(xs, means - sds, means + sds, color=f"C{k}", alpha=0.2)
        paper = sorted(
            (n, f[metric].mean) for (key, n), f in PAPER_RESULTS.items() if key == "mcts_heuristic"
        )
        ax.plot(*zip(*paper, strict=True), "kx--", label="paper: MCTS, heuristic rollouts")
        ax.set_xlabel("belt length n")
        ax.set_ylabel(f"mean {METRIC_FORMAT[metric][0]}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Against belt length (band: one standard deviation over trials)")
    fig.savefig(path, dpi=110)
    return True


def figure_ranking(comparison: RankingComparison, path: Path) -> None:
    """Each allocator's mean (95% interval) and rank in every scenario, the baseline first."""
    from matplotlib.figure import Figure

    c = comparison
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    means_ax, ranks_ax = fig.subplots(1, 2)
    xs = np.arange(len(c.scenarios), dtype=np.float64)
    spread = 0.6 / max(1, len(c.allocators))
    for k, allocator in enumerate(c.allocators):
        found = [c.means.get((allocator, s)) for s in c.scenarios]
        mean = np.array([i.mean if i else np.nan for i in found])
        half = np.array([i.half_width if i else np.nan for i in found])
        offset = (k - (len(c.allocators) - 1) / 2) * spread
        means_ax.errorbar(
            xs + offset, mean, yerr=half, fmt="o", color=f"C{k}", capsize=2, label=allocator
        )
        ranks = [c.rank(allocator, s) for s in c.scenarios]
        ranks_ax.plot(
            xs,
            [np.nan if r is None else r for r in ranks],
            marker="o",
            color=f"C{k}",
            linestyle="-" if allocator in c.common else ":",
            label=allocator,
        )
    ticks = [_wrap(f"{s} (baseline)" if s == c.baseline else s) for s in c.scenarios]
    for ax in (means_ax, ranks_ax):
        ax.set_xticks(xs, ticks, fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    means_ax.set_ylabel(f"mean {METRIC_FORMAT[c.metric][0]} (95% interval)")
    means_ax.legend(fontsize=8)
    ranks_ax.set_ylabel("rank (1: the best)")
    ranks_ax.set_yticks(range(1, max(c.ranks.values()) + 1))
    ranks_ax.invert_yaxis()
    fig.suptitle("The ranking across scenarios (dotted: an allocator not run in every scenario)")
    fig.savefig(path, dpi=110)


def _wrap(label: str, width: int = 12) -> str:
    """A tick label broken into lines of about `width` characters."""
    return textwrap.fill(label, width=width, break_long_words=False)


@dataclass(frozen=True)
class ReportFiles:
    markdown: Path
    html: Path
    figures: tuple[Path, ...]


def exact_blocks(cells: list[Cell], exact: dict[str, dict]) -> list[Block]:
    """Each allocator's optimality gap, and exact expectations beside sampled means, for the
    scenarios whose exact values were computed (`exact = true`)."""
    scenarios = [s for s in dict.fromkeys(c.scenario for c in cells) if s in exact]
    if not scenarios:
        return []
    blocks = [
        Block("h2", "Exact values and optimality gaps"),
        Block(
            "p",
            "By dynamic programming over every reachable state (taskstream.exact): V* is the "
            "best expected total reward an allocator knowing only that boxes arrive "
            "Bernoulli(p) can reach; the clairvoyant bound is the best knowing the fixed "
            "arrival sequence in advance, which no online allocator beats. Gap: the optimum "
            "minus our mean. 'exact' is the allocator's exact expectation, where it has one.",
        ),
    ]
    for scenario in scenarios:
        values = exact[scenario]
        members = [c for c in cells if c.scenario == scenario]
        optimum = values["optimum"]["total_reward"]
        kind = "clairvoyant bound" if values["optimum_kind"] == "clairvoyant" else "V*"
        header = [
            "allocator",
            "total reward (ours)",
            "total reward (exact)",
            "packed (ours)",
            "packed (exact)",
            f"gap below the {kind}",
        ]
        rows = []
        for cell in members:
            reward = cell.interval("total_reward")
            known = exact_of(values, cell.rows[0])
            rows.append(
                [
                    cell.allocator,
                    _fmt(reward, "total_reward"),
                    f"{known['total_reward']:.2f}" if known else "—",
                    _fmt(cell.interval("packed"), "packed"),
                    f"{known['packed']:.2f}" if known else "—",
                    f"{optimum - reward.mean:.2f}",
                ]
            )
        policy = values["allocators"]["optimal"]
        rows.append(
            [
                "V* policy (exact)",
                "—",
                f"{policy['total_reward']:.2f}",
                "—",
                f"{policy['packed']:.2f}",
                f"{optimum - policy['total_reward']:.2f}",
            ]
        )
        for name, pair in (
            ("V*, Bernoulli arrivals", values["v_star"]),
            ("clairvoyant bound", values["clairvoyant"]),
        ):
            if pair is not None:
                rows.append(
                    [name, "—", f"{pair['total_reward']:.2f}", "—", f"{pair['packed']:.2f}", "—"]
                )
        blocks.append(
            Block("h3", f"Scenario {scenario} (n = {members[0].n}, {values['arrivals']})")
        )
        blocks.append(_table(header, rows))
    return blocks


def _by_rules(values: dict) -> dict[str, dict]:
    """variant -> allocators of a stored exact solution (one made before `by_rules`: its
    own variant's)."""
    return values.get("by_rules") or {values.get("rules", "spec"): values["allocators"]}


def exact_of(values: dict, row: dict) -> dict | None:
    """The exact expectation of a trial row's allocator, if the solution has it: an
    allocator the solver evaluates, built with exactly one stored variant's options."""
    from ..allocators import allocator_presets

    name = row["allocator_name"]
    if name not in values["allocators"]:
        return None
    options = json.loads(row["allocator_options"] or "{}")
    presets = allocator_presets(name)
    for rules, allocators in _by_rules(values).items():
        if presets.get(rules) == options:
            return allocators[name]
    return None


#: Exact policy -> the published experiment (key, at the scenario's n) it stands beside.
_EXACT_PUBLISHED = {"random": "random", "greedy": "greedy"}


def exact_published_blocks(cells: list[Cell], exact: dict[str, dict]) -> list[Block]:
    """The exact expectations under the authors' rules beside the published intervals, for
    scenarios with exact values and allocators that stand beside published trials."""
    scenarios = [
        s
        for s in dict.fromkeys(c.scenario for c in cells if c.published_trials is not None)
        if s in exact
    ]
    if not scenarios:
        return []
    blocks = [
        Block("h3", "Exact expectations beside the published trials"),
        Block(
            "p",
            "The exact expected total reward (taskstream.exact, the authors' variants of "
            "greedy and heuristic) of each policy, beside the 95% Student-t interval of the "
            "published trials of the same policy; 'inside' says whether the exact value lies "
            "in it. The heuristic (the MCTS rollout policy) and the optimum were not "
            "published on their own.",
        ),
    ]
    for scenario in scenarios:
        values = exact[scenario]
        n = next(c.n for c in cells if c.scenario == scenario)
        variants = _by_rules(values)
        # Random and the optimum are the same in every variant; greedy and heuristic not.
        authors = variants.get("boxpusher") or {
            k: v for k, v in values["allocators"].items() if k in ("random", "optimal")
        }
        rows = []
        for name in ("random", "greedy", "heuristic", "optimal"):
            pair = authors.get(name)
            label = "V* policy" if name == "optimal" else name
            rows.append(_exact_published_row(label, pair, _EXACT_PUBLISHED.get(name), n))
        for label, pair in (
            ("V*, Bernoulli arrivals", values["v_star"]),
            ("clairvoyant bound", values["clairvoyant"]),
        ):
            if pair is not None:
                rows.append(_exact_published_row(label, pair, None, n))
        header = [
            "policy",
            "total reward (exact)",
            "packed after 30 steps (exact)",
            "published (script)",
            "total reward (published)",
            "inside",
        ]
        blocks.append(Block("p", f"Scenario {scenario} (n = {n}, {values['arrivals']}):"))
        blocks.append(_table(header, rows))
        if "boxpusher" not in variants:
            blocks.append(
                Block(
                    "p",
                    "These exact values are of the spec variants of greedy and heuristic, "
                    "not the authors' (no allocator here is built with their preset).",
                )
            )
        bound = values["optimum"]["total_reward"]
        above = [
            f"{key} ({t.values('total_reward').mean():.2f})"
            for (key, length), t in published_trials().items()
            if length == n and t.values("total_reward").mean() > bound
        ]
        blocks.append(
            Block(
                "p",
                f"No online allocator's expectation exceeds the optimum ({bound:.2f}); "
                + (
                    "published means above it: " + ", ".join(above) + "."
                    if above
                    else f"every published mean at n = {n} is below it."
                ),
            )
        )
    return blocks


def _exact_published_row(label: str, pair: dict | None, key: str | None, n: int) -> list[str]:
    if pair is None:
        return [label, "—", "—", "—", "—", "—"]
    trials = published_trials().get((key, n)) if key else None
    row = [label, f"{pair['total_reward']:.2f}", f"{pair['packed']:.2f}"]
    if trials is None:
        return row + ["—", "—", "—"]
    interval = mean_interval(trials.values("total_reward"))
    inside = interval.low <= pair["total_reward"] <= interval.high
    return row + [f"{key} ({trials.script})", _fmt2(interval), "yes" if inside else "no"]


def write_report(
    rows: list[dict],
    out_dir: str | Path,
    *,
    title: str | None = None,
    exact: dict[str, dict] | None = None,
    viewers: bool = True,
    baseline: str | None = None,
) -> ReportFiles:
    """Write report.md, report.html and the figures of one experiment's rows.

    `exact`: scenario -> `taskstream.exact.exact_values` dict, for the optimality gaps.
    `viewers`: replay each cell's best, median and worst trial into viewers/*.html.
    `baseline`: the scenario the ranking across scenarios compares with (default: the
    one named "baseline", else the first).
    """
    if not rows:
        raise ValueError("report: no trials to report; run the experiment first")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    experiments = sorted({r["experiment"] for r in rows})
    title = title or f"Experiment {', '.join(experiments)}"
    cells = cells_of(rows)
    ranking = ranking_of(cells, baseline)
    exact = exact or {}
    hidden_exact = {k: v for k, v in exact.items() if "pomdp_value" in v}
    exact = {k: v for k, v in exact.items() if k not in hidden_exact}
    versions = sorted({r["version"] or "?" for r in rows})
    blocks = [
        Block("h1", title),
        Block(
            "p",
            f"{len(rows)} trials in {len(cells)} (scenario, allocator) cells; taskstream "
            f"{', '.join(versions)}; {sum(r['wall_seconds'] or 0 for r in rows):.1f} s of "
            "trial wall time in all.",
        ),
    ]
    if any(c.paper for c in cells) or not any(c.published for c in cells):
        blocks += paper_table_blocks(cells)
    blocks += published_blocks(cells)
    blocks += exact_published_blocks(cells, exact or {})
    blocks += exact_blocks(cells, exact or {})
    blocks += summary_blocks(cells)
    if viewers:
        blocks += viewer_blocks(cells, out)
    blocks += paired_blocks(cells)
    hidden, figures = hidden_blocks(cells, out, hidden_exact)
    blocks += hidden
    blocks += ranking_blocks(ranking)

    blocks.append(Block("h2", "Figures"))
    scenarios = list(dict.fromkeys(c.scenario for c in cells))
    for k, scenario in enumerate(scenarios):
        members = [c for c in cells if c.scenario == scenario]
        path = out / f"fig3-{scenario}.png"
        figure_distributions(members, path)
        figures.append(path)
        caption = (
            f"Fig. 3{'' if k == 0 else ' (more)'}: distributions of total reward and packed "
            f"per allocator, scenario {scenario} (n = {members[0].n}); red diamonds: the paper's "
            "means (where the settings are the paper's)."
        )
        if any(c.published for c in members):
            caption = caption[:-1] + (
                "; purple squares: the means of the authors' published trials (where the "
                "settings are theirs)."
            )
        blocks += [Block("h3", caption), Block("img", path.name, header=(caption,))]
    path = out / "fig4.png"
    if figure_belt_lengths(cells, path):
        figures.append(path)
        caption = (
            "Fig. 4: mean total reward and packed against belt length, with a band of one "
            "standard deviation; crosses: the paper's MCTS with heuristic rollouts."
        )
        blocks += [Block("h3", caption), Block("img", path.name, header=(caption,))]
    else:
        blocks.append(Block("p", "Fig. 4 needs an allocator run at two or more belt lengths."))
    if ranking is not None:
        path = out / "ranking.png"
        figure_ranking(ranking, path)
        figures.append(path)
        caption = (
            f"The ranking across scenarios: mean {METRIC_FORMAT[ranking.metric][0]} with its "
            f"95% interval, and rank, of every allocator in every scenario (baseline "
            f"{ranking.baseline}); a rank follows the means alone, and 'Pairs whose order "
            "changes' says which swaps the intervals confirm."
        )
        blocks += [Block("h3", caption), Block("img", path.name, header=(caption,))]
    blocks.append(Block("h2", "Settings"))
    blocks.append(_settings_table(cells))

    md = out / "report.md"
    md.write_text(render_markdown(blocks), encoding="utf-8")
    page = out / "report.html"
    page.write_text(render_html(blocks, title), encoding="utf-8")
    return ReportFiles(md, page, tuple(figures))


def viewer_blocks(cells: list[Cell], out: Path) -> list[Block]:
    """Links to the episode viewer of each cell's best, median and worst trial."""
    from .viewers import write_viewers

    rows, seconds, differ = write_viewers(cells, out)
    replays = len({link for row in rows for link in row[2:]})
    text = (
        "Each cell's best, median and worst trial by total reward, replayed from its "
        f"stored seed into the episode viewer (docs/viewer.md): {replays} "
        f"replays in {seconds:.1f} s ('experiment report --no-viewers' skips them)."
    )
    if differ:
        text += " A replay differs from the stored trial (a time-limited search): " + (
            "; ".join(differ) + "."
        )
    return [
        Block("h2", "Watch a trial"),
        Block("p", text),
        _table(["scenario", "allocator", "best", "median", "worst"], rows),
    ]


def _settings_table(cells: list[Cell]) -> Block:
    rows = []
    for c in cells:
        first = c.rows[0]
        changed = {
            k: v for k, v in c.config.items() if k not in ("n",) and v != _default_config().get(k)
        }
        rows.append(
            [
                c.scenario,
                str(c.n),
                c.arrivals,
                json.dumps(changed) if changed else "defaults",
                c.allocator,
                first["allocator_name"],
                first["allocator_options"],
            ]
        )
    header = ["scenario", "n", "arrivals", "other fields", "allocator", "name", "options"]
    return _table(header, rows)


def _default_config() -> dict:
    from ..conveyor import ConveyorConfig

    return ConveyorConfig().to_dict()
