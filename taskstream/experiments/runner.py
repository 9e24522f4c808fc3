"""Running an experiment: pending trials out to workers, finished rows into the store.

A trial is a plain `TrialTask` value; `run_trial` turns it into a row in any process
(it builds a fresh model and allocator, so a trial's result depends on its task
alone, never on which worker ran it or what ran before). The main process writes
each row to the store the moment it arrives, so a run can be killed at any point
and resumed: finished trials are skipped.

Backends: "local", a process pool over the machine's cores ("spawn" processes:
no inherited state), or `jobs=1` in this process; "ray", remote tasks on a Ray
cluster (`ray.init(address=...)`), or on a local Ray started for the run.
"""

from __future__ import annotations

import concurrent.futures as cf
import datetime
import json
import multiprocessing
import os
import platform
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from ..allocators import allocator_observes, make_allocator
from ..conveyor import ConveyorConfig, ConveyorModel
from ..episode import population_stream, run_episode
from ..hidden import TraitPrior
from .seeds import trial_seed
from .spec import ExperimentSpec
from .store import ResultsMismatchError, ResultStore

BACKENDS = ("local", "ray")


@dataclass(frozen=True)
class TrialTask:
    """Everything one trial needs, as plain values (so it pickles to any worker)."""

    experiment: str
    scenario: str
    config: ConveyorConfig
    """The trial's scenario, with its human drawn when the scenario has a population or
    a hidden human."""
    arrivals: str
    allocator: str
    """The allocator's label."""
    allocator_name: str
    options: tuple[tuple[str, object], ...]
    """The options it is built with: its preset's, overridden by the file's."""
    paper: str | None
    trial: int
    seed: int
    preset: str | None = None
    """The allocator's preset (already applied to `options`; kept for the record)."""
    published: str | None = None
    hidden: TraitPrior | None = None
    """The hidden human's prior; the allocators that observe get it and `base_config`."""
    base_config: ConveyorConfig | None = None
    """The scenario before its human was drawn (what observing allocators are built on)."""

    @property
    def key(self) -> tuple[str, str, int]:
        return self.scenario, self.allocator, self.trial


def plan(spec: ExperimentSpec) -> list[TrialTask]:
    """Every trial of the experiment, trial index outermost.

    That order keeps the progress rate (and so its estimate of the time left) steady,
    and leaves a stopped run with paired trials of every allocator. A scenario's
    population draws trial i's human from the trial's seed alone (`trial_config`), so
    every allocator on trial i meets the same human.
    """
    cells = [(s, a, tuple(sorted(a.settings().items()))) for s, a in spec.cells()]
    most = max((spec.trials_of(a, s) for s, a, _ in cells), default=0)
    return [
        TrialTask(
            experiment=spec.name,
            scenario=scenario.name,
            config=trial_config(scenario, trial_seed(spec.seed, scenario.name, i)),
            arrivals=scenario.arrivals,
            allocator=allocator.label,
            allocator_name=allocator.name,
            options=options,
            paper=allocator.paper,
            trial=i,
            seed=trial_seed(spec.seed, scenario.name, i),
            preset=allocator.preset,
            published=allocator.published,
            hidden=scenario.hidden,
            base_config=scenario.config if scenario.hidden is not None else None,
        )
        for i in range(most)
        for scenario, allocator, options in cells
        if i < spec.trials_of(allocator, scenario)
    ]


def trial_config(scenario, seed: int) -> ConveyorConfig:
    """The scenario of the trial with this seed: its human drawn from the population's
    (or the hidden prior's) stream of the seed (`episode.population_stream`), or the
    scenario's own."""
    if scenario.hidden is not None:
        return scenario.hidden.draw(scenario.config, population_stream(seed))[1]
    if scenario.population is None:
        return scenario.config
    return scenario.population.draw(scenario.config, population_stream(seed))


