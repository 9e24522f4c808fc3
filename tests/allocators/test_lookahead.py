"""The learnt values (allocators/lookahead/) and the lookahead on them."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest

import taskstream as ts
from taskstream.allocators import delivery
from taskstream.allocators.lookahead import backup, learning
from taskstream.allocators.lookahead.table import learnt_value, no_values
from taskstream.allocators.registry import allocator_option_help, allocator_options
from taskstream.allocators.rules import planning_rule
from taskstream.exact import solve
from taskstream.experiments import ExperimentFileError, parse
from taskstream.experiments.runner import run_experiment
from tests.test_cli import check_episode_output, expected_total, run_main

SMALL = dict(learn_rounds=2, learn_states=300)

pytestmark = pytest.mark.usefixtures("own_learnt_tables")


def _learn(model, rounds=2, states=300, explore=0.3, seed=0):
    rule = planning_rule(model.config.horizon).vector()
    return learning.learn_values(
        model, rule, rounds=rounds, states=states, explore=explore, seed=seed
    )


def test_values_are_the_exact_optimum_when_every_state_is_sampled():
    """n = 2 over 4 steps: every state the useful actions reach is sampled and the finest
    key is the whole state, so fitted value iteration is dynamic programming: V* at
    every one (whose maximum over all actions shows that the useful ones suffice)."""
    config = ts.ConveyorConfig(n=2, horizon=4)
    model = ts.ConveyorModel(config)
    table = _learn(model, rounds=1, states=5000, explore=1.0)
    solution = solve(config, v_star_only=True, keep_values=True)
    rows, found = learning.sample_states(
        model.encode(model.initial_state()), model.params, planning_rule(4).vector(), 4,
        5000, 1.0, np.random.default_rng(0), no_values(), delivery.harmonic_tail(4),
    )  # fmt: skip
    assert (found < 5000).all()  # the sampler ran out of new states, not of room
    assert found.sum() > 500
    for t in range(4):
        for row in rows[t, : found[t]]:
            learnt = learnt_value(*table, row, model.params, 4)
            assert learnt == pytest.approx(solution.state_value(model.decode(row)), abs=1e-9)


def test_the_last_decision_is_exactly_optimal():
    """At the last step nothing follows, so the one-step expectation is exact."""
    config = ts.ConveyorConfig(n=3, horizon=8)
    model = ts.ConveyorModel(config)
    solution = solve(config, v_star_only=True, keep_values=True)
    allocator = ts.make_allocator("lookahead", model, seed=0, deepen=0, **SMALL)
    for seed in range(10):
        record = ts.run_episode(model, allocator, "bernoulli", seed=seed, trace=True)
        last = record.trace[-1].state
        robot, human = allocator.act(last)
        assert solution.action_value(model, last, robot, human) == pytest.approx(
            solution.state_value(last), abs=1e-9
        )


def test_it_comes_close_to_the_optimum():
    """n = 3 over 12 steps, 30 trials: the summed regret against the exact Q* is small
    (Algorithm 1 loses about a quarter of V* there)."""
    config = ts.ConveyorConfig(n=3, horizon=12)
    model = ts.ConveyorModel(config)
    solution = solve(config, v_star_only=True, keep_values=True)
    v_star = solution.values["bernoulli"]["optimal"][0]
    allocator = ts.make_allocator("lookahead", model, seed=0, learn_rounds=3, learn_states=500)
    heuristic = ts.make_allocator("heuristic", model, seed=0)
    regrets = {"lookahead": [], "heuristic": []}
    for name, inner in (("lookahead", allocator), ("heuristic", heuristic)):
        for seed in range(30):
            total = [0.0]

            class Regret:
                def act(self, state, inner=inner, total=total):
                    robot, human = inner.act(state)
                    best = solution.state_value(state)
                    total[0] += best - solution.action_value(model, state, robot, human)
                    return robot, human

            inner.reset(seed)
            ts.run_episode(model, Regret(), "bernoulli", seed=seed)
            regrets[name].append(total[0])
    assert np.mean(regrets["lookahead"]) < 0.02 * v_star
    assert np.mean(regrets["lookahead"]) < 0.25 * np.mean(regrets["heuristic"])


def test_learning_is_reproducible_and_seeded():
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    first, again, other = _learn(model), _learn(model), _learn(model, seed=1)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not all(
        a.shape == b.shape and np.array_equal(a, b) for a, b in zip(first, other, strict=True)
    )


def test_tables_are_kept_on_disk_and_loaded(tmp_path, monkeypatch):
    config = ts.ConveyorConfig(n=3, horizon=10)
    rule = planning_rule(10)
    learnt = learning.learnt_values(config, rule, (2, 300, 0.3, 0))
    kept = list((tmp_path / "cache").glob("values-*.npz"))
    assert len(kept) == 1
    learning.learnt_values.cache_clear()
    loaded = learning.learnt_values(config, rule, (2, 300, 0.3, 0))
    for a, b in zip(learnt, loaded, strict=True):
        np.testing.assert_array_equal(a, b)
    learning.learnt_values(config, rule, (2, 300, 0.3, 1))  # another seed: another table
    assert len(list((tmp_path / "cache").glob("values-*.npz"))) == 2
    made = (np.array([-1, 7]), np.array([0.0, 2.5]), np.array([0, 1]))
    learning.keep_values(config, rule, (3, 300, 0.3, 0), made)  # as benchmarks/learning.py does
    for a, b in zip(learning.learnt_values(config, rule, (3, 300, 0.3, 0)), made, strict=True):
        np.testing.assert_array_equal(a, b)  # read, not learnt again
    monkeypatch.setenv("TASKSTREAM_CACHE", "off")
    learning.learnt_values.cache_clear()
    learning.learnt_values(config, rule, (1, 100, 0.3, 0))
    assert len(list((tmp_path / "cache").glob("values-*.npz"))) == 3


def test_decisions_are_reproducible_and_deepen_as_asked(tmp_path, monkeypatch):
    """Two allocators that learn apart (no table shared, in memory or on disk) make the
    same decisions."""
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    a = ts.make_allocator("lookahead", model, seed=0, deepen=3, **SMALL)
    learning.learnt_values.cache_clear()
    monkeypatch.setenv("TASKSTREAM_CACHE", str(tmp_path / "elsewhere"))
    b = ts.make_allocator("lookahead", model, seed=5, deepen=3, **SMALL)
    assert a.values[0] is not b.values[0]
    ra = ts.run_episode(model, a, "bernoulli", seed=2, trace=True)
    rb = ts.run_episode(model, b, "bernoulli", seed=2, trace=True)
    actions = [[(s.robot_action, s.human_action) for s in r.trace] for r in (ra, rb)]
    assert actions[0] == actions[1]
    assert a.last.deepened == 3
    assert a.iterations_done == 3 * a.decisions


def test_one_step_plays_the_learnt_values_best_action():
    """deepen = 0 plays what the learning's own backup picks, ties broken alike."""
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    allocator = ts.make_allocator("lookahead", model, seed=0, deepen=0, **SMALL)
    record = ts.run_episode(model, allocator, "bernoulli", seed=4, trace=True)
    work = backup.backup_work(3)
    names = model.action_names
    for step in record.trace:
        row = model.encode(step.state)
        _, robot, human = backup.best_backup(
            row, model.params, 10, delivery.harmonic_tail(10), *allocator.values, work
        )
        assert (step.robot_action, step.human_action) == (names[robot], names[human])


