"""The text-against-code ablation: its rows, its cache, its page (tiny sizes)."""

from __future__ import annotations

from dataclasses import asdict, replace

import pytest

from taskstream.allocators.mcts import MctsAllocator
from taskstream.allocators.rules import RULE_PRESETS, RuleSettings
from taskstream.conveyor import ConveyorConfig, make_arrivals
from taskstream.exact import solve
from taskstream.experiments import fidelity
from taskstream.experiments.fidelity_report import markdown

N, HORIZON, ITERATIONS, TRIALS = 1, 4, 20, 3


def _all_moved(system, to_authors):
    for difference in fidelity.differences(N):
        system = difference.move(system, to_authors)
    return system


def _effective(system):
    """The system with MCTS's options made whole (a default spelled out is the same)."""
    return replace(system, mcts={**MctsAllocator.__init__.__kwdefaults__, **system.mcts})


def test_switching_every_difference_turns_one_end_into_the_other():
    spec = fidelity.spec_system(N, HORIZON, ITERATIONS)
    authors = fidelity.authors_system(N, HORIZON, ITERATIONS)
    assert spec != authors
    assert _effective(_all_moved(spec, True)) == _effective(authors)
    assert _effective(_all_moved(authors, False)) == _effective(spec)


def test_every_row_is_a_valid_scenario_and_resting_moves_with_the_rest_location():
    rows = {row.label: row for row in fidelity.plan_rows(N, HORIZON, ITERATIONS)}
    for row in rows.values():
        row.system.scenario()  # validates
        RuleSettings(**row.system.greedy)
        RuleSettings(**row.system.heuristic)
    assert rows["+ resting"].system.config["rest_location"] == "shared"
    assert rows["- rest_location"].system.config["resting"] == "rest_action"
    assert rows["+ start"].system.config["start"] == "belt_and_rest"
    assert rows["- legal actions only"].system.mcts["legal_only"] is False


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    cache = tmp_path_factory.mktemp("fidelity") / "cache.jsonl"
    results = fidelity.run(N, TRIALS, cache, jobs=1, horizon=HORIZON, iterations=ITERATIONS)
    return cache, results


def test_a_second_run_reads_the_cache_and_computes_nothing(ran):
    cache, results = ran
    lines = cache.read_text().splitlines()
    again = fidelity.run(N, TRIALS, cache, jobs=1, horizon=HORIZON, iterations=ITERATIONS)
    assert again == results and cache.read_text().splitlines() == lines


def test_the_ends_exact_values_are_the_solvers(ran):
    _, results = ran
    items = fidelity.table(N, TRIALS, results, horizon=HORIZON, iterations=ITERATIONS)
    spec = items[0]
    config = ConveyorConfig(n=N, horizon=HORIZON)
    bits = tuple(int(b) for b in make_arrivals("paper").draw(HORIZON))
    rules = RULE_PRESETS["spec"]
    fixed = solve(config, bits, greedy=rules["greedy"], heuristic=rules["heuristic"])
    fixed = fixed.values["fixed"]
    assert spec["greedy"] == pytest.approx(fixed["greedy"][0], abs=1e-12)
    assert spec["clairvoyant"] == pytest.approx(fixed["clairvoyant"][0], abs=1e-12)
    for item in items:
        for column in fidelity.EXACT_COLUMNS:
            if item["label"].startswith(("the authors' rules", "the spec's rules")):
                assert item[column] is None  # the crossed rows are for MCTS only
            else:
                assert item[column] is not None
        assert item["mcts_heuristic"].n == TRIALS
        if item["direction"] in ("spec", "authors"):
            assert item["mcts_heuristic_delta"] is not None


def test_a_difference_that_does_not_touch_mcts_leaves_its_trials_paired_at_zero(ran):
    _, results = ran
    items = {i["label"]: i for i in fidelity.table(N, TRIALS, results, horizon=HORIZON,
                                                    iterations=ITERATIONS)}  # fmt: skip
    delta = items["+ robot_fallback (greedy, heuristic)"]["mcts_random_delta"].difference
    assert delta.mean == 0 and delta.sd == 0


def test_the_page_names_every_row_and_answers_the_three_questions(ran):
    _, results = ran
    page = markdown(N, TRIALS, results, horizon=HORIZON, iterations=ITERATIONS)
    for row in fidelity.plan_rows(N, HORIZON, ITERATIONS):
        assert f"| {row.label} |" in page
    for question in ("how much the search", "optimum of its own problem", "Table III"):
        assert question in page
    assert asdict(RULE_PRESETS["spec"]["greedy"])  # the rule presets are plain values