def run_trial(task: TrialTask) -> dict:
    """Run one trial and return its store row."""
    from .. import __version__

    tic = time.perf_counter()
    model = ConveyorModel(task.config)
    if task.hidden is not None and allocator_observes(task.allocator_name):
        planner = ConveyorModel(task.base_config)  # the scenario, not the drawn human
        allocator = make_allocator(
            task.allocator_name, planner, seed=task.seed, prior=task.hidden, **dict(task.options)
        )
    else:
        allocator = make_allocator(task.allocator_name, model, seed=task.seed, **dict(task.options))
    record = run_episode(
        model, allocator, task.arrivals, seed=task.seed, trial=task.trial, prior=task.hidden
    )
    wall = time.perf_counter() - tic
    return {
        "experiment": task.experiment,
        "scenario": task.scenario,
        "allocator": task.allocator,
        "trial": task.trial,
        "allocator_name": task.allocator_name,
        "allocator_options": json.dumps(dict(task.options), sort_keys=True),
        "allocator_preset": task.preset,
        "paper": task.paper,
        "published": task.published,
        "n": task.config.n,
        "scenario_config": json.dumps(task.config.to_dict(), sort_keys=True),
        "arrivals": task.arrivals,
        "human": json.dumps(task.config.human_record(), sort_keys=True),
        **record.metrics(),
        "deliveries": json.dumps(list(record.deliveries)),
        **_hidden_columns(task, record),
        "wall_seconds": wall,
        "version": __version__,
        "host": platform.node(),
        "finished_at": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }


def _hidden_columns(task: TrialTask, record) -> dict:
    if task.hidden is None:
        return dict.fromkeys(
            ("hidden_type", "hidden_prior", "prior_of_true_type", "true_type_belief")
        )
    return {
        "hidden_type": task.hidden.index_of(task.config),
        "hidden_prior": json.dumps(task.hidden.to_spec()),  # in the grid's order
        "prior_of_true_type": record.prior_of_true_type,
        "true_type_belief": json.dumps(list(record.true_type_belief)),
    }


def pending(spec: ExperimentSpec, store: ResultStore) -> list[TrialTask]:
    """The planned trials not yet in the store, after checking the stored ones still fit."""
    tasks = plan(spec)
    stored = store.settings(spec.name)
    for task in tasks:
        old = stored.get(task.key)
        if old is None:
            continue
        now = {
            "allocator_name": task.allocator_name,
            "allocator_options": json.dumps(dict(task.options), sort_keys=True),
            "scenario_config": json.dumps(task.config.to_dict(), sort_keys=True),
            "arrivals": task.arrivals,
            "seed": task.seed,
        }
        for column, value in now.items():
            if old[column] != value:
                raise ResultsMismatchError(
                    f"{store.path}: trial {task.trial} of scenario {task.scenario!r}, allocator "
                    f"{task.allocator!r} was run with {column} {old[column]!r}, the file now says "
                    f"{value!r}; allowed: the same settings, or another --results file"
                )
    return [task for task in tasks if task.key not in stored]


@dataclass(frozen=True)
class RunSummary:
    """What a run did."""

    planned: int
    skipped: int
    finished: int
    failed: tuple[tuple[TrialTask, str], ...]
    seconds: float


def run_experiment(
    spec: ExperimentSpec,
    results: str | Path,
    *,
    jobs: int | None = None,
    backend: str = "local",
    address: str | None = None,
    progress: bool = True,
) -> RunSummary:
    """Run every pending trial of `spec`, storing each in `results` as it finishes."""
    if backend not in BACKENDS:
        raise ValueError(f"backend: got {backend!r}; allowed: {', '.join(BACKENDS)}")
    if jobs is not None and (not isinstance(jobs, int) or jobs < 1):
        raise ValueError(f"jobs: got {jobs!r}; allowed: an integer >= 1")
    tic = time.perf_counter()
    with ResultStore(results) as store:
        todo = pending(spec, store)
        planned = spec.n_trials
        failed: list[tuple[TrialTask, str]] = []
        finished = 0
        bar = _progress(len(todo), planned - len(todo), spec.name, progress)
        exact = _ExactJobs(spec, store, bar, background=jobs != 1)
        stream = _run_here([])
        try:
            if backend == "ray":
                stream = _run_ray(todo, jobs, address)
            elif jobs == 1 or len(todo) <= 1:
                stream = _run_here(todo)
            else:
                stream = _run_pool(todo, jobs or os.cpu_count() or 1)
            for task, row, error in stream:
                if error is None:
                    finished += store.add(row)
                else:
                    failed.append((task, error))
                    bar.write(
                        f"trial {task.trial} of {task.scenario!r} / {task.allocator!r} failed: "
                        f"{error}"
                    )
                bar.update(1)
                exact.collect(wait=False)
            exact.collect(wait=True)
        finally:
            stream.close()  # stops the workers when the run is interrupted
            exact.close()
            bar.close()
    return RunSummary(
        planned, planned - len(todo), finished, tuple(failed), time.perf_counter() - tic
    )


