"""The rules of one step (docs/scenario.md, "One step, in order"), compiled, written once.

Where the paper's code follows another rule than its text (docs/scenario.md), the rule
is one small function below whose alternatives sit side by side, chosen by the
configuration's rule code (`config.RULES`); the step calls the function.

A step is a deterministic function of the state, the joint action and four
discrete *outcomes*: did the human fail, where did the human land, where did the
robot land, did a box arrive. `apply_outcome` is that function. The human's
fatigue is its model's (`humans`, chosen by a code in `p`). The probability
of each outcome comes from `human_fail_prob`, `human_dest_prob`, `robot_dest_prob`
and the arrival probability. The sampler (`sample_step`) and the exact
enumeration (`enumerate_transitions`) are both built from these, so the
simulator, the planners' rollouts and dynamic programming share one rulebook.

States are int64 rows laid out as in `layout`; `p` is `ConveyorConfig.params()`, and
`k` its `constants.StepConstants`: a loop of steps reads them once and calls the `*_with`
functions, which take both; the plain ones take `p` and read `k` themselves.
"""

import numpy as np
from numba import njit
from numba.np.random.random_methods import buffered_bounded_lemire_uint32

from .config import (
    ARRIVAL_BURSTY,
    BURSTY_SWITCH,
    P_ARRIVAL_TABLE,
    P_DELIVERY_REWARD,
    P_N,
    P_STEP_COST,
)
from .constants import human_constants, robot_constants, step_constants
from .humans.engine import human_after_with, human_fail_chance_with
from .humans.paper import tiredness_after  # noqa: F401 (the paper's rule, long imported from here)
from .layout import (
    AT_ACTIVE,
    AT_FATIGUED,
    AT_HAS_BOX,
    AT_POS,
    AT_TIME_SINCE_REST,
    AT_TIREDNESS,
    BELT,
    HUMAN_ACTIVE,
    HUMAN_POS,
    PACKED,
    REGIME,
    ROBOT_POS,
    STATE_SIZE,
    TIME_STEP,
    belt_column,
    fractions_column,
    get_real,
    human_column,
    regime_column,
    robot_column,
    row_equals,
    set_real,
)

# Bits of the event mask a step returns.
EV_HUMAN_FAILED = 1
EV_COLLISION = 2
EV_HUMAN_PICKUP = 4
EV_ROBOT_PICKUP = 8
EV_HUMAN_PUTDOWN = 16
EV_ROBOT_PUTDOWN = 32
EV_BOX_LOST = 64
EV_ARRIVAL = 128
EV_HUMAN_RESTED = 256
#: A team's step (more than two agents) also sets, for agent a in the kernel's order
#: (humans, then robots), the bits AG_* at EV_AGENT + EV_AGENT_BITS * a.
EV_AGENT = 16
EV_AGENT_BITS = 5
AG_PICKUP = 0
AG_PUTDOWN = 1
AG_RESTED = 2
AG_FAILED = 3
AG_YIELDED = 4

#: Bits an agent takes in a packed action or landing cell (`agent_value`).
AGENT_BITS = 7
AGENT_MASK = (1 << AGENT_BITS) - 1

#: `arrival` argument meaning "draw it from the planner's model" (`planner_arrival_p`).
ARRIVAL_RANDOM = -1


@njit(cache=True, inline="always")
def belt_length(p):
    return np.int64(p[P_N])


@njit(cache=True, inline="always")
def can_pickup(pos, has_box, belt, n):
    """pickup's precondition: at a belt cell whose box is there at the start of the step,
    holding nothing."""
    return pos < n and has_box == 0 and (belt >> pos) & 1 == 1


@njit(cache=True, inline="always")
def can_putdown(pos, has_box, n):
    """putdown's precondition: at the drop-off (location n) holding a box."""
    return pos == n and has_box == 1


@njit(cache=True, inline="always")
def rest_location(n):
    """The shared rest location's index (reached only under the authors' rules)."""
    return n + 3


@njit(cache=True, inline="always")
def can_fail(s, human_action, k):
    """Whether tiredness can make this human action fail."""
    return can_fail_at(s, HUMAN_POS, human_action, k)


@njit(cache=True, inline="always")
def can_fail_at(s, column, human_action, k):
    """`can_fail` for the human whose block starts at `column`."""
    # Arrays are read before the first branch: an inlined function that reads one after
    # a branch leaves reference-count updates that no pass removes (docs/performance.md).
    n = k.n
    text_rule = k.human_failures == 0
    valid_putdown = can_putdown(s[column + AT_POS], s[column + AT_HAS_BOX], n)
    if text_rule:
        return True  # the paper's text: every action
    # the paper's code: goto_i, goto_drop and a valid putdown; pickup and rest never fail.
    if human_action <= n + 1:
        return human_action != n
    if human_action == n + 2:
        return valid_putdown
    return False


@njit(cache=True, inline="always")
def human_fail_prob(s, human_action, p, k):
    """Probability that the human's action has no effect this step (the human model's
    failure chance, for the actions that can fail)."""
    return human_fail_prob_at(s, HUMAN_POS, HUMAN_ACTIVE, human_action, p, k)


