"""The hidden human's planners (allocators/belief/planners.py) against plain readings:
with one type they are the joint search; belief search draws its types as the belief
says and keys its nodes by what is seen; certainty equivalence plans with the argmax
type; the prior planner never learns, and tracks the hidden part by the human's rule;
seeds reproduce; bad inputs are one line.

Budgets are iterations and seeds fixed, so every test is deterministic; nothing asserts
a speed.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chisquare

import taskstream as ts
from taskstream.allocators import (
    BeliefSearchAllocator,
    JointAllocator,
    MostProbableAllocator,
    PriorMeanAllocator,
    delivery,
)
from taskstream.allocators.joint import JointConfig
from taskstream.allocators.registry import allocator_option_help, allocator_options
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.conveyor.layout import (
    HUMAN_ACTIVE,
    HUMAN_FATIGUED,
    HUMAN_TIREDNESS,
    MISSED,
    PACKED,
)
from taskstream.hidden import HIDDEN_COLUMNS, BeliefFilter, Observation, TraitPrior, visible_row

PLANNERS = ("belief-search", "most-probable", "prior-mean")
SIGNIFICANCE = 1e-4  # as tests/allocators/test_joint.py
HIDDEN = list(HIDDEN_COLUMNS)


@pytest.fixture(scope="module")
def config():
    return ConveyorConfig(n=3, horizon=12)


@pytest.fixture(scope="module")
def prior(config):
    """Six types: every cell for lr_bias, two fatigue rates."""
    return TraitPrior.from_table({"lr_bias": "cells", "fatigue_rate": [0.1, 0.4]}, config)


def _true_model(prior, config, k):
    return ConveyorModel(prior.type_config(config, k))


class Watch:
    """Wraps an observing allocator; after each decision calls `check(inner, observation,
    joint)` and keeps what `keep(inner)` returns."""

    observes = True

    def __init__(self, inner, check=None, keep=None):
        self.inner, self.check, self.keep = inner, check, keep
        self.kept = []

    def reset(self, seed=None):
        self.inner.reset(seed)

    def act(self, observation):
        joint = self.inner.act(observation)
        if self.check is not None:
            self.check(self.inner, observation, joint)
        if self.keep is not None:
            self.kept.append(self.keep(self.inner))
        return joint


def _stats(allocator):
    """The last decision's search statistics but its wall time."""
    last = allocator.last
    return last.iterations, last.nodes, last.reused_visits, last.best


def _actions(record):
    return [(s.robot_action, s.human_action) for s in record.trace]


# --- with one type, the joint search ------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
def test_with_the_true_human_as_the_only_type_each_planner_is_the_joint_search(config, name):
    """The belief is certain from the start, so each planner searches the true state with
    the true parameters: the same decisions, step by step, and the same statistics."""
    model = ConveyorModel(config)
    one = TraitPrior.grid(lr_bias=[config.lr_bias], fatigue_rate=[config.fatigue_rate])
    runs = []
    for allocator in (
        ts.make_allocator("joint", model, seed=7, iterations=250),
        ts.make_allocator(name, model, seed=7, prior=one, iterations=250),
    ):
        watch = Watch(allocator, keep=_stats)
        watch.observes = getattr(allocator, "observes", False)
        record = ts.run_episode(model, watch, "bernoulli", seed=11, trace=True)
        runs.append((_actions(record), record.total_reward, watch.kept))
    assert runs[0] == runs[1]
    assert len(runs[0][0]) == config.horizon


def test_the_oracle_is_the_joint_search(config):
    model = ConveyorModel(config)
    oracle = ts.make_allocator("oracle", model, seed=3, iterations=200)
    assert isinstance(oracle, JointAllocator) and not oracle.teams  # the hidden human's: a pair
    assert allocator_options("oracle") == allocator_options("joint")


# --- belief search ------------------------------------------------------------------------


def _pooled(observed, expected, least=5.0):
    """Types expected fewer than `least` times pooled into one bin (chi-square's rule)."""
    small = expected < least
    if not small.any():
        return observed, expected
    return (
        np.append(observed[~small], observed[small].sum()),
        np.append(expected[~small], expected[small].sum()),
    )


def test_the_types_drawn_each_iteration_follow_the_belief(config, prior):
    """At every decision of a trial, the iterations' types are a sample of the posterior
    over the live types (chi-square), and every iteration drew one."""
    iterations = 3000
    tested = []

    def check(inner, observation, joint):
        live = inner.last_types
        probabilities = inner.belief.probabilities
        assert (probabilities[live] > 0).all()
        assert np.count_nonzero(probabilities) == len(live)  # every live type, no other
        drawn = inner.type_draws()
        assert drawn.sum() == iterations
        if len(live) > 1:
            observed, expected = _pooled(drawn, iterations * probabilities[live])
            if len(observed) > 1:
                tested.append(chisquare(observed, expected).pvalue)

    allocator = ts.make_allocator("belief-search", ConveyorModel(config), seed=2, prior=prior,
                                  iterations=iterations)  # fmt: skip
    truth = _true_model(prior, config, 4)
    ts.run_episode(truth, Watch(allocator, check), "bernoulli", seed=5, prior=prior)
    assert len(tested) >= 3  # the belief was spread at several decisions
    assert min(tested) > SIGNIFICANCE


