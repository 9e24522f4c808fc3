"""experiments/robustness.toml: what it asks for, that its recorded stream ships with the
repository and is what its generator makes, and a tiny version of it run end to end
through the command line (two trials of six steps)."""

from __future__ import annotations

import runpy
import shutil
import subprocess
from pathlib import Path

import pytest

from taskstream.cli import main
from taskstream.conveyor import make_arrivals
from taskstream.experiments import ResultStore, load

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
FILE = EXPERIMENTS / "robustness.toml"
CSV = EXPERIMENTS / "data" / "recorded_arrivals.csv"
GENERATOR = EXPERIMENTS / "data" / "recorded_arrivals.py"
CHEAP = ["Random", "Greedy", "Heuristic", "MCTS, random rollouts", "MCTS, heuristic rollouts"]


def test_the_file_poses_every_scenario_with_the_optimum_where_it_is_computed():
    spec = load(FILE, build=False)
    assert spec.name == "robustness" and spec.trials == 30
    assert [a.label for a in spec.allocators] == CHEAP + ["Optimal"]
    mcts = [a for a in spec.allocators if a.name == "mcts"]
    assert all(a.options_dict["iterations"] == 300 for a in mcts)
    scenarios = {s.name: s for s in spec.scenarios}
    assert list(scenarios) == [
        "baseline",
        "bursty",
        "lunch",
        "recorded",
        "three-compartment",
        "population",
    ]
    assert all(s.config.n == 3 and s.config.horizon == 30 for s in spec.scenarios)
    assert [s.name for s in spec.scenarios if s.exact] == ["baseline"]
    with_optimum = [s.name for s in spec.scenarios if "Optimal" in s.allocators]
    assert with_optimum == ["baseline", "population"]
    assert all(list(s.allocators) == CHEAP for s in spec.scenarios if s.name not in with_optimum)
    bursty = make_arrivals(scenarios["bursty"].arrivals, 0.8)
    assert bursty.stationary_rate == pytest.approx(0.8)  # the baseline's rate, clustered
    assert scenarios["three-compartment"].config.human_record()["model"] == "three_compartment"
    assert scenarios["population"].population is not None
    assert str(CSV) in scenarios["recorded"].arrivals


def test_the_recorded_stream_is_what_its_seeded_generator_writes():
    generator = runpy.run_path(str(GENERATOR))
    assert generator["csv_text"]() == CSV.read_text(encoding="utf-8")
    rows = CSV.read_text().splitlines()
    assert rows[0] == ",".join(f"stream{k}" for k in range(1, 7)) and len(rows) == 61


def test_the_recorded_stream_ships_with_the_repository():
    """A fresh clone has the CSV: git tracks it (in a git checkout) and ignores nothing."""
    root = EXPERIMENTS.parent
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    for path in (CSV, GENERATOR, FILE):
        relative = str(path.relative_to(root))
        listed = subprocess.run(
            ["git", "ls-files", "--error-unmatch", relative], cwd=root, capture_output=True
        )
        assert listed.returncode == 0, f"{relative} is not tracked by git"
        ignored = subprocess.run(["git", "check-ignore", "-q", relative], cwd=root)
        assert ignored.returncode == 1, f"{relative} is ignored by git"


def _tiny(tmp_path: Path) -> Path:
    """The file with 2 trials of 6 steps, beside a copy of its data folder."""
    text = FILE.read_text(encoding="utf-8")
    assert text.count("trials = 30") == 1 and "horizon" not in text
    text = text.replace("trials = 30", "trials = 2").replace("n = 3\n", "n = 3\nhorizon = 6\n")
    shutil.copytree(EXPERIMENTS / "data", tmp_path / "data")
    path = tmp_path / "robustness.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_tiny_version_runs_and_reports_end_to_end(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _tiny(tmp_path)
    assert main(["experiment", "run", str(path), "--jobs", "1", "--quiet"]) == 0
    assert "64 trials run, 0 already stored, 0 failed" in capsys.readouterr().out
    db = tmp_path / "results" / "robustness.sqlite"
    with ResultStore(db) as store:
        assert set(store.exact("robustness")) == {"baseline"}
    assert main(["experiment", "report", str(db), "--no-viewers"]) == 0
    md = (tmp_path / "results" / "robustness-report" / "report.md").read_text()
    for scenario in ("baseline", "bursty", "lunch", "recorded", "three-compartment"):
        assert f"### Scenario {scenario} (n = 3)" in md  # its paired differences
    section = md.split("## How the ranking changes across scenarios")[1].split("\n## ")[0]
    assert "| allocator | baseline (baseline) | bursty | lunch | population | recorded |" in section
    assert "(Optimal)" in section and "| Optimal | (" in section
    assert (tmp_path / "results" / "robustness-report" / "ranking.png").is_file()
    assert main(["experiment", "report", str(db), "--baseline", "nowhere"]) == 2
    assert "--baseline: got 'nowhere'; allowed: a scenario of the results" in (
        capsys.readouterr().err
    )
