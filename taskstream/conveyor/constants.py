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

from .humans.base import model_code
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
    ),
)


@njit(cache=True, inline="always")
def step_constants(p):
    """The `StepConstants` of the parameter vector `p`."""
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
    )
