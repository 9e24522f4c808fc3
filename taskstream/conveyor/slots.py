"""Slots of the float64 parameter vector the compiled kernel reads (`ConveyorConfig.params()`).

A leaf module (it imports nothing) so that the scenario's parts, such as the human
models, can read their parameters in compiled code without importing the
configuration. `config` re-exports every name.

The vector is laid out as

    [ the N_PARAMS fixed slots | the planner's arrival table (L) | the human model's block
      | the team block ]

The arrival table is there only when the planner believes a schedule (L > 0) or the
bursty process (P_ARRIVAL_STEPS = ARRIVAL_BURSTY: the table is its four parameters); the
human block only for a model other than the paper's (`humans.base.human_block`), or
when a team block follows it (the paper's block is then its code alone); the team block
[humans, robots, every agent's traits] only for a team other than one human and one
robot with the scenario's traits (`constants.team_block_start`): the default
configuration's vector is the N_PARAMS fixed slots alone, as it always was.
"""

P_N = 0
P_LR_BIAS = 1
P_ARRIVAL = 2
P_MAX_TIREDNESS = 3
P_FATIGUE_RATE = 4
P_REST_RECOVERY = 5
P_FAILURE_DIVISOR = 6
P_HUMAN_FOLLOW = 7
P_ROBOT_ACCURACY = 8
P_STEP_COST = 9
P_DELIVERY_REWARD = 10
# Rule codes: the index of the field's value in RULES[field].
P_REST_LOCATION = 11
P_RESTING = 12
P_TIREDNESS_VALUES = 13
P_TIREDNESS_COUNT = 14
P_HUMAN_FAILURES = 15
P_ROBOT_INVALID = 16
P_COLLISION_TO = 17
# The planner's arrival schedule: 0 = Bernoulli(P_ARRIVAL) every step; L > 0 = the
# probability of step t is p[P_ARRIVAL_TABLE + min(t, L) - 1], the last entry holding.
# ARRIVAL_BURSTY = the bursty model: the table holds BURSTY_TABLE entries, the calm and
# busy rates and the switching probabilities to_busy and to_calm, and the state's REGIME
# column picks the rate (layout.py).
P_ARRIVAL_STEPS = 18
N_PARAMS = 19
ARRIVAL_BURSTY = -1
BURSTY_TABLE = 4
#: Offsets in the bursty model's table: the regime r's rate at r, its switching
#: probability at BURSTY_SWITCH + r (calm -> busy, busy -> calm).
BURSTY_SWITCH = 2
#: Where the planner's per-step table starts (the vector is N_PARAMS + L long).
P_ARRIVAL_TABLE = N_PARAMS
