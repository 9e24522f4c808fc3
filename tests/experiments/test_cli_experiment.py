"""`taskstream experiment run|report|export`, as a user types them."""

from __future__ import annotations

from exp_helpers import SMALL

from taskstream.cli import main
from taskstream.experiments import ResultStore, parse


def test_run_report_export(small_file, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["experiment", "run", str(small_file), "--jobs", "1", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "15 trials run, 0 already stored, 0 failed" in out
    db = tmp_path / "results" / "small.sqlite"
    with ResultStore(db) as store:
        assert store.count() == parse(SMALL).n_trials
    assert main(["experiment", "run", str(small_file), "--jobs", "1", "--quiet"]) == 0
    assert "0 trials run, 15 already stored" in capsys.readouterr().out

    assert main(["experiment", "report", str(db)]) == 0
    out = capsys.readouterr().out
    assert "results/small-report/report.html" in out
    assert (tmp_path / "results" / "small-report" / "report.md").is_file()

    assert main(["experiment", "export", str(db), "--format", "csv"]) == 0
    assert (tmp_path / "results" / "small.csv").read_text().count("\n") == 16


def test_mistakes_are_one_line(small_file, tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(small_file.read_text().replace("n = 9", "n = 99"))
    assert main(["experiment", "run", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("taskstream experiment: error: ") and "\n" not in err
    assert "bad.toml:30: scenario[1].n: got 99; allowed: an integer from 1 to 62" in err
    assert main(["experiment", "report", str(tmp_path / "none.sqlite")]) == 2
    assert "no file" in capsys.readouterr().err
