"""The clairvoyant bound over the fixed sequence's reachable states (`clairvoyant_bound`)
equals `solve`'s clairvoyant column; its relaxation is an upper bound on it."""

import json

import pytest

from taskstream.cli import main
from taskstream.conveyor import ConveyorConfig
from taskstream.exact import exact_values, solve
from taskstream.exact.clairvoyant import clairvoyant_bound


def _config(rules: str, n: int) -> ConveyorConfig:
    return ConveyorConfig(n=n) if rules == "spec" else ConveyorConfig.preset("boxpusher", n=n)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
@pytest.mark.parametrize("rules,arrivals", [("spec", "paper"), ("boxpusher", "boxpusher")])
def test_equals_the_solvers_clairvoyant_column(rules, arrivals, n):
    config = _config(rules, n)
    bound = clairvoyant_bound(config, arrivals)
    reward, packed = solve(config, bound.sequence).values["fixed"]["clairvoyant"]
    assert bound.total_reward == pytest.approx(reward, abs=1e-9)
    assert bound.packed == pytest.approx(packed, abs=1e-9)
    assert bound.relax is None


def test_a_short_horizon_and_another_sequence():
    config = ConveyorConfig(n=3, horizon=8, lr_bias=1)
    bound = clairvoyant_bound(config, "10110111", parallel=True)
    reward, packed = solve(config, "10110111").values["fixed"]["clairvoyant"]
    assert bound.total_reward == pytest.approx(reward, abs=1e-9)
    assert bound.packed == pytest.approx(packed, abs=1e-9)


@pytest.mark.parametrize("rules,arrivals", [("spec", "paper"), ("boxpusher", "boxpusher")])
def test_the_relaxation_is_above_the_bound(rules, arrivals):
    config = _config(rules, 3)
    exact = clairvoyant_bound(config, arrivals)
    relaxed = clairvoyant_bound(config, arrivals, relax="tireless")
    assert relaxed.total_reward >= exact.total_reward - 1e-9
    assert relaxed.reachable_states < exact.reachable_states


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"sequence": "bernoulli"}, "sequence: got 'bernoulli'"),
        ({"sequence": None}, "sequence: got None"),
        ({"relax": "lazy"}, "relax: got 'lazy'"),
        ({"max_bytes": 1000}, "n: got 3"),
    ],
)
def test_one_line_errors(kwargs, message):
    kwargs.setdefault("sequence", "paper")
    with pytest.raises(ValueError, match=message) as err:
        clairvoyant_bound(ConveyorConfig(n=3), **kwargs)
    assert "\n" not in str(err.value)


def test_exact_values_gives_the_bound_beyond_the_limit():
    config = ConveyorConfig(n=3)
    values = exact_values(config, "paper", max_bytes=1000, bound=True)
    assert values["v_star"] is None and values["allocators"] is None
    expected = clairvoyant_bound(config, "paper").total_reward
    assert values["optimum"]["total_reward"] == pytest.approx(expected, abs=1e-12)
    assert values["bound"]["relax"] is None and values["optimum_kind"] == "clairvoyant"
    with pytest.raises(ValueError, match="n: got 3"):
        exact_values(config, "paper", max_bytes=1000)


def test_cli_bound_only(capsys):
    assert main(["optimal", "--n", "2", "--bound-only", "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    expected = clairvoyant_bound(ConveyorConfig(n=2), "paper").total_reward
    assert values["bound"]["total_reward"] == pytest.approx(expected, abs=1e-12)
    assert main(["optimal", "--n", "2", "--relax", "tireless"]) == 0
    assert "relaxed bound: total reward" in capsys.readouterr().out


def test_cli_one_line_errors(capsys):
    assert main(["optimal", "--n", "2", "--bound-only", "--arrivals", "bernoulli"]) == 2
    err = capsys.readouterr().err.strip()
    assert "arrivals: got 'bernoulli'" in err and "\n" not in err


def test_a_checkpointed_solve_resumes_where_it_stopped(tmp_path):
    """Stopped in the backward pass, a solve resumes from the stages its folder kept and
    gives the bound of one uninterrupted; another solve's folder is refused."""
    config = ConveyorConfig(n=3, horizon=10)
    whole = clairvoyant_bound(config, "paper")

    class StoppedError(Exception):
        pass

    def stop_midway(phase, done, total):
        if phase == "backward" and done == 4:
            raise StoppedError

    folder = tmp_path / "bound"
    with pytest.raises(StoppedError):
        clairvoyant_bound(config, "paper", checkpoint=folder, progress=stop_midway)
    kept = sorted(p.name for p in folder.glob("*.npy"))
    assert kept == ["backward-006.npy"] + [f"forward-{t:03d}.npy" for t in range(1, 11)]
    seen = []
    resumed = clairvoyant_bound(
        config, "paper", checkpoint=folder, progress=lambda *a: seen.append(a)
    )
    assert resumed.total_reward == whole.total_reward and resumed.packed == whole.packed
    assert resumed.reachable_states == whole.reachable_states
    assert [a for a in seen if a[0] == "forward"] == []  # nothing done twice
    assert [a[1] for a in seen if a[0] == "backward"] == [5, 6, 7, 8, 9, 10]
    with pytest.raises(ValueError, match="checkpoint: .* holds the stages of another solve"):
        clairvoyant_bound(ConveyorConfig(n=3, horizon=10, lr_bias=1), "paper", checkpoint=folder)


def test_cli_checkpoint(tmp_path, capsys):
    folder = tmp_path / "bound"
    assert main(["optimal", "--n", "2", "--checkpoint", str(folder), "--json"]) == 0
    values = json.loads(capsys.readouterr().out)
    expected = clairvoyant_bound(ConveyorConfig(n=2), "paper").total_reward
    assert values["bound"]["total_reward"] == pytest.approx(expected, abs=1e-12)
    assert (folder / "backward-000.npy").exists()


def test_threads_find_the_same_stages_and_bound():
    config = ConveyorConfig(n=4, horizon=12)
    one = clairvoyant_bound(config, "paper")
    threaded = clairvoyant_bound(config, "paper", parallel=True)
    assert threaded.reachable_states == one.reachable_states
    assert threaded.largest_stage == one.largest_stage
    assert threaded.total_reward == pytest.approx(one.total_reward, abs=1e-12)


def test_a_damaged_checkpoint_is_computed_again_and_a_bad_folder_refused(tmp_path):
    config = ConveyorConfig(n=2, horizon=8)
    whole = clairvoyant_bound(config, "paper")
    folder = tmp_path / "bound"
    clairvoyant_bound(config, "paper", checkpoint=folder)
    (folder / "forward-003.npy").write_bytes(b"")  # as a crash of the disk might leave it
    (folder / "backward-000.npy").rename(folder / "backward-002.npy")  # the wrong stage's
    with pytest.warns(UserWarning) as caught:
        again = clairvoyant_bound(config, "paper", checkpoint=folder)
    said = " ".join(str(w.message) for w in caught)
    assert "forward-003.npy set aside" in said and "backward-002.npy set aside" in said
    assert again.total_reward == whole.total_reward
    assert (folder / "forward-003.damaged").exists()
    a_file = tmp_path / "a-file"
    a_file.write_text("")
    with pytest.raises(ValueError, match="checkpoint: got .*a-file.*allowed: a folder"):
        clairvoyant_bound(config, "paper", checkpoint=a_file)
