"""Experiment files: what a good file becomes, and how each mistake is reported."""

from __future__ import annotations

import re
import textwrap
from collections import Counter
from pathlib import Path

import pytest
from exp_helpers import SMALL

from taskstream.allocators import registered_names
from taskstream.conveyor import ConveyorConfig
from taskstream.experiments import ExperimentFileError, load, parse
from taskstream.experiments.runner import plan
from taskstream.experiments.spec import format_path, key_lines

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
PAPER_FILE = EXPERIMENTS / "paper.toml"
COMPARISON_FILE = EXPERIMENTS / "comparison.toml"


def test_a_good_file_becomes_frozen_specs():
    spec = parse(SMALL, source="small.toml")
    assert (spec.name, spec.seed, spec.trials) == ("small", 11, 3)
    assert [a.label for a in spec.allocators] == ["Random", "Greedy", "Heuristic"]
    assert spec.allocators[2].options_dict == {"rest_threshold": 2.5}
    n5, n9 = spec.scenarios
    assert n5.config == ConveyorConfig(n=5, horizon=5)
    assert n5.allocators == ("Random", "Greedy", "Heuristic")
    assert n9.allocators == ("Greedy", "Heuristic")  # the file's order, not the list's
    assert (n5.arrivals, n9.arrivals) == ("paper", "bernoulli")
    assert spec.n_trials == 3 * (3 + 2)
    with pytest.raises(AttributeError):
        spec.trials = 4


def test_key_lines_follow_headers_arrays_and_inline_tables():
    lines = key_lines(SMALL)
    text = SMALL.splitlines()
    assert text[lines[("experiment", "trials")] - 1].startswith("trials")
    assert text[lines[("allocator", 2, "options", "rest_threshold")] - 1].startswith("options")
    assert text[lines[("scenario", 1, "allocators")] - 1].startswith("allocators")
    assert text[lines[("scenario", 1)] - 1] == "[[scenario]]"
    sub = key_lines(
        '[[allocator]]\nname = "a"\n[[allocator]]\nname = "b"\n[allocator.options]\nx = 1\n'
    )
    assert sub[("allocator", 1, "options", "x")] == 6
    assert sub[("allocator", 0, "name")] == 2


def _error(text: str) -> str:
    with pytest.raises(ExperimentFileError) as caught:
        parse(text, source="bad.toml")
    message = str(caught.value)
    assert "\n" not in message
    return message


def _line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


# (how to break SMALL, the line the error must name, what the message must say)
MISTAKES = [
    (
        ("trials = 3", "trials = 0"),
        "trials = 0",
        "experiment.trials: got 0; allowed: an integer >= 1",
    ),
    (("seed = 11", "seed = -1"), "seed = -1", "experiment.seed: got -1"),
    (
        ('name = "small"', 'name = "small"\ncolour = 1'),
        "colour",
        "experiment.colour: unknown key; allowed: name, seed",
    ),
    (("n = 9", "n = 0"), "n = 0", "scenario[1].n: got 0; allowed: an integer from 1 to 62"),
    (
        ("horizon = 5\n\n[[scenario]]", "horizont = 5\n\n[[scenario]]"),
        "horizont",
        "scenario[0].horizont: unknown key; allowed: name, preset, arrivals, allocators, exact, "
        "trials, n, lr_bias",
    ),
    (
        ('name = "greedy"', 'name = "gredy"'),
        'name = "gredy"',
        "allocator[1].name: unknown name 'gredy'; allowed: belief-search, fifo, greedy, "
        "heuristic, ",
    ),
    (
        ("rest_threshold = 2.5", "rest_threshold = 2.5, patience = 3"),
        "rest_threshold",
        "allocator[2].options.patience: allocator 'heuristic': unknown option(s) patience; "
        "allowed: target, entry_box, robot_seeks_box, robot_fallback, rest_threshold",
    ),
    (
        ("rest_threshold = 2.5", 'rest_threshold = "high"'),
        "rest_threshold",
        "allocator[2].options.rest_threshold: rest_threshold: got 'high'; allowed: a number",
    ),
    (
        ('["Heuristic", "Greedy"]', '["Heuristic", "Greedie"]'),
        "Greedie",
        "scenario[1].allocators: unknown allocator label 'Greedie'; "
        "allowed: 'Random', 'Greedy', 'Heuristic'",
    ),
    (
        ('label = "Greedy"', 'label = "Random"'),
        'label = "Random"\nname = "greedy"',
        "allocator[1].label: 'Random' is used twice",
    ),
    (
        ('arrivals = "paper"', 'arrivals = "1101"'),
        '"1101"',
        "scenario[0].arrivals: the fixed sequence has 4 steps but the horizon is 5",
    ),
    (
        ('arrivals = "paper"', 'arrivals = "sometimes"'),
        "sometimes",
        "scenario[0].arrivals: got 'sometimes'; allowed: 'paper', 'boxpusher', 'bernoulli'",
    ),
    (
        ('paper = "greedy"', 'paper = "mcts"'),
        'paper = "mcts"',
        "allocator[1].paper: got 'mcts'; allowed: random, greedy, mcts_random, mcts_heuristic",
    ),
    (
        ('name = "n9"', 'name = "n5"'),
        'name = "n5"\narrivals = "bernoulli"',
        "scenario[1].name: 'n5' is used twice",
    ),
    (
        ('name = "n9"', 'name = "n 9"'),
        '"n 9"',
        "scenario[1].name: got 'n 9'; allowed: letters, digits",
    ),
]


