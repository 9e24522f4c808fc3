"""Per-trial seeds, the same for every allocator: common random numbers.

Trial i of scenario k gets one seed from (base seed, scenario name, i) and nothing
else, so every allocator in that scenario runs trial i with the same seed.
`episode.run_episode` splits a seed into the arrivals, the step outcomes (four
uniforms a step whatever the actions) and the allocator's own stream, so allocators
compared on trial i meet the same boxes and the same draws of human and robot
outcomes: their differences are paired.
"""

from __future__ import annotations

import hashlib

import numpy as np


def scenario_words(name: str) -> list[int]:
    """The scenario's name as four 32-bit words (stable across processes and machines)."""
    digest = hashlib.sha256(name.encode("utf-8")).digest()
    return [int.from_bytes(digest[k : k + 4], "little") for k in range(0, 16, 4)]


def trial_seed(base_seed: int, scenario: str, trial: int) -> int:
    """The seed of trial `trial` (from 0) of scenario `scenario`: 63 bits, fits SQLite."""
    if base_seed < 0 or trial < 0:
        raise ValueError(f"seed: got base {base_seed}, trial {trial}; allowed: integers >= 0")
    sequence = np.random.SeedSequence([base_seed, *scenario_words(scenario), trial])
    return int(sequence.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
