"""Experiment files: sweeps expanding into named scenarios, and every arrival process
(and planner model) as a scenario key, stored as text and run."""

from __future__ import annotations

import json
import textwrap

import pytest

from taskstream.conveyor import ConveyorConfig, make_arrivals
from taskstream.experiments import ExperimentFileError, parse, run_experiment
from taskstream.experiments.runner import plan
from taskstream.experiments.seeds import trial_seed

HEAD = textwrap.dedent(
    """\
    [experiment]
    name = "sweeps"
    seed = 3
    trials = 2

    [[allocator]]
    name = "greedy"

    [[allocator]]
    name = "heuristic"

    """
)


BURSTY = '{ process = "bursty", calm = 0.3, busy = 0.9, to_busy = 0.1, to_calm = 0.1 }'


def spec_of(scenarios: str, **kwargs):
    return parse(HEAD + textwrap.dedent(scenarios), source="s.toml", build=False, **kwargs)


def error_of(scenarios: str, **kwargs) -> str:
    with pytest.raises(ExperimentFileError) as caught:
        spec_of(scenarios, **kwargs)
    assert "\n" not in str(caught.value)
    return str(caught.value)


def test_a_list_valued_scalar_expands_into_named_scenarios():
    spec = spec_of(
        """\
        [[scenario]]
        name = "paper-n5"
        arrivals = "paper"
        lr_bias = [0, 2, 4]
        horizon = 5
        """
    )
    assert [s.name for s in spec.scenarios] == [
        "paper-n5-lr_bias=0",
        "paper-n5-lr_bias=2",
        "paper-n5-lr_bias=4",
    ]
    assert [s.config for s in spec.scenarios] == [
        ConveyorConfig(lr_bias=b, horizon=5) for b in (0, 2, 4)
    ]
    assert all(s.arrivals == "paper" for s in spec.scenarios)
    assert spec.scenarios[1].sweep == (("lr_bias", 2),)
    # each swept scenario is a scenario of its own: its own seeds, every allocator paired
    tasks = plan(spec)
    assert len(tasks) == 3 * 2 * 2
    for task in tasks:
        assert task.seed == trial_seed(3, task.scenario, task.trial)


def test_several_lists_give_the_product_in_the_files_order():
    spec = spec_of(
        """\
        [[scenario]]
        name = "grid"
        n = [3, 5]
        horizon = 4
        p_arrival = [0.5, 0.9]
        sweep = { arrivals = ["bernoulli", "1111"] }
        """
    )
    names = [s.name for s in spec.scenarios]
    assert names == [
        f"grid-n={n}-p_arrival={p}-arrivals={a}"
        for n in (3, 5)
        for p in (0.5, 0.9)
        for a in ("bernoulli", "1111")
    ]
    last = spec.scenarios[-1]
    assert (last.config.n, last.config.p_arrival, last.arrivals) == (5, 0.9, "1111")


def test_lists_that_are_values_are_not_sweeps():
    spec = spec_of(
        """\
        [[scenario]]
        name = "fixed"
        arrivals = [1, 1, 0, 1, 1]
        allocators = ["greedy", "heuristic"]
        horizon = 5
        """
    )
    (only,) = spec.scenarios
    assert only.name == "fixed" and only.arrivals == "11011" and only.sweep == ()
    assert only.allocators == ("greedy", "heuristic")


def test_sweeping_arrivals_tables_names_them_by_position():
    spec = spec_of(
        """\
        [[scenario]]
        name = "mix"
        horizon = 5
        sweep = { arrivals = [
            "paper",
            { process = "bursty", calm = 0.3, busy = 0.95, to_busy = 0.1, to_calm = 0.2 },
            [1, 1, 1, 1, 1],
        ] }
        """
    )
    assert [s.name for s in spec.scenarios] == [
        "mix-arrivals=paper",
        "mix-arrivals@2",
        "mix-arrivals@3",
    ]
    assert json.loads(spec.scenarios[1].arrivals)["process"] == "bursty"
    assert spec.scenarios[2].arrivals == "11111"