@pytest.mark.parametrize(
    ("change", "where", "says"), MISTAKES, ids=[m[2].split(":")[0] for m in MISTAKES]
)
def test_a_mistake_names_the_line_the_key_and_what_is_allowed(change, where, says):
    old, new = change
    assert old in SMALL
    text = SMALL.replace(old, new, 1)
    first_line = where.split("\n")[0]
    line = _line_of(text, first_line) if "\n" not in where else _line_of_block(text, where)
    message = _error(text)
    assert message.startswith(f"bad.toml:{line}: "), message
    assert says in message


def _line_of_block(text: str, block: str) -> int:
    return text[: text.index(block)].count("\n") + 1


def test_invalid_toml_is_reported_with_its_line():
    message = _error(SMALL.replace("trials = 3", "trials = "))
    assert re.search(r"bad\.toml: not valid TOML: .*line 4", message), message


def test_missing_pieces_are_named():
    assert "experiment: missing table [experiment]" in _error('[[allocator]]\nname = "random"\n')
    head = '[experiment]\nname = "x"\ntrials = 1\n'
    assert "allocator: missing or not a list of tables" in _error(head)
    assert "scenario: missing" in _error(head + '[[allocator]]\nname = "random"\n')
    assert "experiment: missing key 'trials'" in _error('[experiment]\nname = "x"\n')


def test_load_names_an_unreadable_file(tmp_path):
    with pytest.raises(ExperimentFileError, match="cannot read"):
        load(tmp_path / "absent.toml")


def test_format_path():
    assert format_path(("scenario", 1, "n")) == "scenario[1].n"
    assert format_path(("experiment",)) == "experiment"


def test_comparison_file_describes_the_papers_experiments():
    spec = load(COMPARISON_FILE, build=False)
    assert (spec.name, spec.trials) == ("comparison", 50)
    assert {s.name: s.config.n for s in spec.scenarios} == {"n5": 5, "n9": 9, "n13": 13}
    assert all(s.arrivals == "paper" and s.config.horizon == 30 for s in spec.scenarios)
    assert all(s.config.lr_bias == 0 for s in spec.scenarios)
    papers = {a.paper: a for a in spec.allocators if a.paper}
    assert set(papers) == {"random", "greedy", "mcts_random", "mcts_heuristic"}
    assert papers["mcts_random"].name == papers["mcts_heuristic"].name == "mcts"
    assert papers["mcts_random"].options_dict["rollout"] == "random"
    assert papers["mcts_heuristic"].options_dict["rollout"] == "heuristic"
    assert "iterations" in papers["mcts_heuristic"].options_dict
    mcts_h = papers["mcts_heuristic"].label
    assert all(mcts_h in s.allocators for s in spec.scenarios)  # Table IV
    assert set(spec.scenarios[0].allocators) >= {a.label for a in papers.values()}  # Tables I-III


#: The paper's published rows: (paper key, published key, n).
PUBLISHED_ROWS = [
    ("random", "random", 5),
    ("greedy", "greedy", 5),
    ("mcts_random", "mcts_random_rollouts", 5),
    ("mcts_heuristic", "mcts_heuristic", 5),
    ("mcts_heuristic", "mcts_heuristic", 9),
    ("mcts_heuristic", "mcts_heuristic", 13),
]


def test_paper_file_runs_every_published_row_three_ways():
    """The main job: each published row under the authors' rules (beside their trials)
    and the text's, and the lookahead with the optimum or a stored bound at each n."""
    spec = load(PAPER_FILE, build=False)
    assert (spec.name, spec.trials) == ("paper", 50)
    by_label = {a.label: a for a in spec.allocators}
    authors = [s for s in spec.scenarios if s.arrivals == "boxpusher"]
    text = [s for s in spec.scenarios if s.arrivals == "paper"]
    assert len(authors) + len(text) == len(spec.scenarios)
    for s in authors:
        assert s.config == ConveyorConfig.preset("boxpusher", n=s.config.n)
    for s in text:
        assert s.config == ConveyorConfig(n=s.config.n)
    for paper, published, n in PUBLISHED_ROWS:
        assert any(
            by_label[label].published == published
            for s in authors
            if s.config.n == n
            for label in s.allocators
        ), (published, n)
        assert any(
            by_label[label].paper == paper
            for s in text
            if s.config.n == n
            for label in s.allocators
        ), (paper, n)
    assert sorted(s.config.n for s in text) == [5, 9, 13]
    assert all("Lookahead" in s.allocators for s in text)
    assert all(s.exact == (s.config.n == 5) for s in spec.scenarios)
    budgets = {a.label: a.options_dict for a in spec.allocators}
    assert budgets["MCTS, heuristic rollouts"]["iterations"] == 25_000  # no less than before
    assert budgets["Lookahead"]["deepen"] == 8


@pytest.mark.skipif("mcts" not in registered_names(), reason="the mcts allocator is not here yet")
@pytest.mark.parametrize("path", [PAPER_FILE, COMPARISON_FILE], ids=["paper", "comparison"])
def test_paper_files_build_every_allocator(path):
    load(path)


def test_a_scenario_may_set_its_own_trials_and_an_allocators_own_win():
    text = textwrap.dedent(
        """\
        [experiment]
        name = "counts"
        seed = 1
        trials = 4

        [[allocator]]
        name = "greedy"

        [[allocator]]
        name = "heuristic"
        trials = 3

        [[scenario]]
        name = "few"
        trials = 2

        [[scenario]]
        name = "default"
        """
    )
    spec = parse(text)
    counts = Counter((t.scenario, t.allocator) for t in plan(spec))
    assert counts == {
        ("few", "greedy"): 2,
        ("few", "heuristic"): 3,
        ("default", "greedy"): 4,
        ("default", "heuristic"): 3,
    }
    assert spec.n_trials == 12
    with pytest.raises(ExperimentFileError, match=r"scenario\[0\]\.trials: got 0; allowed"):
        parse(text.replace("trials = 2", "trials = 0"))