Outcome = tuple[TrialTask, dict | None, str | None]


def exact_job(
    config: ConveyorConfig,
    arrivals: str,
    rules: tuple[str, ...] = ("spec",),
    hidden: TraitPrior | None = None,
) -> tuple[dict, float]:
    """A scenario's exact values and the seconds taken.

    The dict is `taskstream.exact.exact_values` under the first of `rules`, plus
    `by_rules`: each variant of `rules` -> its `allocators` (one solve a variant). With a
    hidden human it is the POMDP's optimum instead (`hidden_exact_values`).
    """
    if hidden is not None:
        return hidden_exact_values(config, hidden)
    from ..exact import exact_values

    tic = time.perf_counter()
    solved = [exact_values(config, arrivals, rules=r) for r in rules]
    by_rules = {r: v["allocators"] for r, v in zip(rules, solved, strict=True)}
    values = {**solved[0], "by_rules": by_rules}
    return values, time.perf_counter() - tic


def hidden_exact_values(config: ConveyorConfig, prior: TraitPrior) -> tuple[dict, float]:
    """The hidden human's exact values: the POMDP's optimum (`pomdp_value`), the oracle's
    (`oracle_value`, the prior-weighted mean of each type's MDP optimum) and each type's;
    and the seconds taken."""
    from ..exact.hidden import oracle_value, solve_hidden

    tic = time.perf_counter()
    solution = solve_hidden(config, prior)
    oracle, by_type = oracle_value(config, prior)
    values = {
        "pomdp_value": solution.value,
        "oracle_value": oracle,
        "type_values": by_type,
        "belief_states": solution.states,
        "rules": "spec",
        "prior": prior.to_spec(),
    }
    return values, time.perf_counter() - tic


def stored_rules(values: dict) -> tuple[str, ...]:
    """The variants a stored exact solution holds (one made before `by_rules`: its own)."""
    return tuple(values.get("by_rules") or (values.get("rules", "spec"),))


class _ExactJobs:
    """The exact solutions a run owes (scenarios with `exact = true` not yet stored).

    In the background they run in a process of their own beside the trials, and each is
    stored as it finishes; with `background=False` they run here when collected.
    """

    def __init__(self, spec: ExperimentSpec, store: ResultStore, bar, background: bool) -> None:
        self.spec, self.store, self.bar = spec, store, bar
        stored = store.exact(spec.name)
        self.todo = [
            s
            for s in spec.scenarios
            if s.exact
            and (s.name not in stored or stored[s.name]["scenario_config"] != s.config_json()
                 or stored[s.name]["arrivals"] != s.arrivals
                 or stored_rules(stored[s.name]["exact_values"]) != s.exact_rules
                 or (s.hidden is not None
                     and stored[s.name]["exact_values"].get("prior") != s.hidden.to_spec()))
        ]  # fmt: skip
        self.pool = None
        self.futures: dict = {}
        if background and self.todo:
            context = multiprocessing.get_context("spawn")
            self.pool = cf.ProcessPoolExecutor(
                max_workers=1, mp_context=context, initializer=_watch_parent,
                initargs=(os.getpid(),),
            )  # fmt: skip
            for scenario in self.todo:
                future = self.pool.submit(
                    exact_job,
                    scenario.config,
                    scenario.arrivals,
                    scenario.exact_rules,
                    scenario.hidden,
                )
                self.futures[future] = scenario
            names = ", ".join(s.name for s in self.todo)
            self.bar.write(f"exact values of {names}: computing beside the trials")

    def collect(self, wait: bool) -> None:
        if self.pool is None:
            if wait:
                for scenario in self.todo:
                    self.bar.write(f"exact values of {scenario.name}: computing")
                    self._store(
                        scenario,
                        *exact_job(
                            scenario.config,
                            scenario.arrivals,
                            scenario.exact_rules,
                            scenario.hidden,
                        ),
                    )
                self.todo = []
            return
        for future in [f for f in self.futures if wait or f.done()]:
            scenario = self.futures.pop(future)
            try:
                values, seconds = future.result()
            except Exception as err:
                self.bar.write(f"exact values of {scenario.name} failed: {_describe(err)}")
                continue
            self._store(scenario, values, seconds)

    def _store(self, scenario, values: dict, seconds: float) -> None:
        self.store.add_exact(
            self.spec.name, scenario.name, scenario.config_json(), scenario.arrivals, values,
            seconds,
        )  # fmt: skip
        self.bar.write(f"exact values of {scenario.name}: stored ({seconds:.0f} s)")

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=False, cancel_futures=True)


