"""Where the first compilation goes: every Numba compile of a run, timed, as a pytest plugin.

    find taskstream -name '*.nb[ic]' -delete      # a fresh clone's state: nothing cached
    PYTHONPATH=benchmarks python -m pytest -n 0 -p compile_profile   # writes compile-profile.json
    python benchmarks/compile_profile.py compile-profile.json         # the table

Numba announces each compile as an event (`numba.core.event`, "numba:compile"); a
listener times it, and since a compile runs the compiles of what it calls inside it,
each function's own (exclusive) seconds are its time less its callees'. The run must be
one process (`-n 0`) for the listener to see every compile, and must start with empty
caches to count first compiles. The table lists the functions by exclusive seconds:
those are the compiles a change of the code can save (docs/performance.md, "The test
suite's run time").
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter

from numba.core import event

_stack: list[list] = []
_records: list[tuple[str, float, float]] = []


class _Listener(event.Listener):
    def on_start(self, ev) -> None:
        _stack.append([ev.data.get("dispatcher"), time.perf_counter(), 0.0])

    def on_end(self, ev) -> None:
        dispatcher, start, inner = _stack.pop()
        seconds = time.perf_counter() - start
        if _stack:
            _stack[-1][2] += seconds
        func = getattr(dispatcher, "py_func", None)
        name = f"{func.__module__}.{func.__qualname__}" if func else str(dispatcher)
        _records.append((name, seconds, seconds - inner))


def pytest_configure(config) -> None:
    event.register("numba:compile", _Listener())


def pytest_sessionfinish(session, exitstatus) -> None:
    path = os.environ.get("COMPILE_PROFILE", "compile-profile.json")
    with open(path, "w", encoding="utf-8") as out:
        json.dump(_records, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("profile", help="the JSON the plugin wrote")
    parser.add_argument("--top", type=int, default=25)
    args = parser.parse_args()
    with open(args.profile, encoding="utf-8") as f:
        records = json.load(f)
    own, total, count = Counter(), Counter(), Counter()
    for name, seconds, exclusive in records:
        own[name] += exclusive
        total[name] += seconds
        count[name] += 1
    print(f"{len(records)} compiles, {sum(own.values()):.0f} s in all")
    print("| function | own s | with callees s | compiles |")
    print("|---|---|---|---|")
    for name, seconds in own.most_common(args.top):
        print(f"| `{name}` | {seconds:.1f} | {total[name]:.1f} | {count[name]} |")


if __name__ == "__main__":
    main()
