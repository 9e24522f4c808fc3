"""The JSON bodies of the service, as pydantic models: the served OpenAPI schema.

The scenario, state and observation are open objects here on purpose: their keys and
rules are the library's (docs/scenario.md, experiment files), checked by the library's
own code so that a mistake reads as it does on the command line. A pair's decision is
`Decision` (robot, human), a team's `TeamDecision` (every agent's action by name); the
rest of the two is one set of fields, so that they cannot drift apart.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr

#: A pair's state (ConveyorState.to_dict), its start under the default scenario.
STATE_EXAMPLE = {
    "time_step": 0,
    "belt": [0, 0, 0, 0, 0],
    "packed": 0,
    "missed": 0,
    "human": {"pos": "human_home", "has_box": False, "tiredness": 0.0, "time_since_rest": 0},
    "robot": {"pos": "robot_home", "has_box": False},
}
#: A state of a team of 2 humans and 2 robots (TeamState.to_dict): "home" is each agent's own.
TEAM_STATE_EXAMPLE = {
    "time_step": 3,
    "belt": [0, 1, 0, 1, 1],
    "packed": 0,
    "missed": 0,
    "humans": [
        {"pos": 1, "has_box": False, "tiredness": 1.319, "time_since_rest": 2},
        {"pos": 4, "has_box": True, "tiredness": 1.319, "time_since_rest": 2},
    ],
    "robots": [{"pos": 3, "has_box": False}, {"pos": "home", "has_box": False}],
}
#: A team's actions by agent (heuristic's for TEAM_STATE_EXAMPLE under TEAM_SCENARIO_EXAMPLE).
TEAM_ACTIONS_EXAMPLE = {
    "robot_0": "pickup",
    "robot_1": "goto_0",
    "human_0": "pickup",
    "human_1": "goto_drop",
}
#: The scenario TEAM_STATE_EXAMPLE is a state of.
TEAM_SCENARIO_EXAMPLE = {"n": 5, "humans": 2, "robots": 2, "human_traits": [{}, {"lr_bias": 3}]}


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class AllocatorChoice(_Body):
    """The allocator of a session: a registered name (or 'package.module:Class'), an
    optional preset, and options that override the preset's."""

    name: StrictStr = Field(
        description="a registered allocator ('heuristic', 'mcts', 'joint', 'lookahead', "
        "'belief-search', ...) or an import path 'package.module:Class'",
        examples=["mcts"],
    )
    preset: StrictStr | None = Field(
        default=None, description="one of the allocator's presets ('spec', 'boxpusher')"
    )
    options: dict[str, Any] = Field(
        default_factory=dict,
        description="the allocator's keyword options, as an experiment file's `options`",
        examples=[{"iterations": 200}],
    )


class SessionCreate(_Body):
    """A new session: one scenario and one allocator, built once."""

    scenario: dict[str, Any] = Field(
        default_factory=dict,
        description="the keys of an experiment file's [[scenario]] table (docs/experiments.md)"
        ", presets included; `name` is optional, and `allocators`, `exact`, `trials` "
        "belong to experiment files only; `humans`, `robots`, `human_traits`, "
        "`robot_traits` make a team (docs/teams.md)",
        examples=[{"n": 5, "arrivals": "paper"}, TEAM_SCENARIO_EXAMPLE],
    )
    allocator: AllocatorChoice
    seed: StrictInt = Field(
        default=0,
        ge=0,
        description="the allocator's seed (its reset(seed)); run_episode's is "
        "trial_streams(seed)[2]",
    )


class ErrorDetail(BaseModel):
    """What was wrong with a request."""

    path: str = Field(description="the JSON path of the field at fault, e.g. state.human.pos")
    message: str = Field(description="one line, the same as the command line's")
    allowed: str | None = Field(default=None, description="what the field allows")
    got: Any = Field(default=None, description="what the request gave at that path")


class ErrorBody(BaseModel):
    """Every 4xx answer."""

    error: ErrorDetail


class Counters(BaseModel):
    """A session's counts since it was made (kept across restarts)."""

    model_config = ConfigDict(extra="allow")

    decisions: int = Field(description="decisions answered")
    searched: int = Field(description="answered by the allocator within the deadline")
    fallbacks: int = Field(description="answered by the fallback (Algorithm 1)")
    searches_past_deadline: int = Field(
        description="searches that went on past their deadline (their answer replaced)"
    )
    observations: int = Field(description="observations taken")
    resets: int = Field(description="resets (new trials)")
    restarts: int = Field(description="times the session was rebuilt by a restarted service")
    build_seconds: float | None = Field(
        description="seconds building (compiling, learning) took, once ready"
    )