@njit(cache=True, inline="always")
def human_fail_prob_at(s, column, fractions, human_action, p, k):
    """`human_fail_prob` for the human whose block starts at `column` and whose model
    fractions at `fractions`, with its own constants `k` (`human_constants`)."""
    fails = can_fail_at(s, column, human_action, k)
    chance = human_fail_chance_with(
        get_real(s, column + AT_TIREDNESS),
        get_real(s, fractions + AT_ACTIVE),
        get_real(s, fractions + AT_FATIGUED),
        p,
        k,
    )
    return chance if fails else 0.0


@njit(cache=True, inline="always")
def rest_destination(pos, n, k):
    """Where an agent's rest leaves it."""
    if k.rest_location == 0:
        return pos  # the paper's text: rest keeps the agent where it is
    return rest_location(n)  # the paper's code: rest moves it to the shared location


@njit(cache=True, inline="always")
def is_resting(rest_took_effect, new_pos, n, k):
    """Whether the human recovers this step."""
    if k.resting == 0:
        return rest_took_effect  # the paper's text: a rest action that did not fail
    return new_pos == rest_location(n)  # the paper's code: it ends the step at the rest location


@njit(cache=True, inline="always")
def robot_invalid_destination(pos, n, k):
    """Where a robot's pickup or putdown whose precondition fails leaves it."""
    if k.robot_invalid == 0:
        return pos  # the paper's text: no effect
    return rest_location(n)  # the paper's code: sent to the rest location


@njit(cache=True, inline="always")
def collision_destination(n, k):
    """Where a collision sends the robot (of a pair)."""
    return yield_destination(n + 2, n, k)


@njit(cache=True, inline="always")
def yield_destination(home, n, k):
    """Where a conflict sends the agent that yields, whose home is `home`."""
    if k.collision_to == 0:
        return home  # the paper's text: its home
    return rest_location(n)  # the paper's code: the rest location


@njit(cache=True, inline="always")
def human_home(n, i):
    """Human i's home: n + 1 for human_0 (the pair's), then after the rest location."""
    return n + 1 if i == 0 else n + 3 + i


@njit(cache=True, inline="always")
def robot_home(n, humans, j):
    """Robot j's home: n + 2 for robot_0 (the pair's), then after the humans' homes."""
    return n + 2 if j == 0 else n + 2 + humans + j


@njit(cache=True, inline="always")
def human_dest_prob(target, dest, k):
    """P(human lands at cell dest | sent to cell target and did not fail).

    follow_prob at the target outright, the rest spread evenly over the cells
    from the target to lr_bias inclusive.
    """
    bias = k.lr_bias
    follow = k.human_follow
    low = min(target, bias)
    high = max(target, bias)
    if dest < low or dest > high:
        return 0.0
    spread = (1.0 - follow) / (high - low + 1)
    if dest == target:
        return follow + spread
    return spread


@njit(cache=True, inline="always")
def robot_dest_prob(target, dest, k):
    """P(robot's tentative cell is dest | sent to cell target): a neighbour off the belt
    gives its share back to the target."""
    n = k.n
    accuracy = k.robot_accuracy
    side = (1.0 - accuracy) / 2.0
    if dest == target:
        prob = accuracy
        if target == 0:
            prob += side
        if target == n - 1:
            prob += side
        return prob
    if (dest == target - 1 or dest == target + 1) and 0 <= dest < n:
        return side
    return 0.0


@njit(cache=True, inline="always")
def has_regime(k):
    """Whether the planner's model is the bursty process (the state's REGIME column)."""
    return k.arrival_steps == ARRIVAL_BURSTY


@njit(cache=True, inline="always")
def planner_arrival_p(s, p):
    """P(a box arrives in the step taken from `s`) under the planner's model: p_arrival,
    the schedule's entry for step t = s[TIME_STEP] + 1 (its last entry past its end), or
    the bursty model's rate of the regime s[REGIME]."""
    return planner_arrival_p_with(s, p, step_constants(p))


@njit(cache=True, inline="always")
def planner_arrival_p_with(s, p, k):
    """`planner_arrival_p` with `p`'s constants `k` read beforehand."""
    steps = k.arrival_steps
    rate = k.p_arrival
    g = belt_column(k.humans, k.robots)
    regime = s[regime_column(k.humans, k.robots)]
    t = s[g + 3]  # the time step
    # Read before branching (see `can_fail`); with steps 0 the slot read is a fixed one.
    entry = regime if steps == ARRIVAL_BURSTY else min(t, steps - 1)
    table_rate = p[P_ARRIVAL_TABLE + entry]
    return rate if steps == 0 else table_rate


@njit(cache=True, inline="always")
def regime_switch_p(s, p):
    """P(the bursty model's regime switches after the step from `s`): to_busy when calm,
    to_calm when busy. The switch comes after the step's arrival, independent of it.

    Meaningless but safe to read under another planner model (the slot is clipped to
    `p`), so that the sampler reads it before it branches (see `can_fail`)."""
    return regime_switch_p_at(s, p, REGIME)