def test_a_time_budget_binds_and_a_generous_one_deepens_all():
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    row = model.encode(model.initial_state())
    tight = ts.make_allocator("lookahead", model, seed=0, time_limit=1e-6, **SMALL)
    robot, human = tight.search(row)
    assert tight.last.deepened == 0  # no outcome fits in a microsecond
    assert (robot, human) == ts.make_allocator("lookahead", model, deepen=0, **SMALL).search(row)
    # The first decision compiled; its seconds must not hold back later budgets.
    generous = ts.make_allocator("lookahead", model, seed=0, time_limit=2.0, **SMALL)
    for _ in range(3):
        generous.search(row)
        assert generous.last.deepened == generous.settings.deepen


def test_workers_share_the_deepening_and_without_a_budget_decide_as_one():
    """Two workers deepen the same actions as one (each the next best not yet taken), so
    without a time budget their decisions and values are one worker's; with a generous
    budget they deepen every action asked for, and a binding one stops both."""
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    one = ts.make_allocator("lookahead", model, seed=0, deepen=6, **SMALL)
    two = ts.make_allocator("lookahead", model, seed=0, deepen=6, workers=2, **SMALL)
    records = [ts.run_episode(model, a, "bernoulli", seed=3, trace=True) for a in (one, two)]
    actions = [[(s.robot_action, s.human_action) for s in r.trace] for r in records]
    assert actions[0] == actions[1]
    assert one.last.best == two.last.best  # the same values, to the last bit
    assert two.iterations_done == 6 * two.decisions
    row = model.encode(model.initial_state())
    generous = ts.make_allocator("lookahead", model, time_limit=2.0, deepen=6, workers=2,
                                 **SMALL)  # fmt: skip
    assert generous.search(row) == one.search(row)
    assert generous.last.deepened == 6
    tight = ts.make_allocator("lookahead", model, time_limit=1e-6, workers=2, **SMALL)
    tight.search(row)
    assert tight.last.deepened == 0


