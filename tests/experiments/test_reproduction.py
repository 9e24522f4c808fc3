"""The report's opening section for the main job (experiments/paper.toml): each published
row, the authors' system beside it and tested against their trials, the text's reading,
and the best allocator beside the optimum or a stored bound; and the stored bounds."""

from __future__ import annotations

import textwrap

import pytest

from taskstream.conveyor import ConveyorConfig
from taskstream.exact import clairvoyant_bound
from taskstream.experiments import ResultStore, parse, published_trials, run_experiment
from taskstream.experiments.bounds import stored_bound, stored_bounds
from taskstream.experiments.document import render_markdown
from taskstream.experiments.report import cells_of, write_report
from taskstream.experiments.report.reproduction import reproduction_blocks
from taskstream.experiments.stats import mean_interval, two_sample_test

FILE = textwrap.dedent(
    """\
    [experiment]
    name = "reproduced"
    seed = 3
    trials = 6

    [[allocator]]
    label = "Random (authors')"
    name = "random"
    preset = "boxpusher"
    published = "random"

    [[allocator]]
    label = "Greedy (authors')"
    name = "greedy"
    preset = "boxpusher"
    published = "greedy"

    [[allocator]]
    label = "Random"
    name = "random"
    paper = "random"

    [[allocator]]
    label = "Greedy"
    name = "greedy"
    paper = "greedy"

    [[allocator]]
    label = "Heuristic"
    name = "heuristic"

    [[scenario]]
    name = "authors-n5"
    preset = "boxpusher"
    arrivals = "boxpusher"
    n = 5
    allocators = ["Random (authors')", "Greedy (authors')"]

    [[scenario]]
    name = "n5"
    arrivals = "paper"
    n = 5
    allocators = ["Random", "Greedy", "Heuristic"]
    """
)


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    db = tmp_path_factory.mktemp("reproduced") / "r.sqlite"
    run_experiment(parse(FILE), db, jobs=1, progress=False)
    with ResultStore(db) as store:
        return store.rows()


def _section(md: str) -> str:
    start = md.index("## The paper reproduced")
    return md[start : md.index("\n## ", start + 1)]


def _table_row(section: str, first: str, n: int) -> list[str]:
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        if cells[:2] == [first, str(n)]:
            return cells
    raise AssertionError(f"no row {first}, n = {n}")


def _cells(section: str, start: str) -> list[str]:
    line = next(x for x in section.splitlines() if x.startswith(start))
    return [c.strip() for c in line.strip("|").split("|")]


def _rewards(rows, scenario, allocator):
    return [
        r["total_reward"] for r in rows if (r["scenario"], r["allocator"]) == (scenario, allocator)
    ]


def test_each_published_row_stands_beside_the_authors_system_and_the_texts_reading(rows, tmp_path):
    md = write_report(rows, tmp_path / "report", viewers=False).markdown.read_text()
    section = _section(md)
    assert md.index("## The paper reproduced") < md.index("## The paper's tables")
    for paper, published, label in (("Random policy", "random", "Random"),
                                     ("Greedy policy", "greedy", "Greedy")):  # fmt: skip
        row = _table_row(section, paper, 5)
        ours = _rewards(rows, "authors-n5", f"{label} (authors')")
        theirs = published_trials()[(published, 5)].values("total_reward")
        interval = mean_interval(ours)
        assert row[3] == f"{interval.mean:.1f} ± {interval.half_width:.1f}"
        test = two_sample_test(ours, theirs)
        assert float(row[4]) == pytest.approx(test.welch_p, abs=5e-4)
        assert row[6] == ("differs" if test.rejects(0.01) else "agrees")
        read = mean_interval(_rewards(rows, "n5", label))
        assert row[7] == f"{read.mean:.1f} ± {read.half_width:.1f}"
    # The rows the experiment did not run are listed as such, not left out.
    assert _table_row(section, "MCTS, heuristic rollouts", 13)[3] == "not run"
    assert "docs/fidelity.md" in section


def test_the_best_allocator_stands_beside_the_optimum_or_the_stored_bound(rows, tmp_path):
    md = write_report(rows, tmp_path / "report", viewers=False).markdown.read_text()
    adds = _section(md).split("### What taskstream adds")[1]
    best = max(("Random", "Greedy", "Heuristic"), key=lambda a: sum(_rewards(rows, "n5", a)))
    row = _cells(adds, "| 5 |")
    mean = mean_interval(_rewards(rows, "n5", best)).mean
    assert row[1] == best
    assert row[3].startswith("the bound, 57.00")  # no exact solve here: the stored bound
    assert float(row[4]) == pytest.approx(57.000591 - mean, abs=0.006)
    # With the exact solution given, the optimum (the V* policy on the sequence) instead.
    exact = {"n5": {"allocators": {"optimal": {"total_reward": 56.4886, "packed": 10.5}}}}
    md = render_markdown(reproduction_blocks(cells_of(rows), exact))
    row = _cells(md.split("### What taskstream adds")[1], "| 5 |")
    assert row[3] == "the optimum, 56.49"
    assert row[4] == f"{56.4886 - mean:.2f}"


def test_an_experiment_without_both_readings_has_no_such_section(rows, tmp_path):
    text_only = [r for r in rows if r["scenario"] == "n5"]
    md = write_report(text_only, tmp_path / "report", viewers=False).markdown.read_text()
    assert "## The paper reproduced" not in md


@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("preset, arrivals", [("spec", "paper"), ("boxpusher", "boxpusher")])
def test_stored_bounds_are_the_bounds_computed_again(preset, arrivals, n):
    config = ConveyorConfig.preset(preset, n=n)
    stored = stored_bound(config, arrivals)
    if stored is None:
        assert (preset, n) == ("boxpusher", 3)  # not stored: nothing to check
        return
    computed = clairvoyant_bound(config, arrivals)
    assert stored.total_reward == pytest.approx(computed.total_reward, abs=1e-6)
    assert stored.packed == pytest.approx(computed.packed, abs=1e-6)
    assert stored.reachable_states == computed.reachable_states


def test_a_stored_bound_stands_for_exactly_its_configuration():
    assert stored_bound(ConveyorConfig(n=13), "paper").total_reward == 55.585134
    assert stored_bound(ConveyorConfig(n=13, lr_bias=1), "paper") is None
    assert stored_bound(ConveyorConfig(n=13), "boxpusher") is None
    assert stored_bound(ConveyorConfig(n=13, horizon=20), "paper") is None
    boxpusher9 = ConveyorConfig.preset("boxpusher", n=9)
    assert stored_bound(boxpusher9, "boxpusher").total_reward == 58.651407
    boxpusher13 = ConveyorConfig.preset("boxpusher", n=13)
    assert stored_bound(boxpusher13, "boxpusher").total_reward == 57.995778
    assert stored_bound(boxpusher13, "paper") is None
    assert len({(b.preset, b.arrivals, b.n) for b in stored_bounds()}) == len(stored_bounds())
