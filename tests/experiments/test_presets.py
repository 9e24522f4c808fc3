"""Experiment files with presets: scenarios and allocators built from a named preset, the
published rows, per-allocator trial counts, and the rules variant of the exact values."""

from __future__ import annotations

import json
import textwrap

import pytest

from taskstream.allocators import allocator_presets
from taskstream.conveyor import ConveyorConfig
from taskstream.experiments import ExperimentFileError, ResultStore, parse, plan, run_experiment
from taskstream.experiments.spec import exact_rules_of

FILE = textwrap.dedent(
    """\
    [experiment]
    name = "presets"
    seed = 5
    trials = 2

    [[allocator]]
    label = "Greedy"
    name = "greedy"
    preset = "boxpusher"
    published = "greedy"

    [[allocator]]
    label = "MCTS"
    name = "mcts"
    preset = "boxpusher"
    published = "mcts_heuristic"
    trials = 3
    options = { rollout = "heuristic", iterations = 30 }

    [[scenario]]
    name = "n5"
    preset = "boxpusher"
    arrivals = "boxpusher"
    n = 5

    [[scenario]]
    name = "n9"
    preset = "boxpusher"
    arrivals = "boxpusher"
    n = 9
    horizon = 4
    allocators = ["MCTS"]
    """
)


def test_a_scenario_preset_is_the_config_preset_with_the_other_keys_over_it():
    spec = parse(FILE)
    n5, n9 = spec.scenarios
    assert n5.preset == "boxpusher"
    assert n5.config == ConveyorConfig.preset("boxpusher", n=5)
    assert n9.config == ConveyorConfig.preset("boxpusher", n=9, horizon=4)
    assert n9.config.p_arrival == 0.5  # the preset's planner model at n = 9
    text = FILE.replace("n = 9\n", "n = 9\np_arrival = 0.7\n")
    assert parse(text).scenarios[1].config.p_arrival == 0.7


def test_an_allocator_preset_is_applied_under_the_files_options():
    spec = parse(FILE)
    mcts = spec.allocator("MCTS")
    expected = {**allocator_presets("mcts")["boxpusher"], "rollout": "heuristic", "iterations": 30}
    assert mcts.settings() == expected
    assert mcts.options_dict == {"rollout": "heuristic", "iterations": 30}
    tasks = [t for t in plan(spec) if t.allocator == "MCTS"]
    assert all(dict(t.options) == expected and t.preset == "boxpusher" for t in tasks)


def test_an_allocator_may_run_its_own_number_of_trials(tmp_path):
    spec = parse(FILE)
    assert spec.n_trials == 2 + 3 + 3
    tasks = plan(spec)
    assert [t.trial for t in tasks] == [0, 0, 0, 1, 1, 1, 2, 2]  # trial index outermost
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        rows = store.rows("presets")
    counts = {(r["scenario"], r["allocator"]): 0 for r in rows}
    for r in rows:
        counts[r["scenario"], r["allocator"]] += 1
    assert counts == {("n5", "Greedy"): 2, ("n5", "MCTS"): 3, ("n9", "MCTS"): 3}
    mcts = next(r for r in rows if r["allocator"] == "MCTS")
    assert mcts["allocator_preset"] == "boxpusher" and mcts["published"] == "mcts_heuristic"
    assert json.loads(mcts["allocator_options"]) == spec.allocator("MCTS").settings()


@pytest.mark.parametrize(
    "old, new, says",
    [
        (
            'preset = "boxpusher"\narrivals = "boxpusher"\nn = 5',
            'preset = "paper"\narrivals = "boxpusher"\nn = 5',
            "presets.toml:22: scenario[0].preset: got 'paper'; allowed: spec, boxpusher",
        ),
        (
            'name = "greedy"\npreset = "boxpusher"',
            'name = "greedy"\npreset = "authors"',
            "presets.toml:9: allocator[0].preset: got 'authors'; allowed: spec, boxpusher",
        ),
        (
            'published = "greedy"',
            'published = "greedy_n5"',
            "presets.toml:10: allocator[0].published: got 'greedy_n5'; allowed: random, greedy, "
            "mcts_random_rollouts, mcts_heuristic",
        ),
        (
            'published = "mcts_heuristic"',
            'published = "mcts_random_rollouts"',
            "presets.toml:16: allocator[1].published: 'mcts_random_rollouts' runs in scenario "
            "'n9' with n = 9, but was published at n = 5 only",
        ),
        ("trials = 3", "trials = 0", "presets.toml:17: allocator[1].trials: got 0; allowed: an"),
        (
            "iterations = 30",
            "iteration = 30",
            "presets.toml:18: allocator[1].options.iteration: allocator 'mcts': unknown option",
        ),
    ],
)
def test_a_mistake_is_one_line_naming_file_line_and_key(old, new, says):
    assert FILE.count(old) == 1
    text = FILE.replace(old, new)
    with pytest.raises(ExperimentFileError) as caught:
        parse(text, source="presets.toml")
    message = str(caught.value)
    assert "\n" not in message
    assert message.startswith(says), message


def _allocators(*entries: str) -> tuple:
    text = FILE.split("[[allocator]]")[0] + "".join(
        f'[[allocator]]\nlabel = "{k}"\n{e}\n' for k, e in enumerate(entries)
    )
    return parse(text + '[[scenario]]\nname = "s"\nn = 3\n', build=False).allocators


def test_the_exact_rules_follow_the_greedy_and_heuristic_allocators():
    spec_greedy = 'name = "greedy"'
    authors_greedy = 'name = "greedy"\npreset = "boxpusher"'
    authors_heuristic = 'name = "heuristic"\npreset = "boxpusher"'
    tuned = 'name = "heuristic"\noptions = { rest_threshold = 2.5 }'
    assert exact_rules_of(_allocators(spec_greedy)) == ("spec",)
    assert exact_rules_of(_allocators(authors_greedy, authors_heuristic)) == ("boxpusher",)
    assert exact_rules_of(_allocators(spec_greedy, authors_heuristic)) == ("spec", "boxpusher")
    # Nobody matches a variant: the scenario's preset decides.
    assert exact_rules_of(_allocators(tuned, 'name = "random"'), "boxpusher") == ("boxpusher",)
    assert exact_rules_of(_allocators(tuned), None) == ("spec",)


def test_the_boxpusher_file_is_the_six_published_experiments_under_the_authors_rules():
    from pathlib import Path

    from taskstream.experiments import load
    from taskstream.experiments.reference import PUBLISHED_SCRIPTS, published_settings

    spec = load(Path(__file__).resolve().parents[2] / "experiments" / "boxpusher.toml", build=False)
    cells = {(a.published, s.config.n) for s, a in spec.cells() if a.published}
    assert cells == set(PUBLISHED_SCRIPTS)
    for scenario, allocator in spec.cells():
        assert scenario.arrivals == "boxpusher"
        assert scenario.config == ConveyorConfig.preset("boxpusher", n=scenario.config.n)
        if allocator.published:
            assert (allocator.name, allocator.settings()) == published_settings(allocator.published)
    assert [s.exact_rules for s in spec.scenarios if s.exact] == [("boxpusher",)]