def test_an_action_another_worker_finished_never_beats_one_left_unvalued(monkeypatch):
    """If the deadline stops the worker deepening the best action while another finishes
    a later one, only the actions up to the first unvalued count: here none, so the best
    one-step action is played, however high the later one's value."""
    from taskstream.allocators.lookahead import allocator as lookahead

    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10))
    row = model.encode(model.initial_state())
    best = ts.make_allocator("lookahead", model, deepen=0, **SMALL).search(row)
    allocator = ts.make_allocator("lookahead", model, deepen=4, workers=2, **SMALL)

    def value(self, row, robot, human, *rest):
        if (robot, human) == best:
            time.sleep(0.2)  # the other worker deepens the rest meanwhile
            return None
        return 1e9

    monkeypatch.setattr(lookahead._Deepener, "value", value)
    assert allocator.search(row) == best
    assert allocator.last.deepened == 0


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(deepen=-1), "deepen: got -1; allowed: an integer >= 0"),
        (dict(workers=0), "workers: got 0; allowed: an integer from 1 to 64"),
        (dict(time_limit=0), "time_limit: got 0; allowed: seconds > 0, or none"),
        (dict(learn_rounds=0), "learn_rounds: got 0; allowed: an integer >= 1"),
        (dict(learn_states=1.5), "learn_states: got 1.5; allowed: an integer >= 1"),
        (dict(learn_explore=2), "learn_explore: got 2; allowed: a number from 0 to 1"),
        (dict(learn_seed=-1), "learn_seed: got -1; allowed: an integer >= 0"),
        (dict(arrival_belief=1.5), "arrival_belief: got 1.5; allowed: a probability from 0"),
        (
            dict(arrival_belief={"process": "schedule", "q": [1]}),
            "arrival_belief.q: unknown key for process 'schedule'; allowed: process, p",
        ),
        (
            dict(arrival_belief={"process": "bursty"}),
            "arrival_belief: got {'process': 'bursty'}; allowed: a bernoulli or schedule",
        ),
        (dict(horizon=2**21), "horizon: got 2097152; allowed for the lookahead: at most"),
        (
            dict(depth=2),
            "allocator 'lookahead': unknown option(s) depth; allowed: time_limit, "
            "deepen, learn_rounds",
        ),
    ],
)
def test_bad_options_are_refused_in_one_line(options, message):
    horizon = options.pop("horizon", 10)
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=horizon))
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        ts.make_allocator("lookahead", model, **options)


