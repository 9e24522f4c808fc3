"""The hidden human's exact optimum against a brute-force expectimax over beliefs, the MDP
solver and the oracle's bound."""

from __future__ import annotations

from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from taskstream.allocators import make_allocator
from taskstream.conveyor import ConveyorConfig, ConveyorModel
from taskstream.episode import run_episode
from taskstream.exact import solve
from taskstream.exact.hidden import oracle_value, solve_hidden
from taskstream.hidden import TraitPrior
from tests import reference


def brute_force(config, prior):
    """The POMDP optimum by plain expectimax: the belief over the types by Bayes' rule
    (memoised on it rounded to 12 digits), every joint action, tests/reference.py's step,
    the reward as docs/scenario.md writes it (packed kept in the state)."""
    K, horizon, width = len(prior), config.horizon, config.n + 4
    configs = [prior.type_config(config, k) for k in range(K)]

    @cache
    def step(k, state, ra, ha):
        dist = reference.step_distribution(configs[k], state, ra, ha)
        return [(float(p), succ) for succ, p in dist.items()]

    @cache
    def value(states, belief):
        first = next(s for s in states if s is not None)
        if first.time_step == horizon:
            return 0.0
        best = -np.inf
        for ra in range(width):
            for ha in range(width):
                if first.time_step == horizon - 1:  # the last step: its reward alone
                    q = sum(
                        belief[k] * p * reference.reward(config, succ)
                        for k in range(K) if belief[k] > 0
                        for p, succ in step(k, states[k], ra, ha)
                    )  # fmt: skip
                    best = max(best, q)
                    continue
                seen = {}  # visible successor -> per-type (probability, state)
                for k in range(K):
                    if belief[k] == 0:
                        continue
                    for p, succ in step(k, states[k], ra, ha):
                        vis = replace(succ, human=replace(succ.human, tiredness=0.0))
                        seen.setdefault(vis, {})[k] = (p, succ)
                q = 0.0
                for vis, by_type in seen.items():
                    joint = [belief[k] * by_type[k][0] if k in by_type else 0 for k in range(K)]
                    total = sum(joint)
                    post = tuple(round(j / total, 12) for j in joint)
                    nxt = tuple(by_type[k][1] if k in by_type else None for k in range(K))
                    q += total * (reference.reward(config, vis) + value(nxt, post))
                best = max(best, q)
        return best

    start = ConveyorModel(config).initial_state()
    prior_belief = tuple(float(w) for w in prior.weights())
    return value((start,) * K, prior_belief)


def test_equals_brute_force_on_a_tiny_case():
    # Horizon 4: the first box can be delivered at step 4 (at horizon 3 every policy
    # scores -3, which would test nothing).
    config = ConveyorConfig(n=2, horizon=4, p_arrival=0.7)
    prior = TraitPrior.grid(lr_bias=[0, 1], fatigue_rate=([0.2, 1.5], [1, 2]))
    got = solve_hidden(config, prior, prune=False).value
    assert got > -4.0 + 1.0
    assert got == pytest.approx(brute_force(config, prior), abs=1e-9)
    assert solve_hidden(config, prior).value == pytest.approx(got, abs=1e-12)


@pytest.mark.parametrize("n, horizon, traits", [
    (2, 6, {"lr_bias": [0, 1], "human_follow_prob": [0.1, 1.0]}),
    (3, 5, {"lr_bias": [0, 2], "fatigue_rate": [0.1, 0.4]}),
])  # fmt: skip
def test_pruning_the_useless_actions_keeps_the_value(n, horizon, traits):
    config = ConveyorConfig(n=n, horizon=horizon)
    prior = TraitPrior.grid(**traits)
    full = solve_hidden(config, prior, prune=False)
    pruned = solve_hidden(config, prior)
    assert pruned.value == pytest.approx(full.value, abs=1e-12)
    assert pruned.states < full.states


@pytest.mark.parametrize("n, horizon, trait", [
    (3, 5, {"lr_bias": 2, "fatigue_rate": 0.4}),
    (2, 7, {"lr_bias": 1, "human_follow_prob": 0.2}),
])  # fmt: skip
def test_one_type_is_the_mdp_optimum(n, horizon, trait):
    config = replace(ConveyorConfig(n=n, horizon=horizon), **trait)
    prior = TraitPrior.grid(**{name: [value] for name, value in trait.items()})
    mdp = solve(config, v_star_only=True).values["bernoulli"]["optimal"][0]
    assert solve_hidden(config, prior).value == pytest.approx(mdp, abs=1e-9)


def test_below_the_oracle_and_it_is_strictly_below_when_the_type_matters():
    config = ConveyorConfig(n=2, horizon=6)
    prior = TraitPrior.grid(lr_bias=[0, 1], human_follow_prob=([0.1, 1.0], [1, 3]))
    value = solve_hidden(config, prior).value
    oracle, per_type = oracle_value(config, prior)
    assert value <= oracle + 1e-12
    assert oracle - value > 1e-3  # knowing the type is worth something here
    assert value >= min(per_type)


def test_its_allocator_scores_the_value_in_trials():
    config = ConveyorConfig(n=2, horizon=6)
    prior = TraitPrior.grid(lr_bias=[0, 1], human_follow_prob=([0.1, 1.0], [1, 3]))
    value = solve_hidden(config, prior).value
    rng = np.random.default_rng(3)
    scores = []
    for trial in range(600):
        _, human = prior.draw(config, rng)
        model = ConveyorModel(human)
        allocator = make_allocator("pomdp-optimal", model, seed=trial, prior=prior)
        scores.append(run_episode(model, allocator, seed=trial).total_reward)
    mean, se = np.mean(scores), np.std(scores, ddof=1) / np.sqrt(len(scores))
    assert abs(mean - value) < 4 * se


def test_too_big_is_one_line_naming_the_horizon():
    config = ConveyorConfig(n=3, horizon=6)
    prior = TraitPrior.grid(lr_bias=[0, 1, 2])
    with pytest.raises(ValueError, match="horizon: got 6") as err:
        solve_hidden(config, prior, max_nodes=1000)
    assert "max_nodes = 1,000" in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ValueError, match="n: got 9"):
        solve_hidden(ConveyorConfig(n=9, horizon=2), prior)
    with pytest.raises(ValueError, match="human: got"):
        solve_hidden(replace(config, human={"model": "three_compartment"}), prior)
