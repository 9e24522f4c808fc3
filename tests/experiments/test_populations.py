"""Populations (docs/scenarios.md, "Populations"): the human drawn per trial, the same for
every allocator on a trial index; draws against their distributions; bad input in one
line naming the key; the drawn human stored with each trial."""

from __future__ import annotations

import json
import textwrap
from collections import Counter

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.conveyor import ConveyorConfig
from taskstream.conveyor.humans.population import Population
from taskstream.experiments import spec as spec_module
from taskstream.experiments.runner import plan, run_experiment
from taskstream.experiments.store import ResultStore

SIGNIFICANCE = 1e-4


def _file(population: str, allocators=("greedy", "heuristic"), extra: str = "") -> str:
    blocks = "".join(f'\n[[allocator]]\nname = "{name}"\n' for name in allocators)
    return textwrap.dedent(
        f"""\
        [experiment]
        name = "people"
        seed = 5
        trials = 6
        {blocks}
        [[scenario]]
        name = "crowd"
        n = 4
        horizon = 6
        population = {population}
        {extra}
        """
    )


POPULATION = (
    '{ lr_bias = { draw = "cells" }, human_follow_prob = { draw = "choice", '
    'values = [0.2, 0.9], weights = [1, 3] }, fatigue_rate = { draw = "uniform", '
    "low = 0.1, high = 0.3 } }"
)


def _humans(spec) -> dict:
    """(allocator label, trial) -> the trial's human, from the plan."""
    return {(t.allocator, t.trial): t.config.human_record() for t in plan(spec)}


def test_every_allocator_meets_the_same_human_on_a_trial_whatever_their_order():
    humans = _humans(spec_module.parse(_file(POPULATION)))
    backwards = _humans(spec_module.parse(_file(POPULATION, ("heuristic", "greedy"))))
    assert humans == backwards
    for trial in range(6):
        assert humans[("greedy", trial)] == humans[("heuristic", trial)]
    assert len({json.dumps(h, sort_keys=True) for h in humans.values()}) > 1


def test_draws_follow_their_distributions():
    config = ConveyorConfig(n=4)
    population = Population.from_table(spec_module.tomllib.loads(f"p = {POPULATION}")["p"], config)
    rng = np.random.default_rng(12)
    draws = [population.draw(config, rng) for _ in range(8000)]
    cells = Counter(c.lr_bias for c in draws)
    assert chisquare([cells[j] for j in range(4)], [2000] * 4).pvalue > SIGNIFICANCE
    follow = Counter(c.human_follow_prob for c in draws)
    assert set(follow) == {0.2, 0.9}
    assert chisquare([follow[0.2], follow[0.9]], [2000, 6000]).pvalue > SIGNIFICANCE
    rates = np.array([c.fatigue_rate for c in draws])
    assert rates.min() >= 0.1 and rates.max() <= 0.3
    assert chisquare(np.histogram(rates, bins=4, range=(0.1, 0.3))[0]).pvalue > SIGNIFICANCE


def test_an_integer_range_and_a_choice_of_models_and_their_parameters():
    config = ConveyorConfig(n=5)
    table = {
        "lr_bias": {"draw": "uniform", "low": 1, "high": 3},
        "human": {"draw": "choice", "values": [{"model": "three_compartment"}]},
        "human.work_load": {"draw": "uniform", "low": 0.2, "high": 0.4},
    }
    population = Population.from_table(table, config)
    rng = np.random.default_rng(3)
    drawn = [population.draw(config, rng) for _ in range(300)]
    assert {c.lr_bias for c in drawn} == {1, 2, 3}
    assert all(0.2 <= c.human.work_load <= 0.4 for c in drawn)
    assert {c.human.to_spec()["model"] for c in drawn} == {"three_compartment"}


@pytest.mark.parametrize(
    ("population", "words"),
    [
        (
            '{ human_follow_prob = { draw = "choice", values = [0.2, 0.9], weights = [-1, 2] } }',
            "population: human_follow_prob.weights: got [-1, 2]; allowed:",
        ),
        (
            '{ fatigue_rate = { draw = "choice", values = [] } }',
            "population: fatigue_rate.values: got []; allowed: a non-empty list",
        ),
        (
            '{ lr_bias = { draw = "uniform", low = 0, high = 7 } }',
            "population: lr_bias.high: got 7; allowed: an integer from 0 to 3",
        ),
        (
            '{ human_follow_prob = { draw = "uniform", low = 0.5, high = 1.5 } }',
            "population: human_follow_prob.high: got 1.5; allowed:",
        ),
        ('{ n = { draw = "cells" } }', "population: n: not a parameter of the human; allowed:"),
        (
            '{ fatigue_rate = { draw = "cells" } }',
            "population: fatigue_rate.draw: got 'cells'; allowed: 'cells' for lr_bias only",
        ),
        ('{ lr_bias = { draw = "normal" } }', "population: lr_bias.draw: got 'normal'"),
    ],
)
def test_bad_populations_are_one_line_naming_the_key(population, words):
    with pytest.raises(spec_module.ExperimentFileError) as err:
        spec_module.parse(_file(population), source="f.toml")
    message = str(err.value)
    assert message.startswith("f.toml:") and "\n" not in message
    assert f"scenario[0].{words}" in message, message


def test_a_population_has_no_exact_values():
    with pytest.raises(spec_module.ExperimentFileError, match=r"exact: got true with a population"):
        spec_module.parse(_file('{ lr_bias = { draw = "cells" } }', extra="exact = true"))


def test_each_trial_stores_its_drawn_human(tmp_path):
    path = tmp_path / "people.toml"
    path.write_text(_file(POPULATION, ("greedy",)))
    spec = spec_module.load(path)
    run_experiment(spec, tmp_path / "r.sqlite", jobs=1, progress=False)
    with ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.rows("people")
    assert len(rows) == 6
    for row, task in zip(rows, plan(spec), strict=True):
        human = json.loads(row["human"])
        assert human == task.config.human_record()
        assert json.loads(row["scenario_config"])["lr_bias"] == human["lr_bias"]