def test_with_several_types_the_nodes_are_what_the_robot_sees(config, prior):
    """Every key has its hidden part 0, no two keys look alike, and the root is the
    observation's node; the joint search's keys do hold tiredness."""
    model = _true_model(prior, config, 5)
    allocator = ts.make_allocator("belief-search", model, seed=1, prior=prior, iterations=1500)
    first = Observation.from_state(model, model.initial_state())
    allocator.act(first)
    assert len(allocator.last_types) == len(prior)
    t = allocator.engine.workers[0].table
    keys = t.keys[: t.n_nodes]
    assert t.n_nodes > 100
    assert not keys[:, HIDDEN].any()
    assert len({tuple(k) for k in keys}) == t.n_nodes
    root = allocator.engine.workers[0].root
    expected = visible_row(first.row(model))
    expected[[PACKED, MISSED]] = 0
    np.testing.assert_array_equal(t.keys[root], expected)
    joint = ts.make_allocator("joint", model, seed=1, iterations=1500)
    joint.act(model.initial_state())
    jt = joint.workers[0].table
    assert jt.keys[: jt.n_nodes, HUMAN_TIREDNESS].any()


def test_a_walk_starts_from_the_drawn_types_own_hidden_part(config):
    """Two rows alike to the robot: the human at the drop-off with a box, rested or
    all but certain to fail (tiredness 9.99 of failure_divisor 10). Searched with nearly
    all the weight on one, the root's putdown is worth a delivery more for the rested
    one: each walk starts from its drawn row, hidden part included, not from the node's
    key (which has no hidden part)."""
    model = ConveyorModel(config)
    start = model.initial_state()
    state = replace(start, human=replace(start.human, pos="drop", has_box=True, time_since_rest=3))
    rows = np.stack([model.encode(state)] * 2)
    rows[1, HUMAN_TIREDNESS] = np.float64(9.99).view(np.int64)
    params = np.stack([model.params] * 2)
    putdown = model.action_index("putdown")
    engine = JointAllocator(model, seed=0, iterations=400)
    means = []
    for heavy in (0, 1):
        weights = np.full(2, 1e-12)
        weights[heavy] = 1.0
        engine.reset(3)
        engine.search_types(rows, params, weights)
        assert engine.type_draws()[heavy] == 400
        visits, value, _, _ = engine.workers[0].root_arms()
        assert visits[putdown] > 0
        means.append(value[putdown] / visits[putdown])
    reward = config.delivery_reward * delivery.harmonic_tail(config.horizon)[1]
    assert means[0] - means[1] > 0.5 * reward


def test_the_table_is_reused_across_decisions(config, prior):
    model = _true_model(prior, config, 2)
    allocator = ts.make_allocator("belief-search", model, seed=4, prior=prior, iterations=600)
    watch = Watch(allocator, keep=lambda a: a.last.reused_visits)
    ts.run_episode(model, watch, "bernoulli", seed=8)
    assert watch.kept[0] == 0
    assert sum(v > 0 for v in watch.kept[1:]) >= len(watch.kept[1:]) // 2


@pytest.mark.parametrize("name", PLANNERS)
def test_a_seed_reproduces_a_trial(config, prior, name):
    truth = _true_model(prior, config, 3)
    runs = []
    for _ in range(2):
        allocator = ts.make_allocator(name, ConveyorModel(config), seed=9, prior=prior,
                                      iterations=300)  # fmt: skip
        watch = Watch(allocator, keep=_stats)
        record = ts.run_episode(truth, watch, "bernoulli", seed=6, trace=True, prior=prior)
        runs.append((_actions(record), watch.kept, record.true_type_belief))
    assert runs[0] == runs[1]


def test_several_workers_search_in_threads(config, prior):
    truth = _true_model(prior, config, 1)
    allocator = ts.make_allocator("belief-search", ConveyorModel(config), seed=1, prior=prior,
                                  iterations=200, workers=2)  # fmt: skip
    record = ts.run_episode(truth, allocator, "bernoulli", seed=2, horizon=4, prior=prior)
    assert record.steps == 4 and allocator.last.iterations == 400
    allocator.close()


# --- certainty equivalence ----------------------------------------------------------------


def test_most_probable_plans_with_the_argmax_type_from_its_row(config, prior):
    """Each decision searches one type: the argmax of a filter fed the same observations,
    from that filter's row for it, with its parameters."""
    mirror = BeliefFilter(prior, config)
    planned = []

    def check(inner, observation, joint):
        if observation.last_robot_action is None:
            mirror.reset(observation)
        else:
            mirror.update(observation)
        k = int(np.argmax(mirror.probabilities))
        assert list(inner.last_types) == [k]
        types = inner.engine.workers[0].types
        np.testing.assert_array_equal(types.roots, mirror.states[k : k + 1])
        np.testing.assert_array_equal(types.params[0], _true_model(prior, config, k).params)
        planned.append(k)

    allocator = ts.make_allocator("most-probable", ConveyorModel(config), seed=3, prior=prior,
                                  iterations=300)  # fmt: skip
    truth = _true_model(prior, config, 5)
    ts.run_episode(truth, Watch(allocator, check), "bernoulli", seed=3, prior=prior)
    assert len(set(planned)) > 1  # it did change its mind