def _describe(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"


def _run_here(tasks: list[TrialTask]) -> Iterator[Outcome]:
    for task in tasks:
        try:
            yield task, run_trial(task), None
        except Exception as err:
            yield task, None, _describe(err)


def _run_pool(tasks: list[TrialTask], jobs: int) -> Iterator[Outcome]:
    """The trials on `jobs` worker processes, started one per free worker
    (`_next_task`), yielded as they finish."""
    context = multiprocessing.get_context("spawn")
    workers = min(jobs, len(tasks))
    pool = cf.ProcessPoolExecutor(
        max_workers=workers,
        mp_context=context,
        initializer=_watch_parent,
        initargs=(os.getpid(),),
    )
    waiting = list(tasks)
    running: dict[cf.Future, TrialTask] = {}
    built: set[str] = set()
    try:
        while waiting or running:
            while waiting and len(running) < workers:
                busy = {task.allocator_name for task in running.values()}
                task = _next_task(waiting, built, busy)
                running[pool.submit(run_trial, task)] = task
            done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for future in done:
                task = running.pop(future)
                built.add(task.allocator_name)
                try:
                    yield task, future.result(), None
                except Exception as err:
                    yield task, None, _describe(err)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _next_task(waiting: list[TrialTask], built: set[str], busy: set[str]) -> TrialTask:
    """Take the next trial to start: the first whose allocator has finished a trial
    already or is in no worker now, else the first. An allocator's first build compiles
    its search or learns its values, for minutes on a fresh install; this keeps two
    workers from doing the same first build at once while other trials wait."""
    for i, task in enumerate(waiting):
        if task.allocator_name in built or task.allocator_name not in busy:
            return waiting.pop(i)
    return waiting.pop(0)


def _watch_parent(parent: int) -> None:
    """In a pool worker: exit once the main process is gone (killed, say), rather than
    run on as an orphan."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="watch-parent").start()


def _run_ray(tasks: list[TrialTask], jobs: int | None, address: str | None) -> Iterator[Outcome]:
    try:
        import ray
    except ImportError:
        raise RuntimeError(
            "the ray backend needs Ray; install it with: pip install 'taskstream[ray]'"
        ) from None
    started = not ray.is_initialized()
    if started:
        ray.init(address=address, runtime_env=_ray_runtime_env(address), log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(run_trial)
        limit = jobs or max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = list(reversed(tasks))
        running: dict = {}
        while queue or running:
            while queue and len(running) < limit:
                task = queue.pop()
                running[remote.remote(task)] = task
            done, _ = ray.wait(list(running), num_returns=1)
            for ref in done:
                task = running.pop(ref)
                try:
                    yield task, ray.get(ref), None
                except Exception as err:
                    yield task, None, _describe(getattr(err, "cause", None) or err)
    finally:
        if started:
            ray.shutdown()


def _ray_runtime_env(address: str | None) -> dict:
    """Workers must import this very taskstream: on a local Ray, from where it is; on a
    cluster, shipped with the job (its dependencies must be installed on the nodes)."""
    import taskstream

    package = Path(taskstream.__file__).parent
    if address is None:
        path = [str(package.parent), *filter(None, [os.environ.get("PYTHONPATH")])]
        return {"env_vars": {"PYTHONPATH": os.pathsep.join(path)}}
    return {"py_modules": [str(package)]}


def _progress(total: int, skipped: int, name: str, enabled: bool):
    from tqdm import tqdm

    desc = f"{name}" + (f" ({skipped} done before)" if skipped else "")
    return tqdm(total=total, desc=desc, unit="trial", disable=not enabled, dynamic_ncols=True)
