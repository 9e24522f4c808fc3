"""Scenarios with `exact = true`: the optimum is computed beside the trials, stored, and the
report shows each allocator's optimality gap and the exact expectations."""

from __future__ import annotations

import pytest

from taskstream.conveyor import ConveyorConfig
from taskstream.exact import exact_values
from taskstream.experiments import ResultStore, parse, run_experiment
from taskstream.experiments.report import write_report
from taskstream.experiments.spec import ExperimentFileError

FILE = """
[experiment]
name = "tiny-exact"
seed = 3
trials = 3

[[allocator]]
name = "heuristic"

[[allocator]]
name = "greedy"

[[scenario]]
name = "n2"
arrivals = "10111"
exact = true
n = 2
horizon = 5
"""


@pytest.mark.parametrize("jobs", [1, 2])
def test_exact_values_are_stored_and_reported(tmp_path, jobs):
    spec = parse(FILE)
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=jobs, progress=False)
    with ResultStore(results) as store:
        stored = store.exact("tiny-exact")
        rows = store.rows("tiny-exact")
    expected = exact_values(ConveyorConfig(n=2, horizon=5), "10111")
    values = stored["n2"]["exact_values"]
    assert values["optimum"] == pytest.approx(expected["optimum"])
    assert values["allocators"]["heuristic"] == pytest.approx(expected["allocators"]["heuristic"])
    files = write_report(rows, tmp_path / "report", exact={"n2": values})
    text = files.markdown.read_text()
    assert "Exact values and optimality gaps" in text
    heuristic = expected["allocators"]["heuristic"]["total_reward"]
    assert f"{heuristic:.2f}" in text
    assert f"{expected['clairvoyant']['total_reward']:.2f}" in text


def test_a_second_run_does_not_solve_again(tmp_path):
    spec = parse(FILE)
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        store.db.execute("UPDATE exact SET seconds = -1")
        store.db.commit()
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        (seconds,) = store.db.execute("SELECT seconds FROM exact").fetchone()
    assert seconds == -1


def test_exact_must_be_a_boolean_and_fit():
    with pytest.raises(ExperimentFileError, match=r"scenario\[0\]\.exact: got 'yes'"):
        parse(FILE.replace("exact = true", 'exact = "yes"'))
    with pytest.raises(ExperimentFileError, match=r"exact: the exact solution does not fit"):
        parse(FILE.replace("n = 2\n", "n = 12\n").replace('"10111"', '"paper"'))


MIXED = """
[experiment]
name = "tiny-mixed"
seed = 3
trials = 2

[[allocator]]
label = "Greedy (spec)"
name = "greedy"

[[allocator]]
label = "Greedy (authors')"
name = "greedy"
preset = "boxpusher"

[[scenario]]
name = "n2"
preset = "boxpusher"
arrivals = "10111"
exact = true
n = 2
horizon = 5
"""


def test_allocators_of_both_variants_get_an_exact_solve_each(tmp_path):
    spec = parse(MIXED)
    assert spec.scenarios[0].exact_rules == ("spec", "boxpusher")
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        values = store.exact("tiny-mixed")["n2"]["exact_values"]
        rows = store.rows("tiny-mixed")
    config = ConveyorConfig.preset("boxpusher", n=2, horizon=5)
    for rules in ("spec", "boxpusher"):
        expected = exact_values(config, "10111", rules=rules)["allocators"]["greedy"]
        assert values["by_rules"][rules]["greedy"] == pytest.approx(expected)
    text = write_report(rows, tmp_path / "report", exact={"n2": values}).markdown.read_text()
    for rules, label in (("spec", "Greedy (spec)"), ("boxpusher", "Greedy (authors')")):
        line = next(x for x in text.splitlines() if x.startswith(f"| {label} |"))
        assert f"{values['by_rules'][rules]['greedy']['total_reward']:.2f}" in line


def test_schedule_arrivals_get_the_optimum_for_that_schedule(tmp_path):
    schedule = '{ process = "schedule", p = [0.9, 0.2, 0.8, 0.8, 0.1] }'
    spec = parse(FILE.replace('arrivals = "10111"', f"arrivals = {schedule}"))
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        values = store.exact("tiny-exact")["n2"]["exact_values"]
    expected = exact_values(
        ConveyorConfig(n=2, horizon=5),
        {"process": "schedule", "p": [0.9, 0.2, 0.8, 0.8, 0.1]},
    )
    assert values["optimum_kind"] == "v_star"
    assert values["optimum"] == pytest.approx(expected["optimum"])
    assert values["allocators"]["greedy"] == pytest.approx(expected["allocators"]["greedy"])


TEAM = """
[experiment]
name = "tiny-team"
seed = 3
trials = 3

[[allocator]]
name = "fifo"

[[allocator]]
name = "optimal"

[[scenario]]
name = "team"
arrivals = "1011"
exact = true
n = 2
horizon = 4
humans = 2
robots = 1
"""


def test_a_teams_exact_values_are_stored_and_reported(tmp_path):
    spec = parse(TEAM)
    results = tmp_path / "r.sqlite"
    run_experiment(spec, results, jobs=1, progress=False)
    with ResultStore(results) as store:
        values = store.exact("tiny-team")["team"]["exact_values"]
        rows = store.rows("tiny-team")
    expected = exact_values(ConveyorConfig(n=2, horizon=4, humans=2, robots=1), "1011")
    assert values["optimum"] == pytest.approx(expected["optimum"])
    assert values["allocators"]["greedy"] == pytest.approx(expected["allocators"]["greedy"])
    text = write_report(rows, tmp_path / "report", exact={"team": values}).markdown.read_text()
    assert f"{expected['clairvoyant']['total_reward']:.2f}" in text
    with pytest.raises(ExperimentFileError, match=r"exact: the exact solution does not fit"):
        parse(TEAM.replace("humans = 2", "humans = 4"))
