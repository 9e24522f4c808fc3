"""The compiled dispatch from a parameter vector's model code to the model's functions.

The kernel calls `human_after` and `human_fail_chance` and never looks at the model;
adding a model adds one branch to each (and its module). Every branch is inlined, so
a step pays one comparison of the code for the choice. A model's functions read the
scenario's fields from the step's constants `k` (`constants.StepConstants`) and their
own parameters from `p`'s human block.
"""

from numba import njit

from ..constants import step_constants
from . import linear, paper, three_compartment


@njit(cache=True, inline="always")
def human_after(tired, active, fatigued, since_rest_before, resting, p):
    """The human's (tiredness, active, fatigued) after a step, by the model of `p`."""
    k = step_constants(p)
    return human_after_with(tired, active, fatigued, since_rest_before, resting, p, k)


@njit(cache=True, inline="always")
def human_after_with(tired, active, fatigued, since_rest_before, resting, p, k):
    """`human_after` with `p`'s constants `k` read beforehand."""
    if k.model == three_compartment.CODE:
        return three_compartment.after(tired, active, fatigued, since_rest_before, resting, p, k)
    if k.model == linear.CODE:
        return linear.after(tired, active, fatigued, since_rest_before, resting, p, k)
    return paper.after(tired, active, fatigued, since_rest_before, resting, p, k)


@njit(cache=True, inline="always")
def human_fail_chance(tired, active, fatigued, p):
    """P(an action that can fail does), by the model of `p`."""
    return human_fail_chance_with(tired, active, fatigued, p, step_constants(p))


@njit(cache=True, inline="always")
def human_fail_chance_with(tired, active, fatigued, p, k):
    """`human_fail_chance` with `p`'s constants `k` read beforehand."""
    if k.model == three_compartment.CODE:
        return three_compartment.fail_chance(tired, active, fatigued, p, k)
    if k.model == linear.CODE:
        return linear.fail_chance(tired, active, fatigued, p, k)
    return paper.fail_chance(tired, active, fatigued, p, k)