@njit(cache=True, inline="always")
def regime_switch_p_at(s, p, column):
    """`regime_switch_p` with the regime in `column` (a team's `regime_column`)."""
    return p[min(P_ARRIVAL_TABLE + BURSTY_SWITCH + s[column], p.shape[0] - 1)]


@njit(cache=True, inline="always")
def step_reward(next_state, p):
    """r_t = -step_cost + delivery_reward * packed_t / t, t counted from 1."""
    return -p[P_STEP_COST] + p[P_DELIVERY_REWARD] * next_state[PACKED] / next_state[TIME_STEP]


@njit(cache=True, inline="always")
def robot_tentative(s, robot_action, robot_dest, p):
    """The robot's tentative outcome (step 2 of docs/scenario.md), from `s` alone:
    (location, whether its pickup is pending, whether its putdown is pending).

    `robot_dest` matters only for a goto. A step's successor depends on the robot's
    action and landing cell only through this triple.
    """
    return robot_tentative_with(s, robot_action, robot_dest, step_constants(p))


@njit(cache=True, inline="always")
def robot_tentative_with(s, robot_action, robot_dest, k):
    """`robot_tentative` with the constants `k` of `p` read beforehand."""
    return robot_tentative_at(s, ROBOT_POS, BELT, robot_action, robot_dest, k)


@njit(cache=True, inline="always")
def robot_tentative_at(s, column, belt_at, robot_action, robot_dest, k):
    """`robot_tentative` for the robot whose block starts at `column` (the belt's column
    `belt_at`)."""
    n = k.n
    r_pos = s[column + AT_POS]
    r_box = s[column + AT_HAS_BOX]
    belt = s[belt_at]
    invalid_to = robot_invalid_destination(r_pos, n, k)
    rest_to = rest_destination(r_pos, n, k)
    r_new = r_pos
    r_picks = False
    r_puts = False
    if robot_action < n:
        r_new = robot_dest
    elif robot_action == n + 1:  # goto_drop
        r_new = n
    elif robot_action == n:  # pickup
        r_picks = can_pickup(r_pos, r_box, belt, n)
        if not r_picks:
            r_new = invalid_to
    elif robot_action == n + 2:  # putdown
        r_puts = can_putdown(r_pos, r_box, n)
        if not r_puts:
            r_new = invalid_to
    elif robot_action == n + 3:  # rest
        r_new = rest_to
    return r_new, r_picks, r_puts


@njit(cache=True, inline="always")
def apply_outcome(
    s, out, robot_action, human_action, human_failed, human_dest, robot_dest, arrival, p
):
    """Write into `out` the successor of `s` for the given outcomes; return the event mask.

    `human_dest` matters only for a human goto that did not fail, `robot_dest`
    only for a robot goto. `out` may be `s` itself: every field is read first.
    """
    k = step_constants(p)
    return apply_outcome_with(
        s, out, robot_action, human_action, human_failed, human_dest, robot_dest, arrival, p, k
    )


@njit(cache=True)
def apply_outcome_called(
    s, out, robot_action, human_action, human_failed, human_dest, robot_dest, arrival, p
):
    """`apply_outcome` compiled once and called, not inlined: for callers off the hot path
    (building the exact solver's tables and state space), where each inlined copy of the
    step is seconds of compilation and a call costs little beside their own work. In the
    exact solver's successor loop, the lookahead's backup and the hidden human's belief
    solver an inlined step is worth 10 to 20% of their time (docs/performance.md), so
    they keep it.
    """
    return apply_outcome(
        s, out, robot_action, human_action, human_failed, human_dest, robot_dest, arrival, p
    )


@njit(cache=True, inline="always")
def apply_outcome_with(
    s, out, robot_action, human_action, human_failed, human_dest, robot_dest, arrival, p, k
):
    """`apply_outcome` with `p`'s constants `k` read beforehand: a pair's outcomes packed
    for the team's step (`apply_team_outcome_with`, human_0 then robot_0)."""
    actions = np.int64(human_action) | (np.int64(robot_action) << AGENT_BITS)
    dests = np.int64(human_dest) | (np.int64(robot_dest) << AGENT_BITS)
    failed = np.int64(1) if human_failed else np.int64(0)
    return team_outcome(s, out, actions, failed, dests, arrival, p, k, 1, 1)


@njit(cache=True, inline="always")
def agent_value(packed, agent):
    """Agent `agent`'s entry of a packed int64 (AGENT_BITS bits an agent, in the kernel's
    order: humans, then robots)."""
    return (packed >> (AGENT_BITS * agent)) & AGENT_MASK