class Belief(BaseModel):
    """An observing session's belief over the hidden human's types."""

    step: int = Field(description="the step of the last observation")
    types: int = Field(description="the prior's number of types")
    most_probable: list[dict[str, Any]] = Field(
        description="the most probable types: index, probability, traits"
    )


class SessionInfo(BaseModel):
    """A session: its state, its configuration and its counters."""

    id: str
    status: Literal["building", "ready", "failed"] = Field(
        description="'building' while it compiles or learns; decisions then get the fallback"
    )
    error: str | None = Field(default=None, description="why building failed")
    created: str = Field(description="when it was made (UTC, ISO 8601)")
    configuration: dict[str, Any] = Field(
        description="the request, the full ConveyorConfig, the arrivals' text, the "
        "allocator's settings; a team's also `agents`, its agents' names in the joint "
        "action's order (robots first), the keys of its decisions' `actions`"
    )
    observes: bool = Field(description="the allocator plans for a hidden human (observe first)")
    counters: Counters
    belief: Belief | None = Field(default=None, description="observing sessions only")


class SessionList(BaseModel):
    """Every session the service keeps."""

    sessions: list[SessionInfo]


class DecideRequest(_Body):
    """A decision for a state, within a deadline."""

    state: dict[str, Any] | None = Field(
        default=None,
        description="the state (the JSON of docs/scenario.md): a pair's ConveyorState.to_dict "
        "(`human`, `robot`), a team's TeamState.to_dict (`humans`, `robots`: lists in order, "
        "of the session's sizes); none for a session that observes (it decides for its last "
        "observation)",
        examples=[STATE_EXAMPLE, TEAM_STATE_EXAMPLE],
    )
    deadline_ms: StrictFloat = Field(
        gt=0,
        allow_inf_nan=False,
        description="milliseconds from the request's arrival to the answer: a number > 0 "
        "(at most the service's max_deadline_ms)",
        examples=[50],
    )


# What a pair's and a team's decisions share, field by field, in the answer's order.
_Fallback = Annotated[
    bool,
    Field(
        description="true: the allocator could not answer in time, and this is Algorithm "
        "1's choice (the heuristic allocator's rule)"
    ),
]
_Reason = Annotated[
    Literal["deadline", "building", "failed"] | None,
    Field(description="why the fallback answered"),
]
_Seconds = Annotated[float, Field(description="from the request's arrival to the answer")]
_SearchSeconds = Annotated[
    float | None, Field(description="the allocator's own time (null with the fallback)")
]
_Count = Annotated[int, Field(description="the session's count of decisions, this one included")]


class Decision(BaseModel):
    """A pair's joint action, who chose it, and why."""

    robot: str = Field(description="the robot's action name")
    human: str = Field(description="the human's action name")
    fallback: _Fallback
    reason: _Reason = None
    seconds: _Seconds
    search_seconds: _SearchSeconds = None
    deadline_ms: float
    decision: _Count
    explanation: dict[str, Any] | None = Field(
        default=None,
        description="the allocator's `last` (e.g. iterations and the best joint actions "
        "with their visits and values); null for allocators that keep none, and with the "
        "fallback",
    )


class TeamDecision(BaseModel):
    """A team's joint action (every agent's, by name), who chose it, and why."""

    actions: dict[str, str] = Field(
        description="every agent's action name by the agent's name, in the joint action's "
        "order: robots first (robot_0, ...), then humans (human_0, ...)",
        examples=[TEAM_ACTIONS_EXAMPLE],
    )
    fallback: _Fallback
    reason: _Reason = None
    seconds: _Seconds
    search_seconds: _SearchSeconds = None
    deadline_ms: float
    decision: _Count
    explanation: dict[str, Any] | None = Field(
        default=None,
        description="the allocator's `last`, as for a pair, with `best` as `taskstream "
        "decide` prints a team's: [{actions: {agent: action}, visits, mean_return}], most "
        "visited first; null for allocators that keep none, and with the fallback",
    )


class ObserveRequest(_Body):
    """What the robot saw (docs/hidden-human.md): the state without the human's hidden
    part, and the joint action carried out."""

    observation: dict[str, Any] = Field(
        description="the JSON of Observation.to_dict: the state's keys without "
        "human.tiredness (nor the muscle fractions), and last_robot_action, "
        "last_human_action (null at a trial's start), human_no_effect"
    )


class ObserveAnswer(BaseModel):
    """The session's belief after an observation."""

    step: int
    belief: Belief


class ResetRequest(_Body):
    """A new trial: the allocator forgets its tree or belief and is reseeded."""

    seed: StrictInt | None = Field(default=None, ge=0, description="default: the session's")
