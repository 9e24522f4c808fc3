"""The compiled dispatch from a parameter vector's model code to the model's functions.

The kernel calls `human_after` and `human_fail_chance` and never looks at the model;
adding a model adds one branch to each (and its module). Every branch is inlined, so
a step pays one comparison of the code for the choice.
"""

from numba import njit

from . import linear, paper, three_compartment
from .base import model_code


@njit(cache=True, inline="always")
def human_after(tired, active, fatigued, since_rest_before, resting, p):
    """The human's (tiredness, active, fatigued) after a step, by the model of `p`."""
    code = model_code(p)
    if code == three_compartment.CODE:
        return three_compartment.after(tired, active, fatigued, since_rest_before, resting, p)
    if code == linear.CODE:
        return linear.after(tired, active, fatigued, since_rest_before, resting, p)
    return paper.after(tired, active, fatigued, since_rest_before, resting, p)


@njit(cache=True, inline="always")
def human_fail_chance(tired, active, fatigued, p):
    """P(an action that can fail does), by the model of `p`."""
    code = model_code(p)
    if code == three_compartment.CODE:
        return three_compartment.fail_chance(tired, active, fatigued, p)
    if code == linear.CODE:
        return linear.fail_chance(tired, active, fatigued, p)
    return paper.fail_chance(tired, active, fatigued, p)