@njit(cache=True, inline="always")
def apply_team_outcome_with(s, out, actions, failed, dests, arrival, p, k):
    """Write into `out` the successor of `s` for the given outcomes; return the event mask
    (docs/scenario.md, "A team": the step of any team, the pair's included).

    `actions` and `dests` hold every agent's action and landing cell, packed
    (`agent_value`: humans first, then robots, the priority order), `failed` a bit a
    human. A landing cell matters only for a goto (a human's only if it did not fail).
    `out` may be `s` itself: each agent's block is read before it is written, and no
    agent reads another's.
    """
    return team_outcome(s, out, actions, failed, dests, arrival, p, k, k.humans, k.robots)


@njit(cache=True, inline="always")
def human_tentative(h_pos, h_box, belt, action, failed, dest, k):
    """A human's tentative outcome (steps 1-2 of docs/scenario.md, before any conflict):
    (location, picks up, puts down, rest took effect), from its own position and box, the
    belt, its action and that action's outcome (failed, or the landing cell of a goto).
    Everything the rest of the step reads of the human's action is in these four."""
    n = k.n
    rest_to = rest_destination(h_pos, n, k)
    picks = False
    puts = False
    rest_took_effect = False
    if failed:
        pass
    elif action < n:
        h_pos = dest
    elif action == n + 1:  # goto_drop
        h_pos = n
    elif action == n:  # pickup
        picks = can_pickup(h_pos, h_box, belt, n)
    elif action == n + 2:  # putdown
        puts = can_putdown(h_pos, h_box, n)
    elif action == n + 3:  # rest
        rest_took_effect = True
        h_pos = rest_to
    return h_pos, picks, puts, rest_took_effect


@njit(cache=True)
def team_outcome_called(s, out, actions, failed, dests, arrival, p):
    """`apply_team_outcome_with` compiled once and called: for the team's exact solve,
    where the team is not a compile-time constant and one copy serves every team."""
    return apply_team_outcome_with(s, out, actions, failed, dests, arrival, p, step_constants(p))


@njit(cache=True, inline="always")
def team_outcome(s, out, actions, failed, dests, arrival, p, k, humans, robots):
    """`apply_team_outcome_with` for a team of `humans` and `robots`: given as constants
    (the pair's 1 and 1), the compiler lays out the columns and unrolls the agents' loops
    at compile time, so the pair's step costs what it did before teams."""
    n = k.n
    drop = n
    team = humans + robots > 2

    g = belt_column(humans, robots)
    belt = s[g]
    packed = s[g + 1]
    missed = s[g + 2]
    t = s[g + 3] + 1
    regime = s[regime_column(humans, robots)]

    events = 0
    taken = np.int64(0)  # bit mask of cells picked up this step
    # The cells and the drop-off taken by the agents resolved so far: only there can two
    # agents meet (a home holds its owner alone, the rest location anyone).
    occupied = np.int64(0)
    # 1-3. Humans in priority order: the outcome, a conflict with those before, fatigue.
    for i in range(humans):
        column = human_column(humans, i)
        fractions = fractions_column(humans, robots, i)
        h_pos = s[column + AT_POS]
        h_box = s[column + AT_HAS_BOX]
        tired = get_real(s, column + AT_TIREDNESS)
        since_rest = s[column + AT_TIME_SINCE_REST]
        active = get_real(s, fractions + AT_ACTIVE)
        fatigued = get_real(s, fractions + AT_FATIGUED)
        hk = human_constants(p, k, i)
        home_to = yield_destination(human_home(n, i), n, k)
        agent_events = 0
        human_failed = (failed >> i) & 1 == 1
        if human_failed:
            events |= EV_HUMAN_FAILED
            agent_events |= 1 << AG_FAILED
        h_pos, picks, puts, rest_took_effect = human_tentative(
            h_pos, h_box, belt, agent_value(actions, i), human_failed, agent_value(dests, i), k
        )
        if h_pos <= drop and (occupied >> h_pos) & 1 == 1:
            events |= EV_COLLISION  # it yields to a human before it
            agent_events |= 1 << AG_YIELDED
            h_pos = home_to
            picks = False
            puts = False
        if h_pos <= drop:
            occupied |= np.int64(1) << h_pos
        if picks:
            h_box = 1
            taken |= np.int64(1) << h_pos
            events |= EV_HUMAN_PICKUP
            agent_events |= 1 << AG_PICKUP
        if puts:
            h_box = 0
            packed += 1
            events |= EV_HUMAN_PUTDOWN
            agent_events |= 1 << AG_PUTDOWN
        # Fatigue: the human model's step, from the state before it.
        resting = is_resting(rest_took_effect, h_pos, n, k)
        tired, active, fatigued = human_after_with(
            tired, active, fatigued, since_rest, resting, p, hk
        )
        if resting:
            events |= EV_HUMAN_RESTED
            agent_events |= 1 << AG_RESTED
            since_rest = 0
        else:
            since_rest += 1
        out[column + AT_POS] = h_pos
        out[column + AT_HAS_BOX] = h_box
        set_real(out, column + AT_TIREDNESS, tired)
        out[column + AT_TIME_SINCE_REST] = since_rest
        set_real(out, fractions + AT_ACTIVE, active)
        set_real(out, fractions + AT_FATIGUED, fatigued)
        if team:
            events |= agent_events << (EV_AGENT + EV_AGENT_BITS * i)

    # 2-3. Robots in priority order: the tentative outcome from s, then conflicts (only
    # final locations count).
    for j in range(robots):
        column = robot_column(humans, j)
        agent = humans + j
        r_box = s[column + AT_HAS_BOX]
        r_new, r_picks, r_puts = robot_tentative_at(
            s, column, g, agent_value(actions, agent), agent_value(dests, agent), k
        )
        agent_events = 0
        if r_new <= drop and (occupied >> r_new) & 1 == 1:
            events |= EV_COLLISION
            agent_events |= 1 << AG_YIELDED
            r_pos = yield_destination(robot_home(n, humans, j), n, k)
        else:
            r_pos = r_new
            if r_picks:
                r_box = 1
                taken |= np.int64(1) << r_pos
                events |= EV_ROBOT_PICKUP
                agent_events |= 1 << AG_PICKUP
            if r_puts:
                r_box = 0
                packed += 1
                events |= EV_ROBOT_PUTDOWN
                agent_events |= 1 << AG_PUTDOWN
        if r_pos <= drop:
            occupied |= np.int64(1) << r_pos
        out[column + AT_POS] = r_pos
        out[column + AT_HAS_BOX] = r_box
        if team:
            events |= agent_events << (EV_AGENT + EV_AGENT_BITS * agent)

    # 4. The belt: picked boxes leave, the box at cell 0 falls off, all shift left.
    belt &= ~taken
    if belt & 1 == 1:
        missed += 1
        events |= EV_BOX_LOST
    belt >>= 1
    if arrival == 1:
        belt |= np.int64(1) << (n - 1)
        events |= EV_ARRIVAL

    # 5. Counters.
    out[g] = belt
    out[g + 1] = packed
    out[g + 2] = missed
    out[g + 3] = t
    out[regime_column(humans, robots)] = regime  # switched by `switch_regime`
    return events


