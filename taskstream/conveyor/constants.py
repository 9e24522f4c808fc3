"""The scenario's scalars that every step reads, taken from the parameter vector at once.

A step reads the scenario's numbers and branches on its rule codes. Read from `p`
inside a loop, each is a load the compiler must repeat after every store to a state
row (the arrays might overlap, for all it knows), and every inlined function that
takes `p` binds it anew, an atomic reference-count update that Numba's pruning does
not always remove (docs/performance.md). A loop of steps (the tree search) therefore
reads them once, `constants = step_constants(p)`, and hands the tuple down to the
kernel's `*_with` functions; the kernel's plain functions (`sample_step` and the like)
take `p` and read it themselves. The tuple holds scalars only, so it is copied, never
counted. What a step reads from `p` still are its tables: the planner's arrival
schedule and the human model's own block.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from .humans import linear, three_compartment
from .humans.base import human_block, model_code
from .slots import (
    P_ARRIVAL,
    P_ARRIVAL_STEPS,
    P_COLLISION_TO,
    P_DELIVERY_REWARD,
    P_FAILURE_DIVISOR,
    P_FATIGUE_RATE,
    P_HUMAN_FAILURES,
    P_HUMAN_FOLLOW,
    P_LR_BIAS,
    P_MAX_TIREDNESS,
    P_N,
    P_REST_LOCATION,
    P_REST_RECOVERY,
    P_RESTING,
    P_ROBOT_ACCURACY,
    P_ROBOT_INVALID,
    P_STEP_COST,
    P_TIREDNESS_COUNT,
    P_TIREDNESS_VALUES,
)

#: The fixed slots of `p` as named scalars (rule codes and counts as int64), and the
#: human model's code.
StepConstants = namedtuple(
    "StepConstants",
    (
        "n",
        "lr_bias",
        "p_arrival",
        "max_tiredness",
        "fatigue_rate",
        "rest_recovery",
        "failure_divisor",
        "human_follow",
        "robot_accuracy",
        "step_cost",
        "delivery_reward",
        "rest_location",
        "resting",
        "tiredness_values",
        "tiredness_count",
        "human_failures",
        "robot_invalid",
        "collision_to",
        "arrival_steps",
        "model",
        "humans",
        "robots",
        "team_at",  # where the team block's traits start in p (0: the scenario's for all)
        "biases",  # each human's lr_bias (MAX_HUMANS entries), for rules that read no p
    ),
)

#: Entries a human and a robot take in the team block (team.HUMAN_TRAITS, ROBOT_TRAITS).
HUMAN_ENTRIES = 6
ROBOT_ENTRIES = 1


@njit(cache=True, inline="always")
def step_constants(p):
    """The `StepConstants` of the parameter vector `p`."""
    team_size = team_block_start(p)
    team_at = team_size + 2 if team_size > 0 else np.int64(0)
    return StepConstants(
        np.int64(p[P_N]),
        np.int64(p[P_LR_BIAS]),
        p[P_ARRIVAL],
        p[P_MAX_TIREDNESS],
        p[P_FATIGUE_RATE],
        p[P_REST_RECOVERY],
        p[P_FAILURE_DIVISOR],
        p[P_HUMAN_FOLLOW],
        p[P_ROBOT_ACCURACY],
        p[P_STEP_COST],
        p[P_DELIVERY_REWARD],
        np.int64(p[P_REST_LOCATION]),
        np.int64(p[P_RESTING]),
        np.int64(p[P_TIREDNESS_VALUES]),
        np.int64(p[P_TIREDNESS_COUNT]),
        np.int64(p[P_HUMAN_FAILURES]),
        np.int64(p[P_ROBOT_INVALID]),
        np.int64(p[P_COLLISION_TO]),
        np.int64(p[P_ARRIVAL_STEPS]),
        model_code(p),
        np.int64(p[team_size] if team_at > 0 else 1),
        np.int64(p[team_size + 1] if team_at > 0 else 1),
        team_at,
        _biases(p, team_at),
    )


@njit(cache=True, inline="always")
def _biases(p, team_at):
    """Each human's lr_bias, as a tuple of MAX_HUMANS (the scenario's where it has none)."""
    own = np.int64(p[P_LR_BIAS])
    humans = np.int64(p[max(team_at - 2, 0)]) if team_at > 0 else np.int64(1)
    return (
        _bias_of(p, team_at, humans, 0, own),
        _bias_of(p, team_at, humans, 1, own),
        _bias_of(p, team_at, humans, 2, own),
        _bias_of(p, team_at, humans, 3, own),
    )


@njit(cache=True, inline="always")
def _bias_of(p, team_at, humans, i, own):
    value = np.int64(p[min(team_at + i * HUMAN_ENTRIES, p.shape[0] - 1)])
    return value if team_at > 0 and i < humans else own


@njit(cache=True, inline="always")
def team_block_start(p):
    """Where the team block starts in `p` (after the human model's block), or 0 if there
    is none (one human and one robot with the scenario's traits)."""
    start = human_block(p)
    size = p.shape[0]
    code = np.int64(p[min(start, size - 1)])
    at = start + block_length(code)
    if start >= size or at >= size:
        return 0
    return at


@njit(cache=True, inline="always")
def block_length(code):
    """Entries of the human model's block with this code (the paper's: its code alone,
    written only when a team block follows)."""
    if code == three_compartment.CODE:
        return three_compartment.BLOCK_LENGTH
    if code == linear.CODE:
        return linear.BLOCK_LENGTH
    return 1


@njit(cache=True, inline="always")
def human_constants(p, k, i):
    """`k` as human i sees it: its own traits from the team block where it has one (the
    scenario's otherwise, `k` itself)."""
    # p is read before the branch, at indices clipped into it: an inlined function that
    # reads an array after a branch leaves reference-count updates in its caller's loop.
    at = min(k.team_at + i * HUMAN_ENTRIES, p.shape[0] - HUMAN_ENTRIES)
    lr_bias = np.int64(p[at])
    fatigue_rate = p[at + 1]
    max_tiredness = p[at + 2]
    rest_recovery = p[at + 3]
    failure_divisor = p[at + 4]
    follow = p[at + 5]
    if k.team_at == 0:
        return k
    return StepConstants(
        k.n,
        lr_bias,
        k.p_arrival,
        max_tiredness,
        fatigue_rate,
        rest_recovery,
        failure_divisor,
        follow,
        k.robot_accuracy,
        k.step_cost,
        k.delivery_reward,
        k.rest_location,
        k.resting,
        k.tiredness_values,
        k.tiredness_count,
        k.human_failures,
        k.robot_invalid,
        k.collision_to,
        k.arrival_steps,
        k.model,
        k.humans,
        k.robots,
        k.team_at,
        k.biases,
    )


@njit(cache=True, inline="always")
def robot_constants(p, k, j):
    """`k` as robot j sees it, likewise."""
    at = min(k.team_at + k.humans * HUMAN_ENTRIES + j * ROBOT_ENTRIES, p.shape[0] - 1)
    accuracy = p[at]  # read before the branch (see `human_constants`)
    if k.team_at == 0:
        return k
    return StepConstants(
        k.n,
        k.lr_bias,
        k.p_arrival,
        k.max_tiredness,
        k.fatigue_rate,
        k.rest_recovery,
        k.failure_divisor,
        k.human_follow,
        accuracy,
        k.step_cost,
        k.delivery_reward,
        k.rest_location,
        k.resting,
        k.tiredness_values,
        k.tiredness_count,
        k.human_failures,
        k.robot_invalid,
        k.collision_to,
        k.arrival_steps,
        k.model,
        k.humans,
        k.robots,
        k.team_at,
        k.biases,
    )