def test_it_plans_with_the_arrival_belief_it_is_given():
    """`arrival_belief` replaces the planners' belief in both the learning and the search:
    on a stream of 0.2 a step, the lookahead told 0.9 (or a schedule of 0.9) decides as
    the lookahead of a scenario of 0.9 does, told 0.2 as the default does, and the two
    beliefs differ."""
    low = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10, p_arrival=0.2))
    high = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10, p_arrival=0.9))
    options = dict(deepen=4, **SMALL)
    told_high = ts.make_allocator("lookahead", low, seed=0, arrival_belief=0.9, **options)
    told_low = ts.make_allocator("lookahead", low, seed=0, arrival_belief=0.2, **options)
    schedule = {"process": "schedule", "p": [0.9]}  # a planner model's table: the same belief
    told_table = ts.make_allocator("lookahead", low, seed=0, arrival_belief=schedule, **options)
    own_high = ts.make_allocator("lookahead", high, seed=0, **options)
    own_low = ts.make_allocator("lookahead", low, seed=0, **options)
    differ = 0
    for seed in range(6):
        for step in ts.run_episode(low, own_low, "bernoulli", seed=seed, trace=True).trace:
            assert told_high.act(step.state) == own_high.act(step.state)
            assert told_low.act(step.state) == own_low.act(step.state)
            assert told_table.act(step.state) == own_high.act(step.state)
            differ += own_high.act(step.state) != own_low.act(step.state)
    assert differ > 0


def test_an_arrival_belief_is_refused_beside_a_bursty_planner_model():
    bursty = {"process": "bursty", "calm": 0.3, "busy": 0.9, "to_busy": 0.2, "to_calm": 0.1}
    model = ts.ConveyorModel(ts.ConveyorConfig(n=3, horizon=10, planner_arrivals=bursty))
    with pytest.raises(ValueError, match="^arrival_belief: got 0.5; allowed: none when the"):
        ts.make_allocator("lookahead", model, arrival_belief=0.5)


def test_options_are_listed_with_help():
    options = allocator_options("lookahead")
    assert options["deepen"] == 8 and options["time_limit"] is None
    assert set(allocator_option_help("lookahead")) == set(options)


def test_the_cli_plays_it(capsys):
    options = dict(learn_rounds=1, learn_states=200, deepen=2)
    code, out, err = run_main(
        ["episode", "--allocator", "lookahead", "--n", "3", "--learn-rounds", "1",
         "--learn-states", "200", "--deepen", "2"],
        capsys,
    )  # fmt: skip
    assert code == 0 and err == ""
    check_episode_output(out, 3, 30, expected_total(3, 30, allocator="lookahead", **options))


LOOKAHEAD_FILE = """\
[experiment]
name = "learnt"
seed = 1
trials = 2

[[allocator]]
name = "lookahead"
options = { deepen = 2, learn_states = 100 }

[[scenario]]
name = "n4"
n = 4
horizon = 6
"""


def test_an_experiment_file_checks_it_without_learning(tmp_path):
    spec = parse(LOOKAHEAD_FILE, source="learnt.toml")
    assert spec.allocators[0].options_dict == {"deepen": 2, "learn_states": 100}
    assert not (tmp_path / "cache").exists()  # nothing learnt, nothing kept
    with pytest.raises(
        ExperimentFileError, match=r"learnt.toml:8: allocator\[0\].options.deepen: deepen: got -2"
    ):
        parse(LOOKAHEAD_FILE.replace("deepen = 2", "deepen = -2"), source="learnt.toml")


def test_an_experiment_runs_it_and_keeps_the_table(tmp_path):
    spec = parse(LOOKAHEAD_FILE, source="learnt.toml")
    summary = run_experiment(spec, tmp_path / "learnt.sqlite", jobs=1, progress=False)
    assert (summary.finished, summary.failed) == (2, ())
    assert len(list((tmp_path / "cache").glob("values-*.npz"))) == 1