# --- the prior planner --------------------------------------------------------------------


def test_prior_mean_never_changes_its_type(config):
    """lr_bias 0 or 2 has mean 1, a type that cannot produce what the human does: the
    planner still plans with it, every step, and never fails."""
    prior = TraitPrior.grid(lr_bias=[0, 2], fatigue_rate=[0.1, 0.4])
    mean = ConveyorModel(prior.mean_config(config))
    assert mean.config.lr_bias == 1 and mean.config.fatigue_rate == pytest.approx(0.25)

    def check(inner, observation, joint):
        assert list(inner.last_types) == [-1]
        np.testing.assert_array_equal(inner.engine.workers[0].types.params[0], mean.params)

    allocator = ts.make_allocator("prior-mean", ConveyorModel(config), seed=1, prior=prior,
                                  iterations=200)  # fmt: skip
    record = ts.run_episode(_true_model(prior, config, 0), Watch(allocator, check), "bernoulli",
                            seed=4, prior=prior)  # fmt: skip
    assert record.steps == config.horizon


@pytest.mark.parametrize("human", [None, {"model": "three_compartment"}])
def test_prior_mean_tracks_the_hidden_part_by_the_humans_rule(human):
    """With only lr_bias hidden the mean type's fatigue is the human's, so the tracked
    hidden part is the true one at every step, though the mean type (lr_bias 1) could
    not have produced the moves of the true human (lr_bias 0)."""
    config = ConveyorConfig(n=3, horizon=14, human=human)
    prior = TraitPrior.grid(lr_bias=[0, 2])
    truth = ConveyorModel(prior.type_config(config, 0))
    allocator = ts.make_allocator("prior-mean", ConveyorModel(config), seed=2, prior=prior,
                                  iterations=150, rest_threshold=0.1)  # fmt: skip
    watch = Watch(allocator, keep=lambda a: a.row.copy())
    record = ts.run_episode(truth, watch, "bernoulli", seed=1, trace=True)
    columns = [HUMAN_TIREDNESS] if human is None else [HUMAN_ACTIVE, HUMAN_FATIGUED]
    rests = 0
    for row, step in zip(watch.kept, record.trace, strict=True):
        true_row = truth.encode(step.state)
        np.testing.assert_array_equal(row[HIDDEN], true_row[HIDDEN])
        np.testing.assert_array_equal(visible_row(row), visible_row(true_row))
        rests += step.state.human.time_since_rest == 0
    assert rests >= 4  # rests happened (the rule's other branch), not only at the start
    assert any(row[columns].any() for row in watch.kept)


# --- the interface ------------------------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
def test_registry_options_are_the_joint_searchs(name):
    options = allocator_options(name)  # the prior is given by the scenario, not an option
    assert options == allocator_options("joint")
    assert set(allocator_option_help(name)) == set(options)


@pytest.mark.parametrize("name", PLANNERS)
def test_a_missing_or_wrong_prior_is_one_line(config, name):
    model = ConveyorModel(config)
    for bad, words in (
        (None, "needs its prior"),
        ({"lr_bias": "cells"}, "allowed: a TraitPrior"),
        (TraitPrior.grid(lr_bias=[0, 7]), "does not fit the scenario"),
        (TraitPrior.grid(colour=[1, 2]), "does not fit the scenario"),
    ):
        with pytest.raises(ValueError, match=words) as err:
            ts.make_allocator(name, model, seed=1, prior=bad, iterations=10)
        assert "\n" not in str(err.value) and name in str(err.value).partition(":")[0]


@pytest.mark.parametrize("name", PLANNERS)
def test_bad_options_are_one_line(config, prior, name):
    model = ConveyorModel(config)
    with pytest.raises(ValueError, match="unknown option") as err:
        ts.make_allocator(name, model, prior=prior, colour=1)
    assert "\n" not in str(err.value)
    with pytest.raises(ValueError, match="exploration: got -1") as err:
        ts.make_allocator(name, model, prior=prior, exploration=-1)
    assert "\n" not in str(err.value)
    allocator = ts.make_allocator(name, model, prior=prior, iterations=10)
    with pytest.raises(ValueError, match="allowed: an Observation"):
        allocator.act(model.initial_state())
    assert allocator.settings == JointConfig(iterations=10)


def test_the_classes_are_the_registered_names():
    for name, cls in zip(
        PLANNERS, (BeliefSearchAllocator, MostProbableAllocator, PriorMeanAllocator), strict=True
    ):
        assert cls.name == name and cls.observes
