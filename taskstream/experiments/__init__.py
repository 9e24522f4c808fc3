"""Experiments: files that say what to compare, a resumable runner, statistics, reports.

Data flows one way: experiment file -> trial tasks -> trial rows in the store ->
statistics -> report. Each stage takes and gives plain values.
"""

from .ranking import RankingComparison, compare_rankings
from .reference import PublishedTrials, published_trials
from .runner import TrialTask, plan, run_experiment, run_trial
from .seeds import trial_seed
from .spec import AllocatorSpec, ExperimentFileError, ExperimentSpec, ScenarioSpec, load, parse
from .stats import (
    Interval,
    PairedDifference,
    TwoSampleTest,
    mean_interval,
    paired_difference,
    two_sample_test,
    welch_interval,
)
from .store import ResultsMismatchError, ResultStore, StoreError, export_csv, export_parquet

__all__ = [
    "AllocatorSpec",
    "ExperimentFileError",
    "ExperimentSpec",
    "Interval",
    "PairedDifference",
    "PublishedTrials",
    "RankingComparison",
    "ResultStore",
    "ResultsMismatchError",
    "ScenarioSpec",
    "StoreError",
    "TrialTask",
    "TwoSampleTest",
    "compare_rankings",
    "export_csv",
    "export_parquet",
    "load",
    "mean_interval",
    "paired_difference",
    "parse",
    "plan",
    "published_trials",
    "run_experiment",
    "run_trial",
    "trial_seed",
    "two_sample_test",
    "welch_interval",
]