@njit(cache=True, inline="always")
def _pick_cell(u, target, k, is_human):
    """Inverse CDF over cells 0..n-1 of the human's or robot's landing distribution.

    The scan covers only the cells that can have mass (from the target to lr_bias for a
    human, the target's neighbours for a robot): the cells outside add nothing to the
    running sum, so the cell found is the full scan's, in fewer steps on a long belt."""
    n = k.n
    if is_human:
        low, high = min(target, k.lr_bias), max(target, k.lr_bias)
    else:
        low, high = max(0, target - 1), min(n - 1, target + 1)
    acc = 0.0
    last = target
    for cell in range(low, high + 1):
        prob = human_dest_prob(target, cell, k) if is_human else robot_dest_prob(target, cell, k)
        if prob > 0.0:
            last = cell
            acc += prob
            if u < acc:
                return cell
    return last  # u beyond the rounded total: the last cell with mass


@njit(cache=True, inline="always")
def switch_regime(out, switched):
    """The bursty model's regime switch, after `apply_outcome` wrote `out`."""
    out[REGIME] ^= np.int64(switched)  # 0 <-> 1; written either way (see `can_fail`)


@njit(cache=True, inline="always")
def switch_regime_at(out, column, switched):
    """`switch_regime` with the regime in `column` (a team's `regime_column`)."""
    out[column] ^= np.int64(switched)


@njit(cache=True, inline="always")
def _switch_uniform(u_arrival, p_box, arrival_drawn, arrived):
    """A uniform for the regime switch, independent of the arrival, from the arrival's
    own: u_arrival itself when the arrival was given, else its rescaled position within
    the arrival's outcome (u / p if a box came, (u - p) / (1 - p) if not)."""
    if not arrival_drawn:
        return u_arrival
    if arrived == 1:
        return u_arrival / p_box
    return (u_arrival - p_box) / (1.0 - p_box)


@njit(cache=True, inline="always")
def sample_outcome_step(
    s, out, robot_action, human_action, p, u_fail, u_human, u_robot, u_arrival, arrival
):
    """One sampled step from four uniforms in [0, 1); returns the event mask.

    Each uniform drives one factor, so a fixed stream of uniforms gives common
    random numbers whatever the actions are. Under the bursty planner model the
    regime's switch is drawn from the arrival's uniform too (`_switch_uniform`), so
    no model draws more uniforms than before.
    """
    k = step_constants(p)
    return sample_outcome_step_with(
        s, out, robot_action, human_action, p, k, u_fail, u_human, u_robot, u_arrival, arrival
    )