@pytest.mark.parametrize(
    ("scenario", "line", "says"),
    [
        ("lr_bias = []", 3, "scenario[0].lr_bias: got []; allowed: a non-empty list"),
        ("lr_bias = [0, 0]", 3, "scenario[0].lr_bias: lr_bias=0 is listed twice"),
        (
            "lr_bias = [0, 7]",
            3,
            "scenario[0].lr_bias: got 7; allowed: an integer from 0 to 4 (in 'x-lr_bias=7')",
        ),
        ('sweep = { name = ["a"] }', 3, "scenario[0].sweep.name: cannot be swept; allowed: preset"),
        ("sweep = { n = 5 }", 3, "scenario[0].sweep.n: got 5; allowed: a list of values"),
        ("n = 5\nsweep = { n = [5] }", 4, "scenario[0].sweep.n: n is given both in the scenario"),
        ('sweep = "n"', 3, "scenario[0].sweep: got 'n'; allowed: a table of key = [values]"),
        (
            "sweep = { lr_bias = [0, 9] }",
            3,
            "scenario[0].sweep.lr_bias: got 9; allowed: an integer",
        ),
    ],
)
def test_sweep_mistakes_name_the_line_and_the_key(scenario, line, says):
    message = error_of(f'[[scenario]]\nname = "x"\n{scenario}\n')
    assert message.startswith(f"s.toml:{11 + line}: "), message
    assert says in message, message


def test_a_sweep_cannot_repeat_another_scenarios_name():
    message = error_of(
        """\
        [[scenario]]
        name = "a"
        n = [3, 5]

        [[scenario]]
        name = "a"
        n = [5, 9]
        """
    )
    assert "scenario[1].name: 'a-n=5' is used twice" in message


def test_every_process_and_planner_model_as_scenario_keys(tmp_path):
    (tmp_path / "streams.csv").write_text("a,b\n1,0\n1,0\n1,1\n1,0\n1,0\n", encoding="utf-8")
    text = HEAD + textwrap.dedent(
        """\
        [[scenario]]
        name = "bursty"
        horizon = 5
        arrivals = { process = "bursty", calm = 0.3, busy = 0.95, to_busy = 0.1, to_calm = 0.2 }

        [[scenario]]
        name = "shift"
        horizon = 5
        arrivals = { process = "schedule", p = "0.9 if t < 3 else 0.2" }
        planner_arrivals = { process = "schedule", p = [[1, 0.9], [3, 0.2]] }

        [[scenario]]
        name = "recorded"
        horizon = 5
        arrivals = { process = "recorded", file = "streams.csv" }
        planner_arrivals = 0.6
        """
    )
    (tmp_path / "e.toml").write_text(text, encoding="utf-8")
    from taskstream.experiments import load

    spec = load(tmp_path / "e.toml")
    bursty, shift, recorded = spec.scenarios
    assert make_arrivals(bursty.arrivals).stationary_rate == pytest.approx(0.3 * 2 / 3 + 0.95 / 3)
    assert shift.config.planner_probabilities().tolist() == [0.9, 0.9, 0.2]
    assert json.loads(recorded.arrivals)["files"] == [str((tmp_path / "streams.csv").resolve())]
    assert recorded.config.to_dict()["planner_arrivals"] == {"process": "bernoulli", "p": 0.6}

    results = tmp_path / "r.sqlite"
    summary = run_experiment(spec, results, jobs=1, progress=False)
    assert summary.finished == 3 * 2 * 2 and not summary.failed
    again = run_experiment(spec, results, jobs=1, progress=False)  # resumes: nothing to do
    assert again.skipped == summary.planned and again.finished == 0
    from taskstream.experiments import ResultStore

    with ResultStore(results) as store:
        rows = store.rows("sweeps")
    arrived = {
        (r["allocator"], r["trial"]): r["arrived"] for r in rows if r["scenario"] == "recorded"
    }
    assert arrived == {("greedy", 0): 5, ("greedy", 1): 1, ("heuristic", 0): 5, ("heuristic", 1): 1}


@pytest.mark.parametrize(
    ("scenario", "says"),
    [
        (
            'arrivals = { process = "bursty", calm = 2, busy = 0.9, to_busy = 0.1, to_calm = 0.1 }',
            "scenario[0].arrivals: calm: got 2; allowed: a number from 0 to 1",
        ),
        (
            'arrivals = { process = "schedule", p = [0.5, 0.5] }',
            "lists 2 steps but the horizon is 30",
        ),
        ('arrivals = { process = "recorded", file = "none.csv" }', "arrivals: files: got"),
        (
            f"exact = true\narrivals = {BURSTY}",
            "scenario[0].exact: the exact solution does not fit: arrivals: got bursty(",
        ),
    ],
)
def test_arrival_mistakes_in_a_file_are_one_line(scenario, says):
    message = error_of(f'[[scenario]]\nname = "x"\n{scenario}\n')
    assert says in message, message
