"""Where a session's allocator runs: a thread of the service's own process, or a thread
of a search process.

Searches in threads of the service's process share its GIL with the event loop, and a
search thread that the operating system pauses while it holds the GIL delays every
answer, the fallbacks at their deadlines included. In search processes (the default of
`taskstream serve`, one a core), the event loop's process does nothing but answer; each
search process keeps its sessions' allocators, one thread each, and runs a session's
jobs in the order they were sent. Both run the same `Engine`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import math
import multiprocessing
import os
import queue
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..allocators import make_allocator
from ..conveyor import ConveyorConfig, ConveyorModel
from ..hidden import Observation

#: How much lower than the event loop the searches run, as a nice increment: with more
#: searches than cores, the operating system still wakes the loop at once.
SEARCH_NICENESS = 10


@dataclass(frozen=True)
class Recipe:
    """What builds a session's allocator (picklable, for a search process)."""

    name: str
    config: ConveyorConfig
    preset: str | None
    prior: object
    options: tuple[tuple[str, object], ...]
    seed: int


@dataclass(frozen=True)
class Searched:
    """The allocator's own answer to one decision."""

    actions: tuple[str, ...]
    """Every agent's action name in the joint action's order (a pair's: robot, human)."""
    seconds: float
    explanation: dict | None


class Engine:
    """One session's allocator and the jobs on it: build, decide, reset, close."""

    def __init__(self) -> None:
        self.allocator = None
        self.model: ConveyorModel | None = None

    def run(self, kind: str, payload):
        return getattr(self, kind)(payload)

    def build(self, recipe: Recipe) -> float:
        tic = time.perf_counter()
        self.model = ConveyorModel(recipe.config)
        self.allocator = make_allocator(
            recipe.name,
            self.model,
            seed=recipe.seed,
            preset=recipe.preset,
            prior=recipe.prior,
            **dict(recipe.options),
        )
        # One decision now, then a reset: whatever compiles at a first call does so here,
        # not in a decision's time, and an answer of the wrong shape (a pair's for a team)
        # fails the build; a reset makes the allocator as it was built.
        state = self.model.initial_state()
        seen = Observation.from_state(self.model, state) if recipe.prior is not None else state
        joint_names(self.model, self.allocator.act(seen))
        self.reset(recipe.seed)
        return time.perf_counter() - tic

    def decide(self, given) -> Searched:
        if self.allocator is None:
            raise RuntimeError("the allocator is not built")
        tic = time.perf_counter()
        joint = self.allocator.act(given)
        seconds = time.perf_counter() - tic
        return Searched(
            joint_names(self.model, joint),
            seconds,
            explanation(getattr(self.allocator, "last", None), self.model),
        )

    def reset(self, seed: int) -> None:
        if callable(getattr(self.allocator, "reset", None)):
            self.allocator.reset(seed)

    def close(self, _=None) -> None:
        close = getattr(self.allocator, "close", None)
        if callable(close):
            close()
        self.allocator = None


def joint_names(model: ConveyorModel, joint) -> tuple[str, ...]:
    """An allocator's joint action as action names in the joint action's order: a pair's
    (robot, human) as it gives them; a team's through the model's packing, which checks
    it (every agent once, in order or by name) and says what is wrong in one line."""
    if model.is_pair:
        robot, human = joint
        return model.action_name(robot), model.action_name(human)
    chosen = model.agent_actions(model.joint_action(joint))
    return tuple(model.action_name(a) for a in chosen)


def explanation(last, model: ConveyorModel | None = None) -> dict | None:
    """An allocator's `last` (its statistics of the last decision) as JSON; a team's
    `best` as `taskstream decide` prints it, each agent's action by name."""
    if last is None or not dataclasses.is_dataclass(last):
        return None
    data = jsonable(dataclasses.asdict(last))
    if model is not None and not model.is_pair and isinstance(data.get("best"), list):
        data["best"] = team_best(data["best"], model.agent_names)
    return data


def team_best(best: list, names: tuple[str, ...]) -> list:
    """[[actions, visits, mean], ...] as [{actions: {agent: action}, visits, mean_return}];
    a list of another shape (a user's allocator's own) is left as it is."""
    fits = all(
        isinstance(entry, list)
        and len(entry) == 3
        and isinstance(entry[0], list)
        and len(entry[0]) == len(names)
        for entry in best
    )
    if not fits:
        return best
    return [
        {"actions": dict(zip(names, actions, strict=True)), "visits": visits, "mean_return": mean}
        for actions, visits, mean in best
    ]


def jsonable(value):
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return round(value, 6) if math.isfinite(value) else None
    if value is None or isinstance(value, str):
        return value
    return str(value)


def lower_priority() -> None:
    """Lower this thread's priority (Linux nices threads one by one, and threads it
    starts inherit it); elsewhere, leave it."""
    try:
        tid = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + SEARCH_NICENESS)
    except (AttributeError, OSError):
        pass


