"""experiments/hidden-human.toml: what it asks for, and a tiny version of it (two trials,
a few steps, small budgets) run and reported end to end through the command line."""

from __future__ import annotations

from pathlib import Path

from taskstream.cli import main
from taskstream.experiments import ResultStore, load

FILE = Path(__file__).resolve().parents[2] / "experiments" / "hidden-human.toml"
PLANNERS = ["oracle", "belief-search", "most-probable", "prior-mean"]


def test_the_file_poses_the_four_planners_at_n5_and_n9_and_the_optimum_at_n3():
    spec = load(FILE, build=False)
    assert spec.name == "hidden-human" and spec.trials == 200
    assert [a.name for a in spec.allocators] == PLANNERS + ["pomdp-optimal"]
    assert all(a.options_dict == {"iterations": 8000} for a in spec.allocators[:4])
    scenarios = {s.name: s for s in spec.scenarios}
    assert list(scenarios) == ["n5", "n9", "n3-exact"]
    for name, n, types in (("n5", 5, 15), ("n9", 9, 27), ("n3-exact", 3, 9)):
        prior = scenarios[name].hidden
        assert scenarios[name].config.n == n and len(prior) == types
        assert prior.names == ("lr_bias", "fatigue_rate")
        assert {t["lr_bias"] for t in prior.types()} == set(range(n))  # every cell
        assert len({t["fatigue_rate"] for t in prior.types()}) >= 3
    assert [s.trials for s in spec.scenarios] == [None, 60, None]
    assert [s.name for s in spec.scenarios if s.exact] == ["n3-exact"]
    assert scenarios["n3-exact"].arrivals == "bernoulli"
    assert all(scenarios[s].arrivals == "paper" for s in ("n5", "n9"))
    assert "POMDP optimum" not in scenarios["n5"].allocators


def _tiny(tmp_path: Path) -> Path:
    text = FILE.read_text(encoding="utf-8")
    assert text.count("iterations = 8000") == 4 and text.count("horizon = 6") == 1
    text = (
        text.replace("trials = 200", "trials = 2")
        .replace("trials = 60", "trials = 2")
        .replace("iterations = 8000", "iterations = 40")
    )
    text = text.replace("n = 5\n", "n = 5\nhorizon = 4\n").replace(
        "n = 9\n", "n = 9\nhorizon = 4\n"
    )
    text = text.replace("horizon = 6", "horizon = 3")
    path = tmp_path / "hidden-human.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_tiny_version_runs_and_reports_end_to_end(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = _tiny(tmp_path)
    assert main(["experiment", "run", str(path), "--jobs", "1", "--quiet"]) == 0
    assert "26 trials run, 0 already stored, 0 failed" in capsys.readouterr().out
    db = tmp_path / "results" / "hidden-human.sqlite"
    with ResultStore(db) as store:
        exact = store.exact("hidden-human")
    assert set(exact) == {"n3-exact"}
    values = exact["n3-exact"]["exact_values"]
    assert values["pomdp_value"] <= values["oracle_value"] + 1e-9
    assert main(["experiment", "report", str(db), "--no-viewers"]) == 0
    out = tmp_path / "results" / "hidden-human-report"
    section = (out / "report.md").read_text().split("## The hidden human")[1].split("\n## ")[0]
    for scenario, n in (("n5", 5), ("n9", 9), ("n3-exact", 3)):
        assert f"### Scenario {scenario} (n = {n})" in section
        assert (out / f"belief-{scenario}.png").is_file()
    assert "of it that belief search closes" in section or "Belief search closes" in section
    assert "The POMDP's exact optimum" in section
