"""Corrected returns: a trial's total reward with its outcomes' luck taken out.

A trial's return is noisy (a standard deviation of about 7), so comparing it with a bound
a percent away takes thousands of trials. Most of the noise is the outcomes' luck, and
the learnt values (`allocators/lookahead/`) say how much each outcome was worth. With d_t the
step's reward scored by delivery (`delivery`), V the learnt value to go and the
expectation taken over the step's outcomes under the trial's own law (the arrival
known when the trial's sequence is fixed, else the planners' Bernoulli model),

    D_t = d_t + V(s_t+1) - E[d_t + V(s_t+1) | s_t, a_t],

each D_t has mean zero given the past, whatever V is and whatever the allocator did, so

    corrected = total reward - sum_t D_t

has exactly the expected return as its mean (a control variate), and when V is close to
the value to go its variance is a fraction of the return's. The martingale is computed
from the trial's trace, so any allocator's trials can be corrected after the fact.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..allocators.delivery import delivery_reward, harmonic_tail
from ..allocators.lookahead import LookaheadConfig
from ..allocators.lookahead.learning import learnt_values
from ..allocators.lookahead.table import learnt_value
from ..allocators.rules import planning_rule
from ..conveyor import ConveyorModel, make_arrivals
from ..conveyor.arrivals import (
    BernoulliArrivals,
    FixedArrivals,
    RecordedArrivals,
    ScheduleArrivals,
)
from ..conveyor.config import P_N
from ..conveyor.kernel import ARRIVAL_RANDOM, enumerate_outcomes, max_outcomes
from ..conveyor.layout import PACKED, STATE_SIZE, TIME_STEP
from ..conveyor.team import require_pair
from ..episode import TrialRecord


@njit(cache=True)
def value_martingale(before, after, robots, humans, arrivals, p, horizon, tail, keys, values,
                     offsets):  # fmt: skip
    """sum_t D_t (module docstring) of one trial: rows `before[t]` -> `after[t]` under the
    joint action (robots[t], humans[t]), the step's arrival bit `arrivals[t]`
    (ARRIVAL_RANDOM: drawn from the planners' model), values from the table."""
    m = max_outcomes(np.int64(p[P_N]))
    out_states = np.empty((m, STATE_SIZE), dtype=np.int64)
    out_probs = np.empty(m, dtype=np.float64)
    out_events = np.empty(m, dtype=np.int64)
    total = 0.0
    for t in range(before.shape[0]):
        s = before[t]
        k = enumerate_outcomes(s, robots[t], humans[t], p, arrivals[t], out_states, out_probs,
                               out_events, False)  # fmt: skip
        expected = 0.0
        for j in range(k):
            nxt = out_states[j]
            worth = delivery_reward(s[PACKED], nxt, p, tail)
            future = learnt_value(keys, values, offsets, nxt, p, horizon)
            expected += out_probs[j] * (worth + future)
        seen = after[t]
        worth = delivery_reward(s[PACKED], seen, p, tail)
        total += worth + learnt_value(keys, values, offsets, seen, p, horizon) - expected
    return total


class ReturnCorrector:
    """Corrects trial records of one model under one arrival process (module docstring).

    `table` is a learnt value table (keys, values, offsets); by default the lookahead's own,
    learnt with `learning` (the lookahead's learn_* options), which any allocator's trials
    can use: the correction is exact in mean whatever the values."""

    def __init__(self, model: ConveyorModel, arrivals="bernoulli", table=None, **learning):
        config = model.config
        require_pair(config, "corrected returns")  # they read a pair's values and steps
        if config.has_regime:
            raise ValueError(
                "arrivals: corrected returns need the step's arrival law; the bursty model's "
                "regime is not known to them (use plain returns)"
            )
        self.model = model
        self.arrivals = make_arrivals(arrivals, config.p_arrival)
        self._known = isinstance(self.arrivals, FixedArrivals | RecordedArrivals)
        if not self._known:
            _check_planners_law(config, self.arrivals)
        other = sorted(k for k in learning if not k.startswith("learn_"))
        if other:
            raise ValueError(
                f"{', '.join(other)}: not a learning option; allowed: learn_rounds, "
                "learn_states, learn_explore, learn_seed"
            )
        if table is None:
            settings = LookaheadConfig(**learning)
            table = learnt_values(config, planning_rule(config.horizon), settings.learning())
        elif learning:
            raise ValueError(f"learning options {sorted(learning)}: given with a table")
        self.table = table
        self.tail = harmonic_tail(config.horizon)

    def __call__(self, record: TrialRecord, trial: int = 0) -> float:
        """The corrected return of `record`, which must carry its trace
        (`run_episode(..., trace=True)`); `trial` is its index (a recorded stream's)."""
        if not record.trace:
            raise ValueError("record: has no trace; run the trial with trace=True")
        if not (isinstance(trial, int) and not isinstance(trial, bool) and trial >= 0):
            raise ValueError(f"trial: got {trial!r}; allowed: the trial's index, an integer >= 0")
        model, steps = self.model, record.trace
        before = np.array([model.encode(step.state) for step in steps])
        after = np.array([model.encode(step.next_state) for step in steps])
        if after[-1, TIME_STEP] > model.config.horizon:
            raise ValueError(
                f"record: ends at step {after[-1, TIME_STEP]}; allowed: at most the "
                f"horizon, {model.config.horizon}"
            )
        robots = np.array([model.action_index(step.robot_action) for step in steps])
        humans = np.array([model.action_index(step.human_action) for step in steps])
        if self._known:  # indexed by the trial's steps, as `run_episode` does
            arrivals = self.arrivals.draw(len(steps), None, trial=trial)
            seen = np.array([step.info.arrived for step in steps], dtype=np.int64)
            if not np.array_equal(arrivals, seen):
                t = int(np.flatnonzero(arrivals != seen)[0])
                raise ValueError(
                    f"record: step {t + 1} had {'an' if seen[t] else 'no'} arrival where "
                    f"{self.arrivals.describe()} (trial {trial}) has "
                    f"{'none' if seen[t] else 'one'}; allowed: a trial run on the "
                    "corrector's arrivals, with its own trial index"
                )
        elif before[0, TIME_STEP] != 0 and len(model.config.planner_probabilities()) > 1:
            raise ValueError(
                "record: starts at a later step under a schedule of arrivals, which the "
                "trial counts from its own first step and the planners from the state's"
            )
        else:
            arrivals = np.full(len(steps), ARRIVAL_RANDOM, dtype=np.int64)
        noise = value_martingale(before, after, robots, humans, arrivals, model.params,
                                 model.config.horizon, self.tail, *self.table)  # fmt: skip
        return record.total_reward - noise


def _check_planners_law(config, arrivals) -> None:
    """A random stream is corrected under the planners' model: it must be the trial's."""
    steps = config.horizon
    if isinstance(arrivals, BernoulliArrivals):
        trial = np.full(steps, arrivals.p)
    elif isinstance(arrivals, ScheduleArrivals):
        trial = np.asarray(arrivals.probabilities(steps), dtype=np.float64)
    else:
        trial = None
    planner = config.planner_probabilities()
    believed = planner[np.minimum(np.arange(steps), len(planner) - 1)]
    if trial is None or not np.array_equal(trial, believed):
        raise ValueError(
            f"arrivals: got {arrivals.describe()}; allowed for corrected returns: a fixed "
            "or recorded sequence, or the planners' own arrival model "
            f"({config.planner_arrivals or f'Bernoulli({config.p_arrival})'})"
        )
