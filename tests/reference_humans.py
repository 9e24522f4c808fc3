"""Plain readings of docs/scenarios.md's human models, to test the compiled ones against.

Written from the page, not from taskstream/conveyor/humans: the three-compartment ODE
stepped by forward Euler, and the toy linear model. `step_distribution` is
tests/reference.py's exact step with the human's fatigue replaced by the model's (the
failure chance stays tiredness / failure_divisor, as the page says for every model).
"""

from __future__ import annotations

import math
from dataclasses import replace
from fractions import Fraction

from taskstream.conveyor import ConveyorConfig, ConveyorState
from tests import reference


def three_compartment_step(model, active: float, fatigued: float, resting: bool):
    """(active, fatigued) after one decision step of `model` (a ThreeCompartmentHuman)."""
    substeps = math.ceil(model.step_seconds / model.substep_seconds - 1e-9)
    dt = model.step_seconds / substeps
    load = 0.0 if resting else model.work_load
    recovery = model.recovery * model.rest_factor if resting else model.recovery
    ma, mf = active, fatigued
    for _ in range(substeps):
        mr = 1.0 - ma - mf
        # The page's three cases of the controller, in its order.
        if ma >= load:  # noqa: SIM114
            c = model.gain * (load - ma)
        elif mr > load - ma:
            c = model.gain * (load - ma)
        else:
            c = model.gain * mr
        ma, mf = ma + dt * (c - model.fatigue * ma), mf + dt * (model.fatigue * ma - recovery * mf)
    return ma, mf


def human_after(config: ConveyorConfig, human, rested: bool) -> dict:
    """The human's fatigue fields after a step, by the configuration's model."""
    since = 0 if rested else human.time_since_rest + 1
    kind = config.human.to_spec()["model"]
    if kind == "three_compartment":
        ma, mf = three_compartment_step(config.human, human.active, human.fatigued, rested)
        return dict(
            tiredness=config.max_tiredness * mf, active=ma, fatigued=mf, time_since_rest=since
        )
    if kind == "linear":
        if rested:
            tired = max(0.0, human.tiredness - config.human.recovery)
        else:
            tired = min(config.max_tiredness, human.tiredness + config.human.rate)
        return dict(tiredness=tired, time_since_rest=since)
    tired, since = reference.fatigue(config, human, rested)
    return dict(tiredness=tired, time_since_rest=since)


def step_distribution(config: ConveyorConfig, state: ConveyorState, robot_action, human_action):
    """[(exact probability, next state)] of one step under the configuration's human model
    (Bernoulli(p_arrival) arrivals), outcomes not merged."""
    out = []
    for ph, ho in reference.human_outcomes(config, state, human_action):
        for pr, ro in reference.robot_outcomes(config, state, robot_action):
            for pa, a in reference.arrival_outcomes(config, None):
                if ph * pr * pa == 0:
                    continue
                nxt = reference.combine(config, state, ho, ro, a)
                fatigue = human_after(config, state.human, ho.rested)
                nxt = replace(nxt, human=replace(nxt.human, **fatigue))
                out.append((Fraction(ph * pr * pa), nxt))
    return out
