"""The `optimal` allocator: plays the dynamic programming policy, looked up by state."""

from __future__ import annotations

from ..allocators.base import Allocator
from ..conveyor import ConveyorModel, ConveyorState, make_arrivals
from ..conveyor.arrivals import FixedArrivals
from .solve import MAX_SOLVE_BYTES, cached_solve, check_size, default_sequence, world_config
from .team import MAX_TEAM_BYTES, cached_solve_team, needs_team_solver


class OptimalAllocator(Allocator):
    """The Bernoulli-optimal policy (arrivals="bernoulli"), or, given a fixed sequence
    ("paper" or a 0/1 string), the clairvoyant optimum for it, which knows the future
    arrivals and is only meaningful in trials run on that sequence.

    The policy is solved at construction (seconds for n = 5 at horizon 30) and kept for
    the last two configurations asked in the process. It covers the states reachable
    from the initial state within the configuration's horizon; any other state is a
    ValueError. Configurations whose solve would allocate more than `max_bytes`
    (`estimated_bytes`; default MAX_SOLVE_BYTES, n <= 7 at horizon 30) are refused.
    A team is solved by `team.solve_team` (minutes for 2 + 1 at n = 3) and refused, in
    one line, once its stages outgrow `max_bytes`.
    """

    name = "optimal"
    teams = True

    def __init__(
        self,
        model: ConveyorModel,
        seed: int | None = None,
        *,
        arrivals: str = "bernoulli",
        max_bytes: int | None = None,
    ) -> None:
        source = make_arrivals(arrivals, model.config.p_arrival)
        config = world_config(model.config, source)
        self.team = needs_team_solver(config)
        default = MAX_TEAM_BYTES if self.team else MAX_SOLVE_BYTES
        limit = default if max_bytes is None else max_bytes
        if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
            raise ValueError(f"max_bytes: got {limit!r}; allowed: an integer >= 1")
        self.clairvoyant = isinstance(source, FixedArrivals)
        if self.clairvoyant:
            sequence = tuple(int(b) for b in source.draw(config.horizon))
        else:
            sequence = default_sequence(config)
        if self.team:
            self.solution = cached_solve_team(config, sequence, limit)
        else:
            check_size(config, limit, sequence=sequence is not None)
            self.solution = cached_solve(config, sequence)
        self.arrivals = source.describe()
        super().__init__(model, seed)

    def act(self, state: ConveyorState) -> tuple[int, ...]:
        if self.team:
            return self.solution.actions(state, clairvoyant=self.clairvoyant)
        return self.solution.joint_action(state, clairvoyant=self.clairvoyant)

    def __repr__(self) -> str:
        return f"OptimalAllocator(n={self.model.n}, arrivals={self.arrivals!r})"
