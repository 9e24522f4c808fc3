"""A small experiment on every backend gives the same rows as a run in this process."""

from __future__ import annotations

import pytest
from exp_helpers import SMALL, comparable

from taskstream.experiments import ResultStore, parse, run_experiment


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    db = tmp_path_factory.mktemp("reference") / "here.sqlite"
    run_experiment(parse(SMALL), db, jobs=1, progress=False)
    with ResultStore(db) as store:
        return store.rows()


def test_in_process_run_stores_every_trial(reference):
    spec = parse(SMALL)
    assert len(reference) == spec.n_trials
    assert {r["n"] for r in reference} == {5, 9}


def test_local_process_pool(tmp_path, reference):
    db = tmp_path / "pool.sqlite"
    summary = run_experiment(parse(SMALL), db, jobs=2, progress=False)
    assert summary.finished == len(reference) and not summary.failed
    with ResultStore(db) as store:
        assert comparable(store.rows()) == comparable(reference)


def test_ray_backend_on_a_local_ray(tmp_path, reference):
    pytest.importorskip("ray")
    db = tmp_path / "ray.sqlite"
    summary = run_experiment(parse(SMALL), db, jobs=2, backend="ray", progress=False)
    assert summary.finished == len(reference) and not summary.failed
    with ResultStore(db) as store:
        assert comparable(store.rows()) == comparable(reference)


def test_a_failing_trial_is_reported_and_not_stored(tmp_path):
    # The horizon is checked when the experiment is read; a source shorter than a
    # trial can only come from a task built by hand, which is what this simulates.
    from dataclasses import replace

    from taskstream.experiments.runner import _run_here, plan

    spec = parse(SMALL)
    task = replace(plan(spec)[0], arrivals="11")
    ((_, row, error),) = list(_run_here([task]))
    assert row is None and "fixed sequence has 2 steps" in error


def test_bad_backend_and_jobs(tmp_path):
    with pytest.raises(ValueError, match="backend"):
        run_experiment(parse(SMALL), tmp_path / "x.sqlite", backend="dask")
    with pytest.raises(ValueError, match="jobs"):
        run_experiment(parse(SMALL), tmp_path / "x.sqlite", jobs=0)


def test_a_first_build_runs_in_one_worker_while_others_take_other_trials():
    """`_next_task`: an allocator no trial has finished (its first build compiles or
    learns) runs in one worker; the next worker takes the first trial of another."""
    from dataclasses import replace

    from taskstream.experiments.runner import _next_task, plan

    first = plan(parse(SMALL))[0]
    names = ["mcts", "mcts", "heuristic", "mcts", "random"]
    waiting = [replace(first, allocator_name=name, trial=i) for i, name in enumerate(names)]
    assert _next_task(waiting, built=set(), busy=set()).trial == 0
    assert _next_task(waiting, built=set(), busy={"mcts"}).trial == 2
    assert _next_task(waiting, built={"mcts"}, busy={"mcts", "heuristic"}).trial == 1
    assert _next_task(waiting, built=set(), busy={"mcts", "random"}).trial == 3  # none free
    assert [t.trial for t in waiting] == [4]