@njit(cache=True, inline="always")
def sample_outcome_step_with(
    s, out, robot_action, human_action, p, k, u_fail, u_human, u_robot, u_arrival, arrival
):
    """`sample_outcome_step` with `p`'s constants `k` read beforehand."""
    n = k.n
    failed = u_fail < human_fail_prob(s, human_action, p, k)
    bursty = has_regime(k)
    p_box = planner_arrival_p_with(s, p, k)
    p_switch = regime_switch_p(s, p)
    h_dest = 0
    if not failed and human_action < n:
        h_dest = _pick_cell(u_human, human_action, k, True)
    r_dest = 0
    if robot_action < n:
        r_dest = _pick_cell(u_robot, robot_action, k, False)
    drawn = arrival == ARRIVAL_RANDOM
    if drawn:
        arrival = 1 if u_arrival < p_box else 0
    # One apply_outcome for both models: each inlined copy costs reference counts too.
    events = apply_outcome_with(
        s, out, robot_action, human_action, failed, h_dest, r_dest, arrival, p, k
    )
    switch_regime(out, bursty and _switch_uniform(u_arrival, p_box, drawn, arrival) < p_switch)
    return events


@njit(cache=True, inline="always")
def sample_step(s, out, robot_action, human_action, p, rng, arrival):
    """One step drawing exactly four uniforms from the generator `rng`."""
    k = step_constants(p)
    return sample_step_with(s, out, robot_action, human_action, p, k, rng, arrival)


@njit(cache=True, inline="always")
def sample_step_with(s, out, robot_action, human_action, p, k, rng, arrival):
    """`sample_step` with `p`'s constants `k` read beforehand."""
    u_fail = rng.random()
    u_human = rng.random()
    u_robot = rng.random()
    u_arrival = rng.random()
    return sample_outcome_step_with(
        s, out, robot_action, human_action, p, k, u_fail, u_human, u_robot, u_arrival, arrival
    )


@njit(cache=True, inline="always")
def draw_below(rng, high):
    """`rng.integers(0, high)` for 1 <= high < 2**32: the same draw from the same stream
    (Numba's own routine), without the one-element array that `integers` allocates and
    frees for a single draw, which costs more than the draw."""
    top = np.int64(high) - np.int64(1)
    if top == 0:
        return np.int64(0)  # as `integers` does: no draw
    return np.int64(buffered_bounded_lemire_uint32(rng.bit_generator, top))


@njit(cache=True)
def max_outcomes(n):
    """Upper bound on the distinct successors of one step: (fail + n cells) x 3 robot
    cells x 2 arrivals x 2 regime switches (the bursty planner model's)."""
    return (n + 1) * 3 * 2 * 2


@njit(cache=True)
def human_outcomes(s, human_action, p, out_failed, out_dest, out_probs):
    """The human's outcomes of `human_action` in `s`, each with its probability.

    Writes rows (failed 0/1, landing cell, probability) into the three arrays, each of
    length at least n + 1, and returns the count. `out_dest` matters only for a goto
    that did not fail. The failure comes first, then the landing cells in order;
    zero-probability outcomes are left out. The human's, the robot's and the arrival's
    outcomes are independent, so a step's probability is the product of the three.
    """
    k = step_constants(p)
    n = k.n
    p_fail = human_fail_prob(s, human_action, p, k)
    count = 0
    if p_fail > 0.0:
        out_failed[0] = 1
        out_dest[0] = 0
        out_probs[0] = p_fail
        count = 1
    if human_action < n:
        for cell in range(n):
            prob = (1.0 - p_fail) * human_dest_prob(human_action, cell, k)
            if prob > 0.0:
                out_failed[count] = 0
                out_dest[count] = cell
                out_probs[count] = prob
                count += 1
    elif p_fail < 1.0:
        out_failed[count] = 0
        out_dest[count] = 0
        out_probs[count] = 1.0 - p_fail
        count += 1
    return count


@njit(cache=True)
def robot_outcomes(robot_action, p, out_dest, out_probs):
    """The robot's tentative outcomes of `robot_action`: (cell, probability) rows in cell
    order, zero-probability ones left out; arrays of length at least n; returns the count.
    `out_dest` matters only for a goto; every other action has one outcome."""
    k = step_constants(p)
    n = k.n
    if robot_action >= n:
        out_dest[0] = 0
        out_probs[0] = 1.0
        return 1
    count = 0
    for cell in range(n):
        prob = robot_dest_prob(robot_action, cell, k)
        if prob > 0.0:
            out_dest[count] = cell
            out_probs[count] = prob
            count += 1
    return count


@njit(cache=True)
def arrival_prob(s, arrived, arrival, p):
    """P(a box arrives (1) or not (0)) in the step from `s` under the `arrival` argument:
    ARRIVAL_RANDOM (the planner's model) or 0/1."""
    if arrival == ARRIVAL_RANDOM:
        p_box = planner_arrival_p(s, p)
        return p_box if arrived == 1 else 1.0 - p_box
    return 1.0 if arrived == arrival else 0.0


@njit(cache=True)
def arrival_prob_with(s, arrived, arrival, p, k):
    """`arrival_prob` for any team's row."""
    if arrival == ARRIVAL_RANDOM:
        p_box = planner_arrival_p_with(s, p, k)
        return p_box if arrived == 1 else 1.0 - p_box
    return 1.0 if arrived == arrival else 0.0


