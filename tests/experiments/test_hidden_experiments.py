"""The hidden human in experiment files (docs/hidden-human.md): the `hidden` prior, the
type drawn per trial and met by every allocator, what is stored, one-line mistakes, and
the report's section."""

from __future__ import annotations

import json
import textwrap
from collections import Counter

import numpy as np
import pytest
from scipy.stats import chisquare

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.episode import run_episode
from taskstream.experiments import spec as spec_module
from taskstream.experiments.report import write_report
from taskstream.experiments.runner import plan, run_experiment
from taskstream.experiments.store import ResultStore
from taskstream.hidden import BeliefFilter, Observation, TraitPrior

HIDDEN = '{ lr_bias = "cells", fatigue_rate = { values = [0.1, 0.4], weights = [1, 3] } }'
OBSERVER = "exp_helpers:ObservingHeuristic"


def _file(hidden: str = HIDDEN, names=("heuristic", OBSERVER), extra: str = "", trials=6) -> str:
    blocks = "".join(f'\n[[allocator]]\nname = "{name}"\n' for name in names)
    return textwrap.dedent(
        f"""\
        [experiment]
        name = "unseen"
        seed = 8
        trials = {trials}
        {blocks}
        [[scenario]]
        name = "belt"
        n = 3
        horizon = 6
        hidden = {hidden}
        {extra}
        """
    )


def test_every_allocator_meets_the_same_hidden_type_on_a_trial():
    tasks = plan(spec_module.parse(_file(trials=12)))
    prior = tasks[0].hidden
    by_trial = {}
    for task in tasks:
        by_trial.setdefault(task.trial, set()).add(prior.index_of(task.config))
        assert task.base_config == ConveyorConfig(n=3, horizon=6)
    assert all(len(types) == 1 for types in by_trial.values())
    assert len(set().union(*by_trial.values())) > 1


def test_the_types_drawn_follow_the_prior():
    spec = spec_module.parse(_file(trials=1))
    scenario = spec.scenarios[0]
    from taskstream.experiments.runner import trial_config

    counts = Counter(scenario.hidden.index_of(trial_config(scenario, seed)) for seed in range(4000))
    expected = 4000 * scenario.hidden.weights()
    assert chisquare([counts[k] for k in range(6)], expected).pvalue > 1e-4


def test_a_hidden_run_stores_the_type_and_the_posterior_of_it(tmp_path):
    spec = spec_module.parse(_file())
    run_experiment(spec, tmp_path / "r.sqlite", jobs=1, progress=False)
    with ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.rows("unseen")
    assert len(rows) == 12
    prior = spec.scenarios[0].hidden
    for row in rows:
        human = json.loads(row["human"])
        assert prior.types()[row["hidden_type"]] == {
            "lr_bias": human["lr_bias"],
            "fatigue_rate": human["fatigue_rate"],
        }
        belief = json.loads(row["true_type_belief"])
        assert len(belief) == 6 and all(0.0 <= b <= 1.0 for b in belief)
        assert row["prior_of_true_type"] == pytest.approx(prior.weights()[row["hidden_type"]])
    by_trial = {}
    for row in rows:
        by_trial.setdefault(row["trial"], set()).add(row["hidden_type"])
    assert all(len(types) == 1 for types in by_trial.values())


def test_the_recorded_posterior_is_the_filter_fed_the_trials_observations():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.grid(lr_bias=[0, 1, 2], fatigue_rate=[0.1, 0.4])
    model = ConveyorModel(prior.type_config(config, 4))
    record = run_episode(
        model, make_allocator("heuristic", model, seed=2), "bernoulli", seed=9, trace=True,
        prior=prior,
    )  # fmt: skip
    belief = BeliefFilter(prior, config)
    belief.reset(Observation.from_state(model, record.trace[0].state))
    expected = []
    for step in record.trace:
        seen = Observation.from_state(
            model, step.next_state, step.state, (step.robot_action, step.human_action)
        )
        expected.append(belief.update(seen)[4])
    assert np.allclose(record.true_type_belief, expected, rtol=0, atol=0)
    assert record.prior_of_true_type == pytest.approx(1 / 6)


def test_an_observing_allocator_is_handed_observations_not_states():
    config = ConveyorConfig(n=3)
    prior = TraitPrior.grid(lr_bias=[0, 2])
    model = ConveyorModel(prior.type_config(config, 1))
    observer = make_allocator(OBSERVER, ConveyorModel(config), seed=1, prior=prior)
    record = run_episode(model, observer, "paper", seed=3)
    assert record.steps == 30


@pytest.mark.parametrize(
    ("hidden", "names", "extra", "words"),
    [
        ("{ lr_bias = [0, 7] }", None, "", "hidden: lr_bias: the type {'lr_bias': 7}"),
        ("{ n = [3] }", None, "", "hidden: n: not a trait of the human; allowed:"),
        ("{ fatigue_rate = [] }", None, "", "hidden: fatigue_rate.values: got []"),
        (
            "{ fatigue_rate = { values = [0.1], weights = [-1] } }",
            None,
            "",
            "hidden: fatigue_rate.weights: got [-1]",
        ),
        ('"cells"', None, "", "hidden: got 'cells'; allowed: a table"),
        (
            HIDDEN,
            None,
            'population = { lr_bias = { draw = "cells" } }',
            "hidden: got it with a population",
        ),
    ],
)
def test_mistakes_are_one_line_naming_the_key(hidden, names, extra, words):
    with pytest.raises(spec_module.ExperimentFileError) as err:
        spec_module.parse(_file(hidden, extra=extra), source="f.toml")
    message = str(err.value)
    assert message.startswith("f.toml:") and "\n" not in message
    assert f"scenario[0].{words}" in message, message


