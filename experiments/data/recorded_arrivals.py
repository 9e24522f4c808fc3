"""Write recorded_arrivals.csv, the recorded stream of experiments/robustness.toml.

The file is a stand-in for a recording, not a measurement: six streams (columns
stream1 .. stream6, a header row, then one 0/1 a step for 60 steps), drawn from this
seeded generator so that anyone can make it again byte for byte:

    python experiments/data/recorded_arrivals.py          # rewrites the CSV beside it

Each stream imitates a belt fed from pallets, a renewal process unlike the Bernoulli
and bursty processes: a layer of 4 to 8 boxes (uniform) arrives one a step, then 1 to
3 empty steps (uniform) while the next layer is reached; once a stream, after the first
such gap that ends at or past a step drawn from 4 to 24 (uniform), a pause of 6 to 10
more empty steps (a pallet changed). Without the pause the rate is 6 / 8 = 0.75 boxes a
step; the shipped streams average 0.66 over their 60 steps and 0.60 over the first 30.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

SEED = 2026
STREAMS = 6
STEPS = 60
CSV = Path(__file__).with_name("recorded_arrivals.csv")


def stream(rng: np.random.Generator, steps: int = STEPS) -> list[int]:
    """One stream's bits, step 1 first."""
    pause_at = int(rng.integers(5, 26))
    pause = int(rng.integers(6, 11))
    bits: list[int] = []
    while len(bits) < steps:
        bits += [1] * int(rng.integers(4, 9))
        bits += [0] * int(rng.integers(1, 4))
        if len(bits) >= pause_at - 1 and pause:
            bits += [0] * pause
            pause = 0
    return bits[:steps]


def csv_text(seed: int = SEED) -> str:
    """The whole file: a header, then one row a step."""
    rng = np.random.default_rng(seed)
    columns = [stream(rng) for _ in range(STREAMS)]
    lines = [",".join(f"stream{k + 1}" for k in range(STREAMS))]
    lines += [",".join(str(c[t]) for c in columns) for t in range(STEPS)]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else CSV
    out.write_text(csv_text(), encoding="utf-8")
    print(f"wrote {out}")