class ThreadRunner:
    """A session's jobs on one thread of the service's process."""

    def __init__(self, session_id: str) -> None:
        self.engine = Engine()
        self._jobs = ThreadPoolExecutor(
            1, thread_name_prefix=f"session-{session_id[:8]}", initializer=lower_priority
        )

    def submit(self, kind: str, payload=None) -> Future:
        return self._jobs.submit(self.engine.run, kind, payload)

    def drop(self, future: Future) -> None:
        """Skip a job not started yet (its future is then cancelled)."""
        future.cancel()

    def close(self) -> None:
        self._jobs.submit(self.engine.close)
        self._jobs.shutdown(wait=False)


class SearchProcess:
    """A child process keeping sessions' engines, a thread each; jobs and answers go
    through one pipe, in order."""

    def __init__(self, context) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve_engines, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.sessions = 0
        self._ids = itertools.count()
        self._pending: dict[int, Future] = {}
        self._send_lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name="search-process", daemon=True)
        self._reader.start()

    def submit(self, session_id: str, kind: str, payload=None) -> Future:
        future: Future = Future()
        future.set_running_or_notify_cancel()
        job = next(self._ids)
        future.job = job
        self._pending[job] = future
        try:
            with self._send_lock:
                self.conn.send((kind, session_id, job, payload))
        except (OSError, ValueError) as err:
            self._pending.pop(job, None)
            future.set_exception(RuntimeError(f"the search process is gone ({err})"))
        return future

    def drop(self, session_id: str, future: Future) -> None:
        """Skip a job not started yet (its answer is then None)."""
        if not future.done():
            try:
                with self._send_lock:
                    self.conn.send(("drop", session_id, None, future.job))
            except (OSError, ValueError):
                pass

    def _read(self) -> None:
        while True:
            try:
                job, ok, value = self.conn.recv()
            except (EOFError, OSError):
                break
            future = self._pending.pop(job, None)
            if future is None:
                continue
            if ok:
                future.set_result(value)
            else:
                future.set_exception(RuntimeError(value))
        for future in list(self._pending.values()):  # the process ended
            if not future.done():
                future.set_exception(RuntimeError("the search process ended"))
        self._pending.clear()

    def stop(self) -> None:
        try:
            with self._send_lock:
                self.conn.send(("stop", None, None, None))
        except (OSError, ValueError):
            pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=5)
        self.conn.close()


class ProcessRunner:
    """A session's jobs in a search process (the ThreadRunner's interface)."""

    def __init__(self, process: SearchProcess, session_id: str) -> None:
        self.process = process
        self.session_id = session_id
        process.sessions += 1

    def submit(self, kind: str, payload=None) -> Future:
        return self.process.submit(self.session_id, kind, payload)

    def drop(self, future: Future) -> None:
        self.process.drop(self.session_id, future)

    def close(self) -> None:
        self.process.submit(self.session_id, "close")
        self.process.sessions -= 1


class SearchPool:
    """`size` search processes, started when first needed; a new session goes to the one
    with the fewest."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.processes: list[SearchProcess] = []
        self._context = multiprocessing.get_context("spawn")  # the service has threads

    def runner(self, session_id: str):
        if self.size == 0:
            return ThreadRunner(session_id)
        self.processes = [p for p in self.processes if p.process.is_alive()]
        if len(self.processes) < self.size:
            self.processes.append(SearchProcess(self._context))
        chosen = min(self.processes, key=lambda p: p.sessions)
        return ProcessRunner(chosen, session_id)

    def close(self) -> None:
        for process in self.processes:
            process.stop()
        self.processes = []


def _serve_engines(conn) -> None:
    """A search process: a thread per session runs its jobs from a queue, in order."""
    with contextlib.suppress(AttributeError, OSError):
        os.nice(SEARCH_NICENESS)
    send_lock = threading.Lock()
    queues: dict[str, queue.Queue] = {}
    dropped: set[int] = set()

    def answer(job, ok, value) -> None:
        with send_lock, contextlib.suppress(OSError, ValueError):
            conn.send((job, ok, value))

    def work(jobs: queue.Queue) -> None:
        engine = Engine()
        while True:
            kind, job, payload = jobs.get()
            if job in dropped:
                dropped.discard(job)
                answer(job, True, None)
                continue
            try:
                answer(job, True, engine.run(kind, payload))
            except Exception as err:
                answer(job, False, f"{type(err).__name__}: {err}")
            dropped.discard(job)  # a drop that came too late
            if kind == "close":
                return

    while True:
        try:
            kind, session_id, job, payload = conn.recv()
        except (EOFError, OSError):
            return
        if kind == "stop":
            return
        if kind == "drop":
            dropped.add(payload)
            continue
        if session_id not in queues:
            queues[session_id] = queue.Queue()
            threading.Thread(target=work, args=(queues[session_id],), daemon=True).start()
        queues[session_id].put((kind, job, payload))
        if kind == "close":
            del queues[session_id]