def test_an_observing_allocator_needs_a_hidden_scenario():
    text = _file().replace(f"hidden = {HIDDEN}", "")
    with pytest.raises(spec_module.ExperimentFileError, match="plans for a hidden human"):
        spec_module.parse(text)


def test_make_allocator_gives_the_prior_to_observers_only():
    model = ConveyorModel(ConveyorConfig(n=3))
    prior = TraitPrior.grid(lr_bias=[0, 2])
    with pytest.raises(ValueError, match="needs its prior"):
        make_allocator(OBSERVER, model, seed=1)
    with pytest.raises(ValueError, match="takes no prior"):
        make_allocator("heuristic", model, seed=1, prior=prior)


def test_the_report_has_the_hidden_human_section_and_its_figure(tmp_path):
    spec = spec_module.parse(_file())
    run_experiment(spec, tmp_path / "r.sqlite", jobs=1, progress=False)
    with ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.rows("unseen")
    files = write_report(rows, tmp_path / "report", viewers=False)
    text = files.markdown.read_text()
    assert "## The hidden human" in text
    assert "value of information (oracle - it)" in text
    assert (tmp_path / "report" / "belief-belt.png").stat().st_size > 1000


def test_exact_with_a_hidden_human_is_the_pomdp_optimum_beside_the_trials(tmp_path):
    text = _file(
        '{ lr_bias = "cells", fatigue_rate = [0.1, 0.4] }',
        names=("heuristic", "pomdp-optimal"),
        extra='exact = true\narrivals = "bernoulli"',
        trials=40,
    ).replace("n = 3\nhorizon = 6", "n = 2\nhorizon = 4")
    spec = spec_module.parse(text)
    run_experiment(spec, tmp_path / "r.sqlite", jobs=1, progress=False)
    with ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.rows("unseen")
        exact = store.exact("unseen")["belt"]["exact_values"]
    from taskstream.exact.hidden import oracle_value, solve_hidden

    config, prior = spec.scenarios[0].config, spec.scenarios[0].hidden
    assert exact["pomdp_value"] == pytest.approx(solve_hidden(config, prior).value, abs=1e-12)
    assert exact["oracle_value"] == pytest.approx(oracle_value(config, prior)[0], abs=1e-12)
    assert exact["prior"] == prior.to_spec()
    optimal = [r["total_reward"] for r in rows if r["allocator_name"] == "pomdp-optimal"]
    assert abs(np.mean(optimal) - exact["pomdp_value"]) < 4 * np.std(optimal) / np.sqrt(40) + 1e-9
    files = write_report(rows, tmp_path / "report", exact={"belt": exact}, viewers=False)
    assert "The POMDP's exact optimum" in files.markdown.read_text()


def test_exact_with_a_hidden_human_needs_bernoulli_arrivals():
    text = _file(extra='exact = true\narrivals = "paper"')
    with pytest.raises(spec_module.ExperimentFileError, match="arrivals = 'bernoulli'"):
        spec_module.parse(text)


def test_a_stored_hidden_trial_replays_exactly_for_its_viewer(tmp_path):
    from taskstream.viewer.replay import replay_row

    text = _file('{ fatigue_rate = [0.1, 0.4], lr_bias = "cells" }', trials=3)
    spec = spec_module.parse(text)
    run_experiment(spec, tmp_path / "r.sqlite", jobs=1, progress=False)
    with ResultStore(tmp_path / "r.sqlite") as store:
        rows = store.rows("unseen")
    prior = spec.scenarios[0].hidden
    for row in rows:
        assert json.loads(row["hidden_prior"]) == prior.to_spec()
        assert list(json.loads(row["hidden_prior"])) == ["fatigue_rate", "lr_bias"]  # its order
        assert replay_row(row)[1], (row["allocator"], row["trial"])


def test_the_share_of_the_gap_is_told_only_when_the_gap_is_shown():
    from taskstream.experiments.hidden_report import _share_text

    class Cell:
        def __init__(self, values):
            self.values = dict(enumerate(values))

        def by_trial(self, metric):
            return self.values

    rng = np.random.default_rng(4)
    prior = rng.normal(50, 5, 200)
    oracle, belief = prior + rng.normal(3, 1, 200), prior + rng.normal(2, 1, 200)
    text = _share_text(Cell(belief), Cell(prior), Cell(oracle))
    assert text.startswith("Belief search closes 6") and "200 paired trials" in text
    tied = prior + rng.normal(0, 1, 200)
    assert "not distinguishable from 0" in _share_text(Cell(belief), Cell(prior), Cell(tied))