@njit(cache=True)
def regime_prob_with(s, switched, p, k):
    """`regime_prob` for any team's row."""
    if not has_regime(k):
        return 1.0 if switched == 0 else 0.0
    p_switch = regime_switch_p_at(s, p, regime_column(k.humans, k.robots))
    return p_switch if switched == 1 else 1.0 - p_switch


@njit(cache=True, inline="always")
def team_step_reward(next_state, p, k):
    """`step_reward` for any team's row."""
    g = belt_column(k.humans, k.robots)
    return -k.step_cost + k.delivery_reward * next_state[g + 1] / next_state[g + 3]


@njit(cache=True)
def regime_prob(s, switched, p):
    """P(the regime switches (1) or not (0)) after the step from `s`: 1 for "not" when
    the planner's model has no regime."""
    if not has_regime(step_constants(p)):
        return 1.0 if switched == 0 else 0.0
    p_switch = regime_switch_p(s, p)
    return p_switch if switched == 1 else 1.0 - p_switch


@njit(cache=True)
def enumerate_transitions(
    s, robot_action, human_action, p, arrival, out_states, out_probs, out_events
):
    """Every successor of `s` with its probability; equal successors merged.

    Writes rows of `out_states` [M, STATE_SIZE], `out_probs` [M] and `out_events` [M]
    (the events of the first outcome that led there) and returns the count used.
    M must be at least `max_outcomes(n)`. Zero-probability outcomes are left out. Under
    the bursty planner model the regime's switch is one more independent outcome.
    """
    return enumerate_outcomes(
        s, robot_action, human_action, p, arrival, out_states, out_probs, out_events, True
    )


@njit(cache=True)
def enumerate_outcomes(
    s, robot_action, human_action, p, arrival, out_states, out_probs, out_events, merge
):
    """`enumerate_transitions`, its equal successors merged only if `merge`: an
    expectation needs no merging, and merging costs a comparison of every pair."""
    k = step_constants(p)
    n = k.n
    h_failed = np.empty(n + 1, dtype=np.int64)
    h_dest = np.empty(n + 1, dtype=np.int64)
    h_prob = np.empty(n + 1, dtype=np.float64)
    r_dest = np.empty(n, dtype=np.int64)
    r_prob = np.empty(n, dtype=np.float64)
    n_human = human_outcomes(s, human_action, p, h_failed, h_dest, h_prob)
    n_robot = robot_outcomes(robot_action, p, r_dest, r_prob)
    count = 0
    scratch = np.empty(STATE_SIZE, dtype=np.int64)
    for i in range(n_human):
        for j in range(n_robot):
            for arrived in range(2):
                p_a = arrival_prob(s, arrived, arrival, p)
                if p_a <= 0.0:
                    continue
                for switched in range(2):
                    p_r = regime_prob(s, switched, p)
                    if p_r <= 0.0:
                        continue
                    prob = h_prob[i] * r_prob[j] * p_a * p_r
                    ev = apply_outcome_with(
                        s,
                        scratch,
                        robot_action,
                        human_action,
                        h_failed[i] == 1,
                        h_dest[i],
                        r_dest[j],
                        arrived,
                        p,
                        k,
                    )
                    switch_regime(scratch, switched == 1)
                    slot = count
                    for m in range(count if merge else 0):
                        if row_equals(out_states, m, scratch):
                            slot = m
                            break
                    if slot == count:
                        out_states[count, :] = scratch
                        out_probs[count] = prob
                        out_events[count] = ev
                        count += 1
                    else:
                        out_probs[slot] += prob
    return count


@njit(cache=True)
def max_team_outcomes(n, humans, robots):
    """Upper bound on the distinct successors of a team's step: (fail + n cells) a human,
    3 cells a robot, 2 arrivals, 2 regime switches."""
    return (n + 1) ** humans * 3**robots * 2 * 2


@njit(cache=True)
def team_agent_outcomes(s, actions, p, k, failed, dests, probs, counts):
    """Every agent's outcomes (kernel order: humans, then robots): row a of `failed`,
    `dests` and `probs` [agents, n + 1] holds agent a's, `counts[a]` of them, in the pair's
    order (a human's failure first, then landing cells; a robot's cells)."""
    n = k.n
    humans = k.humans
    for i in range(humans):
        hk = human_constants(p, k, i)
        action = agent_value(actions, i)
        column = human_column(humans, i)
        fractions = fractions_column(humans, k.robots, i)
        p_fail = human_fail_prob_at(s, column, fractions, action, p, hk)
        count = 0
        if p_fail > 0.0:
            failed[i, 0] = 1
            dests[i, 0] = 0
            probs[i, 0] = p_fail
            count = 1
        if action < n:
            for cell in range(n):
                prob = (1.0 - p_fail) * human_dest_prob(action, cell, hk)
                if prob > 0.0:
                    failed[i, count] = 0
                    dests[i, count] = cell
                    probs[i, count] = prob
                    count += 1
        elif p_fail < 1.0:
            failed[i, count] = 0
            dests[i, count] = 0
            probs[i, count] = 1.0 - p_fail
            count += 1
        counts[i] = count
    for j in range(k.robots):
        a = humans + j
        rk = robot_constants(p, k, j)
        action = agent_value(actions, a)
        count = 0
        if action >= n:
            failed[a, 0] = 0
            dests[a, 0] = 0
            probs[a, 0] = 1.0
            count = 1
        else:
            for cell in range(n):
                prob = robot_dest_prob(action, cell, rk)
                if prob > 0.0:
                    failed[a, count] = 0
                    dests[a, count] = cell
                    probs[a, count] = prob
                    count += 1
        counts[a] = count


@njit(cache=True)
def enumerate_team_outcomes(s, actions, p, arrival, out_states, out_probs, out_events, merge):
    """`enumerate_outcomes` for any team: every successor of `s` under the packed joint
    action `actions` (`agent_value`), in the order of the agents' outcomes (human_0's
    outermost), then the arrival, then the regime's switch; equal successors merged if
    `merge`. `out_states` needs `max_team_outcomes` rows of the team's row size."""
    k = step_constants(p)
    n = k.n
    agents = k.humans + k.robots
    failed = np.zeros((agents, n + 1), dtype=np.int64)
    dests = np.zeros((agents, n + 1), dtype=np.int64)
    probs = np.zeros((agents, n + 1), dtype=np.float64)
    counts = np.zeros(agents, dtype=np.int64)
    team_agent_outcomes(s, actions, p, k, failed, dests, probs, counts)
    digit = np.zeros(agents, dtype=np.int64)
    scratch = np.empty(s.shape[0], dtype=np.int64)
    count = 0
    while True:
        prob_agents = 1.0
        packed_failed = np.int64(0)
        packed_dests = np.int64(0)
        for a in range(agents):
            c = digit[a]
            prob_agents *= probs[a, c]
            packed_failed |= failed[a, c] << a
            packed_dests |= dests[a, c] << (AGENT_BITS * a)
        for arrived in range(2):
            p_a = arrival_prob_with(s, arrived, arrival, p, k)
            if p_a <= 0.0:
                continue
            for switched in range(2):
                p_r = regime_prob_with(s, switched, p, k)
                if p_r <= 0.0:
                    continue
                ev = apply_team_outcome_with(
                    s, scratch, actions, packed_failed, packed_dests, arrived, p, k
                )
                switch_regime_at(scratch, regime_column(k.humans, k.robots), switched == 1)
                prob = prob_agents * p_a * p_r
                slot = count
                for m in range(count if merge else 0):
                    if row_equals(out_states, m, scratch):
                        slot = m
                        break
                if slot == count:
                    out_states[count, :] = scratch
                    out_probs[count] = prob
                    out_events[count] = ev
                    count += 1
                else:
                    out_probs[slot] += prob
        # the next combination: the last agent's outcome fastest
        a = agents - 1
        while a >= 0:
            digit[a] += 1
            if digit[a] < counts[a]:
                break
            digit[a] = 0
            a -= 1
        if a < 0:
            return count


@njit(cache=True, inline="always")
def sample_team_step(s, out, actions, p, rng, arrival):
    """One step of any team, drawing 2 uniforms a human (failure, landing), 1 a robot and
    1 for the arrival, in that order (docs/scenario.md, "A team"); returns the events."""
    k = step_constants(p)
    n = k.n
    humans = k.humans
    failed = np.int64(0)
    dests = np.int64(0)
    for i in range(humans):
        hk = human_constants(p, k, i)
        action = agent_value(actions, i)
        u_fail = rng.random()
        u_land = rng.random()
        column = human_column(humans, i)
        fractions = fractions_column(humans, k.robots, i)
        if u_fail < human_fail_prob_at(s, column, fractions, action, p, hk):
            failed |= np.int64(1) << i
        elif action < n:
            dests |= _pick_cell(u_land, action, hk, True) << (AGENT_BITS * i)
    for j in range(k.robots):
        a = humans + j
        action = agent_value(actions, a)
        u_land = rng.random()
        if action < n:
            dests |= _pick_cell(u_land, action, robot_constants(p, k, j), False) << (AGENT_BITS * a)
    u_arrival = rng.random()
    p_box = planner_arrival_p_with(s, p, k)
    drawn = arrival == ARRIVAL_RANDOM
    if drawn:
        arrival = 1 if u_arrival < p_box else 0
    regime_at = regime_column(humans, k.robots)
    p_switch = regime_switch_p_at(s, p, regime_at)  # read from s before `out` is written
    events = apply_team_outcome_with(s, out, actions, failed, dests, arrival, p, k)
    switched = has_regime(k) and _switch_uniform(u_arrival, p_box, drawn, arrival) < p_switch
    switch_regime_at(out, regime_at, switched)
    return events


@njit(cache=True)
def team_step_called(s, out, actions, p, rng, arrival):
    """`sample_team_step` as a called function: one compiled copy for the callers that
    need not inline it (the trials, the environments, a team's search), where each
    inlined call site would compile its own."""
    return sample_team_step(s, out, actions, p, rng, arrival)
